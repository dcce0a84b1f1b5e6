#include "kernels/backend.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>

#include "kernels/cpu/backend_cpu.h"
#if WINGMAN_HAVE_VULKAN
#include "kernels/vulkan/backend_vulkan.h"
#include "kernels/vulkan/vulkan_context.h"
#endif

namespace wingman::kernels {
namespace {

// One line per process and reason: a daemon opening many sessions says it once.
void LogOnce(const std::string& line) {
  static std::mutex mutex;
  static std::string last;
  std::lock_guard<std::mutex> lock(mutex);
  if (line == last) return;
  last = line;
  std::cerr << line << "\n";
}

}  // namespace

std::uint64_t NewFrameId() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1);
}

void Backend::DetectTranslationFrames(Span<const FrameRequests<TranslationDetectRequest>> batch,
                                      std::vector<FrameResults<TranslationDetectResult>>* out) {
  out->assign(batch.size(), {});
  for (size_t f = 0; f < batch.size(); ++f) {
    (*out)[f].status = DetectTranslation(batch[f].frame, batch[f].requests, &(*out)[f].results);
  }
}

void Backend::UpdateTranslationFrames(Span<const FrameRequests<TranslationUpdateRequest>> batch,
                                      std::vector<Status>* out) {
  out->assign(batch.size(), OkStatus());
  for (size_t f = 0; f < batch.size(); ++f) {
    (*out)[f] = UpdateTranslation(batch[f].frame, batch[f].requests);
  }
}

void Backend::DetectScaleFrames(Span<const FrameRequests<ScaleDetectRequest>> batch,
                                std::vector<FrameResults<ScaleDetectResult>>* out) {
  out->assign(batch.size(), {});
  for (size_t f = 0; f < batch.size(); ++f) {
    (*out)[f].status = DetectScale(batch[f].frame, batch[f].requests, &(*out)[f].results);
  }
}

Status CheckScaleAtPeak(Span<const TranslationDetectRequest> translation,
                        const ScaleAtPeakRequest& scale) {
  if (translation.empty()) {
    return InvalidArgumentError("scale at peak: no translation request");
  }
  const Point2f lo = scale.center_min, hi = scale.center_max;
  if (!std::isfinite(lo.x) || !std::isfinite(lo.y) || !std::isfinite(hi.x) ||
      !std::isfinite(hi.y) || lo.x > hi.x || lo.y > hi.y) {
    return InvalidArgumentError(Concat("scale at peak: center bounds (", lo.x, ", ", lo.y, ") .. (",
                                       hi.x, ", ", hi.y, ") are not finite or not ordered"));
  }
  return OkStatus();
}

Point2f ScaleCenterAtPeak(Span<const TranslationDetectRequest> translation,
                          Span<const TranslationDetectResult> results,
                          const ScaleAtPeakRequest& scale) {
  size_t best = 0;
  for (size_t i = 1; i < results.size(); ++i) {
    if (results[i].psr > results[best].psr) best = i;
  }
  const Point2f c = translation[best].window.center + results[best].shift_px;
  return {std::clamp(c.x, scale.center_min.x, scale.center_max.x),
          std::clamp(c.y, scale.center_min.y, scale.center_max.y)};
}

Window ScaleCenterReach(Span<const TranslationDetectRequest> translation, Span<const Size> cells,
                        const ScaleAtPeakRequest& scale) {
  Point2f lo(std::numeric_limits<float>::max(), std::numeric_limits<float>::max());
  Point2f hi(-lo.x, -lo.y);
  for (size_t i = 0; i < translation.size(); ++i) {
    const TranslationDetectRequest& r = translation[i];
    const Point2f half(r.window.size.width * (0.5f + 1.f / cells[i].width),
                       r.window.size.height * (0.5f + 1.f / cells[i].height));
    lo = {std::min(lo.x, r.window.center.x - half.x), std::min(lo.y, r.window.center.y - half.y)};
    hi = {std::max(hi.x, r.window.center.x + half.x), std::max(hi.y, r.window.center.y + half.y)};
  }
  const auto clamp = [&](Point2f p) {
    return Point2f(std::clamp(p.x, scale.center_min.x, scale.center_max.x),
                   std::clamp(p.y, scale.center_min.y, scale.center_max.y));
  };
  lo = clamp(lo);
  hi = clamp(hi);
  return {0.5f * (lo + hi), {hi.x - lo.x, hi.y - lo.y}};
}

