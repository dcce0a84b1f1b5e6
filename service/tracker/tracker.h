// wingman's single-target long-term tracker: DSST (Danelljan et al. 2014) with fHOG + intensity
// features, a 1-D scale filter, PSR/APCE confidence and the thresholded control flow of paper
// 000's Algorithm 1 (SPEC section 2), plus MPBTrack's long-term additions (SPEC section 4): a
// status recognizer (PSR, APCE, SCR, TS), a Kalman motion model that carries the search through
// occlusions, a re-detector H_rd learned only on high-confidence frames whose candidates H_t
// confirms, block search over an enlarged area (3x3 blocks; 5x5 around the past trajectory when
// the target left the view), and a bounded memory of high-quality templates used when the
// response quality drops. The numerical work runs in a kernels::Backend; this class keeps the
// geometry (center, scale, working resolution) and the control flow.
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
  // The running means of APCE and PSR average the last ~apce_mean_frames learned frames
  // (exponentially, weight 1 / apce_mean_frames once that many were learned); 0 averages all of
  // them since the initialization, which lets the near-perfect responses of the first frames
  // hold the gate high for the rest of the flight.
  int apce_mean_frames = 0;
  // A frame with PSR > T_t that fails only the APCE gate learns at gated_learning_factor x the
  // learning rates (translation filter, its histograms, the scale filter); 0 = it does not learn
  // (LMCF's rule).
  float gated_learning_factor = 0.f;
  float gated_learning_psr = 0.f;  // ... and only with PSR above this as well
  // The translation search is centred on the last center moved by motion_search_factor x the
  // motion model's velocity (the Kalman filter's, px per frame; long_term only); 0 = on the last
  // center (the papers' search). A target that moves fast across the image stays nearer the
  // window's middle, where the cosine window does not suppress its peak.
  float motion_search_factor = 0.f;

  // --- long-term tracking (SPEC section 4); long_term = false gives the short-term tracker ---
  bool long_term = true;
  // Status recognizer (MPBTrack): drift is declared when APCE < apce_drift_ratio x its running
  // mean, TS < ts_quality and (with drift_needs_scr) SCR is outside [1/scr_band, scr_band], all
  // at once; a drift is handled as a loss.
  float apce_drift_ratio = 0.3f;
  float ts_quality = 0.6f;        // TS above it marks a high-quality frame (template memory)
  float ts_penalty_k = 0.1f;      // k of TS's scale/aspect change penalty
  float ts_window_weight = 0.2f;  // weight of the cosine window in TS
  float scr_band = 2.8f;          // SCR band (MPBTrack's best, their Table 3)
  int scr_history = 20;           // sizes of good frames kept for SCR
  bool drift_needs_scr = true;
  // A run of more than uncertain_lost_frames consecutive uncertain frames whose PSR is below
  // weak_psr is also a drift (the filter has not been able to learn for that long and its peak
  // is weak: it sits on an occluder or the background; TS does not separate these from a
  // deforming target on the dev set, so it is not part of this rule). 0 disables.
  int uncertain_lost_frames = 5;
  float weak_psr = 8.0f;
  // Motion model (Kalman, state [x, y, w, h, vx, vy]): Q = q I, R = r I. While the target is
  // lost the local search follows the prediction, whose velocity is multiplied by
  // loss_velocity_decay each frame (1 keeps it constant).
  double kalman_process_noise = 0.1;
  double kalman_measurement_noise = 1.0;
  float loss_velocity_decay = 0.9f;
  // Re-detector H_rd: a translation filter of its own, learned with redetector_learning_rate on
  // every redetector_update_interval-th frame whose PSR > T_d (psr_redetector).
  float redetector_learning_rate = 0.02f;
  int redetector_update_interval = 5;
  // Re-detection: a candidate needs PSR > redetect_candidate_psr (from H_rd, H_t or the
  // initial template) and is accepted only when H_t, correlated at the candidate, gives PSR >
  // redetect_confirm_psr and APCE >= redetect_confirm_apce_ratio x its running mean.
  float redetect_candidate_psr = 6.0f;
  float redetect_confirm_psr = 8.5f;
  float redetect_confirm_apce_ratio = 0.15f;
  // After a re-detection the target is on probation for redetect_probation frames: reported
  // `redetecting` (no measurement, nothing learned); a frame on probation with PSR < weak_psr x
  // the share of the box inside the frame (less for a target coming back over the frame's edge,
  // partly out of view) is a loss again. Tracking resumes (with a measurement) after the
  // probation.
  int redetect_probation = 1;
  // Candidates are ranked by PSR x exp(-0.5 (d / (redetect_distance_sigma x D))^2), d their
  // distance from the local search center, D the search window's diagonal (a look-alike far
  // away loses against the target near where it was lost); the best redetect_confirm_candidates
  // are confirmed by H_t in one batch.
  float redetect_distance_sigma = 1.0f;
  int redetect_confirm_candidates = 3;
  // Block search: when the local search has not re-found the target within block_search_after
  // frames, an area of block_area_factor x the search window split into block_grid x block_grid
  // blocks around the prediction; when the target left the view, oov_area_factor x the window
  // in oov_block_grid x oov_block_grid blocks around the mean of the last trajectory_history
  // centers. Repeated every block_search_interval frames. At most max_blocks_per_frame blocks
  // go into one frame's batch (the rest into the next frames); 0 = by backend: the whole search
  // in one batch (one submission) on a GPU backend, up to 25 blocks a frame on the CPU backend
  // (a 5x5 search, whose blocks share their features, fits a 30 fps frame: README, "Long-term").
  // The re-found box size is
  // (1 - redetect_size_blend) x the previous size + redetect_size_blend x the predicted one.
  int block_search_after = 20;
  int block_search_interval = 20;
  float block_area_factor = 2.f;
  int block_grid = 3;
  float oov_area_factor = 3.f;
  int oov_block_grid = 5;
  // Out of view, the target comes back over the frame's edge: a filter candidate (H_rd, H_t,
  // the initial template, H_d) found farther inside than a search window from every edge needs
  // oov_interior_confirm_factor x the PSR its confirmation needs otherwise (a background
  // structure that H_t half matches, such as a skyline the camera pans over, is what is found
  // there; a moving blob there is not taken at all). 1 = no difference.
  float oov_interior_confirm_factor = 1.5f;
  int max_blocks_per_frame = 0;
  // The k-th repetition (k = 0, 1, ...) of the block search in one loss covers
  // block_search_growth^k x the area above, up to the frame, with the grid grown alike up to
  // block_search_max_grid blocks a side (a grid of the options above that is larger stays):
  // a target lost for long can be anywhere, and a small target's 2x area is a small part of the
  // frame. 1 = the area above every time.
  float block_search_growth = 1.5f;
  int block_search_max_grid = 8;
  float redetect_size_blend = 0.5f;
  // Multi-scale re-detection: H_rd searches the local window and every block at
  // redetect_num_scales sizes, redetect_scale_step^k x the current one (k centred on 0), since a
  // target that comes back (after a turn, a look away, an occlusion) is often nearer or farther
  // than when it was lost; a candidate is confirmed by H_t at its own size, which becomes the
  // tracker's. The block grid at a smaller size has proportionally more blocks (the same area
  // covered: longterm::GridForScale). 1 = the current size only.
  // A candidate found at k x the current size is confirmed only with H_t's PSR above
  // redetect_confirm_psr x (1 + redetect_size_psr_penalty x |ln k|) (at k = 0.59: 1.53 x):
  // smaller windows see less context and match patches of background more easily.
  int redetect_num_scales = 5;
  float redetect_scale_step = 1.3f;
  float redetect_size_psr_penalty = 1.f;
  int trajectory_history = 30;
  // Moving-object re-detection (motion.h): while the target is lost, the background's motion
  // between consecutive frames is compensated (a homography from tracked corners) and the
  // strongest motion_candidates blobs of what still moved are confirmed by H_t, each at every
  // re-detection size, with PSR > motion_confirm_psr x (1 + redetect_size_psr_penalty x |ln k|)
  // and the APCE gate of the other candidates. motion_scale: the analysis image's size relative
  // to the frame; motion_diff_threshold: gray levels of difference that count.
  bool motion_redetect = true;
  int motion_candidates = 3;
  float motion_confirm_psr = 8.5f;
  float motion_scale = 0.5f;
  float motion_diff_threshold = 25.f;
  // Re-acquisition by motion (needs motion_redetect; only on a frame where H_t confirmed no
  // candidate): the moving blobs of a loss are followed as tracks (motion::MovingTracks, gate
  // half the search window's diagonal). A track becomes the target, with its look learned anew,
  // when it was seen on motion_acquire_frames analysed frames and on this one; its size (its box
  // less its own motion) is within motion_acquire_size_band x the target's and its aspect within
  // motion_acquire_aspect_band x, either way; it is no piece of a longer moving column or row (a
  // pillar in parallax, cut by its bands); and where it came from says it is the target: it
  // began at the loss (on one of its first 2 analysed frames, within the gate of where the
  // target was predicted then: the target moved on while its look changed, as a car turning),
  // or, once the target left the view, it entered over the frame's edge later on. The strongest
  // such track. Its box: at its center, of the size at which H_t responds best at the nearest
  // moving blob when that PSR exceeds motion_acquire_size_psr, else of the target's size unless
  // the track's (area x motion_acquire_area_factor) differs by more than
  // motion_acquire_resize_ratio either way. H_t and the scale filter learn there in new models at
  // motion_acquire_learning_rate (1: anew; below, blended into a copy of the old look); the old
  // ones are kept through motion_acquire_probation frames on which the target is followed and H_t
  // learns but nothing is reported, and the track must still be seen moving at the box, or else
  // the old H_t must confirm the box (PSR > redetect_confirm_psr: a target that moves with the
  // background, flying away from the follower while the camera turns, ends its track). A failed
  // probation restores the old look and the loss (H_rd and the templates never learn the new
  // look on probation).
  bool motion_acquire = true;
  int motion_acquire_frames = 5;
  float motion_acquire_size_band = 3.f;
  float motion_acquire_area_factor = 1.5f;
  float motion_acquire_resize_ratio = 2.f;
  float motion_acquire_size_psr = 7.5f;
  float motion_acquire_aspect_band = 2.f;
  float motion_acquire_learning_rate = 1.f;
  int motion_acquire_probation = 10;
  // The relative standard deviation of an acquisition's size (TrackResult::size_sigma): measured
  // 0.26 (RMS of ln(box size / true size) just after the probation) over the six acquisitions
  // of the dev set and the simulated sets, against 0.095 on frames tracked all along; 0.24 is
  // what the acquisitions add.
  float motion_acquire_size_sigma = 0.24f;
  // Template memory (MPBTrack's dynamic templates): up to template_memory_size templates (a
  // filter trained on one frame's sample), one taken at most every template_interval tracked
  // frames whose TS > ts_quality, plus the initial one (the first frame's sample). Templates used
  // per frame: TemplateCount (longterm.h) of the previous frame's APCE ratio, at most
  // template_max_used (1 disables the memory), and on at most one frame in template_stride (a
  // long low-APCE stretch would otherwise add the extra correlations to every frame:
  // vottir2015_horse, +60 % median frame time with stride 1). The initial template is also
  // searched on every frame while the target is lost.
  int template_memory_size = 8;
  int template_interval = 10;
  int template_max_used = 4;
  int template_stride = 3;
  float template_sigmoid_center = 0.5f;
  float template_sigmoid_slope = 12.f;

  // --- trained detector H_d (automatic initialization; Tracker::SetDetector, detector.h) ---
  // While searching, a full-frame search runs on the first Update and then on every
  // detector_interval-th frame: detector_num_scales box sizes (the model's mean box x
  // detector_scale_step^k, k centred on 0), each tiling the frame with H_d's template windows
  // spaced at most detector_stride x the window apart, all correlated in one batched backend
  // call. Its best detector_candidates peaks (non-maximum suppressed) are correlated again on the
  // next frame, each with windows centred on it at its size x sqrt(step)^{-1, 0, 1}; the best
  // one with PSR > detector_psr and a peak >= detector_peak_ratio x the model's training mean
  // peak (DetectorTrainingStats::mean_peak; the rule is off for a model without one)
  // initializes the tracker there. Two consecutive frames must agree: the full-frame search
  // only proposes, the second look on the next frame decides. The thresholds were set on the
  // synthetic generator's scenes without the look-alike drone (day and thermal, 640x480 with
  // detectors trained on 30 frames, 320x240 with 15 frames, seeds 1-3; 15,000 second-look
  // windows on background, 1,600 on the target): the background reached PSR 17.5 and a peak
  // ratio 0.58, never both PSR > 14 and ratio >= 0.5; the target passed both in 78-98 % of its
  // windows.
  int detector_interval = 5;
  int detector_num_scales = 5;
  float detector_scale_step = 1.25f;
  float detector_stride = 0.5f;
  int detector_candidates = 5;
  float detector_psr = 14.f;
  float detector_peak_ratio = 0.5f;
  // While the target is lost, H_d is also correlated on every block of a block search (a window
  // of H_d's geometry for the current target size, centred on the block, in the same batch);
  // its peaks that pass detector_psr and detector_peak_ratio join the candidates that H_t
  // confirms. A block then costs two windows. On the generator's day and thermal sequences
  // (with and without the look-alike) re-acquisition after the pole and the exit was the same
  // with and without H_d: H_rd and H_t find the target first there. With H_d's candidates held
  // only to redetect_candidate_psr, the look-alike won and the drone was never re-acquired.
  bool detector_redetect = true;

  // Checks ranges and the ordering of thresholds; INVALID_ARGUMENT names the bad field.
  absl::Status Validate() const;
};

