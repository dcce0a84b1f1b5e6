// Response reductions on a Vulkan device (shaders/peak.comp and shaders/scale_*.comp): what the
// host needs of a correlation response, computed where the response is, so that only a few
// floats per patch come back. Each matches its CPU reference in kernels/cpu/spectral_cpu.h and
// kernels/cpu/backend_cpu.cc.
//
// 2-D (translation): integer peak, sub-cell parabolic shift wrapped to [-n/2, n/2), PSR with a
// (2r+1)^2 circular exclusion, APCE (cpu::AnalyzeResponse), optionally on a merged response
// (1 - w) * correlation + w * histogram for the peak and shift (Staple), PSR/APCE always on the
// correlation alone.
// 1-D (scale): the S-point spectrum of SPEC's scale filter (correlate.comp's output) inverse
// transformed (direct DFT), argmax, parabolic offset clamped to +-0.5, PSR with a +-r exclusion.
// Also the forward scale transform: windowed real samples -> per-row S-point DFT (direct DFT,
// S need not be 2,3,5-smooth; S = 33 by default), and the scale samples' center at the best
// translation peak (kernels/backend.h ScaleCenterAtPeak), so that translation and scale are one
// submission.
#ifndef WINGMAN_KERNELS_VULKAN_RESPONSE_VULKAN_H_
#define WINGMAN_KERNELS_VULKAN_RESPONSE_VULKAN_H_

#include <cstdint>
#include <memory>

#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {

// Per-patch parameters of a 2-D reduction (std430 of peak.comp's PatchParams).
struct PeakPatch {
  std::uint32_t exclusion = 2;   // PSR exclusion radius r in cells
  float histogram_weight = 0.f;  // w; 0: no merge (histogram map not read)
  std::uint32_t histogram_offset = 0;  // first float of this patch's rows x cols histogram map
  std::uint32_t pad = 0;
};
static_assert(sizeof(PeakPatch) == 16);

// One patch's result (std430 of peak.comp's PeakResult), as cpu::PeakStats (+ merged peak).
struct PeakResult {
  std::int32_t peak_x = 0, peak_y = 0;  // integer peak of the (merged) response
  float shift_x = 0.f, shift_y = 0.f;   // sub-cell shift of the (merged) response, in cells
  float value = 0.f;                    // (merged) response at the integer peak
  float psr = 0.f;                      // of the correlation response
  float apce = 0.f;                     // of the correlation response
  float pad = 0.f;
};
static_assert(sizeof(PeakResult) == 32);

// A patch with histogram_weight > 0 whose map does not lie inside `histograms` (or with no
// histogram buffer) gets peak_x = peak_y = -1 and zeros.
struct PeakArgs {
  std::uint32_t rows = 0, cols = 0;
  std::uint32_t patches = 0;
  // P x rows x cols complex (the inverse FFT of correlate.comp's output); the real part is the
  // response, zero shift at index (0, 0).
  const Buffer* responses = nullptr;
  const Buffer* histograms = nullptr;  // floats, read only where histogram_weight > 0; may be
                                       // nullptr when no patch merges
  const Buffer* params = nullptr;      // P x PeakPatch
  const Buffer* results = nullptr;     // P x PeakResult (written)
};

// Scale forward transform: out[r][d][k] = sum_n window[n] * samples[r][n][d] e^{-2 pi i k n / S}.
struct ScaleTransformArgs {
  std::uint32_t num_scales = 0;  // S
  std::uint32_t dim = 0;         // d: feature values per scale sample
  std::uint32_t requests = 0;    // R
  const Buffer* samples = nullptr;  // R x S x d floats (each sample's features, channel-major)
  const Buffer* window = nullptr;   // S floats
  const Buffer* spectra = nullptr;  // R x d x S complex (written)
};

// One request's scale result (std430 of scale_peak.comp's ScaleResult); the response itself is
// written to `responses`.
struct ScalePeakResult {
  std::int32_t best = 0;       // argmax sample index
  float peak_offset = 0.f;     // best - (S-1)/2 + parabolic offset in [-0.5, 0.5]
  float peak = 0.f;            // response at best
  float psr = 0.f;             // 0 when fewer than 2 sidelobe samples
};
static_assert(sizeof(ScalePeakResult) == 16);

