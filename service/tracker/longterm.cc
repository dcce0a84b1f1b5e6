// Block geometry, SCR, TS and the dynamic-template rule (see longterm.h).
#include "service/tracker/longterm.h"

#include <algorithm>
#include <cmath>

namespace wingman::longterm {

std::vector<Block> BlockGrid(cv::Point2f area_center, cv::Size2f area, int n, cv::Size2f window,
                             cv::Size cells) {
  std::vector<Block> blocks;
  if (n < 1) return blocks;
  float bw = area.width / static_cast<float>(n);
  float bh = area.height / static_cast<float>(n);
  if (cells.width > 0 && cells.height > 0) {
    const float cell_x = window.width / static_cast<float>(cells.width);
    const float cell_y = window.height / static_cast<float>(cells.height);
    bw = std::max(1.f, std::round(bw / cell_x)) * cell_x;
    bh = std::max(1.f, std::round(bh / cell_y)) * cell_y;
  }
  // Block (r, c) at area_center + (c - (n - 1) / 2, r - (n - 1) / 2) * spacing: without rounding
  // this is area top-left + (c + 0.5) * a / n.
  const float mid = 0.5f * static_cast<float>(n - 1);
  blocks.reserve(static_cast<size_t>(n) * n);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      blocks.push_back({{area_center.x + (static_cast<float>(c) - mid) * bw,
                         area_center.y + (static_cast<float>(r) - mid) * bh},
                        window, r, c});
    }
  }
  return blocks;
}

cv::Point2f BlockPeakToFrame(const Block& block, cv::Size cells, cv::Point2f shift_cells) {
  const float px_x = cells.width > 0 ? block.window.width / cells.width : 0.f;
  const float px_y = cells.height > 0 ? block.window.height / cells.height : 0.f;
  return {block.center.x + shift_cells.x * px_x, block.center.y + shift_cells.y * px_y};
}

std::vector<float> ScaleFactors(int n, float step) {
  if (n < 2 || !(step > 1.f)) return {1.f};
  std::vector<float> factors;
  factors.reserve(static_cast<size_t>(n));
  const float mid = 0.5f * static_cast<float>(n - 1);
  for (int k = 0; k < n; ++k) factors.push_back(std::pow(step, static_cast<float>(k) - mid));
  return factors;
}

int GridForScale(int n, float factor, int max_n) {
  if (n < 1 || !(factor > 0.f)) return std::max(0, std::min(n, max_n));
  // A tolerance keeps n / factor that is a whole number up to rounding on that number.
  const int g = static_cast<int>(std::ceil(static_cast<float>(n) / factor - 1e-3f));
  return std::clamp(g, 1, std::max(1, max_n));
}

cv::Point2f InsideFrame(cv::Point2f c, cv::Size2f w, cv::Size frame) {
  auto axis = [](float v, float half, float extent) {
    if (2.f * half >= extent) return 0.5f * extent;
    return std::clamp(v, half, extent - half);
  };
  return {axis(c.x, 0.5f * w.width, static_cast<float>(frame.width)),
          axis(c.y, 0.5f * w.height, static_cast<float>(frame.height))};
}

cv::Rect2f SearchArea(const BlockSearchSpec& spec, int repetition, cv::Size frame) {
  const float g = std::pow(std::max(1.f, spec.growth), static_cast<float>(std::max(0, repetition)));
  auto grow = [&](float a, int extent) {
    return std::max(a, std::min(a * g, static_cast<float>(extent)));
  };
  const cv::Size2f area(grow(spec.area.width, frame.width), grow(spec.area.height, frame.height));
  const cv::Point2f center = InsideFrame(spec.center, area, frame);
  return {center.x - 0.5f * area.width, center.y - 0.5f * area.height, area.width, area.height};
}

