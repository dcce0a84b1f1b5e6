// The response reductions and the scale transform on a Vulkan device: pipelines for
// shaders/peak.comp, scale_transform.comp, scale_peak.comp and scale_follow.comp, and the
// argument checks of their Record* calls.
#include "kernels/vulkan/response_vulkan.h"

#include <cstddef>
#include <cstdint>
#include <string>

#include "kernels/vulkan/features_vulkan.h"

namespace wingman::kernels::vulkan {
namespace {

// The SPIR-V compiled from shaders/*.comp at build time.
#include "shaders/peak.h"
#include "shaders/scale_follow.h"
#include "shaders/scale_peak.h"
#include "shaders/scale_transform.h"

constexpr std::uint32_t kPeakWorkgroupSize = 256;  // local_size_x of peak.comp
constexpr std::uint32_t kScaleWorkgroupSize = 64;  // local_size_x of scale_transform.comp

// Push-constant blocks, matching the shaders.
struct PeakPush {
  std::uint32_t rows, cols, patches, has_histograms;
};
struct ScaleTransformPush {
  std::uint32_t num_scales, dim, requests;
};
struct ScalePeakPush {
  std::uint32_t num_scales, requests, exclusion;
};
struct ScaleFollowPush {
  std::uint32_t num_scales, first_request, requests;
};
constexpr std::uint32_t kFollowWorkgroupSize = 64;  // local_size_x of scale_follow.comp

Status CheckBuffer(const char* kernel, const char* what, const Buffer* buffer,
                   std::size_t needed_bytes) {
  if (buffer == nullptr) {
    return InvalidArgumentError(Concat(kernel, ": no ", what, " buffer"));
  }
  if (buffer->size() < needed_bytes) {
    return InvalidArgumentError(
        Concat(kernel, ": ", what, " buffer has ", buffer->size(), " bytes, needs ", needed_bytes));
  }
  return OkStatus();
}

Status CheckScales(const char* kernel, std::uint32_t num_scales) {
  if (num_scales == 0) {
    return InvalidArgumentError(Concat(kernel, ": num_scales must be positive"));
  }
  if (num_scales > ResponseKernels::kMaxScales) {
    return InvalidArgumentError(
        Concat(kernel, ": ", num_scales, " scales, at most ", ResponseKernels::kMaxScales));
  }
  return OkStatus();
}

}  // namespace

Result<std::unique_ptr<ResponseKernels>> ResponseKernels::Create(const VulkanContext& context) {
  const VkPhysicalDeviceLimits& limits = context.limits();
  if (limits.maxComputeWorkGroupInvocations < kPeakWorkgroupSize ||
      limits.maxComputeWorkGroupSize[0] < kPeakWorkgroupSize) {
    return UnavailableError(
        Concat("response kernels: the device runs at most ", limits.maxComputeWorkGroupInvocations,
               " invocations per workgroup (", limits.maxComputeWorkGroupSize[0],
               " along x); peak.comp needs ", kPeakWorkgroupSize));
  }
  std::unique_ptr<ResponseKernels> k(new ResponseKernels());
  auto peak = ComputePipeline::Create(
      context, "peak", peak_spv, {Access::kRead, Access::kRead, Access::kRead, Access::kWrite},
      sizeof(PeakPush));
  if (!peak.ok()) return peak.status();
  k->peak_ = *std::move(peak);
  auto transform = ComputePipeline::Create(context, "scale_transform", scale_transform_spv,
                                           {Access::kRead, Access::kRead, Access::kWrite},
                                           sizeof(ScaleTransformPush));
  if (!transform.ok()) return transform.status();
  k->scale_transform_ = *std::move(transform);
  auto scale_peak = ComputePipeline::Create(context, "scale_peak", scale_peak_spv,
                                            {Access::kRead, Access::kWrite, Access::kWrite},
                                            sizeof(ScalePeakPush));
  if (!scale_peak.ok()) return scale_peak.status();
  k->scale_peak_ = *std::move(scale_peak);
  auto follow = ComputePipeline::Create(
      context, "scale_follow", scale_follow_spv,
      {Access::kRead, Access::kRead, Access::kRead, Access::kReadWrite}, sizeof(ScaleFollowPush));
  if (!follow.ok()) return follow.status();
  k->scale_follow_ = *std::move(follow);
  return k;
}

Status ResponseKernels::RecordPeak(Recorder* recorder, const PeakArgs& a) const {
  if (a.rows == 0 || a.cols == 0) {
    return InvalidArgumentError("peak: rows and cols must be positive");
  }
  if (a.patches == 0) return OkStatus();
  const std::size_t n = std::size_t{a.rows} * a.cols, p = a.patches;
  for (Status s : {CheckBuffer("peak", "response", a.responses, p * n * 2 * sizeof(float)),
                   CheckBuffer("peak", "patch-parameter", a.params, p * sizeof(PeakPatch)),
                   CheckBuffer("peak", "result", a.results, p * sizeof(PeakResult))}) {
    if (!s.ok()) return s;
  }
  if (a.histograms != nullptr) {
    // Each merging patch needs a whole map; the shader checks each patch's offset.
    if (Status s = CheckBuffer("peak", "histogram", a.histograms, n * sizeof(float)); !s.ok()) {
      return s;
    }
  }
  const PeakPush push{a.rows, a.cols, a.patches, a.histograms != nullptr ? 1u : 0u};
  // Without histograms the response buffer stands in for binding 1; it is never read there.
  const Buffer* buffers[] = {a.responses, a.histograms != nullptr ? a.histograms : a.responses,
                             a.params, a.results};
  return recorder->Dispatch(*peak_, buffers, Recorder::AsBytes(push), a.patches, 1, 1, "peak");
}

Status ResponseKernels::RecordScaleTransform(Recorder* recorder,
                                             const ScaleTransformArgs& a) const {
  if (Status s = CheckScales("scale_transform", a.num_scales); !s.ok()) return s;
  if (a.dim == 0) return InvalidArgumentError("scale_transform: dim must be positive");
  if (a.requests == 0) return OkStatus();
  const std::size_t s = a.num_scales, d = a.dim, r = a.requests;
  for (Status st :
       {CheckBuffer("scale_transform", "sample", a.samples, r * s * d * sizeof(float)),
        CheckBuffer("scale_transform", "window", a.window, s * sizeof(float)),
        CheckBuffer("scale_transform", "spectrum", a.spectra, r * d * s * 2 * sizeof(float))}) {
    if (!st.ok()) return st;
  }
  const ScaleTransformPush push{a.num_scales, a.dim, a.requests};
  const Buffer* buffers[] = {a.samples, a.window, a.spectra};
  return recorder->Dispatch(*scale_transform_, buffers, Recorder::AsBytes(push),
                            (a.dim + kScaleWorkgroupSize - 1) / kScaleWorkgroupSize, a.requests,
                            1, "scale_transform");
}

Status ResponseKernels::RecordScalePeak(Recorder* recorder, const ScalePeakArgs& a) const {
  if (Status s = CheckScales("scale_peak", a.num_scales); !s.ok()) return s;
  if (a.requests == 0) return OkStatus();
  const std::size_t s = a.num_scales, r = a.requests;
  for (Status st : {CheckBuffer("scale_peak", "spectrum", a.spectra, r * s * 2 * sizeof(float)),
                    CheckBuffer("scale_peak", "response", a.responses, r * s * sizeof(float)),
                    CheckBuffer("scale_peak", "result", a.results, r * sizeof(ScalePeakResult))}) {
    if (!st.ok()) return st;
  }
  const ScalePeakPush push{a.num_scales, a.requests, a.exclusion};
  const Buffer* buffers[] = {a.spectra, a.responses, a.results};
  return recorder->Dispatch(*scale_peak_, buffers, Recorder::AsBytes(push), a.requests, 1, 1,
                            "scale_peak");
}

Status ResponseKernels::RecordScaleFollow(Recorder* recorder, const ScaleFollowArgs& a) const {
  if (Status s = CheckScales("scale_follow", a.num_scales); !s.ok()) return s;
  if (a.requests == 0) return InvalidArgumentError("scale_follow: no scale request");
  if (a.candidates == 0 || a.peak_slots == 0) {
    return InvalidArgumentError("scale_follow: no translation candidate");
  }
  const std::size_t requests = std::size_t{a.first_request} + a.requests;
  for (Status st :
       {CheckBuffer("scale_follow", "peak", a.peaks, a.peak_slots * sizeof(PeakResult)),
        CheckBuffer("scale_follow", "request", a.request_buffer, requests * sizeof(FollowRequest)),
        CheckBuffer("scale_follow", "candidate", a.candidate_buffer,
                    a.candidates * sizeof(FollowCandidate)),
        CheckBuffer("scale_follow", "sampling-parameter", a.param_buffer,
                    std::size_t{a.params} * sizeof(SampleParams))}) {
    if (!st.ok()) return st;
  }
  const ScaleFollowPush push{a.num_scales, a.first_request, a.requests};
  const Buffer* buffers[] = {a.peaks, a.request_buffer, a.candidate_buffer, a.param_buffer};
  return recorder->Dispatch(*scale_follow_, buffers, Recorder::AsBytes(push),
                            (a.num_scales + kFollowWorkgroupSize - 1) / kFollowWorkgroupSize,
                            a.requests, 1, "scale_follow");
}

}  // namespace wingman::kernels::vulkan
