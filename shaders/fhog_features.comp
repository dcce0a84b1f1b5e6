#version 450
// fHOG stage 2 of 2 (the device side of kernels/cpu/fhog_cpu.h ComputeFhog, steps 3 and 4): per
// inner cell, the four 2x2-block normalizations from the energies of the cell and its
// neighbours, truncation at 0.2, the 31 fHOG channels (18 signed orientations, 9 unsigned,
// 4 texture), the mean-intensity channel, an optional window, real or packed complex output.
//
// For cell (by, bx) = (y + 1, x + 1) of the histogram grid (the ring only normalizes):
//   n_k = 1 / sqrt(sum of the energies of block k + eps), blocks k = 0..3 in the CPU's order;
//   signed o:   0.5 * sum_k min(h[o] n_k, 0.2)
//   unsigned o: 0.5 * sum_k min((h[o] + h[o + 9]) n_k, 0.2)
//   texture k:  0.2357 * sum over the 18 signed o of min(h[o] n_k, 0.2)
//   intensity:  sum of the cell's pixels * inv_area - 0.5, inv_area = 1 / (255 cell^2)
// summed in the CPU's order; `precise` keeps each multiply and add separately rounded.
// Output channel-major per patch: out[p][c][y][x], times window[y][x] when a window is given;
// packed output writes channels 2c and 2c + 1 as the real and imaginary parts of complex image
// c, out[p][c][y][x] for c = 0..15 (two real channels per forward FFT; unpack_pairs.comp
// separates their spectra).
// One invocation per output cell: x, y, z = patch.

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Patches { float pixels[]; };  // P x H x W
layout(std430, set = 0, binding = 1) readonly buffer Scratch { float scratch[]; };  // stage 1
layout(std430, set = 0, binding = 2) readonly buffer Window { float window[]; };  // rows x cols
layout(std430, set = 0, binding = 3) writeonly buffer Features { float features[]; };

layout(push_constant) uniform PushConstants {
  uint rows;         // output cells
  uint cols;
  uint cell_size;
  uint patches;      // P
  uint use_window;   // 1: multiply by window[y * cols + x]
  uint packed_pairs;  // 1: channels 2c, 2c + 1 as one complex image c (unpack_pairs.comp)
  float inv_area;    // 1 / (255 * cell_size^2), rounded on the host like the CPU's
} pc;

const float kTruncation = 0.2;
const float kTextureWeight = 0.2357;
const float kEps = 1e-4;

void main() {
  const uint x = gl_GlobalInvocationID.x;
  const uint y = gl_GlobalInvocationID.y;
  const uint p = gl_GlobalInvocationID.z;
  if (x >= pc.cols || y >= pc.rows || p >= pc.patches) return;
  const uint hb = pc.rows + 2u;
  const uint wb = pc.cols + 2u;
  const uint energies = pc.patches * hb * wb * 18u;
  const uint c0 = (p * hb + y) * wb + x;  // cell (by - 1, bx - 1)
  const uint c1 = c0 + wb;                // row by
  const uint c2 = c1 + wb;                // row by + 1
  // e[r][c]: energy of cell (by - 1 + r, bx - 1 + c).
  float e[3][3];
  for (uint c = 0u; c < 3u; ++c) {
    e[0][c] = scratch[energies + c0 + c];
    e[1][c] = scratch[energies + c1 + c];
    e[2][c] = scratch[energies + c2 + c];
  }
  precise float s0 = e[1][1] + e[1][2] + e[2][1] + e[2][2] + kEps;
  precise float s1 = e[0][1] + e[0][2] + e[1][1] + e[1][2] + kEps;
  precise float s2 = e[1][0] + e[1][1] + e[2][0] + e[2][1] + kEps;
  precise float s3 = e[0][0] + e[0][1] + e[1][0] + e[1][1] + kEps;
  precise float n[4];
  n[0] = 1.0 / sqrt(s0);
  n[1] = 1.0 / sqrt(s1);
  n[2] = 1.0 / sqrt(s2);
  n[3] = 1.0 / sqrt(s3);

  const uint hist = (c1 + 1u) * 18u;
  float h[18];
  for (uint o = 0u; o < 18u; ++o) h[o] = scratch[hist + o];

  const uint plane = pc.rows * pc.cols;
  const uint at = y * pc.cols + x;
  const uint first = p * 32u * plane + at;
  const uint pair_first = p * 16u * plane + at;  // packed: complex image of channels 2c, 2c + 1
  const float w = pc.use_window != 0u ? window[at] : 1.0;
  precise float value;
  precise float t[4] = float[4](0.0, 0.0, 0.0, 0.0);
  // One output value: windowed when asked, real or (value, 0).
#define WRITE(channel, v)                                  \
  {                                                        \
    precise float out_v = pc.use_window != 0u ? (v) * w : (v); \
    const uint c_ = uint(channel);                         \
    if (pc.packed_pairs != 0u) {                           \
      features[2u * (pair_first + (c_ >> 1u) * plane) + (c_ & 1u)] = out_v; \
    } else {                                               \
      features[first + c_ * plane] = out_v;                \
    }                                                      \
  }
  for (int o = 0; o < 18; ++o) {
    precise float sum = 0.0;
    for (int k = 0; k < 4; ++k) {
      precise float q = min(h[o] * n[k], kTruncation);
      sum += q;
      t[k] += q;
    }
    value = 0.5 * sum;
    WRITE(o, value);
  }
  for (int o = 0; o < 9; ++o) {
    precise float s = h[o] + h[o + 9];
    precise float sum = 0.0;
    for (int k = 0; k < 4; ++k) sum += min(s * n[k], kTruncation);
    value = 0.5 * sum;
    WRITE(18 + o, value);
  }
  for (int k = 0; k < 4; ++k) {
    value = kTextureWeight * t[k];
    WRITE(27 + k, value);
  }

  // Intensity: the cell's pixels in raster order.
  const int cs = int(pc.cell_size);
  const uint width = wb * pc.cell_size;
  const uint top_left = p * width * hb * pc.cell_size + (y + 1u) * pc.cell_size * width +
                        (x + 1u) * pc.cell_size;
  precise float sum = 0.0;
  for (int dy = 0; dy < cs; ++dy) {
    for (int dx = 0; dx < cs; ++dx) sum += pixels[top_left + uint(dy) * width + uint(dx)];
  }
  value = sum * pc.inv_area - 0.5;
  WRITE(31, value);
#undef WRITE
}
