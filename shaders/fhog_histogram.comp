#version 450
// fHOG stage 1 of 2 (Felzenszwalb et al., PAMI 2010, voc-release5; the device side of
// kernels/cpu/fhog_cpu.h ComputeFhog, steps 1 and 2): the 18-bin orientation histogram and the
// gradient energy of every cell of every patch, border ring included.
//
// Per pixel (x, y) with 1 <= x < W-1, 1 <= y < H-1: gx = I(x+1, y) - I(x-1, y),
// gy = I(x, y+1) - I(x, y-1), magnitude m = sqrt(gx^2 + gy^2); orientation: the bin o of the 9
// axes (o * 20 deg) with the largest |u_o gx + v_o gy| (the first one on ties), o + 9 when that
// dot product is negative. The pixel votes m into the 2x2 cells around its position
// ((x + 0.5) / cell - 0.5, (y + 0.5) / cell - 0.5), bilinearly; votes falling outside the grid
// are dropped.
//
// A gather instead of the CPU's scatter: one invocation per cell walks the pixels that vote into
// it in raster order (y, then x), so every bin sums the same terms in the same order as the CPU
// and no atomics are needed. Each pixel's gradient and orientation is recomputed by the (up to)
// four cells it votes into: cheap arithmetic on cached loads. (A variant that first computed a
// workgroup tile's pixels once into shared memory was not faster on lavapipe.) `precise` keeps
// each multiply and add separately rounded, like the CPU's float code.
// Energy = sum over the 9 unsigned bins of (h[o] + h[o + 9])^2.
//
// Scratch: histograms P x hb x wb x 18 floats, then energies P x hb x wb floats.
// One invocation per cell: x = cell column, y = cell row, z = patch.

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Patches { float pixels[]; };  // P x H x W
layout(std430, set = 0, binding = 1) writeonly buffer Scratch { float scratch[]; };

layout(push_constant) uniform PushConstants {
  uint hb;         // cell rows of a patch, border ring included (H = hb * cell_size)
  uint wb;         // cell columns (W = wb * cell_size)
  uint cell_size;  // pixels per cell side
  uint patches;    // P
  float inv_cell;  // 1 / cell_size, rounded to float on the host like the CPU's
  float u[9];      // cos(o * pi / 9), from the host (the CPU's table)
  float v[9];      // sin(o * pi / 9)
} pc;

// Gradient magnitude and orientation bin of pixel (x, y), 1 <= x < width-1, 1 <= y < height-1.
void PixelVote(uint base, int width, int x, int y, out float m, out int bo) {
  const uint i = base + uint(y) * uint(width) + uint(x);
  precise float gx = pixels[i + 1] - pixels[i - 1];
  precise float gy = pixels[i + uint(width)] - pixels[i - uint(width)];
  precise float mag = sqrt(gx * gx + gy * gy);
  m = mag;
  float best = -1.0;
  bo = 0;
  for (int o = 0; o < 9; ++o) {
    precise float dot = pc.u[o] * gx + pc.v[o] * gy;
    const float a = abs(dot);
    if (a > best) {
      best = a;
      bo = dot < 0.0 ? o + 9 : o;
    }
  }
}

// The left (top) cell of pixel column (row) x's bilinear pair, computed like the CPU's.
int CellOf(int x) {
  precise float xp = (float(x) + 0.5) * pc.inv_cell - 0.5;
  return int(floor(xp));
}

void main() {
  const uint cx = gl_GlobalInvocationID.x;
  const uint cy = gl_GlobalInvocationID.y;
  const uint p = gl_GlobalInvocationID.z;
  if (cx >= pc.wb || cy >= pc.hb || p >= pc.patches) return;
  const int cs = int(pc.cell_size);
  const int width = int(pc.wb) * cs;
  const int height = int(pc.hb) * cs;
  const uint base = p * uint(width) * uint(height);

  precise float h[18];
  for (int o = 0; o < 18; ++o) h[o] = 0.0;

  // The pixels voting into this cell: those whose left (top) cell is this one or the one before,
  // a contiguous range since the cell index is monotonic in x (y).
  const int icx = int(cx), icy = int(cy);
  int x_lo = icx * cs - cs / 2 - 1, x_hi = icx * cs + cs + cs / 2 + 1;
  while (CellOf(x_lo) < icx - 1) ++x_lo;
  while (CellOf(x_hi) > icx) --x_hi;
  int y_lo = icy * cs - cs / 2 - 1, y_hi = icy * cs + cs + cs / 2 + 1;
  while (CellOf(y_lo) < icy - 1) ++y_lo;
  while (CellOf(y_hi) > icy) --y_hi;
  x_lo = max(x_lo, 1);
  x_hi = min(x_hi, width - 2);
  y_lo = max(y_lo, 1);
  y_hi = min(y_hi, height - 2);
  for (int y = y_lo; y <= y_hi; ++y) {
    precise float yp = (float(y) + 0.5) * pc.inv_cell - 0.5;
    const float fyp = floor(yp);
    const int iyp = int(fyp);
    precise float vy0 = yp - fyp;
    precise float vy1 = 1.0 - vy0;
    const float wy = iyp == icy ? vy1 : vy0;  // this cell is the top or the bottom one
    for (int x = x_lo; x <= x_hi; ++x) {
      precise float xp = (float(x) + 0.5) * pc.inv_cell - 0.5;
      const float fxp = floor(xp);
      const int ixp = int(fxp);
      float m;
      int bo;
      PixelVote(base, width, x, y, m, bo);
      if (m == 0.0) continue;
      precise float vx0 = xp - fxp;
      precise float vx1 = 1.0 - vx0;
      const float wx = ixp == icx ? vx1 : vx0;  // this cell is the left or the right one
      precise float vote = wx * wy * m;
      h[bo] += vote;
    }
  }

  const uint cell = (p * pc.hb + cy) * pc.wb + cx;
  precise float e = 0.0;
  for (int o = 0; o < 9; ++o) {
    scratch[cell * 18u + uint(o)] = h[o];
    scratch[cell * 18u + uint(o + 9)] = h[o + 9];
    precise float s = h[o] + h[o + 9];
    e += s * s;
  }
  scratch[pc.patches * pc.hb * pc.wb * 18u + cell] = e;
}
