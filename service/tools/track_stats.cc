#include "service/tools/track_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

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

std::vector<std::string> ProfileLines(const kernels::BackendProfile& profile,
                                      std::string_view backend, int frames) {
  if (!profile.measured) {
    return {absl::StrCat("profile: the ", std::string(backend),
                         " backend measures nothing (--profile times the Vulkan backend's "
                         "shaders and host phases)")};
  }
  const double per = 1.0 / std::max(1, frames);
  double device_ms = 0.0;
  for (const kernels::BackendProfile::Kernel& k : profile.kernels) device_ms += k.device_ms;
  std::vector<std::string> lines;
  lines.push_back(absl::StrFormat(
      "profile: %s backend, %d frames, %d submissions; per frame: host prepare %.3f ms, "
      "submit+wait %.3f ms (device %.3f ms inside%s)",
      std::string(backend), frames, profile.calls, profile.host_prepare_ms * per,
      profile.host_submit_wait_ms * per, device_ms * per,
      profile.kernels.empty() ? ": the device reports no timestamps" : ""));
  std::vector<kernels::BackendProfile::Kernel> kernels = profile.kernels;
  std::sort(kernels.begin(), kernels.end(),
            [](const auto& a, const auto& b) { return a.device_ms > b.device_ms; });
  for (const kernels::BackendProfile::Kernel& k : kernels) {
    lines.push_back(absl::StrFormat("profile: %-18s %8.3f ms/frame %5.1f %%  %5.2f dispatches/frame",
                                    k.label, k.device_ms * per,
                                    device_ms > 0 ? 100.0 * k.device_ms / device_ms : 0.0,
                                    k.dispatches * per));
  }
  return lines;
}

}  // namespace wingman::tools
