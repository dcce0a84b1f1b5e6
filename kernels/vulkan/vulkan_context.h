// The Vulkan compute layer's device side: a VulkanContext (instance, physical device, logical
// device, one compute queue, optional validation) and host-visible storage buffers.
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
};

class VulkanContext;

// A storage buffer in host-visible, host-coherent memory, persistently mapped (host writes are
// visible to the next submission; device writes are visible after its fence). Move-only.
class Buffer {
 public:
  Buffer() = default;
  Buffer(Buffer&& other) noexcept;
  Buffer& operator=(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer();

  VkBuffer handle() const { return buffer_; }
  std::size_t size() const { return size_; }
  void* data() const { return mapped_; }
  template <typename T>
  Span<T> as() const {
    return Span<T>(static_cast<T*>(mapped_), size_ / sizeof(T));
  }

 private:
  friend class VulkanContext;
  void Reset();

  VkDevice device_ = VK_NULL_HANDLE;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  void* mapped_ = nullptr;
  std::size_t size_ = 0;
};

class VulkanContext {
 public:
  // Creates the instance, picks a physical device (Vulkan 1.1+ with a compute queue) and creates
  // the logical device. UNAVAILABLE when there is no driver or no suitable device.
  static Result<std::unique_ptr<VulkanContext>> Create(const VulkanContextOptions& options = {});

  VulkanContext(const VulkanContext&) = delete;
  VulkanContext& operator=(const VulkanContext&) = delete;
  ~VulkanContext();

  // A storage buffer of `bytes` (> 0, at most maxStorageBufferRange), contents undefined.
  Result<Buffer> CreateBuffer(std::size_t bytes) const;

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
  std::unique_ptr<ValidationLog> validation_;  // stable address for the messenger callback
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_VULKAN_CONTEXT_H_