std::vector<Block> BlockSearch(const BlockSearchSpec& spec, int repetition, cv::Size frame) {
  const cv::Rect2f rect = SearchArea(spec, repetition, frame);
  const cv::Size2f area = rect.size();
  const float ratio = std::max(area.width / std::max(1e-6f, spec.area.width),
                               area.height / std::max(1e-6f, spec.area.height));
  const int max_grid = std::max(spec.grid, spec.max_grid);
  const int grid =
      std::min(max_grid, static_cast<int>(std::ceil(static_cast<float>(spec.grid) * ratio - 1e-3f)));
  const cv::Point2f center(rect.x + 0.5f * rect.width, rect.y + 0.5f * rect.height);
  // The size nearest the current one first (1 itself for an odd count), the others in order.
  std::vector<float> order = spec.factors.empty() ? std::vector<float>{1.f} : spec.factors;
  const auto nearest = std::min_element(order.begin(), order.end(), [](float a, float b) {
    return std::abs(std::log(a)) < std::abs(std::log(b));
  });
  std::rotate(order.begin(), nearest, nearest + 1);
  std::vector<Block> blocks;
  for (float k : order) {
    const std::vector<Block> b =
        BlockGrid(center, area, GridForScale(grid, k, max_grid), spec.window * k, spec.cells);
    blocks.insert(blocks.end(), b.begin(), b.end());
  }
  return blocks;
}

float SizeChangeRatio(absl::Span<const float> sizes, float current) {
  if (sizes.size() < 2 || !(current > 0.f)) return 1.f;
  const size_t half = sizes.size() / 2;
  double sum = 0.0;
  for (size_t i = half; i < sizes.size(); ++i) sum += sizes[i];
  return static_cast<float>(sum / static_cast<double>(sizes.size() - half)) / current;
}

bool ScrOutsideBand(float scr, float band) { return scr > band || scr < 1.f / band; }

namespace {

float Hann(float d) {
  if (std::abs(d) > 0.5f) return 0.f;
  return 0.5f * (1.f + std::cos(2.f * static_cast<float>(CV_PI) * d));
}

float Ratio(float a, float b) {
  if (!(a > 0.f) || !(b > 0.f)) return 1.f;
  return std::max(a / b, b / a);
}

}  // namespace

float TrackingScore(float peak, float usual_peak, cv::Size2f size, cv::Size2f previous_size,
                    cv::Point2f displacement, cv::Size2f window, float penalty_k,
                    float window_weight) {
  const float rel = usual_peak > 0.f ? std::clamp(peak / usual_peak, 0.f, 1.f) : 0.f;
  const float r = size.height > 0.f ? size.width / size.height : 1.f;
  const float rp = previous_size.height > 0.f ? previous_size.width / previous_size.height : 1.f;
  const float s = std::sqrt(std::max(0.f, size.area()));
  const float sp = std::sqrt(std::max(0.f, previous_size.area()));
  const float penalty = std::exp(-penalty_k * (Ratio(r, rp) * Ratio(s, sp) - 1.f));
  const float dx = window.width > 0.f ? displacement.x / window.width : 0.f;
  const float dy = window.height > 0.f ? displacement.y / window.height : 0.f;
  return (1.f - window_weight) * rel * penalty + window_weight * Hann(dx) * Hann(dy);
}

int TemplateCount(float apce_ratio, int max_used, float center, float slope) {
  if (max_used <= 1) return 1;
  const float s = 1.f / (1.f + std::exp(slope * (apce_ratio - center)));
  return 1 + static_cast<int>(std::lround((max_used - 1) * s));
}

std::vector<int> SelectTemplates(absl::Span<const float> scores, int count) {
  std::vector<int> chosen;
  if (scores.empty() || count < 1) return chosen;
  chosen.push_back(0);
  // Candidates: 1 .. size - 2 (the newest is never used: it is closest to the current model).
  const int first = 1;
  const int last = static_cast<int>(scores.size()) - 2;
  const int candidates = last - first + 1;
  const int segments = std::min(count - 1, std::max(0, candidates));
  for (int k = 0; k < segments; ++k) {
    const int begin = first + k * candidates / segments;
    const int end = first + (k + 1) * candidates / segments;  // exclusive
    int best = begin;
    for (int i = begin; i < end; ++i) {
      if (scores[i] >= scores[best]) best = i;
    }
    chosen.push_back(best);
  }
  return chosen;
}

}  // namespace wingman::longterm
