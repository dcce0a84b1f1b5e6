// The Vulkan backend: kernels::Backend on a Vulkan compute device, the same per-frame math as
// the CPU backend (kernels/cpu/backend_cpu.h) in GLSL compute shaders.
//
// One backend call records its whole chain of dispatches — patch sampling, fHOG + window, 2-D
// FFTs, the spectral correlation or update, the inverse FFT and the response reductions — into
// one command buffer and submits it once; an update's chain waits, recorded, for the next
// call's submission (VulkanBackendOptions::defer_updates), and DetectTranslationAndScale
// centres the scale samples on the translation peak on the device (shaders/scale_follow.comp),
// so that a tracked frame (the previous frame's updates, translation, scale) is one submission.
// Every request of a call is batched into the same dispatches: all blocks of a block search, the
// S scale samples, the targets of several trackers sharing the backend, and in a call over
// several frames (Backend::DetectTranslationFrames and the others) the frames of several
// cameras or sessions. The filter models live in device-local
// memory for their whole life, and so do a call's intermediates: only the frames' gray source
// regions and the requests' parameters go up and a few floats per request come down
// (host-visible buffers).
//
// What stays on the host: gray conversion and integer decimation of the needed frame regions
// (cpu::RegionCache, the same as the CPU backend, so both sample identical pixels) and the
// Staple colour histograms (small per-pixel table lookups); the histogram response is uploaded
// and merged on the device.
//
// A Vulkan failure during a call (device lost, out of memory) fails that call with UNAVAILABLE
// naming the cause; the backend then refuses further work with the same error, and
// CreateBackend("auto") stops choosing Vulkan for new backends in this process.
#ifndef WINGMAN_KERNELS_VULKAN_BACKEND_VULKAN_H_
#define WINGMAN_KERNELS_VULKAN_BACKEND_VULKAN_H_

#include <memory>
#include <string>

#include "kernels/backend.h"
#include "kernels/vulkan/compute.h"

namespace wingman::kernels {

struct VulkanBackendOptions {
  int device_index = -1;    // -1: the first discrete GPU, else integrated, virtual, CPU (lavapipe)
  bool validation = false;  // VK_LAYER_KHRONOS_validation (also WINGMAN_VK_VALIDATION=1)
  // Per-dispatch GPU timings (timestamp queries) of every submission: last_timings(),
  // TakeDispatchTimings(). Costs two queries a dispatch; off for tracking.
  bool timestamps = false;
  // Models and intermediates in device memory never mapped, even where it is host-visible, so
  // that the host reaches them through staging as on a discrete GPU (tests; also
  // WINGMAN_VK_FORCE_STAGING=1).
  bool force_staging = false;
  // Updates (UpdateTranslation, UpdateScale) recorded into the next call's submission instead
  // of one of their own (Backend::Flush): with DetectTranslationAndScale a tracked frame is one
  // submission instead of four (two with the updates on their own). Results are the same.
  // WINGMAN_VK_DEFER_UPDATES=0 turns it off in any program (A/B runs).
  bool defer_updates = true;
};

// Host time of the backend's steps since the last VulkanBackendInfo::TakeHostTimes, by phase.
struct VulkanHostTimes {
  // Preparing the requests: source regions extracted from the frames (8-bit to float, decimated
  // where a window is large), sampling parameters, staging and upload of the regions.
  double prepare_ms = 0.0;
  // vkQueueSubmit and the wait on the fence: the device's execution is inside it.
  double submit_wait_ms = 0.0;
  int calls = 0;  // step calls (a call over several frames counts once)
};

// Extra surface of the Vulkan backend for benchmarks and tests.
class VulkanBackendInfo {
 public:
  virtual ~VulkanBackendInfo() = default;
  virtual std::string device_name() const = 0;
  // True if the device is a CPU implementation (lavapipe).
  virtual bool is_cpu_device() const = 0;
  virtual int validation_error_count() const = 0;
  // Dispatches, barriers and per-dispatch timings ("label ms; ...") of the last submission.
  virtual int last_dispatch_count() const = 0;
  virtual std::string last_timings() const = 0;
  // Every timed dispatch of the submissions since the previous call, in order, and forgets
  // them: what a step of several submissions (a frame: translation, then scale) spent on the
  // device, dispatch by dispatch. Empty unless the backend has timestamps on a device that
  // supports them; at most kMaxKeptTimings are kept between calls (the oldest stay).
  static constexpr std::size_t kMaxKeptTimings = 1 << 16;
  virtual std::vector<vulkan::DispatchTiming> TakeDispatchTimings() = 0;
  // The host side of the same steps (always measured: two clock reads a phase), reset by the
  // call. A step's wall time less these is recording the dispatches and reading the results.
  virtual VulkanHostTimes TakeHostTimes() = 0;
  // Translation windows of the last Detect/UpdateTranslation call whose spectra were computed
  // (requests on a window that an earlier request of the call shares are not counted).
  virtual int last_translation_samples() const = 0;
  // Submissions since the backend was made: one per detection call, whatever the number of
  // frames, plus one per update call when updates are not deferred (or Flush runs them).
  virtual int submission_count() const = 0;
  // Update calls deferred into a later submission since the backend was made.
  virtual int deferred_call_count() const = 0;
  // Descriptor sets allocated since the backend was made (vulkan::Recorder::sets_allocated):
  // once per shader and buffer combination, none in a steady stream of frames.
  virtual std::uint64_t descriptor_sets_allocated() const = 0;
  // Makes the next submission fail as if the device were lost (tests of the error path).
  virtual void InjectDeviceLossForTesting() = 0;
};

// UNAVAILABLE when there is no Vulkan driver or device; INTERNAL when the device cannot set up.
Result<std::unique_ptr<Backend>> CreateVulkanBackend(const VulkanBackendOptions& options);

// Process-wide health of the Vulkan path: a backend that hits a device failure marks it, and
// CreateBackend("auto") then chooses the CPU for new backends. Empty reason = healthy.
void MarkVulkanUnhealthy(const std::string& reason);
std::string VulkanUnhealthyReason();

// The VulkanBackendInfo of a backend made by CreateVulkanBackend, nullptr for any other.
VulkanBackendInfo* AsVulkanBackend(Backend* backend);

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_VULKAN_BACKEND_VULKAN_H_