Status Backend::DetectTranslationAndScale(const Frame& frame,
                                          Span<const TranslationDetectRequest> translation,
                                          const ScaleAtPeakRequest& scale,
                                          std::vector<TranslationDetectResult>* translation_out,
                                          ScaleDetectResult* scale_out) {
  if (auto s = CheckScaleAtPeak(translation, scale); !s.ok()) return s;
  if (auto s = DetectTranslation(frame, translation, translation_out); !s.ok()) return s;
  const ScaleDetectRequest req{scale.model, ScaleCenterAtPeak(translation, *translation_out, scale),
                               scale.base_size};
  std::vector<ScaleDetectResult> out;
  if (auto s = DetectScale(frame, {&req, 1}, &out); !s.ok()) return s;
  *scale_out = std::move(out[0]);
  return OkStatus();
}

void Backend::DetectTranslationAndScaleFrames(Span<const TranslationAndScaleRequests> batch,
                                              std::vector<TranslationAndScaleResults>* out) {
  out->assign(batch.size(), {});
  for (size_t f = 0; f < batch.size(); ++f) {
    TranslationAndScaleResults& r = (*out)[f];
    r.status = DetectTranslationAndScale(batch[f].frame, batch[f].translation, batch[f].scale,
                                         &r.translation, &r.scale);
    if (!r.status.ok()) r = {r.status, {}, {}};
  }
}

void Backend::UpdateScaleFrames(Span<const FrameRequests<ScaleUpdateRequest>> batch,
                                std::vector<Status>* out) {
  out->assign(batch.size(), OkStatus());
  for (size_t f = 0; f < batch.size(); ++f) {
    (*out)[f] = UpdateScale(batch[f].frame, batch[f].requests);
  }
}

Result<std::unique_ptr<Backend>> CreateBackend(const BackendOptions& options) {
  // The one place that decides the backend; nothing else asks again.
  if (options.kind == "cpu") return CreateCpuBackend(options.threads);
  if (options.kind != "auto" && options.kind != "vulkan") {
    return InvalidArgumentError(
        Concat("unknown backend '", options.kind, "': valid are auto, vulkan, cpu"));
  }
#if WINGMAN_HAVE_VULKAN
  VulkanBackendOptions vopts;
  vopts.device_index = options.device_index;
  vopts.validation = options.validation;
  vopts.timestamps = options.profile;
  if (options.kind == "vulkan") {
    auto b = CreateVulkanBackend(vopts);
    if (!b.ok()) {
      return UnavailableError(
          Concat("backend 'vulkan' requested but unusable: ", std::string(b.status().message())));
    }
    return b;
  }
  // auto
  if (const std::string reason = VulkanUnhealthyReason(); !reason.empty()) {
    LogOnce(
        Concat("wingman: backend auto: using the CPU backend (the Vulkan device failed "
               "earlier in this process: ",
               reason, ")"));
    return CreateCpuBackend(options.threads);
  }
  // Probe the devices once per process (and device index): creating a backend per tracker
  // just to learn that the only device is lavapipe would cost every session.
  static std::mutex probe_mutex;
  static std::map<int, std::string> probe;  // device index -> "" (use Vulkan) or why not
  std::string why_not;
  {
    std::lock_guard<std::mutex> lock(probe_mutex);
    auto it = probe.find(options.device_index);
    if (it == probe.end()) {
      vulkan::VulkanContextOptions copts;
      copts.device_index = options.device_index;
      auto context = vulkan::VulkanContext::Create(copts);
      std::string reason;
      if (!context.ok()) {
        reason = Concat("no usable Vulkan device: ", std::string(context.status().message()));
      } else if ((*context)->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU &&
                 options.device_index < 0) {
        reason = Concat("the only Vulkan device, '", (*context)->device_name(),
                        "', is a CPU implementation; choose backend vulkan to use it");
      }
      it = probe.emplace(options.device_index, reason).first;
    }
    why_not = it->second;
  }
  if (!why_not.empty()) {
    LogOnce(Concat("wingman: backend auto: using the CPU backend (", why_not, ")"));
    return CreateCpuBackend(options.threads);
  }
  auto b = CreateVulkanBackend(vopts);
  if (!b.ok()) {
    LogOnce(Concat("wingman: backend auto: using the CPU backend (Vulkan setup failed: ",
                   std::string(b.status().message()), ")"));
    return CreateCpuBackend(options.threads);
  }
  return b;
#else
  if (options.kind == "vulkan") {
    return UnavailableError(
        "backend 'vulkan' requested but this build has no Vulkan (built with WINGMAN_VULKAN=OFF)");
  }
  LogOnce("wingman: backend auto: using the CPU backend (built without Vulkan)");
  return CreateCpuBackend(options.threads);
#endif
}

