// One-pass evaluation (OPE) metrics of single-object tracking (SPEC section 5; Wu et al., "Online
// Object Tracking: A Benchmark", CVPR 2013): IoU, center location error, the success curve and
// its AUC, the precision curve, and the scoring of one tracker run on one sequence.
//
// Boxes are 0-based cv::Rect2f in frame pixels (as everywhere in wingman). A missing box
// (std::nullopt) means "target absent" in ground truth and "target lost" in a tracker result.
//
// Absent ground truth: the long-term protocols (UAV20L, LaSOT, got10k) drop those frames, the OTB
// toolkit keeps them in the denominator as failures. SequenceScore carries both; the headline
// numbers (success_auc, precision20, the results.csv columns) are the dropped variant.
#ifndef WINGMAN_SERVICE_SEQUENCE_METRICS_H_
#define WINGMAN_SERVICE_SEQUENCE_METRICS_H_

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace wingman::eval {

// A box in frame pixels (0-based top-left), or nullopt: absent (ground truth) / lost (result).
using OptionalBox = std::optional<cv::Rect2f>;

// Number of overlap thresholds of the success curve: 0, 0.05, ..., 1.
inline constexpr int kNumOverlapThresholds = 21;
// Largest location-error threshold of the precision curve, in pixels (curve at 0, 1, ..., 50).
inline constexpr int kMaxLocationErrorPx = 50;
// Location-error threshold of the headline precision number, in pixels.
inline constexpr double kPrecisionThresholdPx = 20.0;

// Intersection over union of two boxes, in [0, 1]. 0 when they do not overlap, when a box has a
// side <= 0, or when a coordinate is not finite.
double IoU(const cv::Rect2f& a, const cv::Rect2f& b);

// Euclidean distance between the box centers (x + w/2, y + h/2), in pixels.
double CenterError(const cv::Rect2f& a, const cv::Rect2f& b);

// The overlap thresholds of the success curve: i / 20 for i = 0..20.
std::vector<double> OverlapThresholds();

// Success curve: for each of the 21 overlap thresholds t, the share of `ious` strictly greater
// than t (so IoU 0 never succeeds and IoU 1 fails at t = 1). All zeros for an empty list.
std::vector<double> SuccessCurve(absl::Span<const double> ious);

// Area under a success curve: the mean of its values (OTB's AUC). 0 for an empty curve.
double Auc(absl::Span<const double> success_curve);

// Precision curve: for each threshold t = 0, 1, ..., kMaxLocationErrorPx pixels, the share of
// `center_errors` <= t. Infinite errors (lost frames) never count. All zeros for an empty list.
std::vector<double> PrecisionCurve(absl::Span<const double> center_errors);

// Share of `center_errors` <= threshold_px. 0 for an empty list.
double PrecisionAt(absl::Span<const double> center_errors, double threshold_px);

// Scores of one tracker run on one sequence.
struct SequenceScore {
  int frames = 0;          // frames of the sequence
  int present_frames = 0;  // frames whose ground truth is present: the scored frames
  // Per scored frame, in frame order: IoU (0 when lost) and center error in px (inf when lost).
  std::vector<double> ious;
  std::vector<double> center_errors;
  // Curves and headline numbers over the present frames (absent frames dropped).
  std::vector<double> success_curve;    // kNumOverlapThresholds values
  std::vector<double> precision_curve;  // kMaxLocationErrorPx + 1 values
  double success_auc = 0.0;
  double precision20 = 0.0;
  // OTB-toolkit variant: absent frames kept in the denominator (they count as failures).
  double success_auc_all_frames = 0.0;
  double precision20_all_frames = 0.0;
};

// Scores tracker `results` against `ground_truth` (one entry per frame each). Frames whose ground
// truth is absent are not scored; a present frame with no result (lost, or before the tracker was
// initialized) counts as IoU 0 and infinite center error. INVALID_ARGUMENT when the lengths
// differ.
absl::StatusOr<SequenceScore> ScoreSequence(absl::Span<const OptionalBox> results,
                                            absl::Span<const OptionalBox> ground_truth);

// Mean of equally long curves, element by element (the OTB per-tracker average over sequences,
// every sequence weighted equally). Empty for no curves; INVALID_ARGUMENT for differing lengths.
absl::StatusOr<std::vector<double>> MeanCurve(absl::Span<const std::vector<double>> curves);

// Median of `values` (mean of the two middle values for an even count); NaN when empty.
double Median(std::vector<double> values);

}  // namespace wingman::eval

#endif  // WINGMAN_SERVICE_SEQUENCE_METRICS_H_