enum class TrackStatus {
  kTracking,     // PSR > T_t and APCE >= apce_update_ratio x its mean: confident, filter updated
  kUncertain,    // otherwise, with PSR > T_m: box reported, filter not updated
  kLost,         // PSR <= T_m or drift: no measurement; the search follows the prediction
  kRedetecting,  // lost, and a block search ran on this frame, or a re-found target on probation
  kAbsent,       // the target left the view: waiting for it (local and periodic block search)
  kSearching,    // not yet found (automatic initialization)
};

const char* TrackStatusName(TrackStatus status);

// True for the statuses whose box is a measurement of the target (tracking, uncertain).
inline bool HasMeasurement(TrackStatus status) {
  return status == TrackStatus::kTracking || status == TrackStatus::kUncertain;
}

struct TrackResult {
  // Frame pixels, 0-based top-left. A measurement when HasMeasurement(status); otherwise the
  // predicted box where the tracker searches (predicted = true), never a measurement.
  cv::Rect2f box;
  cv::Point2f center;    // frame pixels, center of box
  float scale = 1.f;     // target size relative to the initial box
  // Relative standard deviation of the box's absolute size beyond the measurement noise: 0 from
  // Init; each motion acquisition that passed its probation adds motion_acquire_size_sigma in
  // quadrature (its size was taken anew, and the new scale filter follows relative changes from
  // it). A range from the box's size inherits it (service/geometry: range_sigma_m).
  float size_sigma = 0.f;
  // Translation response PSR (H_t; while lost, at the prediction; while searching, the best
  // detection of this frame's full-frame search, 0 on frames without one).
  float psr = 0.f;
  float apce = 0.f;      // translation response APCE
  float scr = 1.f;       // size change ratio (MPBTrack)
  float ts = 0.f;        // tracking score (MPBTrack), 0 on frames without a measurement
  float scale_psr = 0.f; // scale response PSR (0 when the scale filter did not run)
  TrackStatus status = TrackStatus::kLost;
  bool predicted = false;          // box is the motion model's prediction, not a measurement
  bool drift = false;              // the joint APCE/TS/SCR rule declared a drift on this frame
  bool redetected = false;         // tracking resumed on this frame after a loss
  // ... at a moving object, whose look H_t and the scale filter learned anew (motion_acquire;
  // model_updated is set: H_t learned on this frame)
  bool motion_acquired = false;
  // On the probation of a motion acquisition: followed, and learned from as when tracking
  // (model_updated), but not reported (status redetecting, the box a prediction).
  bool motion_probation = false;
  bool model_updated = false;      // translation filter H_t updated on this frame
  bool redetector_candidate = false;  // measured with PSR > T_d
  bool redetector_updated = false;    // the re-detector H_rd learned on this frame
  bool template_stored = false;       // this frame's sample became a memory template
  int templates_used = 0;          // memory templates correlated besides H_t on this frame
  // Block-search windows correlated on this frame; while searching (kSearching), H_d's windows
  // (the full-frame search and the confirmation of its candidates).
  int blocks_searched = 0;
  int moving_blobs = 0;            // while lost: blobs that moved against the background
  float confirm_psr = 0.f;         // while lost: the best H_t PSR at a re-detection candidate
  int frames_lost = 0;             // consecutive frames without a measurement, this one included
  // The detector H_d found the target (confirmed on two consecutive frames) and the tracker
  // initialized on it on this frame: status kTracking, box = the detection, psr and apce H_d's.
  bool detected = false;
  double time_ms = 0.0;  // wall time of this Update
};

