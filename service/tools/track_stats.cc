#include "service/tools/track_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace wingman::tools {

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
  const size_t frames = std::min(results.size(), ground_truth.size());
  // Equal lengths by construction, so ScoreSequence cannot fail.
  const eval::SequenceScore s =
      eval::ScoreSequence(results.subspan(0, frames), ground_truth.subspan(0, frames)).value();
  RunScore score;
  score.frames = s.frames;
  score.present_frames = s.present_frames;
  if (!s.ious.empty()) {
    score.mean_iou = std::accumulate(s.ious.begin(), s.ious.end(), 0.0) / s.ious.size();
  }
  score.success_auc = s.success_auc;
  score.precision20 = s.precision20;
  return score;
}

}  // namespace wingman::tools
