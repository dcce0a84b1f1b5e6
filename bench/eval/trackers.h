// Trackers under evaluation behind one interface: wingman's DSST tracker and the OpenCV trackers
// it is compared with (CSRT, KCF, MOSSE, TLD), created by name.
//
//   absl::StatusOr<std::unique_ptr<TrackerAdapter>> t = CreateTrackerAdapter("kcf");
//   (*t)->Init(frame0, box0);
//   absl::StatusOr<TrackerOutput> out = (*t)->Update(frame1);  // out->box: nullopt when lost
#ifndef WINGMAN_BENCH_EVAL_TRACKERS_H_
#define WINGMAN_BENCH_EVAL_TRACKERS_H_

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace wingman::eval {

// What a tracker reports for one frame.
struct TrackerOutput {
  // Target box in frame pixels (0-based top-left); nullopt when the tracker reports the target
  // lost (wingman: status kLost; OpenCV: update() returned false or an empty box).
  std::optional<cv::Rect2f> box;
  // Tracker-specific confidence, higher is more confident: wingman the translation PSR; the
  // OpenCV trackers expose no score, so 1 when a box is reported and 0 when lost.
  float confidence = 0.f;
};

// A single-target tracker as the evaluation sees it.
class TrackerAdapter {
 public:
  virtual ~TrackerAdapter() = default;

  // The name it was created by ("wingman", "csrt", ...).
  virtual const std::string& name() const = 0;

  // Starts tracking `box` (frame pixels, 0-based) in `frame` (CV_8UC1, CV_8UC3 BGR or CV_16UC1).
  // INVALID_ARGUMENT for a box the tracker rejects, INTERNAL for a failure inside it.
  virtual absl::Status Init(const cv::Mat& frame, const cv::Rect2f& box) = 0;

  // Tracks into the next frame. FAILED_PRECONDITION before Init, INTERNAL for a failure inside
  // the tracker.
  virtual absl::StatusOr<TrackerOutput> Update(const cv::Mat& frame) = 0;
};

// Names CreateTrackerAdapter accepts, in the order of this list: wingman, csrt, kcf, mosse, tld.
const std::vector<std::string>& TrackerNames();

// True when `name` is one of TrackerNames().
bool IsKnownTracker(std::string_view name);

// Creates the tracker called `name` with its default parameters. INVALID_ARGUMENT naming the
// known trackers for an unknown name; errors of the tracker's own factory are passed through.
absl::StatusOr<std::unique_ptr<TrackerAdapter>> CreateTrackerAdapter(std::string_view name);

}  // namespace wingman::eval

#endif  // WINGMAN_BENCH_EVAL_TRACKERS_H_
