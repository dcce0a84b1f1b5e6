// Long-term measures of one tracker run (SPEC section 5, VOT long-term style): precision, recall
// and F-score of the tracker's presence calls, and the re-detection delay after each
// reappearance of the target.
//
// For a confidence threshold tau, a frame is predicted present when the tracker reports a box
// with confidence >= tau. Precision(tau) = mean IoU over the predicted-present frames (IoU 0 where
// the ground truth is absent); recall(tau) = mean IoU over the frames whose ground truth is
// present (0 where no box was predicted); F(tau) = 2 P R / (P + R). The reported F is the maximum
// over the thresholds (every distinct confidence of a reported box), with the precision and
// recall at that threshold. Only frames after the init frame are scored. OpenCV's trackers have
// confidence 1 for a box, so their single threshold scores every box they report.
//
// Re-detection delay: for each frame after the init frame whose ground truth is present while the
// previous frame's is absent, the number of frames from it until the first reported box with
// IoU > 0.5 (0 = on the reappearance frame itself), searched up to the next absence; -1 when the
// target is not re-acquired before then.
#ifndef WINGMAN_BENCH_EVAL_LONGTERM_METRICS_H_
#define WINGMAN_BENCH_EVAL_LONGTERM_METRICS_H_

#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "service/sequence/metrics.h"

namespace wingman::eval {

// IoU above which a reappeared target counts as re-acquired.
inline constexpr double kRedetectionIoU = 0.5;

struct LongTermScore {
  double precision = 0.0;  // at the F-maximizing threshold
  double recall = 0.0;
  double f = 0.0;          // max over thresholds of 2 P R / (P + R); 0 when nothing was reported
  float threshold = 0.f;   // the F-maximizing confidence threshold
  std::vector<int> reappearances;       // frame indices where the target reappeared
  std::vector<int> redetection_delays;  // frames until IoU > 0.5, -1 if never (one per reappearance)
};

// Scores `results` (boxes, nullopt = no box) with their `confidences` against `ground_truth`,
// frames after `init_frame` only. INVALID_ARGUMENT when the three lengths differ.
absl::StatusOr<LongTermScore> ScoreLongTerm(absl::Span<const OptionalBox> results,
                                            absl::Span<const float> confidences,
                                            absl::Span<const OptionalBox> ground_truth,
                                            int init_frame);

}  // namespace wingman::eval

#endif  // WINGMAN_BENCH_EVAL_LONGTERM_METRICS_H_
