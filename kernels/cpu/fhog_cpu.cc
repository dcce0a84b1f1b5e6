#include "kernels/cpu/fhog_cpu.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "kernels/backend.h"
#include "kernels/cpu/parallel_cpu.h"

namespace wingman::kernels::cpu {
namespace {

constexpr int kOrientations = 9;          // unsigned orientations over 180 degrees
constexpr float kTruncation = 0.2f;       // voc-release5: min(h / norm, 0.2)
constexpr float kTextureWeight = 0.2357f; // voc-release5: 1 / sqrt(18)
constexpr float kEps = 1e-4f;

// Unit vectors of the 9 orientation bin centers, angle o * 20 degrees.
struct OrientationTable {
  float u[kOrientations];
  float v[kOrientations];
  std::int32_t u_bits[kOrientations];  // the same as bit patterns
  std::int32_t v_bits[kOrientations];
  OrientationTable() {
    for (int o = 0; o < kOrientations; ++o) {
      const double a = o * M_PI / kOrientations;
      u[o] = static_cast<float>(std::cos(a));
      v[o] = static_cast<float>(std::sin(a));
      std::memcpy(&u_bits[o], &u[o], sizeof u[o]);
      std::memcpy(&v_bits[o], &v[o], sizeof v[o]);
    }
  }
};

}  // namespace

void ComputeFhog(const PlaneView& patch, int cell_size, FeatureMap* out, float share_band_degrees) {
  assert(cell_size >= 1 && patch.rows % cell_size == 0 && patch.cols % cell_size == 0);
  static const OrientationTable kTable;

  const int hb = patch.rows / cell_size;  // histogram grid incl. the border ring
  const int wb = patch.cols / cell_size;
  assert(hb >= 3 && wb >= 3);
  const int rows = hb - 2;
  const int cols = wb - 2;

  // 1. Orientation histograms with bilinear spatial interpolation (voc-release5 "hist").
  // The histogram grid carries one extra ring of cells on every side so that the four votes of
  // a pixel need no bounds checks; the ring is discarded (voc-release5 drops those votes).
  const int hw = wb + 2;
  thread_local std::vector<float> padded;
  padded.assign(static_cast<size_t>(hb + 2) * hw * 18, 0.f);
  auto bin = [&](int by, int bx) {
    return padded.data() + (static_cast<size_t>(by + 1) * hw + (bx + 1)) * 18;
  };
  // Per column: the left cell of its bilinear pair and the weight of the right one.
  const float inv_cell = 1.f / cell_size;
  thread_local std::vector<int> cell_x;
  thread_local std::vector<float> weight_x;
  cell_x.resize(patch.cols);
  weight_x.resize(patch.cols);
  for (int x = 0; x < patch.cols; ++x) {
    const float xp = (x + 0.5f) * inv_cell - 0.5f;
    cell_x[x] = static_cast<int>(std::floor(xp));
    weight_x[x] = xp - cell_x[x];
  }
  thread_local std::vector<float> gx, gy, mag, best, mag1, mag2;
  thread_local std::vector<int> best_o, negative, bin1, bin2;
  // The nearest axis's cos and sin, as float bit patterns (blended as integers: exact, and the
  // loop stays vectorizable).
  thread_local std::vector<std::int32_t> best_u, best_v;
  for (auto* v : {&gx, &gy, &mag, &best, &mag1, &mag2}) v->resize(patch.cols);
  for (auto* v : {&best_o, &negative, &bin1, &bin2, &best_u, &best_v}) v->resize(patch.cols);
  const VoteShare share = VoteShareFor(share_band_degrees);  // once, not per row
  for (int y = 1; y < patch.rows - 1; ++y) {
    const float* prev = patch.row(y - 1);
    const float* row = patch.row(y);
    const float* next = patch.row(y + 1);
    // Gradients and magnitudes of the row first (a loop the compiler vectorizes).
    for (int x = 1; x < patch.cols - 1; ++x) {
      gx[x] = row[x + 1] - row[x - 1];
      gy[x] = next[x] - prev[x];
      mag[x] = std::sqrt(gx[x] * gx[x] + gy[x] * gy[x]);
    }
    const float yp = (y + 0.5f) * inv_cell - 0.5f;
    const int iyp = static_cast<int>(std::floor(yp));
    const float vy0 = yp - iyp;
    const float vy1 = 1.f - vy0;
    // Every pixel's nearest of the 18 signed orientations: the unsigned bin o whose axis has the
    // largest |dot product| with the gradient, then o + 9 when the gradient points the other
    // way. Bin-major loops over the row keep this branch-free and vectorizable.
    for (int x = 1; x < patch.cols - 1; ++x) {
      best[x] = -1.f;
      negative[x] = 0;
      best_o[x] = 0;
      best_u[x] = 0;
      best_v[x] = 0;
    }
    const int end = patch.cols - 1;
    {
      const float* __restrict pgx = gx.data();
      const float* __restrict pgy = gy.data();
      float* __restrict pbest = best.data();
      std::int32_t* __restrict pu = best_u.data();
      std::int32_t* __restrict pv = best_v.data();
      int* __restrict pneg = negative.data();
      int* __restrict po = best_o.data();
      for (int o = 0; o < kOrientations; ++o) {
        const float u = kTable.u[o];
        const float v = kTable.v[o];
        const std::int32_t u_bits = kTable.u_bits[o];
        const std::int32_t v_bits = kTable.v_bits[o];
        // (The streams do not overlap; without the pragma there are too many of them for GCC's
        // run-time alias checks, and the loop would not vectorize.)
#pragma GCC ivdep
        for (int x = 1; x < end; ++x) {
          // Arithmetic selects instead of branches: gradients of real images change direction
          // often enough that a branch here mispredicts badly.
          const float dot = u * pgx[x] + v * pgy[x];
          const float a = std::abs(dot);
          const int better = a > pbest[x];
          pbest[x] = std::max(a, pbest[x]);
          po[x] += better * (o - po[x]);
          pneg[x] += better * (static_cast<int>(dot < 0.f) - pneg[x]);
          const std::int32_t keep = better - 1;  // 0 where better, all ones where not
          pu[x] = (u_bits & ~keep) | (pu[x] & keep);
          pv[x] = (v_bits & ~keep) | (pv[x] & keep);
        }
      }
    }
    // Each pixel's two votes: its nearest signed orientation and the next nearest one, the
    // magnitude shared between the two (VoteOrientations), for the whole row (vectorized).
    {
      const float* __restrict pgx = gx.data();
      const float* __restrict pgy = gy.data();
      const float* __restrict pm = mag.data();
      const std::int32_t* __restrict pu = best_u.data();
      const std::int32_t* __restrict pv = best_v.data();
      const int* __restrict po = best_o.data();
      const int* __restrict pneg = negative.data();
      float* __restrict pm1 = mag1.data();
      float* __restrict pm2 = mag2.data();
      int* __restrict pb1 = bin1.data();
      int* __restrict pb2 = bin2.data();
#pragma GCC ivdep
      for (int x = 1; x < end; ++x) {
        float u, v;
        std::memcpy(&u, &pu[x], sizeof u);
        std::memcpy(&v, &pv[x], sizeof v);
        const OrientationVotes ov =
            VoteOrientations(u, v, share, pgx[x], pgy[x], pm[x], po[x], pneg[x] != 0);
        pm1[x] = ov.first_magnitude;
        pm2[x] = ov.second_magnitude;
        pb1[x] = ov.first;
        pb2[x] = ov.second;
      }
    }
    // Then bilinearly into the 2x2 cells around the pixel.
    for (int x = 1; x < end; ++x) {
      if (mag[x] == 0.f) continue;
      const float vx0 = weight_x[x];
      const float vx1 = 1.f - vx0;
      float* top = bin(iyp, cell_x[x]);
      float* bottom = top + static_cast<size_t>(hw) * 18;
      const int b1 = bin1[x], b2 = bin2[x];
      const float m1 = mag1[x], m2 = mag2[x];
      top[b1] += vx1 * vy1 * m1;
      top[18 + b1] += vx0 * vy1 * m1;
      bottom[b1] += vx1 * vy0 * m1;
      bottom[18 + b1] += vx0 * vy0 * m1;
      top[b2] += vx1 * vy1 * m2;
      top[18 + b2] += vx0 * vy1 * m2;
      bottom[b2] += vx1 * vy0 * m2;
      bottom[18 + b2] += vx0 * vy0 * m2;
    }
  }
  // The normalization reads the histograms in place (cells 0..hb-1 of the padded grid).
  auto cell = [&](int by, int bx) -> const float* { return bin(by, bx); };

  // 2. Gradient energy per cell, from the contrast-insensitive sums.
  thread_local std::vector<float> norm;
  norm.assign(static_cast<size_t>(hb) * wb, 0.f);
  for (int by = 0; by < hb; ++by) {
    for (int bx = 0; bx < wb; ++bx) {
      const float* h = cell(by, bx);
      float e = 0.f;
      for (int o = 0; o < kOrientations; ++o) {
        const float s = h[o] + h[o + kOrientations];
        e += s * s;
      }
      norm[static_cast<size_t>(by) * wb + bx] = e;
    }
  }
  auto energy = [&](int by, int bx) { return norm[static_cast<size_t>(by) * wb + bx]; };

  // 3. Normalize and truncate (voc-release5 "features"), inner cells only.
  out->rows = rows;
  out->cols = cols;
  out->channels = kFeatureChannels;
  out->data.assign(static_cast<size_t>(rows) * cols * kFeatureChannels, 0.f);
  const size_t plane = static_cast<size_t>(rows) * cols;
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const int by = y + 1;
      const int bx = x + 1;
      // The four 2x2 blocks containing cell (by, bx).
      const float n[4] = {
          1.f / std::sqrt(energy(by, bx) + energy(by, bx + 1) + energy(by + 1, bx) +
                          energy(by + 1, bx + 1) + kEps),
          1.f / std::sqrt(energy(by - 1, bx) + energy(by - 1, bx + 1) + energy(by, bx) +
                          energy(by, bx + 1) + kEps),
          1.f / std::sqrt(energy(by, bx - 1) + energy(by, bx) + energy(by + 1, bx - 1) +
                          energy(by + 1, bx) + kEps),
          1.f / std::sqrt(energy(by - 1, bx - 1) + energy(by - 1, bx) + energy(by, bx - 1) +
                          energy(by, bx) + kEps)};
      const float* h = cell(by, bx);
      float* dst = out->data.data() + static_cast<size_t>(y) * cols + x;
      float t[4] = {0.f, 0.f, 0.f, 0.f};
      for (int o = 0; o < 2 * kOrientations; ++o) {
        float sum = 0.f;
        for (int k = 0; k < 4; ++k) {
          const float v = std::min(h[o] * n[k], kTruncation);
          sum += v;
          t[k] += v;
        }
        dst[o * plane] = 0.5f * sum;
      }
      for (int o = 0; o < kOrientations; ++o) {
        const float s = h[o] + h[o + kOrientations];
        float sum = 0.f;
        for (int k = 0; k < 4; ++k) sum += std::min(s * n[k], kTruncation);
        dst[(2 * kOrientations + o) * plane] = 0.5f * sum;
      }
      for (int k = 0; k < 4; ++k) dst[(3 * kOrientations + k) * plane] = kTextureWeight * t[k];
    }
  }

  // 4. Intensity: mean gray of each inner cell, mapped to [-0.5, 0.5].
  float* inten = out->channel(kFhogChannels);
  const float inv_area = 1.f / (255.f * cell_size * cell_size);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      float s = 0.f;
      for (int dy = 0; dy < cell_size; ++dy) {
        const float* p = patch.row((y + 1) * cell_size + dy) + (x + 1) * cell_size;
        for (int dx = 0; dx < cell_size; ++dx) s += p[dx];
      }
      inten[y * cols + x] = s * inv_area - 0.5f;
    }
  }
}

