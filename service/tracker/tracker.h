// wingman's single-target tracker: DSST (Danelljan et al. 2014) with fHOG + intensity features,
// a 1-D scale filter, PSR/APCE confidence and the thresholded control flow of paper 000's
// Algorithm 1 (SPEC section 2). The numerical work runs in a kernels::Backend; this class keeps
// the geometry (center, scale, working resolution) and the control flow.
//
//   auto tracker = wingman::Tracker::Create(wingman::TrackerOptions{});
//   tracker.value()->Init(first_frame, box);
//   for (...) { auto r = tracker.value()->Update(frame); ... r->box, r->status ... }
#ifndef WINGMAN_SERVICE_TRACKER_TRACKER_H_
#define WINGMAN_SERVICE_TRACKER_TRACKER_H_

#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "kernels/backend.h"

namespace wingman {

// Tracker options. Defaults are the published ones (DSST, Staple, LMCF) except padding and the PSR
// thresholds, which the dev set decided (README, "Options", gives the numbers).
struct TrackerOptions {
  // --- translation filter (SPEC eqs. 4, 6, 7) ---
  // Search window = target size + padding x (w + h) / 2 on each axis.
  float padding = 1.0f;
  // fHOG cell size in working pixels.
  int cell_size = 4;
  // The search window is resampled so that sqrt(its area) in working pixels lies in
  // [min_window_px, max_window_px]: large targets are downsampled (speed), small ones upsampled
  // (so an 8-px target still spans a few cells).
  float min_window_px = 128.f;
  float max_window_px = 160.f;
  // Gaussian label sigma = output_sigma_factor x sqrt(target area), in cells (DSST: 1/16).
  float output_sigma_factor = 1.f / 16.f;
  // Learning rate eta of eq. 6 (DSST: 0.025).
  float learning_rate = 0.025f;
  // Regularizer lambda of eq. 7.
  float lambda = 1e-2f;
  // PSR sidelobe excludes (2r+1)x(2r+1) cells around the peak.
  int psr_exclusion_cells = 2;

  // --- colour/intensity histograms (Staple), merged into the translation response ---
  // Merge weight w: response = (1 - w) correlation + w histogram likelihood; 0 disables.
  float histogram_weight = 0.3f;
  float histogram_learning_rate = 0.04f;
  int histogram_bins = 32;  // per BGR channel on day frames, intensity bins on gray/thermal

  // --- scale filter (SPEC section 2) ---
  int num_scales = 33;          // S
  float scale_step = 1.02f;     // a
  float scale_sigma_factor = 0.25f;  // label sigma = factor x sqrt(S) samples (DSST)
  float scale_learning_rate = 0.025f;
  float scale_lambda = 1e-2f;
  float scale_model_max_area = 512.f;  // scale samples are resampled to at most this many px
  float scale_update_psr = 0.f;  // T_s: update the scale filter only when psr_s > T_s
  float scale_apply_psr = 0.f;   // T_o: apply its output only when psr_s > T_o
  float min_scale = 0.05f;       // limits on the scale relative to the initial box
  float max_scale = 20.f;

  // --- control flow (Algorithm 1), thresholds on the translation PSR, T_m < T_t < T_d ---
  float psr_lost = 5.0f;        // T_m: PSR <= T_m reports the target lost
  // Also lost when PSR < psr_lost_ratio x the running mean PSR of the frames the filter learned
  // from: a response that collapsed relative to this target's usual quality. 0 disables.
  float psr_lost_ratio = 0.0f;
  float psr_update = 6.0f;      // T_t: PSR > T_t updates the translation filter
  float psr_redetector = 10.0f; // T_d: PSR > T_d marks a frame fit to train the re-detector
  // High-confidence update (LMCF, Wang et al. CVPR 2017): besides PSR > T_t, the filter learns
  // only when APCE >= apce_update_ratio x the running mean APCE of the frames it learned from,
  // so a sudden drop of response quality (occlusion, a distractor crossing) is not learned.
  // 0 disables the relative gate.
  float apce_update_ratio = 0.45f;

  // Checks ranges and the ordering of thresholds; INVALID_ARGUMENT names the bad field.
  absl::Status Validate() const;
};

enum class TrackStatus {
  kTracking,   // PSR > T_t and APCE >= apce_update_ratio x its mean: confident, filter updated
  kUncertain,  // otherwise, with PSR > T_m: box reported, filter not updated
  kLost,       // PSR <= T_m: no box; the tracker keeps its last state and searches there
};

const char* TrackStatusName(TrackStatus status);

struct TrackResult {
  cv::Rect2f box;        // frame pixels, 0-based top-left; the last good box when lost
  cv::Point2f center;    // frame pixels
  float scale = 1.f;     // target size relative to the initial box
  float psr = 0.f;       // translation response PSR
  float apce = 0.f;      // translation response APCE
  float scale_psr = 0.f; // scale response PSR (0 when the scale filter did not run)
  TrackStatus status = TrackStatus::kLost;
  bool model_updated = false;      // translation filter updated on this frame
  bool redetector_candidate = false;  // PSR > T_d
  double time_ms = 0.0;  // wall time of this Update
};

class Tracker {
 public:
  virtual ~Tracker() = default;

  // Creates a tracker. With no backend given, creates one from `backend_kind`
  // ("auto" or "cpu"). INVALID_ARGUMENT for bad options.
  static absl::StatusOr<std::unique_ptr<Tracker>> Create(
      const TrackerOptions& options, std::shared_ptr<kernels::Backend> backend = nullptr);

  // Starts tracking `box` (frame pixels, 0-based) in `frame` (CV_8UC1, CV_8UC3 BGR or CV_16UC1).
  // INVALID_ARGUMENT if the frame is empty or of another type, or the box is not finite, has a
  // side < 1 px, or does not overlap the frame. Calling Init again re-initializes.
  virtual absl::Status Init(const cv::Mat& frame, const cv::Rect2f& box) = 0;

  // Tracks into the next frame. FAILED_PRECONDITION before Init; INVALID_ARGUMENT for a bad frame.
  virtual absl::StatusOr<TrackResult> Update(const cv::Mat& frame) = 0;

  // Re-initializes on a new box (e.g. from a detector), keeping options and backend.
  absl::Status Reinit(const cv::Mat& frame, const cv::Rect2f& box) { return Init(frame, box); }

  virtual const TrackerOptions& options() const = 0;
  virtual std::string_view backend_name() const = 0;
};

}  // namespace wingman

#endif  // WINGMAN_SERVICE_TRACKER_TRACKER_H_
