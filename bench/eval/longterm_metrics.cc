// VOT-style long-term precision/recall/F and re-detection delays (see longterm_metrics.h).
#include "bench/eval/longterm_metrics.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace wingman::eval {

absl::StatusOr<LongTermScore> ScoreLongTerm(absl::Span<const OptionalBox> results,
                                            absl::Span<const float> confidences,
                                            absl::Span<const OptionalBox> ground_truth,
                                            int init_frame) {
  if (results.size() != ground_truth.size() || confidences.size() != ground_truth.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "long-term scoring: ", results.size(), " results, ", confidences.size(),
        " confidences, ", ground_truth.size(), " ground-truth boxes"));
  }
  const int n = static_cast<int>(ground_truth.size());
  LongTermScore score;
  int present = 0;
  std::vector<float> thresholds;
  for (int i = init_frame + 1; i < n; ++i) {
    present += ground_truth[i].has_value();
    if (results[i].has_value()) thresholds.push_back(confidences[i]);
  }
  std::sort(thresholds.begin(), thresholds.end());
  thresholds.erase(std::unique(thresholds.begin(), thresholds.end()), thresholds.end());
  for (float tau : thresholds) {
    double iou_sum = 0.0;
    int predicted = 0;
    for (int i = init_frame + 1; i < n; ++i) {
      if (!results[i].has_value() || confidences[i] < tau) continue;
      ++predicted;
      if (ground_truth[i].has_value()) iou_sum += IoU(*results[i], *ground_truth[i]);
    }
    const double p = predicted > 0 ? iou_sum / predicted : 0.0;
    const double r = present > 0 ? iou_sum / present : 0.0;
    const double f = p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
    if (f > score.f) {
      score.f = f;
      score.precision = p;
      score.recall = r;
      score.threshold = tau;
    }
  }
  for (int i = std::max(1, init_frame + 1); i < n; ++i) {
    if (!ground_truth[i].has_value() || ground_truth[i - 1].has_value()) continue;
    int delay = -1;
    for (int j = i; j < n && ground_truth[j].has_value(); ++j) {
      if (results[j].has_value() && IoU(*results[j], *ground_truth[j]) > kRedetectionIoU) {
        delay = j - i;
        break;
      }
    }
    score.reappearances.push_back(i);
    score.redetection_delays.push_back(delay);
  }
  return score;
}

}  // namespace wingman::eval
