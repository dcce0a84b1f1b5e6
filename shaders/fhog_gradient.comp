#version 450
// fHOG stage 1 of 3 (Felzenszwalb et al., PAMI 2010, voc-release5; the device side of
// kernels/cpu/fhog_cpu.h ComputeFhog, step 1): every interior pixel's gradient and its two
// orientation votes, computed once, for fhog_histogram.comp to gather.
//
// Per pixel (x, y) with 1 <= x < W-1, 1 <= y < H-1: gx = I(x+1, y) - I(x-1, y),
// gy = I(x, y+1) - I(x, y-1), magnitude m = sqrt(gx^2 + gy^2); nearest orientation: the bin o of
// the 9 axes (o * 20 deg) with the largest |u_o gx + v_o gy| (the first one on ties), o + 9 when
// that dot product is negative; then the magnitude shared between that bin and the next nearest
// one within the band of a bin boundary that share_lo / share_k give (kernels/cpu/fhog_cpu.h
// VoteShare and VoteOrientations, the same operations in the same order).
// `precise` keeps each multiply and add separately rounded, like the CPU's float code, so that
// the votes are the CPU's exactly.
//
// Output: per patch W x H triples (first bin's magnitude, second bin's magnitude, first bin * 18
// + second bin as a float) after the histograms and energies in the scratch buffer
// (FeatureKernels::ScratchBytes); border pixels are not written (no cell reads them). One
// invocation per pixel: x, y, z = patch.

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Patches { float pixels[]; };  // P x H x W
layout(std430, set = 0, binding = 1) writeonly buffer Scratch { float scratch[]; };

layout(push_constant) uniform PushConstants {
  uint hb;         // cell rows of a patch, border ring included (H = hb * cell_size)
  uint wb;         // cell columns (W = wb * cell_size)
  uint cell_size;  // pixels per cell side
  uint patches;    // P
  float inv_cell;  // (stage 2's)
  float u[9];      // cos(o * pi / 9), from the host (the CPU's table)
  float v[9];      // sin(o * pi / 9)
  float share_lo;  // cpu::VoteShare of the band (the host's floats)
  float share_k;
} pc;

void main() {
  const int x = int(gl_GlobalInvocationID.x);
  const int y = int(gl_GlobalInvocationID.y);
  const uint p = gl_GlobalInvocationID.z;
  const int width = int(pc.wb * pc.cell_size);
  const int height = int(pc.hb * pc.cell_size);
  if (x < 1 || y < 1 || x >= width - 1 || y >= height - 1 || p >= pc.patches) return;
  const uint i = p * uint(width) * uint(height) + uint(y) * uint(width) + uint(x);
  precise float gx = pixels[i + 1] - pixels[i - 1];
  precise float gy = pixels[i + uint(width)] - pixels[i - uint(width)];
  precise float mag = sqrt(gx * gx + gy * gy);
  float best = -1.0;
  int o_best = 0;
  bool negative = false;
  for (int o = 0; o < 9; ++o) {
    precise float dot = pc.u[o] * gx + pc.v[o] * gy;
    const float a = abs(dot);
    if (a > best) {
      best = a;
      o_best = o;
      negative = dot < 0.0;
    }
  }
  // VoteOrientations: m sin(delta) from the cross product with the nearest bin's signed axis.
  const int first = negative ? o_best + 9 : o_best;
  precise float axis_cross = pc.u[o_best] * gy - pc.v[o_best] * gx;
  const float cross = negative ? -axis_cross : axis_cross;
  precise float ratio = abs(cross) / mag;
  precise float ramp = (ratio - pc.share_lo) * pc.share_k;
  precise float w = 0.5 * (ramp + abs(ramp));  // max(ramp, 0) exactly, as the CPU's; <= 0.5
  const int second = cross > 0.0 ? (first + 1) % 18 : (first + 17) % 18;
  precise float second_mag = w * mag;
  precise float first_mag = (1.0 - w) * mag;
  const uint base = pc.patches * pc.hb * pc.wb * 19u;  // after histograms (18) and energies (1)
  // A zero gradient votes nothing (the CPU skips it).
  scratch[base + 3u * i] = mag == 0.0 ? 0.0 : first_mag;
  scratch[base + 3u * i + 1u] = mag == 0.0 ? 0.0 : second_mag;
  scratch[base + 3u * i + 2u] = float(first * 18 + second);
}
