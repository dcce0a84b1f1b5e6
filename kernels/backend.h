// The compute backend interface: the tracker's per-frame numerical work, one coarse call per step.
//
// A backend owns the correlation-filter models (translation filters of SPEC eqs. 4, 6, 7 and the
// 1-D scale filters of SPEC section 2) and does everything that touches pixels or spectra:
// patch sampling with border replication, fHOG + intensity features, cosine windows, FFTs, the
// multichannel spectral correlation, the filter update, and the response reductions (sub-cell
// peak, PSR, APCE). The tracker (service/tracker) keeps only geometry and control flow, so a GPU
// backend can record one call's whole chain of dispatches as one submission and keep the models
// resident on the device.
//
// Every call takes a batch: several targets, several windows per target (the block search of a
// re-detector), several models. Backends are not thread-safe; use one per thread or serialize.
#ifndef WINGMAN_KERNELS_BACKEND_H_
#define WINGMAN_KERNELS_BACKEND_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "kernels/status.h"
#include "kernels/types.h"

namespace wingman::kernels {

// A frame handed to a backend: 8-bit gray, 8-bit BGR (converted to gray where sampled), or
// 16-bit gray (thermal, scaled by 1/256 to the 8-bit range). Backends read only the pixels they
// sample, during the call. `id` is unique per distinct frame content, so a backend may cache an
// upload across calls on the same frame; 0 means "do not cache". `owner`, when set, keeps the
// pixels alive as long as the frame (kernels/opencv_interop.h's FrameOf holds the cv::Mat).
struct Frame {
  ImageView image;
  std::uint64_t id = 0;
  std::shared_ptr<const void> owner;
};

// A frame id unique in the process (callers that share a backend never collide).
std::uint64_t NewFrameId();

// An axis-aligned sampling window in frame pixels (sub-pixel center and size). It is resampled
// bilinearly to a model's patch size; pixels outside the frame replicate the border.
struct Window {
  Point2f center;  // frame pixels, 0-based, +x right, +y down
  Size2f size;     // frame pixels
};

// Number of feature channels every model sees: 31 fHOG (18 signed + 9 unsigned orientations +
// 4 texture/energy) and 1 normalized intensity (mean gray of the cell, in [-0.5, 0.5]).
inline constexpr int kFhogChannels = 31;
inline constexpr int kFeatureChannels = kFhogChannels + 1;

// Geometry and constants of a 2-D translation filter, fixed when the model is created.
struct TranslationSpec {
  Size cells;                // feature grid = FFT size, each side 2,3,5-smooth
  int cell_size = 4;         // fHOG cell size in patch pixels; the window maps to cells*cell_size px
  float label_sigma = 1.0f;  // Gaussian label sigma in cells (SPEC: output sigma factor x
                             // sqrt(target area), converted to cells)
  float lambda = 1e-2f;      // regularizer of SPEC eq. 7
  int psr_exclusion = 2;     // PSR sidelobe excludes the (2r+1)x(2r+1) cells around the peak
  // Staple's colour/intensity histogram model (kernels/cpu/histogram_cpu.h), merged into the
  // response as (1 - w) * correlation + w * histogram; w = 0 disables it. The peak is taken on
  // the merged response, PSR and APCE on the correlation response alone.
  float histogram_weight = 0.f;
  float histogram_learning_rate = 0.04f;
  int histogram_bins = 32;   // per colour channel (32^3 BGR bins); gray frames: intensity bins
  Size2f target_cells;       // target size in cells, centred in the window (foreground box)
};

// Geometry and constants of a 1-D scale filter (DSST scale filter, SPEC section 2).
struct ScaleSpec {
  int num_scales = 33;          // S; odd, the middle sample is the current scale
  float scale_step = 1.02f;     // a; sample n covers base_size * a^(n - (S-1)/2)
  Size patch_px;                // every scale sample is resampled to this size (multiple of cell)
  int cell_size = 4;            // feature cell size in patch pixels
  float label_sigma = 1.4361f;  // Gaussian label sigma in scale samples
  float lambda = 1e-2f;         // regularizer
  int psr_exclusion = 3;        // PSR sidelobe excludes the 2r+1 samples around the peak
};

using ModelId = std::int32_t;

// A step's requests on one frame, in a call that covers several frames: the trackers of several
// cameras or sessions sharing one backend (kernels/batching.h) hand their frames' requests to
// one call, which the Vulkan backend records into one submission.
template <typename Request>
struct FrameRequests {
  Frame frame;
  Span<const Request> requests;
};

// What a call over several frames returns for one frame: its own status (a bad request fails
// its frame only) and, for a detection, its results in request order.
template <typename Result>
struct FrameResults {
  Status status;
  std::vector<Result> results;
};

// Translation detection: correlate a model with the window's features (SPEC eq. 7).
struct TranslationDetectRequest {
  ModelId model = -1;
  Window window;
  bool want_response = false;  // also return the full response map (tests, visualisation)
};

struct TranslationDetectResult {
  // Displacement of the response peak from the window center, sub-cell (quadratic fit), in cells,
  // +x right, +y down. Multiply by window.size / (cells * cell_size) * cell_size for frame px.
  Point2f shift_cells;
  // The same in frame pixels: ShiftToFramePx(shift_cells, window, model cells).
  Point2f shift_px;
  float peak = 0.f;  // response value at the integer peak
  float psr = 0.f;   // peak-to-sidelobe ratio (SPEC section 2)
  float apce = 0.f;  // average peak-to-correlation energy (SPEC section 4)
  Plane response;    // cells-sized, zero shift at the center; only if want_response
};

// Translation update (SPEC eqs. 4 and 6): A = (1-eta) A + eta conj(Y) F, B likewise.
// A learning rate of 1 replaces the model (initialization).
struct TranslationUpdateRequest {
  ModelId model = -1;
  Window window;
  float learning_rate = 1.f;
  // The model's colour/intensity histograms learn at their own rate (TranslationSpec::
  // histogram_learning_rate) x this, in [0, 1]: a tracker that lowers learning_rate on a doubtful
  // frame lowers this by the same factor, so that neither part of the model learns the occluder.
  float histogram_rate_scale = 1.f;
};

// Scale detection: S windows of base_size * a^k around center, one feature column each.
struct ScaleDetectRequest {
  ModelId model = -1;
  Point2f center;    // frame pixels
  Size2f base_size;  // the target size at the current scale, frame pixels
};

struct ScaleDetectResult {
  float scale_factor = 1.f;    // a^(refined peak offset): multiply the current scale by it
  float peak_offset = 0.f;     // refined peak position minus the middle sample, in samples
  float peak = 0.f;
  float psr = 0.f;
  std::vector<float> response; // S values, index (S-1)/2 = current scale
};

// Scale detection at the peak of the translation detection of the same call
// (Backend::DetectTranslationAndScale): the S windows are centred on ScaleCenterAtPeak.
struct ScaleAtPeakRequest {
  ModelId model = -1;
  Size2f base_size;    // as ScaleDetectRequest::base_size
  Point2f center_min;  // the center found is clamped per axis into [center_min, center_max]
  Point2f center_max;
};

// One frame of a call over several frames of DetectTranslationAndScale
// (Backend::DetectTranslationAndScaleFrames), and what it returns.
struct TranslationAndScaleRequests {
  Frame frame;
  Span<const TranslationDetectRequest> translation;
  ScaleAtPeakRequest scale;
};
struct TranslationAndScaleResults {
  Status status;
  std::vector<TranslationDetectResult> translation;  // in request order
  ScaleDetectResult scale;
};

struct ScaleUpdateRequest {
  ModelId model = -1;
  Point2f center;
  Size2f base_size;
  float learning_rate = 1.f;
};

// The learned filter of a translation model (SPEC eq. 4, blended by eq. 6): one numerator A^l
// per feature channel and the shared denominator B, as full complex spectra (row-major, zero
// frequency at (0, 0), the layout of kernels/cpu/fft_cpu.h and of cv::dft). The same on every
// backend, so a filter trained on one (an offline detector, service/tracker/detector.h) can be
// stored and loaded into another. The histogram model of a spec with histogram_weight > 0 is not
// part of it.
struct TranslationFilterState {
  std::vector<ComplexPlane> numerators;  // kFeatureChannels maps, spec.cells-sized
  Plane denominator;                     // spec.cells-sized, real
};

// Where a backend's time went since the last Backend::TakeProfile: device time by kernel (the
// shader dispatches' labels, from timestamp queries) and the host's phases of its calls. A
// backend measures it only when made with BackendOptions::profile (the Vulkan backend; the CPU
// backend measures nothing: `measured` false).
struct BackendProfile {
  struct Kernel {
    std::string label;    // the dispatch's label, e.g. "fhog_features", "fft64_strided"
    int dispatches = 0;   // how many ran
    double device_ms = 0.0;
  };
  bool measured = false;
  std::vector<Kernel> kernels;  // in order of first appearance; empty without timestamps
  int calls = 0;                // submissions (a deferred update runs in a later one)
  double host_prepare_ms = 0.0;      // regions, sampling parameters, staging
  double host_submit_wait_ms = 0.0;  // submitting and waiting; the device's execution inside
};

class Backend {
 public:
  virtual ~Backend() = default;

