// Scoring of one wingman-track run: the one-pass-evaluation measures (Wu et al., CVPR 2013) over
// the frames whose ground truth is present, and timing percentiles. Boxes are 0-based cv::Rect2f
// in frame pixels; a missing result box (std::nullopt) means the tracker lost the target.
#ifndef WINGMAN_SERVICE_TOOLS_TRACK_STATS_H_
#define WINGMAN_SERVICE_TOOLS_TRACK_STATS_H_

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/types/span.h"
#include "kernels/backend.h"
#include "service/sequence/metrics.h"

namespace wingman::tools {

// The p-th percentile (p in [0, 100]) with linear interpolation between ranks; NaN when empty.
double Percentile(std::vector<double> values, double p);

// Scores of a run over its frames.
struct RunScore {
  int frames = 0;          // frames processed
  int present_frames = 0;  // frames with ground truth present: the scored frames
  double mean_iou = 0.0;   // over the present frames, lost = 0
  double success_auc = 0.0;
  double precision20 = 0.0;
};

// Scores per-frame results against ground truth with eval::ScoreSequence (service/sequence/
// metrics.h; extra entries of the longer list are ignored). Present frames without a result box
// count as IoU 0, center error infinity.
RunScore ScoreRun(absl::Span<const std::optional<cv::Rect2f>> results,
                  absl::Span<const std::optional<cv::Rect2f>> ground_truth);

// wingman-track --profile: the lines ("profile: ...") that report a run's BackendProfile over
// `frames` frames: calls, the host's phases and the device time per frame, then each kernel's
// device time per frame and share, largest first. A backend that measured nothing gets one line
// saying so.
std::vector<std::string> ProfileLines(const kernels::BackendProfile& profile,
                                      std::string_view backend, int frames);

}  // namespace wingman::tools

#endif  // WINGMAN_SERVICE_TOOLS_TRACK_STATS_H_