void ComputeFhogBands(const PlaneView& patch, int cell_size, int bands, FeatureMap* out,
                      int min_rows_per_band) {
  const int hb = patch.rows / cell_size;  // cell rows of the patch, incl. the border ring
  const int rows = hb - 2;                // output rows
  bands = std::min(bands, rows / std::max(1, min_rows_per_band));
  if (bands < 2) {
    ComputeFhog(patch, cell_size, out);
    return;
  }
  const int cols = patch.cols / cell_size - 2;
  out->rows = rows;
  out->cols = cols;
  out->channels = kFeatureChannels;
  out->data.resize(static_cast<size_t>(rows) * cols * kFeatureChannels);
  const size_t plane = static_cast<size_t>(rows) * cols;
  ParallelFor(bands, true, [&](int first, int last) {
    FeatureMap band;
    for (int k = first; k < last; ++k) {
      // Output rows [a, b). Output row y is patch cell row y + 1; its block normalization reads
      // the energies of cell rows y .. y + 2, whose histograms collect votes from the pixels of
      // cell rows y - 1 .. y + 3 (bilinear spread) plus one pixel row for the gradient. Two cell
      // rows of margin above and four below the band's own rows cover that.
      const int a = rows * k / bands;
      const int b = rows * (k + 1) / bands;
      const int s0 = std::max(0, a - 2);
      const int s1 = std::min(hb, b + 4);
      const PlaneView sub = patch.RowRange(s0 * cell_size, s1 * cell_size);
      ComputeFhog(sub, cell_size, &band);
      // Band output row j is whole-patch output row s0 + j.
      for (int c = 0; c < kFeatureChannels; ++c) {
        for (int y = a; y < b; ++y) {
          std::copy_n(band.channel(c) + static_cast<size_t>(y - s0) * cols, cols,
                      out->data.data() + c * plane + static_cast<size_t>(y) * cols);
        }
      }
    }
  });
}

}  // namespace wingman::kernels::cpu
