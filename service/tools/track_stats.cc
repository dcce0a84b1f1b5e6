#include "service/tools/track_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wingman::tools {

double IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float coords[] = {a.x, a.y, a.width, a.height, b.x, b.y, b.width, b.height};
  for (float c : coords) {
    if (!std::isfinite(c)) return 0.0;
  }
  if (a.width <= 0.f || a.height <= 0.f || b.width <= 0.f || b.height <= 0.f) return 0.0;
  const double iw = std::min<double>(a.x + a.width, b.x + b.width) - std::max<double>(a.x, b.x);
  const double ih = std::min<double>(a.y + a.height, b.y + b.height) - std::max<double>(a.y, b.y);
  if (iw <= 0.0 || ih <= 0.0) return 0.0;
  const double inter = iw * ih;
  const double uni = double{a.width} * a.height + double{b.width} * b.height - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

double CenterError(const cv::Rect2f& a, const cv::Rect2f& b) {
  const double dx = (a.x + a.width / 2.0) - (b.x + b.width / 2.0);
  const double dy = (a.y + a.height / 2.0) - (b.y + b.height / 2.0);
  return std::hypot(dx, dy);
}

double SuccessAuc(absl::Span<const double> ious) {
  if (ious.empty()) return 0.0;
  double sum = 0.0;
  for (int i = 0; i < kNumIouThresholds; ++i) {
    const double t = i / static_cast<double>(kNumIouThresholds - 1);
    const auto above = std::count_if(ious.begin(), ious.end(), [t](double v) { return v > t; });
    sum += static_cast<double>(above) / ious.size();
  }
  return sum / kNumIouThresholds;
}

double PrecisionAt(absl::Span<const double> center_errors, double threshold_px) {
  if (center_errors.empty()) return 0.0;
  const auto within = std::count_if(center_errors.begin(), center_errors.end(),
                                    [threshold_px](double e) { return e <= threshold_px; });
  return static_cast<double>(within) / center_errors.size();
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * (values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (rank - lo) * (values[hi] - values[lo]);
}

RunScore ScoreRun(absl::Span<const std::optional<cv::Rect2f>> results,
                  absl::Span<const std::optional<cv::Rect2f>> ground_truth) {
  RunScore score;
  score.frames = static_cast<int>(std::min(results.size(), ground_truth.size()));
  std::vector<double> ious;
  std::vector<double> errors;
  for (int i = 0; i < score.frames; ++i) {
    if (!ground_truth[i].has_value()) continue;
    if (results[i].has_value()) {
      ious.push_back(IoU(*results[i], *ground_truth[i]));
      errors.push_back(CenterError(*results[i], *ground_truth[i]));
    } else {
      ious.push_back(0.0);
      errors.push_back(std::numeric_limits<double>::infinity());
    }
  }
  score.present_frames = static_cast<int>(ious.size());
  if (!ious.empty()) {
    double sum = 0.0;
    for (double v : ious) sum += v;
    score.mean_iou = sum / ious.size();
  }
  score.success_auc = SuccessAuc(ious);
  score.precision20 = PrecisionAt(errors, kPrecisionThresholdPx);
  return score;
}

}  // namespace wingman::tools