  // Short identifier, e.g. "cpu".
  virtual std::string_view name() const = 0;

  // How many translation windows a caller that can spread optional work over frames (the blocks
  // of a re-detection search) should put into one call to stay within a 30 fps frame budget on
  // 1280x720 input; 0 = no limit (one batch is the cheapest way). A property of the backend, so
  // callers never need to ask which backend they run on.
  virtual int preferred_windows_per_call() const { return 0; }

  // Models live in the backend until released. A new model is untrained: Update with learning
  // rate 1 before Detect, or Detect fails with FAILED_PRECONDITION.
  virtual Result<ModelId> CreateTranslationModel(const TranslationSpec& spec) = 0;
  virtual Result<ModelId> CreateScaleModel(const ScaleSpec& spec) = 0;
  virtual Status ReleaseModel(ModelId model) = 0;
  // Copies a trained model's state into another model of the same spec (a re-detector snapshot).
  virtual Status CopyModel(ModelId from, ModelId to) = 0;

  // The filter of a trained translation model. NOT_FOUND for an unknown model,
  // FAILED_PRECONDITION for an untrained one.
  virtual Status ReadTranslationFilter(ModelId model, TranslationFilterState* state) = 0;
  // Replaces a translation model's filter with `state`; the model is then trained. NOT_FOUND for
  // an unknown model; INVALID_ARGUMENT when the state's channels, sizes or types do not match
  // the model's spec, or the model has a histogram model (it would stay untrained).
  virtual Status WriteTranslationFilter(ModelId model, const TranslationFilterState& state) = 0;

