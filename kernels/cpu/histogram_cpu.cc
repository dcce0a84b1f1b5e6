#include "kernels/cpu/histogram_cpu.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace wingman::kernels::cpu {
namespace {

// A pixel rectangle [x0, x1) x [y0, y1) clipped to a w x h grid.
struct Box {
  int x0, y0, x1, y1;
};

Box CenteredBox(const Size& grid, float cx, float cy, float w, float h) {
  Box b{static_cast<int>(std::lround(cx - 0.5f * w)), static_cast<int>(std::lround(cy - 0.5f * h)),
        0, 0};
  b.x1 = b.x0 + std::max(1, static_cast<int>(std::lround(w)));
  b.y1 = b.y0 + std::max(1, static_cast<int>(std::lround(h)));
  b.x0 = std::clamp(b.x0, 0, grid.width);
  b.x1 = std::clamp(b.x1, 0, grid.width);
  b.y0 = std::clamp(b.y0, 0, grid.height);
  b.y1 = std::clamp(b.y1, 0, grid.height);
  return b;
}

inline bool Inside(const Box& b, int x, int y) {
  return x >= b.x0 && x < b.x1 && y >= b.y0 && y < b.y1;
}

}  // namespace

HistogramModelCpu::HistogramModelCpu(const Size& cells, int cell_size, const Size2f& target_cells,
                                     float learning_rate)
    : cells_(cells),
      cell_size_(cell_size),
      target_cells_(target_cells),
      learning_rate_(learning_rate) {}

void HistogramModelCpu::Update(const BinMap& sample, float rate_scale) {
  const Size grid = sample.bins.size();
  const float ppc_x = static_cast<float>(grid.width) / cells_.width;   // sample px per cell
  const float ppc_y = static_cast<float>(grid.height) / cells_.height;
  const float tw = target_cells_.width * ppc_x;
  const float th = target_cells_.height * ppc_y;
  const float cx = 0.5f * grid.width;
  const float cy = 0.5f * grid.height;
  const Box target = CenteredBox(grid, cx, cy, tw, th);
  const Box fg = CenteredBox(grid, cx, cy, 0.8f * tw, 0.8f * th);
  const float pad = 0.5f * (tw + th);
  const Box bg = CenteredBox(grid, cx, cy, tw + pad, th + pad);

  std::vector<float> fg_new(sample.num_bins, 0.f), bg_new(sample.num_bins, 0.f);
  double n_fg = 0.0, n_bg = 0.0;
  for (int y = bg.y0; y < bg.y1; ++y) {
    const std::uint16_t* row = sample.bins.row(y);
    for (int x = bg.x0; x < bg.x1; ++x) {
      if (Inside(fg, x, y)) {
        fg_new[row[x]] += 1.f;
        n_fg += 1.0;
      } else if (!Inside(target, x, y)) {
        bg_new[row[x]] += 1.f;
        n_bg += 1.0;
      }
    }
  }
  const float eta = trained_ ? learning_rate_ * rate_scale : 1.f;
  if (!trained_) {
    fg_.assign(sample.num_bins, 0.f);
    bg_.assign(sample.num_bins, 0.f);
  }
  const float inv_fg = n_fg > 0.0 ? static_cast<float>(1.0 / n_fg) : 0.f;
  const float inv_bg = n_bg > 0.0 ? static_cast<float>(1.0 / n_bg) : 0.f;
  for (int b = 0; b < sample.num_bins; ++b) {
    fg_[b] = (1.f - eta) * fg_[b] + eta * fg_new[b] * inv_fg;
    bg_[b] = (1.f - eta) * bg_[b] + eta * bg_new[b] * inv_bg;
  }
  trained_ = true;
}

void HistogramModelCpu::Likelihood(const BinMap& sample, Plane* likelihood) const {
  assert(trained_ && static_cast<int>(fg_.size()) == sample.num_bins);
  // Per-bin likelihood once, then a lookup per pixel.
  std::vector<float> p(sample.num_bins);
  for (int b = 0; b < sample.num_bins; ++b) {
    const float s = fg_[b] + bg_[b];
    p[b] = s > 0.f ? fg_[b] / s : 0.f;
  }
  likelihood->Create(sample.bins.size());
  for (int y = 0; y < sample.bins.rows(); ++y) {
    const std::uint16_t* in = sample.bins.row(y);
    float* out = likelihood->row(y);
    for (int x = 0; x < sample.bins.cols(); ++x) out[x] = p[in[x]];
  }
}

void HistogramModelCpu::Respond(const BinMap& sample, Plane* response) const {
  Plane lik;
  Likelihood(sample, &lik);
  // Summed-area table, (rows + 1) x (cols + 1) with a zero first row and column, in double:
  // integral(y, x) = sum of lik over [0, x) x [0, y).
  Array2D<double> integral(lik.rows() + 1, lik.cols() + 1, 0.0);
  for (int y = 0; y < lik.rows(); ++y) {
    const float* in = lik.row(y);
    const double* above = integral.row(y);
    double* out = integral.row(y + 1);
    double run = 0.0;
    for (int x = 0; x < lik.cols(); ++x) {
      run += in[x];
      out[x + 1] = above[x + 1] + run;
    }
  }
  const Size grid = sample.bins.size();
  const float ppc_x = static_cast<float>(grid.width) / cells_.width;
  const float ppc_y = static_cast<float>(grid.height) / cells_.height;
  const float tw = target_cells_.width * ppc_x;
  const float th = target_cells_.height * ppc_y;
  const double area = std::max(1.0, static_cast<double>(std::lround(tw))) *
                      std::max(1.0, static_cast<double>(std::lround(th)));
  response->Create(cells_);
  for (int j = 0; j < cells_.height; ++j) {
    const int sy = j <= cells_.height / 2 ? j : j - cells_.height;  // wrapped shift, cells
    for (int i = 0; i < cells_.width; ++i) {
      const int sx = i <= cells_.width / 2 ? i : i - cells_.width;
      const Box b = CenteredBox(grid, 0.5f * grid.width + sx * ppc_x,
                                0.5f * grid.height + sy * ppc_y, tw, th);
      // Divided by the full box area: pixels outside the window count as background, so boxes
      // that reach past the window are not favoured.
      float v = 0.f;
      if (b.x1 > b.x0 && b.y1 > b.y0) {
        const double sum = integral.at(b.y1, b.x1) - integral.at(b.y0, b.x1) -
                           integral.at(b.y1, b.x0) + integral.at(b.y0, b.x0);
        v = static_cast<float>(sum / area);
      }
      response->at(j, i) = v;
    }
  }
}

void MergeResponses(float w, const Plane& histogram, Plane* response) {
  assert(histogram.size() == response->size());
  const double a = 1.f - w, b = w;
  float* r = response->data();
  const float* h = histogram.data();
  for (std::size_t i = 0; i < response->total(); ++i) {
    r[i] = static_cast<float>(r[i] * a + h[i] * b);
  }
}

}  // namespace wingman::kernels::cpu