struct ScalePeakArgs {
  std::uint32_t num_scales = 0;
  std::uint32_t requests = 0;
  std::uint32_t exclusion = 3;         // PSR excludes |n - best| <= exclusion
  const Buffer* spectra = nullptr;     // R x S complex: sum_d conj(A) Z / (B + lambda)
  const Buffer* responses = nullptr;   // R x S floats (written): the real inverse DFT / S
  const Buffer* results = nullptr;     // R x ScalePeakResult (written)
};

// Scale samples centred at the best translation peaks (shaders/scale_follow.comp, the device
// side of kernels/backend.h ScaleCenterAtPeak), for several scale requests at once: one
// FollowRequest per scale request, each naming its translation requests among the
// FollowCandidates and its S sampling parameters.
struct FollowRequest {
  float center_min_x = 0.f, center_min_y = 0.f, center_max_x = 0.f, center_max_y = 0.f;
  std::uint32_t first_candidate = 0;  // its translation requests in the candidates buffer
  std::uint32_t candidates = 0;
  std::uint32_t first_param = 0;  // its S SampleParams in the parameter buffer
  std::uint32_t pad0 = 0;
};
static_assert(sizeof(FollowRequest) == 32);
struct FollowCandidate {
  float center_x = 0.f, center_y = 0.f;            // the request's window center, frame px
  float px_per_cell_x = 0.f, px_per_cell_y = 0.f;  // its window size / cells
  std::uint32_t slot = 0;                          // its PeakResult in `peaks`
  std::uint32_t pad0 = 0, pad1 = 0, pad2 = 0;
};
static_assert(sizeof(FollowCandidate) == 32);

struct ScaleFollowArgs {
  std::uint32_t num_scales = 0;     // S sampling parameters per request get the center
  std::uint32_t first_request = 0;  // the requests served: first_request .. + requests - 1
  std::uint32_t requests = 0;
  std::uint32_t candidates = 0;              // FollowCandidates in `candidate_buffer`
  std::uint32_t peak_slots = 0;              // PeakResults in `peaks`
  std::uint32_t params = 0;                  // SampleParams in `param_buffer`
  const Buffer* peaks = nullptr;             // PeakResult (the translation detection's results)
  const Buffer* request_buffer = nullptr;    // FollowRequest
  const Buffer* candidate_buffer = nullptr;  // FollowCandidate
  const Buffer* param_buffer = nullptr;      // SampleParams (features_vulkan.h): centers written
};

class ResponseKernels {
 public:
  // The most scale samples S the scale kernels take (their twiddles live in shared memory).
  static constexpr std::uint32_t kMaxScales = 1024;

  static Result<std::unique_ptr<ResponseKernels>> Create(const VulkanContext& context);

  // Record one dispatch each; INVALID_ARGUMENT for a zero size (rows, cols, num_scales, dim),
  // S > kMaxScales, or a missing or too small buffer. A batch of 0 records nothing.
  Status RecordPeak(Recorder* recorder, const PeakArgs& args) const;
  Status RecordScaleTransform(Recorder* recorder, const ScaleTransformArgs& args) const;
  Status RecordScalePeak(Recorder* recorder, const ScalePeakArgs& args) const;
  // INVALID_ARGUMENT also for no request or no candidate. The indices in the requests and
  // candidates (first_candidate, first_param, slot) are the caller's: it keeps them below
  // `candidates`, `params` and `peak_slots`.
  Status RecordScaleFollow(Recorder* recorder, const ScaleFollowArgs& args) const;

 private:
  ResponseKernels() = default;
  std::unique_ptr<ComputePipeline> peak_;
  std::unique_ptr<ComputePipeline> scale_transform_;
  std::unique_ptr<ComputePipeline> scale_peak_;
  std::unique_ptr<ComputePipeline> scale_follow_;
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_RESPONSE_VULKAN_H_