  // Batched steps. `out` is resized to the number of requests, in request order.
  virtual Status DetectTranslation(const Frame& frame,
                                   Span<const TranslationDetectRequest> requests,
                                   std::vector<TranslationDetectResult>* out) = 0;
  virtual Status UpdateTranslation(const Frame& frame,
                                   Span<const TranslationUpdateRequest> requests) = 0;
  virtual Status DetectScale(const Frame& frame, Span<const ScaleDetectRequest> requests,
                             std::vector<ScaleDetectResult>* out) = 0;
  virtual Status UpdateScale(const Frame& frame, Span<const ScaleUpdateRequest> requests) = 0;

  // A tracker's frame in one call: translation detection, then scale detection around the
  // translation's answer (ScaleCenterAtPeak), which the Vulkan backend finds on the device, so
  // that the whole chain is one submission. The default makes the two calls. Errors are those
  // of the two calls; INVALID_ARGUMENT also for no translation request or a center_min above
  // center_max (or not finite).
  virtual Status DetectTranslationAndScale(const Frame& frame,
                                           Span<const TranslationDetectRequest> translation,
                                           const ScaleAtPeakRequest& scale,
                                           std::vector<TranslationDetectResult>* translation_out,
                                           ScaleDetectResult* scale_out);

  // The caller makes no more calls on this frame (a tracker, at the end of each frame): the
  // backend may let go of what it keeps for the frame (its source regions), and a shared
  // backend (kernels/batching.h) stops waiting for this caller's next step.
  virtual void FrameDone(std::uint64_t /*frame_id*/) {}

