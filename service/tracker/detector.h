// The trained detector H_d (SPEC section 2; paper 000, section III): a multichannel correlation
// filter in DSST form (SPEC eqs. 4-7) learned offline from a user's annotated images, for fully
// automatic initialization when the target first enters the view (Tracker::SetDetector), and as
// one more candidate source of the tracker's block search while the target is lost.
//
// Training (TrainDetector). Every k-th annotated frame gives one sample per training scale: the
// window around its box (box + padding x (w + h) / 2 per axis, the tracker's rule) resampled so
// that the box covers the template's target cells exactly, whatever its size and aspect: every
// sample lands on one common template grid. The backend computes the tracker's features (fHOG +
// intensity, Hann window) and the filter is solved over all N samples at once,
//   A^l = (1/N) sum_i conj(Y) F_i^l,   B = (1/N) sum_i sum_l conj(F_i^l) F_i^l      (eq. 4)
//   response(Z) = IDFT( sum_l conj(A^l) Z^l / (B + lambda) )                         (eq. 7)
// i.e. SPEC's "sum of numerators over sum of denominators + lambda" with lambda on the scale of
// one sample's energy, as in the tracker. The backend accumulates it as eq. 6 with learning rate
// 1/i for the i-th sample, which is that mean exactly.
//
// Detection (Detector). H_d lives in a backend as a translation model. A full-frame search
// (Detector::Search) tiles the frame, at a few box sizes around the training mean, with windows
// of the template's geometry, correlates all of them in one batched backend call (one submission
// on a GPU backend), keeps the best peaks after non-maximum suppression and refines their size
// and position with centred windows in a second batch; each detection has its PSR.
//
// File format: proto/wingman/v1/detector.proto (WriteDetectorModel, ReadDetectorModel).
//
//   auto model = wingman::TrainDetector(sources, wingman::DetectorTrainOptions{}, backend);
//   wingman::WriteDetectorModel(*model, "leader.pb");
//   auto loaded = wingman::ReadDetectorModel("leader.pb");
//   tracker->SetDetector(std::make_shared<const wingman::DetectorModel>(*std::move(loaded)));
#ifndef WINGMAN_SERVICE_TRACKER_DETECTOR_H_
#define WINGMAN_SERVICE_TRACKER_DETECTOR_H_

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "kernels/backend.h"
#include "service/sequence/sequence.h"

namespace wingman {

// DetectorModel::format of every model file (tells it from any other protobuf).
inline constexpr char kDetectorFormat[] = "wingman.detector";
// The file format version this build writes and reads.
inline constexpr int kDetectorModelVersion = 1;
// The features this build computes (kernels/backend.h): 31 fHOG channels + intensity, each
// pixel's orientation vote shared between its two nearest orientations (kernels/cpu/fhog_cpu.h).
// Models of earlier builds, "fhog31+intensity" (one orientation per pixel), are refused.
inline constexpr char kDetectorFeatures[] = "fhog31s+intensity";

// What went into a detector and how well it detects its own training frames.
struct DetectorTrainingStats {
  int sequences = 0;         // training sources
  int annotated_frames = 0;  // frames with a box in the sources
  int frames_used = 0;       // annotated frames sampled (every k-th)
  int samples = 0;           // filter samples: frames_used x scales, less skipped ones
  // Samples skipped: a box that touches or crosses the frame border (toolkits clip boxes to the
  // frame, so its target may be cut), or a side < 4 px at its scale.
  int skipped_samples = 0;
  int every = 1;              // k
  std::vector<float> scales;  // box scale factors each frame was sampled at
  // Self-check: PSR of the filter at the annotated box of every frame that gave samples (mean
  // and minimum).
  float mean_psr = 0.f;
  float min_psr = 0.f;
  // Self-check: mean response peak at those boxes, the scale of a match (the tracker's
  // acceptance compares a detection's peak with it, TrackerOptions::detector_peak_ratio).
  float mean_peak = 0.f;
  // Self-check: full-frame searches (Detector::Search with the training options' search) on
  // search_frames evenly spaced training frames: search_hits found the box (IoU > 0.5) as their
  // best detection, with mean PSR search_mean_psr; search_background_psr is the highest PSR of
  // a detection that missed the box (the margin to DetectorSearchOptions::min_psr).
  int search_frames = 0;
  int search_hits = 0;
  float search_mean_psr = 0.f;
  float search_background_psr = 0.f;
};

// A trained detector: template geometry, filter constants and the filter itself.
struct DetectorModel {
  cv::Size cells;               // template grid = FFT size, each side 2,3,5-smooth and >= 4
  int cell_size = 4;            // template pixels per feature cell
  float padding = 1.f;          // template window = box + padding x (w + h) / 2 per axis
  cv::Size2f target_cells;      // the box's size in the template, cells (centred)
  float label_sigma = 1.f;      // Gaussian label sigma, cells
  float lambda = 1e-2f;         // regularizer of eq. 7
  int psr_exclusion_cells = 2;  // PSR sidelobe excludes (2r+1) x (2r+1) cells around the peak
  cv::Size2f mean_box;          // mean annotated box, training px
  float mean_aspect = 1.f;      // mean of the annotated boxes' w / h
  // A^l and B. Copies of a model share these maps' pixels (cv::Mat): clone before changing one.
  kernels::TranslationFilterState filter;
  DetectorTrainingStats stats;

