#version 450
// fHOG stage 2 of 3 (Felzenszwalb et al., PAMI 2010, voc-release5; the device side of
// kernels/cpu/fhog_cpu.h ComputeFhog, step 2): the 18-bin orientation histogram and the gradient
// energy of every cell of every patch, border ring included, from the pixels' orientation votes
// of fhog_gradient.comp. Each pixel votes its two magnitudes into the 2x2 cells around its position
// ((x + 0.5) / cell - 0.5, (y + 0.5) / cell - 0.5), bilinearly; votes falling outside the grid
// are dropped.
//
// A gather instead of the CPU's scatter: one invocation per cell walks the pixels that vote into
// it in raster order (y, then x), so every bin sums the same terms in the same order as the CPU
// and no atomics are needed. The gradients come computed once per pixel (stage 1); computing them
// here, by each of the cells a pixel votes into (a window of (2 cell + 2)^2 pixels per cell),
// cost fHOG 6x the orientation arithmetic. `precise` keeps each multiply and add separately
// rounded, like the CPU's float code.
// Energy = sum over the 9 unsigned bins of (h[o] + h[o + 9])^2.
//
// Scratch: histograms P x hb x wb x 18 floats, then energies P x hb x wb floats (written here),
// then the votes P x H x W x 3 floats (read). One invocation per cell: x = cell column,
// y = cell row, z = patch.

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) buffer Scratch { float scratch[]; };

layout(push_constant) uniform PushConstants {
  uint hb;         // cell rows of a patch, border ring included (H = hb * cell_size)
  uint wb;         // cell columns (W = wb * cell_size)
  uint cell_size;  // pixels per cell side
  uint patches;    // P
  float inv_cell;  // 1 / cell_size, rounded to float on the host like the CPU's
  float u[9];      // cos(o * pi / 9), from the host (the CPU's table)
  float v[9];      // sin(o * pi / 9)
  float share_lo;  // cpu::VoteShare of the band (the host's floats)
  float share_k;
} pc;

// The two orientation votes of pixel (x, y), 1 <= x < width-1, 1 <= y < height-1 (stage 1's):
// magnitudes m1 into bin b1, m2 into b2.
void PixelVotes(uint base, int width, int x, int y, out float m1, out float m2, out int b1,
                out int b2) {
  const uint i = base + 3u * (uint(y) * uint(width) + uint(x));
  m1 = scratch[i];
  m2 = scratch[i + 1u];
  const int bins = int(scratch[i + 2u]);
  b1 = bins / 18;
  b2 = bins - 18 * b1;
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
  // Stage 1's votes of this patch (they start after the histograms and energies).
  const uint base = pc.patches * pc.hb * pc.wb * 19u + 3u * p * uint(width) * uint(height);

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
      float m1, m2;
      int b1, b2;
      PixelVotes(base, width, x, y, m1, m2, b1, b2);
      if (m1 == 0.0 && m2 == 0.0) continue;
      precise float vx0 = xp - fxp;
      precise float vx1 = 1.0 - vx0;
      const float wx = ixp == icx ? vx1 : vx0;  // this cell is the left or the right one
      precise float vote1 = wx * wy * m1;
      precise float vote2 = wx * wy * m2;
      h[b1] += vote1;
      h[b2] += vote2;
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