  // What the calls since the previous TakeProfile cost (BackendProfile), and starts anew.
  virtual BackendProfile TakeProfile() { return {}; }

  // An update (UpdateTranslation, UpdateScale and their calls over several frames) may be
  // deferred: checked and accepted at once, its device work run with the backend's next call
  // (the Vulkan backend records it into the next detection's submission, so that with
  // DetectTranslationAndScale a tracked frame is one submission, not four). Everything
  // observable behaves as if it had run at once: a later detection, ReadTranslationFilter,
  // CopyModel see it. A device failure while it runs fails the call it runs with. Flush runs
  // deferred work now and waits for it (benchmarks that time an update alone; a caller that
  // wants a device failure reported before it goes on); OK when nothing is deferred. The CPU
  // backend defers nothing.
  virtual Status Flush() { return OkStatus(); }

  // The same steps over several frames in one call; `out` gets one entry per frame, in order.
  // A frame whose requests are invalid gets the error its one-frame call would return and
  // changes nothing; the other frames go on. A device failure fails every frame. The default
  // makes the one-frame call per frame; the Vulkan backend records every frame's work into one
  // submission, so the cost per frame falls as the batch grows where one frame leaves the
  // device idle.
  virtual void DetectTranslationFrames(Span<const FrameRequests<TranslationDetectRequest>> batch,
                                       std::vector<FrameResults<TranslationDetectResult>>* out);
  virtual void UpdateTranslationFrames(Span<const FrameRequests<TranslationUpdateRequest>> batch,
                                       std::vector<Status>* out);
  virtual void DetectScaleFrames(Span<const FrameRequests<ScaleDetectRequest>> batch,
                                 std::vector<FrameResults<ScaleDetectResult>>* out);
  virtual void UpdateScaleFrames(Span<const FrameRequests<ScaleUpdateRequest>> batch,
                                 std::vector<Status>* out);
  // DetectTranslationAndScale over several frames (several cameras' trackers, each at its
  // frame): on Vulkan every frame's translation, scale at its peak and the updates deferred
  // before it in one submission.
  virtual void DetectTranslationAndScaleFrames(Span<const TranslationAndScaleRequests> batch,
                                               std::vector<TranslationAndScaleResults>* out);
};

// Reports a frame done (Backend::FrameDone) when it goes out of scope: declared right after the
// frame, it covers every way out of a function that steps on it.
class FrameDoneOnExit {
 public:
  FrameDoneOnExit(Backend* backend, std::uint64_t frame_id) : backend_(backend), id_(frame_id) {}
  FrameDoneOnExit(const FrameDoneOnExit&) = delete;
  FrameDoneOnExit& operator=(const FrameDoneOnExit&) = delete;
  ~FrameDoneOnExit() { backend_->FrameDone(id_); }