  // The backend spec of H_d (no histogram model).
  kernels::TranslationSpec Spec() const;
  // The window (frame px) that puts a box of size `box` (frame px) on the target cells.
  cv::Size2f WindowFor(cv::Size2f box) const;
  // INVALID_ARGUMENT naming the first inconsistency: grid, constants, sizes, filter shape, a
  // non-finite or negative value.
  absl::Status Validate() const;
};

// How a full-frame search looks for the target.
struct DetectorSearchOptions {
  // Box sizes searched: the model's mean box x scale_step^k, k = -(num_scales-1)/2 ..
  // (num_scales-1)/2 (num_scales odd); a size larger than the frame or with a side < 4 px is
  // skipped.
  int num_scales = 5;
  float scale_step = 1.25f;
  // Window centers per scale: an even grid over the frame with spacing <= stride x the window
  // (per axis), so every target center lies within stride / 2 windows of some window's center.
  float stride = 0.5f;
  float min_psr = 0.f;  // refined detections with PSR <= min_psr are dropped
  // The best tiled peaks kept (after non-maximum suppression, IoU > 0.3) and refined: at most
  // this many detections come out.
  int max_detections = 5;

  absl::Status Validate() const;
};

// One place searched: a target of size `box` (frame px) centred at `center`.
struct DetectorWindow {
  cv::Point2f center;
  cv::Size2f box;
};

// The peak of H_d's response in one window.
struct Detection {
  cv::Rect2f box;   // frame px: the window's box moved to the peak
  float psr = 0.f;  // peak-to-sidelobe ratio
  float apce = 0.f;
  float peak = 0.f;  // response value at the peak
};

// H_d loaded into a backend (one translation model, released with the Detector). Not
// thread-safe, as the backend.
class Detector {
 public:
  // Validates `model` and writes its filter into a new model of `backend`. INVALID_ARGUMENT for
  // a bad model or a grid the backend does not support.
  static absl::StatusOr<std::unique_ptr<Detector>> Create(
      std::shared_ptr<const DetectorModel> model, std::shared_ptr<kernels::Backend> backend);
  ~Detector();
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  const DetectorModel& model() const { return *model_; }
  const std::shared_ptr<const DetectorModel>& shared_model() const { return model_; }

  // The windows of a full-frame search of a `frame`-sized image (see DetectorSearchOptions),
  // smallest box first.
  std::vector<DetectorWindow> SearchWindows(cv::Size frame,
                                            const DetectorSearchOptions& options) const;

  // The backend request that correlates H_d at `window` (for a caller that merges it into a
  // batch of its own), and the detection its result gives.
  kernels::TranslationDetectRequest Request(const DetectorWindow& window) const;
  Detection ToDetection(const DetectorWindow& window,
                        const kernels::TranslationDetectResult& result) const;

