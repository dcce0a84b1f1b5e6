// The correlation-filter math on a Vulkan device, one dispatch per step and batch: the
// multichannel spectral correlation of SPEC eq. 7 (correlate.comp) and the filter update of
// eqs. 4 and 6 (update.comp). Spectra are full complex N-point spectra stored as interleaved
// (re, im) floats, channel-major per patch/model, exactly like the CPU reference
// (kernels/cpu/spectral_cpu.h) stores one ComplexPlane per channel.
#ifndef WINGMAN_KERNELS_VULKAN_SPECTRAL_VULKAN_H_
#define WINGMAN_KERNELS_VULKAN_SPECTRAL_VULKAN_H_

#include <cstdint>
#include <memory>

#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {

// A patch or request that reads its own sample: Z_p (F_r) for patch p (request r).
inline constexpr std::uint32_t kOwnSample = 0xFFFFFFFFu;

// Per-patch parameters of a correlation (std430 layout of correlate.comp's PatchParams).
struct CorrelatePatch {
  std::uint32_t model = 0;  // which model (A_m, B_m) the patch is correlated with
  float lambda = 1e-2f;     // regularizer of eq. 7
  // Which sample the patch correlates: kOwnSample (its own, Z_p), or the index of another
  // patch's sample (several models on one window share its spectra); below `patches`.
  std::uint32_t sample = kOwnSample;
  std::uint32_t pad = 0;
};
static_assert(sizeof(CorrelatePatch) == 16);

// G_p[k] = sum_l conj(A_{m,l}[k]) Z_{s,l}[k] / (B_m[k] + lambda_p), m = patches[p].model,
// s = patches[p].sample (p for kOwnSample).
struct CorrelateArgs {
  std::uint32_t n = 0;                   // frequencies per channel (the FFT grid's area)
  std::uint32_t channels = 0;            // L
  std::uint32_t patches = 0;             // P
  std::uint32_t models = 0;              // M
  const Buffer* numerators = nullptr;    // A: M x L x N complex
  const Buffer* denominators = nullptr;  // B: M x N real
  const Buffer* samples = nullptr;       // Z: P x L x N complex
  const Buffer* patch_params = nullptr;  // P x CorrelatePatch
  const Buffer* responses = nullptr;     // G: P x N complex (written)
};

// Per-request parameters of an update (std430 layout of update.comp's RequestParams).
struct UpdateRequest {
  std::uint32_t model = 0;    // which model to update; distinct across one dispatch
  std::uint32_t label = 0;    // which label spectrum Y
  float learning_rate = 1.f;  // eta; 1 replaces the model (its old contents are not read)
  // Which sample the request learns from: kOwnSample (its own, F_r) or another request's
  // index (several models learning from one window); below `requests`.
  std::uint32_t sample = kOwnSample;
};
static_assert(sizeof(UpdateRequest) == 16);

// A_{m,l} = (1 - eta) A_{m,l} + eta conj(Y) F_{r,l};  B_m = (1 - eta) B_m + eta sum_l |F_{r,l}|^2.
struct UpdateArgs {
  std::uint32_t n = 0;
  std::uint32_t channels = 0;
  std::uint32_t requests = 0;              // R
  std::uint32_t models = 0;                // M
  std::uint32_t labels = 0;                // K
  const Buffer* samples = nullptr;         // F: R x L x N complex
  const Buffer* label_spectra = nullptr;   // Y: K x N complex
  const Buffer* request_params = nullptr;  // R x UpdateRequest
  const Buffer* numerators = nullptr;      // A: M x L x N complex (read and written)
  const Buffer* denominators = nullptr;    // B: M x N real (read and written)
};

// The pipelines, created once per context.
class SpectralKernels {
 public:
  static Result<std::unique_ptr<SpectralKernels>> Create(const VulkanContext& context);

  // Record one dispatch each into `recorder`; the buffers must be large enough for the sizes
  // (INVALID_ARGUMENT otherwise). Params naming a model or label out of range are skipped.
  Status RecordCorrelate(Recorder* recorder, const CorrelateArgs& args) const;
  Status RecordUpdate(Recorder* recorder, const UpdateArgs& args) const;

 private:
  SpectralKernels() = default;

  std::unique_ptr<ComputePipeline> correlate_;
  std::unique_ptr<ComputePipeline> update_;
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_SPECTRAL_VULKAN_H_
