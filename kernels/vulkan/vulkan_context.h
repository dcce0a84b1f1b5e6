// The Vulkan compute layer's device side: a VulkanContext (instance, physical device, logical
// device, one compute queue, optional validation), storage buffers in host-visible or device-local
// memory, and the host transfers that reach a buffer the host cannot map.
//
// Every failure is a Status (status.h), never an abort: no Vulkan loader driver or no usable
// device is UNAVAILABLE with a message saying so; a failing Vulkan call is INTERNAL naming the
// call and its VkResult. Contexts and buffers are not thread-safe; use one context per thread or
// serialize (like the backends). Buffers, pipelines and recorders must be destroyed before the
// context they were made from.
#ifndef WINGMAN_KERNELS_VULKAN_VULKAN_CONTEXT_H_
#define WINGMAN_KERNELS_VULKAN_VULKAN_CONTEXT_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "kernels/vulkan/status.h"

namespace wingman::kernels::vulkan {

// "VK_ERROR_DEVICE_LOST", ...; "VkResult(<n>)" for values it does not know.
std::string VkResultName(VkResult result);

// OK for VK_SUCCESS; otherwise INTERNAL "<call> failed: <VkResult>".
Status VkCallStatus(VkResult result, const char* call);

// Evaluates a Vulkan call and returns INTERNAL from the enclosing function if it did not
// succeed; the message names the function called (the text before its first parenthesis).
#define WINGMAN_VK_RETURN_IF_ERROR(expr)                                          \
  do {                                                                            \
    const VkResult wingman_vk_result_ = (expr);                                   \
    if (wingman_vk_result_ != VK_SUCCESS) {                                       \
      return ::wingman::kernels::vulkan::VkCallStatus(wingman_vk_result_, #expr); \
    }                                                                             \
  } while (false)

struct VulkanContextOptions {
  // Index into vkEnumeratePhysicalDevices; -1 picks automatically: a discrete GPU, else an
  // integrated one, else a virtual one, else a CPU device (lavapipe).
  int device_index = -1;
  // Enable VK_LAYER_KHRONOS_validation (if installed) with a debug-utils messenger that counts
  // and logs errors. Also enabled by the environment variable WINGMAN_VK_VALIDATION=1.
  bool validation = false;
  // Never map a Residency::kDevice buffer, even where its memory is host-visible (lavapipe,
  // integrated GPUs), so that the staging path of a discrete GPU runs and is tested there. Also
  // enabled by the environment variable WINGMAN_VK_FORCE_STAGING=1.
  bool force_staging = false;
};

// Where a buffer's memory lives.
enum class Residency {
  // Host-visible and host-coherent, persistently mapped; device-local as well where such memory
  // can hold it (lavapipe's only memory type, resizable BAR). For what the host writes or reads
  // on every call: parameters, results, uploaded frame regions.
  kHost,
  // Device-local, host-visible not required: for what only shaders touch per call (models,
  // intermediates), which on a discrete GPU would otherwise be read over PCIe by every dispatch.
  // Mapped only where the memory chosen is host-visible and host-coherent as well (lavapipe,
  // integrated GPUs, resizable BAR) and staging is not forced; otherwise the host reaches it
  // through VulkanContext::Upload, Download and Copy.
  kDevice,
};

class VulkanContext;

// A storage buffer (also a transfer source and destination), mapped persistently when its memory
// is host-visible (host writes are visible to the next submission; device writes are visible
// after its fence); data() is nullptr and as() empty when it is not mapped(). Move-only.
class Buffer {
 public:
  Buffer() = default;
  Buffer(Buffer&& other) noexcept;
  Buffer& operator=(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer();

  VkBuffer handle() const { return buffer_; }
  // Unique in the process for the buffer's lifetime, never reused (0 for no buffer): what a
  // cached descriptor set is keyed by, so that a new buffer with a recycled handle never meets
  // a set written for an old one.
  std::uint64_t id() const { return id_; }
  std::size_t size() const { return size_; }
  bool mapped() const { return mapped_ != nullptr; }
  void* data() const { return mapped_; }
  template <typename T>
  Span<T> as() const {
    return Span<T>(static_cast<T*>(mapped_), mapped() ? size_ / sizeof(T) : 0);
  }

 private:
  friend class VulkanContext;
  void Reset();

  VkDevice device_ = VK_NULL_HANDLE;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  void* mapped_ = nullptr;
  std::size_t size_ = 0;
  std::uint64_t id_ = 0;
};

// A new object id (Buffer::id, ComputePipeline::id): 1, 2, 3, ... for the process.
std::uint64_t NextObjectId();

class VulkanContext {
 public:
  // Creates the instance, picks a physical device (Vulkan 1.1+ with a compute queue) and creates
  // the logical device. UNAVAILABLE when there is no driver or no suitable device.
  static Result<std::unique_ptr<VulkanContext>> Create(const VulkanContextOptions& options = {});

  VulkanContext(const VulkanContext&) = delete;
  VulkanContext& operator=(const VulkanContext&) = delete;
  ~VulkanContext();

  // A storage buffer of `bytes` (> 0, at most maxStorageBufferRange), contents undefined.
  Result<Buffer> CreateBuffer(std::size_t bytes, Residency residency = Residency::kHost) const;

  // Host transfers for any buffer, mapped or not: `bytes` at `offset` (the range must lie inside
  // the buffer; 0 bytes do nothing). For a mapped buffer (Copy: both mapped) a memcpy; otherwise
  // one copy command through a host-visible staging buffer of the context (grown as needed), in
  // one submission waited for on one fence, with barriers that order it after every earlier
  // dispatch or transfer on the queue and before every later one. Either way the transfer takes
  // effect between the submissions before and after it (a Recorder's recorded, unsubmitted
  // dispatches see it). A failed submission is an error as in Recorder::Submit.
  Status Upload(const Buffer& dst, std::size_t offset, const void* src, std::size_t bytes);
  Status Download(const Buffer& src, std::size_t offset, void* dst, std::size_t bytes);
  // Device to device (no staging); within one buffer the two ranges must not overlap.
  Status Copy(const Buffer& src, std::size_t src_offset, const Buffer& dst, std::size_t dst_offset,
              std::size_t bytes);

  // Submits one recorded command buffer to the queue and waits for `fence` (reset afterwards).
  // DEADLINE_EXCEEDED when it does not signal within 60 s (the queue is then waited idle, so that
  // the command buffer's resources can be reused).
  Status SubmitAndWait(VkCommandBuffer command_buffer, VkFence fence) const;

  // What one submission at a time needs (the recorder's frames, the transfers): a transient
  // command pool of the compute queue's family, one primary command buffer from it and an
  // unsignalled fence. The caller destroys the fence and the pool (which frees the buffer).
  Status CreateCommandBuffer(VkCommandPool* pool, VkCommandBuffer* command_buffer,
                             VkFence* fence) const;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_device_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  std::uint32_t queue_family() const { return queue_family_; }
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  const VkPhysicalDeviceLimits& limits() const { return properties_.limits; }
  std::string device_name() const { return properties_.deviceName; }
  // The index of the chosen device in vkEnumeratePhysicalDevices.
  int device_index() const { return device_index_; }
  // True if the queue writes timestamps (Recorder's per-dispatch timings).
  bool timestamps_supported() const { return timestamp_valid_bits_ > 0; }
  double timestamp_period_ns() const { return properties_.limits.timestampPeriod; }

  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }
  // Validation messages of severity ERROR seen so far, and the first few of them.
  int validation_error_count() const { return validation_->error_count; }
  const std::vector<std::string>& validation_errors() const { return validation_->messages; }

 private:
  struct ValidationLog {
    int error_count = 0;
    std::vector<std::string> messages;  // the first kMaxKeptMessages errors
  };
  static constexpr int kMaxKeptMessages = 16;
  static VKAPI_ATTR VkBool32 VKAPI_CALL DebugCallback(
      VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT types,
      const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);

  VulkanContext();
  Status Init(const VulkanContextOptions& options);
  Status CreateInstance(bool want_validation);
  Status PickPhysicalDevice(int requested_index);
  Status CreateDevice();
  // One copy of `bytes` from src to dst in its own submission; `host_reads_dst`: the host reads
  // dst after the fence (a download's staging buffer, a mapped destination).
  Status SubmitCopy(const Buffer& src, std::size_t src_offset, const Buffer& dst,
                    std::size_t dst_offset, std::size_t bytes, bool host_reads_dst);
  Status EnsureStaging(std::size_t bytes);

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_device_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::uint32_t queue_family_ = 0;
  std::uint32_t timestamp_valid_bits_ = 0;
  int device_index_ = -1;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memory_properties_{};
  bool force_staging_ = false;
  std::unique_ptr<ValidationLog> validation_;  // stable address for the messenger callback
  // Host transfers of unmapped buffers.
  VkCommandPool transfer_pool_ = VK_NULL_HANDLE;  // transient: reset before every transfer
  VkCommandBuffer transfer_commands_ = VK_NULL_HANDLE;
  VkFence transfer_fence_ = VK_NULL_HANDLE;
  Buffer staging_;  // host-visible; as large as the largest staged transfer so far
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_VULKAN_CONTEXT_H_
