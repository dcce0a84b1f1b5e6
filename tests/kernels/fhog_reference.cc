// A direct, unoptimized transcription of voc-release5's features.cc (Felzenszwalb et al.,
// PAMI 2010): bilinear voting into cells, block normalization with truncation at 0.2. The one
// departure, as in ComputeFhog by default: each pixel's vote is shared between its two nearest of
// the 18 orientations (kernels/cpu/fhog_cpu.h VoteOrientations); share_votes = false is
// voc-release5's own voting, all of it to the nearest. Here that is computed from the
// gradient's angle (atan2, in double) rather than from dot and cross products with the bins'
// axes. The test holds the optimized ComputeFhog to it.
#include "tests/kernels/fhog_reference.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "kernels/backend.h"

namespace wingman::testing {
using kernels::kFeatureChannels;
using kernels::kFhogChannels;
using kernels::cpu::FeatureMap;
namespace {

constexpr int kOrientations = 9;          // unsigned orientations over 180 degrees
constexpr float kTruncation = 0.2f;       // voc-release5: min(h / norm, 0.2)
constexpr float kTextureWeight = 0.2357f; // voc-release5: 1 / sqrt(18)
constexpr float kEps = 1e-4f;

}  // namespace

void ReferenceFhog(const cv::Mat& patch, int cell_size, FeatureMap* out,
                   double share_band_degrees) {
  CV_Assert(patch.type() == CV_32FC1 && cell_size >= 1);
  CV_Assert(patch.rows % cell_size == 0 && patch.cols % cell_size == 0);

  const int hb = patch.rows / cell_size;  // histogram grid incl. the border ring
  const int wb = patch.cols / cell_size;
  CV_Assert(hb >= 3 && wb >= 3);
  const int rows = hb - 2;
  const int cols = wb - 2;

  // 1. Orientation histograms with bilinear spatial interpolation (voc-release5 "hist").
  std::vector<float> hist(static_cast<size_t>(hb) * wb * 2 * kOrientations, 0.f);
  auto bin = [&](int by, int bx) { return hist.data() + (static_cast<size_t>(by) * wb + bx) * 18; };
  const float inv_cell = 1.f / cell_size;
  for (int y = 1; y < patch.rows - 1; ++y) {
    const float* prev = patch.ptr<float>(y - 1);
    const float* row = patch.ptr<float>(y);
    const float* next = patch.ptr<float>(y + 1);
    const float yp = (y + 0.5f) * inv_cell - 0.5f;
    const int iyp = static_cast<int>(std::floor(yp));
    const float vy0 = yp - iyp;
    const float vy1 = 1.f - vy0;
    for (int x = 1; x < patch.cols - 1; ++x) {
      const float dx = row[x + 1] - row[x - 1];
      const float dy = next[x] - prev[x];
      const float mag = std::sqrt(dx * dx + dy * dy);
      if (mag == 0.f) continue;
      // The nearest of the 18 signed orientations (bin b centred on b * 20 deg), the angle
      // delta from it, and the next nearest bin on delta's side, which gets
      // 0.5 sin|delta| / sin(10 deg) of the magnitude.
      const double step = M_PI / kOrientations;
      double angle = std::atan2(static_cast<double>(dy), static_cast<double>(dx));
      if (angle < 0.0) angle += 2.0 * M_PI;
      const int nearest = static_cast<int>(std::lround(angle / step)) % (2 * kOrientations);
      double delta = angle - nearest * step;
      if (delta > M_PI) delta -= 2.0 * M_PI;  // the bin at 0 deg seen from just below 360
      const int neighbour =
          (nearest + (delta > 0.0 ? 1 : 2 * kOrientations - 1)) % (2 * kOrientations);
      // Shared within share_band_degrees of the boundary (10 deg from the nearest axis).
      const double lo = std::sin(0.5 * step - share_band_degrees * M_PI / 180.0);
      const double w =
          share_band_degrees > 0.0
              ? std::clamp(0.5 * (std::sin(std::abs(delta)) - lo) / (std::sin(0.5 * step) - lo),
                           0.0, 0.5)
              : 0.0;
      const float xp = (x + 0.5f) * inv_cell - 0.5f;
      const int ixp = static_cast<int>(std::floor(xp));
      const float vx0 = xp - ixp;
      const float vx1 = 1.f - vx0;
      for (const auto& [b, m] : {std::pair<int, double>{nearest, (1.0 - w) * mag},
                                 std::pair<int, double>{neighbour, w * mag}}) {
        const float vote = static_cast<float>(m);
        if (ixp >= 0 && iyp >= 0) bin(iyp, ixp)[b] += vx1 * vy1 * vote;
        if (ixp + 1 < wb && iyp >= 0) bin(iyp, ixp + 1)[b] += vx0 * vy1 * vote;
        if (ixp >= 0 && iyp + 1 < hb) bin(iyp + 1, ixp)[b] += vx1 * vy0 * vote;
        if (ixp + 1 < wb && iyp + 1 < hb) bin(iyp + 1, ixp + 1)[b] += vx0 * vy0 * vote;
      }
    }
  }

  // 2. Gradient energy per cell, from the contrast-insensitive sums.
  std::vector<float> norm(static_cast<size_t>(hb) * wb, 0.f);
  for (int i = 0; i < hb * wb; ++i) {
    const float* h = hist.data() + static_cast<size_t>(i) * 18;
    float e = 0.f;
    for (int o = 0; o < kOrientations; ++o) {
      const float s = h[o] + h[o + kOrientations];
      e += s * s;
    }
    norm[i] = e;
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
      const float* h = bin(by, bx);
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
        const float* p = patch.ptr<float>((y + 1) * cell_size + dy) + (x + 1) * cell_size;
        for (int dx = 0; dx < cell_size; ++dx) s += p[dx];
      }
      inten[y * cols + x] = s * inv_area - 0.5f;
    }
  }
}

}  // namespace wingman::testing
