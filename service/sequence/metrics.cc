#include "service/sequence/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace wingman::eval {
namespace {

bool IsFinite(const cv::Rect2f& r) {
  return std::isfinite(r.x) && std::isfinite(r.y) && std::isfinite(r.width) &&
         std::isfinite(r.height);
}

double ShareAtMost(absl::Span<const double> values, double threshold) {
  if (values.empty()) return 0.0;
  const auto count =
      std::count_if(values.begin(), values.end(), [threshold](double v) { return v <= threshold; });
  return static_cast<double>(count) / static_cast<double>(values.size());
}

}  // namespace

double IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  if (!IsFinite(a) || !IsFinite(b)) return 0.0;
  if (a.width <= 0 || a.height <= 0 || b.width <= 0 || b.height <= 0) return 0.0;
  // Double precision: float rounding would make IoU of identical boxes land a hair below 1.
  const double ix =
      std::max(0.0, std::min<double>(a.x + a.width, b.x + b.width) - std::max<double>(a.x, b.x));
  const double iy =
      std::max(0.0, std::min<double>(a.y + a.height, b.y + b.height) - std::max<double>(a.y, b.y));
  const double intersection = ix * iy;
  const double uni = static_cast<double>(a.width) * a.height +
                     static_cast<double>(b.width) * b.height - intersection;
  if (uni <= 0.0) return 0.0;
  return std::clamp(intersection / uni, 0.0, 1.0);
}

double CenterError(const cv::Rect2f& a, const cv::Rect2f& b) {
  const double dx = (a.x + a.width / 2.0) - (b.x + b.width / 2.0);
  const double dy = (a.y + a.height / 2.0) - (b.y + b.height / 2.0);
  return std::hypot(dx, dy);
}

std::vector<double> OverlapThresholds() {
  std::vector<double> thresholds(kNumOverlapThresholds);
  // i / 20 rather than accumulating 0.05, so that 0.5 and 1 are exact.
  for (int i = 0; i < kNumOverlapThresholds; ++i) {
    thresholds[i] = static_cast<double>(i) / (kNumOverlapThresholds - 1);
  }
  return thresholds;
}

std::vector<double> SuccessCurve(absl::Span<const double> ious) {
  std::vector<double> curve;
  curve.reserve(kNumOverlapThresholds);
  for (double t : OverlapThresholds()) {
    if (ious.empty()) {
      curve.push_back(0.0);
      continue;
    }
    const auto count = std::count_if(ious.begin(), ious.end(), [t](double v) { return v > t; });
    curve.push_back(static_cast<double>(count) / static_cast<double>(ious.size()));
  }
  return curve;
}

double Auc(absl::Span<const double> success_curve) {
  if (success_curve.empty()) return 0.0;
  double sum = 0.0;
  for (double v : success_curve) sum += v;
  return sum / static_cast<double>(success_curve.size());
}

std::vector<double> PrecisionCurve(absl::Span<const double> center_errors) {
  std::vector<double> curve;
  curve.reserve(kMaxLocationErrorPx + 1);
  for (int t = 0; t <= kMaxLocationErrorPx; ++t) curve.push_back(ShareAtMost(center_errors, t));
  return curve;
}

double PrecisionAt(absl::Span<const double> center_errors, double threshold_px) {
  return ShareAtMost(center_errors, threshold_px);
}

absl::StatusOr<SequenceScore> ScoreSequence(absl::Span<const OptionalBox> results,
                                            absl::Span<const OptionalBox> ground_truth) {
  if (results.size() != ground_truth.size()) {
    return absl::InvalidArgumentError(absl::StrCat("ScoreSequence: ", results.size(),
                                                   " results for ", ground_truth.size(),
                                                   " ground-truth frames"));
  }
  SequenceScore score;
  score.frames = static_cast<int>(ground_truth.size());
  for (size_t i = 0; i < ground_truth.size(); ++i) {
    if (!ground_truth[i].has_value()) continue;
    if (results[i].has_value()) {
      score.ious.push_back(IoU(*results[i], *ground_truth[i]));
      score.center_errors.push_back(CenterError(*results[i], *ground_truth[i]));
    } else {
      score.ious.push_back(0.0);
      score.center_errors.push_back(std::numeric_limits<double>::infinity());
    }
  }
  score.present_frames = static_cast<int>(score.ious.size());
  score.success_curve = SuccessCurve(score.ious);
  score.precision_curve = PrecisionCurve(score.center_errors);
  score.success_auc = Auc(score.success_curve);
  score.precision20 = PrecisionAt(score.center_errors, kPrecisionThresholdPx);
  // Absent frames are failures at every threshold: scale by present / all frames.
  const double present_share =
      score.frames == 0 ? 0.0 : static_cast<double>(score.present_frames) / score.frames;
  score.success_auc_all_frames = score.success_auc * present_share;
  score.precision20_all_frames = score.precision20 * present_share;
  return score;
}

absl::StatusOr<std::vector<double>> MeanCurve(absl::Span<const std::vector<double>> curves) {
  if (curves.empty()) return std::vector<double>();
  std::vector<double> mean(curves.front().size(), 0.0);
  for (const std::vector<double>& curve : curves) {
    if (curve.size() != mean.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("MeanCurve: curves of ", mean.size(), " and ", curve.size(), " values"));
    }
    for (size_t i = 0; i < curve.size(); ++i) mean[i] += curve[i];
  }
  for (double& v : mean) v /= static_cast<double>(curves.size());
  return mean;
}

double Median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const size_t mid = values.size() / 2;
  if (values.size() % 2 == 1) return values[mid];
  return (values[mid - 1] + values[mid]) / 2.0;
}

}  // namespace wingman::eval