  // Correlates H_d at every window in one batched backend call; one detection per window, in
  // order. Backend errors pass through.
  absl::Status Detect(const kernels::Frame& frame, absl::Span<const DetectorWindow> windows,
                      std::vector<Detection>* out);

  // A full-frame search: SearchWindows and Detect in one batch; the best max_detections peaks
  // whose center lies in the frame (non-maximum suppressed) are refined in a second batch by
  // windows centred on them at 5 sizes (box x scale_step^{-1, -1/2, 0, 1/2, 1}), each replaced
  // by its best; those with PSR > min_psr come out best PSR first, suppressed again.
  // `windows_searched` (optional) receives the number of windows correlated.
  absl::StatusOr<std::vector<Detection>> Search(const kernels::Frame& frame,
                                                const DetectorSearchOptions& options,
                                                int* windows_searched = nullptr);

 private:
  Detector(std::shared_ptr<const DetectorModel> model, std::shared_ptr<kernels::Backend> backend,
           kernels::ModelId id);

  std::shared_ptr<const DetectorModel> model_;
  std::shared_ptr<kernels::Backend> backend_;
  kernels::ModelId id_;
};

// How TrainDetector builds a model.
struct DetectorTrainOptions {
  // The template grid: about template_cells x template_cells cells in area, shaped like the
  // mean window (each side rounded up to a 2,3,5-smooth size).
  int template_cells = 24;
  int cell_size = 4;
  float padding = 1.f;  // as TrackerOptions::padding
  // Label sigma = output_sigma_factor x sqrt(target area in cells) (DSST: 1/16).
  float output_sigma_factor = 1.f / 16.f;
  float lambda = 1e-2f;
  int psr_exclusion_cells = 2;
  int every = 1;  // use every k-th annotated frame of each source
  // Each used frame is sampled with its box scaled by each factor (1 = as annotated); factors
  // near 1 (0.9, 1.1) make the filter tolerate a size between the searched scales.
  std::vector<float> scales{1.f};
  // Full-frame searches of the self-check (DetectorTrainingStats), on evenly spaced training
  // frames; 0 skips them.
  int self_check_searches = 4;
  DetectorSearchOptions search;  // the self-check's search

  absl::Status Validate() const;
};

// Trains H_d from the annotated frames of `sources` (frames without a box are skipped) on
// `backend` (the CPU backend is fine: training runs once). INVALID_ARGUMENT for bad options, no
// sources, or no usable annotated frame; frame read errors pass through, prefixed with the
// source's name and the frame index.
absl::StatusOr<DetectorModel> TrainDetector(
    absl::Span<const sequence::SequenceSource* const> sources, const DetectorTrainOptions& options,
    std::shared_ptr<kernels::Backend> backend);

// The model as the bytes of a wingman.v1.DetectorModel (checksum filled in).
// INVALID_ARGUMENT when the model fails Validate.
absl::StatusOr<std::string> SerializeDetectorModel(const DetectorModel& model);
// Parses the bytes of a model file; `name` (the file name) starts every error message.
// INVALID_ARGUMENT when the bytes do not parse, the format or version is wrong, the features are
// not this build's, the checksum is missing (truncated) or wrong (corrupt), or the model fails
// Validate.
absl::StatusOr<DetectorModel> ParseDetectorModel(const std::string& bytes, const std::string& name);

// Writes `model` to `path`. INVALID_ARGUMENT for a bad model; INTERNAL naming the file when it
// cannot be written.
absl::Status WriteDetectorModel(const DetectorModel& model, const std::string& path);
// Reads a model file. NOT_FOUND naming the file when it does not exist or cannot be read; the
// errors of ParseDetectorModel otherwise.
absl::StatusOr<DetectorModel> ReadDetectorModel(const std::string& path);

}  // namespace wingman

#endif  // WINGMAN_SERVICE_TRACKER_DETECTOR_H_