 private:
  Backend* backend_;
  std::uint64_t id_;
};

// Which backend to create. CreateBackend is the one place that decides:
//   "cpu"    the CPU reference backend;
//   "vulkan" the Vulkan backend on the chosen device (lavapipe included); UNAVAILABLE with the
//            reason when there is none (or the build has no Vulkan);
//   "auto"   Vulkan when a GPU (discrete, integrated or virtual) is usable, otherwise the CPU,
//            with one log line on stderr saying why. A CPU Vulkan device (lavapipe) is not chosen
//            by auto: it is a correctness path, slower than the CPU backend. After a Vulkan
//            device failure in this process, auto chooses the CPU for new backends.
struct BackendOptions {
  std::string kind = "auto";
  // CPU backend: 1 keeps every step on the calling thread; 0 (default) lets independent work of
  // a step (the S scale samples, the feature channels' FFTs) run on the shared worker pool
  // (kernels/cpu/thread_pool.h).
  int threads = 0;
  // Vulkan backend: index into vkEnumeratePhysicalDevices (-1: discrete > integrated > virtual >
  // CPU), and the validation layer (also WINGMAN_VK_VALIDATION=1).
  int device_index = -1;
  bool validation = false;
  // Measure for Backend::TakeProfile: on Vulkan, timestamp queries around every dispatch (two
  // queries each; results are unchanged). The CPU backend ignores it.
  bool profile = false;
};

Result<std::unique_ptr<Backend>> CreateBackend(const BackendOptions& options);

// Request checks shared by the backends (INVALID_ARGUMENT naming the problem): a frame of a
// supported type, a finite window with sides in (0, 32768] px, a learning rate in (0, 1], a
// histogram rate scale in [0, 1].
Status CheckFrame(const Frame& frame);
Status CheckWindow(const Window& window);
Status CheckLearningRate(float rate);
Status CheckRateScale(float scale);
// A filter state that fits a model of `spec` (WriteTranslationFilter's INVALID_ARGUMENT cases).
Status CheckFilterState(const TranslationSpec& spec, const TranslationFilterState& state);
// A ScaleAtPeakRequest's own checks (INVALID_ARGUMENT): at least one translation request,
// finite bounds with center_min <= center_max.
Status CheckScaleAtPeak(Span<const TranslationDetectRequest> translation,
                        const ScaleAtPeakRequest& scale);

// A translation detection's shift in frame pixels: shift_cells times the window's frame pixels
// per cell (window.size / cells), per axis, each product rounded once (the Vulkan backend's
// device computes the same, shaders/scale_follow.comp).
inline Point2f ShiftToFramePx(Point2f shift_cells, const Window& window, Size cells) {
  return {shift_cells.x * (window.size.width / static_cast<float>(cells.width)),
          shift_cells.y * (window.size.height / static_cast<float>(cells.height))};
}

// Where DetectTranslationAndScale centres its scale windows: the window center plus shift_px of
// the translation result with the highest PSR (the first of equals, in request order), clamped
// into [center_min, center_max] per axis.
Point2f ScaleCenterAtPeak(Span<const TranslationDetectRequest> translation,
                          Span<const TranslationDetectResult> results,
                          const ScaleAtPeakRequest& scale);
// Before the translation runs, where ScaleCenterAtPeak can fall (what a backend that finds the
// center on the device must have the source pixels of), given each request's model grid
// (`cells`, one per request): a shift is at most half its window and half a cell (the peak's
// sub-cell refinement), so each window center +- half its window and one cell, the union
// clamped to the bounds.
Window ScaleCenterReach(Span<const TranslationDetectRequest> translation, Span<const Size> cells,
                        const ScaleAtPeakRequest& scale);

// A response map with zero shift at index (0, 0) rearranged so that zero shift is at the
// center (TranslationDetectResult::response).
Plane CenterZeroShift(const Plane& response);

// True if n's only prime factors are 2, 3 and 5 (FFT-friendly sizes).
bool IsFftFriendly(int n);
// The smallest 2,3,5-smooth integer >= n (n >= 1).
int NextFftFriendly(int n);

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_BACKEND_H_