struct DetectorModel;  // service/tracker/detector.h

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

  // Tracks into the next frame; while searching (see SetDetector), searches it with the
  // detector: status kSearching, no box, until the detector finds the target and the tracker
  // initializes on it (TrackResult::detected). FAILED_PRECONDITION before Init when not
  // searching; INVALID_ARGUMENT for a bad frame.
  virtual absl::StatusOr<TrackResult> Update(const cv::Mat& frame) = 0;

  // Loads a trained detector H_d into the tracker's backend (nullptr removes it). A tracker
  // without a target (never initialized) starts searching with it: Update then needs no Init.
  // A tracking tracker keeps its target and uses H_d in its block search while the target is
  // lost (TrackerOptions::detector_redetect). Removing the detector stops a search (Update then
  // needs Init again). INVALID_ARGUMENT for a model that fails DetectorModel::Validate or that the
  // backend cannot hold.
  virtual absl::Status SetDetector(std::shared_ptr<const DetectorModel> model) = 0;
  // Drops the target (if any) and searches for it with the detector from the next Update.
  // FAILED_PRECONDITION without a detector.
  virtual absl::Status StartSearching() = 0;
  // True while the tracker searches with its detector for a target it does not hold yet.
  virtual bool searching() const = 0;

  // Re-initializes on a new box (e.g. from a detector), keeping options and backend.
  absl::Status Reinit(const cv::Mat& frame, const cv::Rect2f& box) { return Init(frame, box); }

  virtual const TrackerOptions& options() const = 0;
  virtual std::string_view backend_name() const = 0;
};

}  // namespace wingman

#endif  // WINGMAN_SERVICE_TRACKER_TRACKER_H_