Status CheckFrame(const Frame& frame) {
  const ImageView& v = frame.image;
  if (v.empty()) {
    return InvalidArgumentError(
        "frame is empty or not of 8-bit gray, 8-bit BGR or 16-bit gray pixels");
  }
  if (v.stride < static_cast<std::size_t>(v.width) * BytesPerPixel(v.format)) {
    return InvalidArgumentError(
        Concat("frame rows of ", v.stride, " bytes are shorter than ", v.width, " pixels"));
  }
  return OkStatus();
}

Status CheckWindow(const Window& w) {
  if (!std::isfinite(w.center.x) || !std::isfinite(w.center.y) || !std::isfinite(w.size.width) ||
      !std::isfinite(w.size.height) || w.size.width <= 0.f || w.size.height <= 0.f) {
    return InvalidArgumentError("sampling window must have a finite center and size > 0");
  }
  // A window of more than 2^15 px per side cannot come from a real frame.
  if (w.size.width > 32768.f || w.size.height > 32768.f) {
    return InvalidArgumentError("sampling window larger than 32768 px");
  }
  return OkStatus();
}

Status CheckLearningRate(float rate) {
  if (!(rate > 0.f && rate <= 1.f)) {
    return InvalidArgumentError("learning_rate must be in (0, 1]");
  }
  return OkStatus();
}

Status CheckRateScale(float scale) {
  if (!(scale >= 0.f && scale <= 1.f)) {
    return InvalidArgumentError("histogram_rate_scale must be in [0, 1]");
  }
  return OkStatus();
}

Status CheckFilterState(const TranslationSpec& spec, const TranslationFilterState& state) {
  if (spec.histogram_weight > 0.f) {
    return InvalidArgumentError(
        "a filter state cannot be written into a model with a histogram model");
  }
  if (static_cast<int>(state.numerators.size()) != kFeatureChannels) {
    return InvalidArgumentError(Concat("filter state has ", state.numerators.size(),
                                       " numerators, expected ", kFeatureChannels));
  }
  for (const ComplexPlane& a : state.numerators) {
    if (a.size() != spec.cells) {
      return InvalidArgumentError(Concat("filter state numerators must be maps of ",
                                         spec.cells.width, "x", spec.cells.height, " cells, not ",
                                         a.cols(), "x", a.rows()));
    }
  }
  const Plane& b = state.denominator;
  if (b.size() != spec.cells) {
    return InvalidArgumentError(Concat("filter state denominator must be a map of ",
                                       spec.cells.width, "x", spec.cells.height, " cells, not ",
                                       b.cols(), "x", b.rows()));
  }
  return OkStatus();
}

Plane CenterZeroShift(const Plane& response) {
  Plane out(response.size());
  const int rows = response.rows(), cols = response.cols();
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      out.at((y + rows / 2) % rows, (x + cols / 2) % cols) = response.at(y, x);
    }
  }
  return out;
}

bool IsFftFriendly(int n) {
  if (n < 1) return false;
  for (int p : {2, 3, 5}) {
    while (n % p == 0) n /= p;
  }
  return n == 1;
}

int NextFftFriendly(int n) {
  int m = n < 1 ? 1 : n;
  while (!IsFftFriendly(m)) ++m;
  return m;
}

}  // namespace wingman::kernels
