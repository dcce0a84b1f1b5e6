#include "kernels/vulkan/spectral_vulkan.h"

#include <cstddef>
#include <cstdint>
#include <string>

namespace wingman::kernels::vulkan {
namespace {

// The SPIR-V compiled from shaders/*.comp at build time.
#include "shaders/correlate.h"
#include "shaders/update.h"

constexpr std::uint32_t kWorkgroupSize = 64;  // local_size_x of both shaders

// Push-constant blocks, matching the shaders.
struct CorrelatePush {
  std::uint32_t n, channels, patches, models;
};
struct UpdatePush {
  std::uint32_t n, channels, requests, models, labels;
};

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

std::uint32_t GroupsFor(std::uint32_t n) { return (n + kWorkgroupSize - 1) / kWorkgroupSize; }

}  // namespace

Result<std::unique_ptr<SpectralKernels>> SpectralKernels::Create(const VulkanContext& context) {
  std::unique_ptr<SpectralKernels> k(new SpectralKernels());
  auto correlate = ComputePipeline::Create(
      context, "correlate", correlate_spv,
      {Access::kRead, Access::kRead, Access::kRead, Access::kRead, Access::kWrite},
      sizeof(CorrelatePush));
  if (!correlate.ok()) return correlate.status();
  k->correlate_ = *std::move(correlate);
  auto update = ComputePipeline::Create(
      context, "update", update_spv,
      {Access::kRead, Access::kRead, Access::kRead, Access::kReadWrite, Access::kReadWrite},
      sizeof(UpdatePush));
  if (!update.ok()) return update.status();
  k->update_ = *std::move(update);
  return k;
}

Status SpectralKernels::RecordCorrelate(Recorder* recorder, const CorrelateArgs& a) const {
  const std::size_t complex = 2 * sizeof(float);
  const std::size_t n = a.n, l = a.channels, p = a.patches, m = a.models;
  if (n == 0 || l == 0 || m == 0) {
    return InvalidArgumentError("correlate: n, channels and models must be positive");
  }
  if (p == 0) return OkStatus();
  for (Status s :
       {CheckBuffer("correlate", "numerator", a.numerators, m * l * n * complex),
        CheckBuffer("correlate", "denominator", a.denominators, m * n * sizeof(float)),
        CheckBuffer("correlate", "sample", a.samples, p * l * n * complex),
        CheckBuffer("correlate", "patch-parameter", a.patch_params, p * sizeof(CorrelatePatch)),
        CheckBuffer("correlate", "response", a.responses, p * n * complex)}) {
    if (!s.ok()) return s;
  }
  const auto params = a.patch_params->as<CorrelatePatch>();
  for (std::size_t i = 0; i < p; ++i) {
    if (params[i].sample != kOwnSample && params[i].sample >= p) {
      return InvalidArgumentError(
          Concat("correlate: patch ", i, " reads sample ", params[i].sample, " of ", p));
    }
  }
  const CorrelatePush push{a.n, a.channels, a.patches, a.models};
  const Buffer* buffers[] = {a.numerators, a.denominators, a.samples, a.patch_params, a.responses};
  return recorder->Dispatch(*correlate_, buffers, Recorder::AsBytes(push), GroupsFor(a.n),
                            a.patches, 1, "correlate");
}

Status SpectralKernels::RecordUpdate(Recorder* recorder, const UpdateArgs& a) const {
  const std::size_t complex = 2 * sizeof(float);
  const std::size_t n = a.n, l = a.channels, r = a.requests, m = a.models, k = a.labels;
  if (n == 0 || l == 0 || m == 0 || k == 0) {
    return InvalidArgumentError("update: n, channels, models and labels must be positive");
  }
  if (r == 0) return OkStatus();
  for (Status s :
       {CheckBuffer("update", "sample", a.samples, r * l * n * complex),
        CheckBuffer("update", "label", a.label_spectra, k * n * complex),
        CheckBuffer("update", "request-parameter", a.request_params, r * sizeof(UpdateRequest)),
        CheckBuffer("update", "numerator", a.numerators, m * l * n * complex),
        CheckBuffer("update", "denominator", a.denominators, m * n * sizeof(float))}) {
    if (!s.ok()) return s;
  }
  const auto params = a.request_params->as<UpdateRequest>();
  for (std::size_t i = 0; i < r; ++i) {
    if (params[i].sample != kOwnSample && params[i].sample >= r) {
      return InvalidArgumentError(
          Concat("update: request ", i, " reads sample ", params[i].sample, " of ", r));
    }
  }
  const UpdatePush push{a.n, a.channels, a.requests, a.models, a.labels};
  const Buffer* buffers[] = {a.samples, a.label_spectra, a.request_params, a.numerators,
                             a.denominators};
  return recorder->Dispatch(*update_, buffers, Recorder::AsBytes(push), GroupsFor(a.n), a.requests,
                            1, "update");
}

}  // namespace wingman::kernels::vulkan
