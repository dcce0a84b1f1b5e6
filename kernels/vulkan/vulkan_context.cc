#include "kernels/vulkan/vulkan_context.h"

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <utility>

namespace wingman::kernels::vulkan {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr std::uint64_t kFenceTimeoutNs = 60ull * 1000 * 1000 * 1000;  // a lost device, not work
constexpr VkMemoryPropertyFlags kHostMappable =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;

// True if the environment variable `name` is "1".
bool EnvFlag(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && std::strcmp(v, "1") == 0;
}

// The largest device-local heap: VRAM on a discrete GPU (not its small BAR window, a heap of its
// own unless the BAR is resizable), the only heap elsewhere. memoryHeapCount if there is none.
std::uint32_t MainDeviceHeap(const VkPhysicalDeviceMemoryProperties& memory) {
  std::uint32_t main = memory.memoryHeapCount;
  for (std::uint32_t i = 0; i < memory.memoryHeapCount; ++i) {
    if ((memory.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) == 0) continue;
    if (main == memory.memoryHeapCount ||
        memory.memoryHeaps[i].size > memory.memoryHeaps[main].size) {
      main = i;
    }
  }
  return main;
}

// INVALID_ARGUMENT unless [offset, offset + bytes) lies inside the buffer.
Status CheckRange(const char* call, const char* what, const Buffer& buffer, std::size_t offset,
                  std::size_t bytes) {
  if (buffer.handle() == VK_NULL_HANDLE) return InvalidArgumentError(Concat(call, ": no ", what));
  if (offset > buffer.size() || bytes > buffer.size() - offset) {
    return InvalidArgumentError(Concat(call, ": ", bytes, " bytes at ", offset, " exceed the ",
                                       what, " of ", buffer.size(), " bytes"));
  }
  return OkStatus();
}

// Lower is preferred: discrete GPU, integrated GPU, virtual GPU, CPU, other.
int DeviceTypeRank(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return 3;
    default:
      return 4;
  }
}

// The first queue family with compute, preferring one without graphics (a dedicated compute
// queue); -1 if none.
int ComputeQueueFamily(VkPhysicalDevice device) {
  std::uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(device, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(device, &count, families.data());
  int any = -1;
  for (std::uint32_t i = 0; i < count; ++i) {
    if ((families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) == 0) continue;
    if ((families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) == 0) return static_cast<int>(i);
    if (any < 0) any = static_cast<int>(i);
  }
  return any;
}

}  // namespace

std::string VkResultName(VkResult result) {
  switch (result) {
#define WINGMAN_VK_RESULT_CASE(r) \
  case r:                         \
    return #r;
    WINGMAN_VK_RESULT_CASE(VK_SUCCESS)
    WINGMAN_VK_RESULT_CASE(VK_NOT_READY)
    WINGMAN_VK_RESULT_CASE(VK_TIMEOUT)
    WINGMAN_VK_RESULT_CASE(VK_EVENT_SET)
    WINGMAN_VK_RESULT_CASE(VK_EVENT_RESET)
    WINGMAN_VK_RESULT_CASE(VK_INCOMPLETE)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_INITIALIZATION_FAILED)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_DEVICE_LOST)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_FRAGMENTED_POOL)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_UNKNOWN)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_FRAGMENTATION)
    WINGMAN_VK_RESULT_CASE(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
#undef WINGMAN_VK_RESULT_CASE
    default:
      return Concat("VkResult(", static_cast<int>(result), ")");
  }
}

Status VkCallStatus(VkResult result, const char* call) {
  if (result == VK_SUCCESS) return OkStatus();
  std::string name(call);
  name = name.substr(0, name.find('('));
  return InternalError(Concat(name, " failed: ", VkResultName(result)));
}

// ---------------------------------------------------------------- Buffer

Buffer::Buffer(Buffer&& other) noexcept { *this = std::move(other); }

Buffer& Buffer::operator=(Buffer&& other) noexcept {
  if (this != &other) {
    Reset();
    device_ = std::exchange(other.device_, VK_NULL_HANDLE);
    buffer_ = std::exchange(other.buffer_, VK_NULL_HANDLE);
    memory_ = std::exchange(other.memory_, VK_NULL_HANDLE);
    mapped_ = std::exchange(other.mapped_, nullptr);
    size_ = std::exchange(other.size_, 0);
    id_ = std::exchange(other.id_, 0);
  }
  return *this;
}

Buffer::~Buffer() { Reset(); }

void Buffer::Reset() {
  if (device_ == VK_NULL_HANDLE) return;
  if (buffer_ != VK_NULL_HANDLE) vkDestroyBuffer(device_, buffer_, nullptr);
  if (memory_ != VK_NULL_HANDLE) vkFreeMemory(device_, memory_, nullptr);  // unmaps
  device_ = VK_NULL_HANDLE;
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
  size_ = 0;
  id_ = 0;
}

std::uint64_t NextObjectId() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1, std::memory_order_relaxed);
}

// ---------------------------------------------------------------- VulkanContext

VulkanContext::VulkanContext() : validation_(std::make_unique<ValidationLog>()) {}

VulkanContext::~VulkanContext() {
  if (device_ != VK_NULL_HANDLE) {
    vkDeviceWaitIdle(device_);
    staging_ = Buffer();
    if (transfer_fence_ != VK_NULL_HANDLE) vkDestroyFence(device_, transfer_fence_, nullptr);
    if (transfer_pool_ != VK_NULL_HANDLE) vkDestroyCommandPool(device_, transfer_pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_ != VK_NULL_HANDLE) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy != nullptr) destroy(instance_, messenger_, nullptr);
  }
  if (instance_ != VK_NULL_HANDLE) vkDestroyInstance(instance_, nullptr);
}

Result<std::unique_ptr<VulkanContext>> VulkanContext::Create(const VulkanContextOptions& options) {
  std::unique_ptr<VulkanContext> context(new VulkanContext());
  Status status = context->Init(options);
  if (!status.ok()) return status;
  return context;
}

Status VulkanContext::Init(const VulkanContextOptions& options) {
  force_staging_ = options.force_staging || EnvFlag("WINGMAN_VK_FORCE_STAGING");
  Status status = CreateInstance(options.validation || EnvFlag("WINGMAN_VK_VALIDATION"));
  if (!status.ok()) return status;
  status = PickPhysicalDevice(options.device_index);
  if (!status.ok()) return status;
  status = CreateDevice();
  if (!status.ok()) return status;
  return CreateCommandBuffer(&transfer_pool_, &transfer_commands_, &transfer_fence_);
}

VKAPI_ATTR VkBool32 VKAPI_CALL VulkanContext::DebugCallback(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT types,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  const char* message = data != nullptr && data->pMessage != nullptr ? data->pMessage : "";
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
    auto* log = static_cast<ValidationLog*>(user);
    ++log->error_count;
    if (static_cast<int>(log->messages.size()) < kMaxKeptMessages) {
      log->messages.emplace_back(message);
    }
    std::cerr << "wingman vulkan validation error: " << message << "\n";
  } else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    std::cerr << "wingman vulkan validation warning: " << message << "\n";
  }
  return VK_FALSE;  // never abort the call
}

Status VulkanContext::CreateInstance(bool want_validation) {
  std::uint32_t loader_version = VK_API_VERSION_1_0;
  if (vkEnumerateInstanceVersion(&loader_version) != VK_SUCCESS ||
      loader_version < VK_API_VERSION_1_1) {
    return UnavailableError("the Vulkan loader supports only Vulkan 1.0; 1.1 is required");
  }

  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  if (want_validation) {
    std::uint32_t count = 0;
    vkEnumerateInstanceLayerProperties(&count, nullptr);
    std::vector<VkLayerProperties> available(count);
    vkEnumerateInstanceLayerProperties(&count, available.data());
    bool found = false;
    for (const VkLayerProperties& layer : available) {
      if (std::strcmp(layer.layerName, kValidationLayer) == 0) found = true;
    }
    if (found) {
      layers.push_back(kValidationLayer);
      extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    } else {
      std::cerr << "wingman vulkan: validation requested but " << kValidationLayer
                << " is not installed; continuing without it\n";
    }
  }

  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "wingman";
  app.applicationVersion = VK_MAKE_API_VERSION(0, 0, 1, 0);
  app.pEngineName = "wingman";
  app.engineVersion = VK_MAKE_API_VERSION(0, 0, 1, 0);
  app.apiVersion = VK_API_VERSION_1_1;

  VkDebugUtilsMessengerCreateInfoEXT messenger_info{};
  messenger_info.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
  messenger_info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                                   VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger_info.pfnUserCallback = &VulkanContext::DebugCallback;
  messenger_info.pUserData = validation_.get();

  VkInstanceCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  info.pApplicationInfo = &app;
  info.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  // Also report problems of vkCreateInstance / vkDestroyInstance themselves.
  if (!layers.empty()) info.pNext = &messenger_info;

  const VkResult result = vkCreateInstance(&info, nullptr, &instance_);
  if (result == VK_ERROR_INCOMPATIBLE_DRIVER || result == VK_ERROR_INITIALIZATION_FAILED) {
    instance_ = VK_NULL_HANDLE;
    return UnavailableError(
        Concat("no Vulkan driver available (vkCreateInstance: ", VkResultName(result),
               "); install a Vulkan driver, e.g. mesa-vulkan-drivers for the lavapipe CPU device"));
  }
  if (result != VK_SUCCESS) {
    instance_ = VK_NULL_HANDLE;
    return VkCallStatus(result, "vkCreateInstance");
  }

  if (!layers.empty()) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (create == nullptr) {
      return InternalError("vkCreateDebugUtilsMessengerEXT is not available");
    }
    WINGMAN_VK_RETURN_IF_ERROR(create(instance_, &messenger_info, nullptr, &messenger_));
  }
  return OkStatus();
}

Status VulkanContext::PickPhysicalDevice(int requested_index) {
  std::uint32_t count = 0;
  VkResult result = vkEnumeratePhysicalDevices(instance_, &count, nullptr);
  if (result != VK_SUCCESS && result != VK_INCOMPLETE) {
    return VkCallStatus(result, "vkEnumeratePhysicalDevices");
  }
  if (count == 0) {
    return UnavailableError(
        "no Vulkan device found; install a Vulkan driver, e.g. mesa-vulkan-drivers for the "
        "lavapipe CPU device");
  }
  std::vector<VkPhysicalDevice> devices(count);
  result = vkEnumeratePhysicalDevices(instance_, &count, devices.data());
  if (result != VK_SUCCESS && result != VK_INCOMPLETE) {
    return VkCallStatus(result, "vkEnumeratePhysicalDevices");
  }
  devices.resize(count);

  // Why each device is unusable, for the error message.
  auto unusable = [&](int i) -> std::string {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(devices[i], &p);
    if (p.apiVersion < VK_API_VERSION_1_1) {
      return Concat(p.deviceName, " supports only Vulkan 1.0");
    }
    if (ComputeQueueFamily(devices[i]) < 0) return Concat(p.deviceName, " has no compute queue");
    return "";
  };

  int chosen = -1;
  if (requested_index >= 0) {
    if (requested_index >= static_cast<int>(count)) {
      return InvalidArgumentError(
          Concat("Vulkan device index ", requested_index, " out of range: ", count, " device(s)"));
    }
    const std::string why = unusable(requested_index);
    if (!why.empty()) {
      return UnavailableError(Concat("Vulkan device ", requested_index, ": ", why));
    }
    chosen = requested_index;
  } else {
    int best_rank = 1 << 30;
    std::string reasons;
    for (int i = 0; i < static_cast<int>(count); ++i) {
      const std::string why = unusable(i);
      if (!why.empty()) {
        reasons += Concat(reasons.empty() ? "" : "; ", why);
        continue;
      }
      VkPhysicalDeviceProperties p;
      vkGetPhysicalDeviceProperties(devices[i], &p);
      const int rank = DeviceTypeRank(p.deviceType);
      if (rank < best_rank) {
        best_rank = rank;
        chosen = i;
      }
    }
    if (chosen < 0) {
      return UnavailableError(Concat("no usable Vulkan device: ", reasons));
    }
  }

  device_index_ = chosen;
  physical_device_ = devices[chosen];
  vkGetPhysicalDeviceProperties(physical_device_, &properties_);
  vkGetPhysicalDeviceMemoryProperties(physical_device_, &memory_properties_);
  queue_family_ = static_cast<std::uint32_t>(ComputeQueueFamily(physical_device_));
  std::uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_device_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_device_, &family_count, families.data());
  timestamp_valid_bits_ = families[queue_family_].timestampValidBits;
  return OkStatus();
}

Status VulkanContext::CreateDevice() {
  const float priority = 1.f;
  VkDeviceQueueCreateInfo queue_info{};
  queue_info.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
  queue_info.queueFamilyIndex = queue_family_;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;

  VkDeviceCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue_info;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreateDevice(physical_device_, &info, nullptr, &device_));
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
  return OkStatus();
}

Status VulkanContext::CreateCommandBuffer(VkCommandPool* pool, VkCommandBuffer* command_buffer,
                                          VkFence* fence) const {
  VkCommandPoolCreateInfo pool_info{};
  pool_info.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
  pool_info.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  pool_info.queueFamilyIndex = queue_family_;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreateCommandPool(device_, &pool_info, nullptr, pool));
  VkCommandBufferAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  alloc.commandPool = *pool;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  WINGMAN_VK_RETURN_IF_ERROR(vkAllocateCommandBuffers(device_, &alloc, command_buffer));
  VkFenceCreateInfo fence_info{};
  fence_info.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreateFence(device_, &fence_info, nullptr, fence));
  return OkStatus();
}

Result<Buffer> VulkanContext::CreateBuffer(std::size_t bytes, Residency residency) const {
  if (bytes == 0) return InvalidArgumentError("buffer size must be positive");
  if (bytes > limits().maxStorageBufferRange) {
    return InvalidArgumentError(Concat("buffer of ", bytes,
                                       " bytes exceeds the device's maxStorageBufferRange of ",
                                       limits().maxStorageBufferRange));
  }
  Buffer buffer;
  buffer.device_ = device_;
  buffer.size_ = bytes;
  buffer.id_ = NextObjectId();

  VkBufferCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  info.size = bytes;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
               VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreateBuffer(device_, &info, nullptr, &buffer.buffer_));

  VkMemoryRequirements requirements;
  vkGetBufferMemoryRequirements(device_, buffer.buffer_, &requirements);
  // The first memory type the buffer allows with all of `wanted`, in a heap `heap_ok` accepts.
  const auto find = [&](VkMemoryPropertyFlags wanted, auto heap_ok) -> int {
    for (std::uint32_t i = 0; i < memory_properties_.memoryTypeCount; ++i) {
      if ((requirements.memoryTypeBits & (1u << i)) == 0) continue;
      const VkMemoryType& t = memory_properties_.memoryTypes[i];
      if ((t.propertyFlags & wanted) == wanted && heap_ok(t.heapIndex)) return static_cast<int>(i);
    }
    return -1;
  };
  const auto any_heap = [](std::uint32_t) { return true; };
  int type = -1;
  if (residency == Residency::kHost) {
    // Host-mappable is required; device-local as well is preferred where its heap can hold the
    // buffer (lavapipe's only type, resizable BAR; not a small BAR window).
    type = find(kHostMappable | VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, [&](std::uint32_t heap) {
      return memory_properties_.memoryHeaps[heap].size >= requirements.size;
    });
    if (type < 0) type = find(kHostMappable, any_heap);
    if (type < 0) {
      return InternalError("the Vulkan device has no host-visible, host-coherent memory type");
    }
  } else {
    // Device-local, preferably host-mappable too where that is the main device heap (lavapipe,
    // integrated GPUs, resizable BAR: the host then maps it and needs no staging); else any type.
    const std::uint32_t main_heap = MainDeviceHeap(memory_properties_);
    type = find(kHostMappable | VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT,
                [&](std::uint32_t heap) { return heap == main_heap; });
    if (type < 0) type = find(VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, any_heap);
    if (type < 0) type = find(0, any_heap);
    if (type < 0) return InternalError("the Vulkan device has no memory type for the buffer");
  }
  const bool map =
      (memory_properties_.memoryTypes[type].propertyFlags & kHostMappable) == kHostMappable &&
      !(residency == Residency::kDevice && force_staging_);

  VkMemoryAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  alloc.allocationSize = requirements.size;
  alloc.memoryTypeIndex = static_cast<std::uint32_t>(type);
  WINGMAN_VK_RETURN_IF_ERROR(vkAllocateMemory(device_, &alloc, nullptr, &buffer.memory_));
  WINGMAN_VK_RETURN_IF_ERROR(vkBindBufferMemory(device_, buffer.buffer_, buffer.memory_, 0));
  if (map) {
    WINGMAN_VK_RETURN_IF_ERROR(
        vkMapMemory(device_, buffer.memory_, 0, VK_WHOLE_SIZE, 0, &buffer.mapped_));
  }
  return buffer;
}

Status VulkanContext::SubmitAndWait(VkCommandBuffer command_buffer, VkFence fence) const {
  VkSubmitInfo submit{};
  submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &command_buffer;
  WINGMAN_VK_RETURN_IF_ERROR(vkQueueSubmit(queue_, 1, &submit, fence));
  const VkResult wait = vkWaitForFences(device_, 1, &fence, VK_TRUE, kFenceTimeoutNs);
  Status status;
  if (wait == VK_TIMEOUT) {
    // The work may still be running: wait for the queue before its resources are reused.
    vkQueueWaitIdle(queue_);
    status = DeadlineExceededError("vkWaitForFences timed out after 60 s");
  } else {
    status = VkCallStatus(wait, "vkWaitForFences");
  }
  vkResetFences(device_, 1, &fence);
  return status;
}

// ---------------------------------------------------------------- host transfers

Status VulkanContext::Upload(const Buffer& dst, std::size_t offset, const void* src,
                             std::size_t bytes) {
  if (Status s = CheckRange("Upload", "destination", dst, offset, bytes); !s.ok()) return s;
  if (bytes == 0) return OkStatus();
  if (dst.mapped()) {
    std::memcpy(static_cast<char*>(dst.data()) + offset, src, bytes);
    return OkStatus();
  }
  if (Status s = EnsureStaging(bytes); !s.ok()) return s;
  std::memcpy(staging_.data(), src, bytes);  // visible to the copy: the submission follows
  return SubmitCopy(staging_, 0, dst, offset, bytes, /*host_reads_dst=*/false);
}

Status VulkanContext::Download(const Buffer& src, std::size_t offset, void* dst,
                               std::size_t bytes) {
  if (Status s = CheckRange("Download", "source", src, offset, bytes); !s.ok()) return s;
  if (bytes == 0) return OkStatus();
  if (src.mapped()) {
    std::memcpy(dst, static_cast<const char*>(src.data()) + offset, bytes);
    return OkStatus();
  }
  if (Status s = EnsureStaging(bytes); !s.ok()) return s;
  if (Status s = SubmitCopy(src, offset, staging_, 0, bytes, /*host_reads_dst=*/true); !s.ok()) {
    return s;
  }
  std::memcpy(dst, staging_.data(), bytes);
  return OkStatus();
}

Status VulkanContext::Copy(const Buffer& src, std::size_t src_offset, const Buffer& dst,
                           std::size_t dst_offset, std::size_t bytes) {
  if (Status s = CheckRange("Copy", "source", src, src_offset, bytes); !s.ok()) return s;
  if (Status s = CheckRange("Copy", "destination", dst, dst_offset, bytes); !s.ok()) return s;
  if (bytes == 0) return OkStatus();
  if (src.handle() == dst.handle() && src_offset < dst_offset + bytes &&
      dst_offset < src_offset + bytes) {
    return InvalidArgumentError(Concat("Copy: ", bytes, " bytes from ", src_offset, " to ",
                                       dst_offset, " overlap within one buffer"));
  }
  if (src.mapped() && dst.mapped()) {
    std::memcpy(static_cast<char*>(dst.data()) + dst_offset,
                static_cast<const char*>(src.data()) + src_offset, bytes);
    return OkStatus();
  }
  return SubmitCopy(src, src_offset, dst, dst_offset, bytes, /*host_reads_dst=*/dst.mapped());
}

Status VulkanContext::EnsureStaging(std::size_t bytes) {
  if (staging_.size() >= bytes) return OkStatus();
  Result<Buffer> staging = CreateBuffer(bytes, Residency::kHost);
  if (!staging.ok()) return staging.status();
  staging_ = *std::move(staging);
  return OkStatus();
}

Status VulkanContext::SubmitCopy(const Buffer& src, std::size_t src_offset, const Buffer& dst,
                                 std::size_t dst_offset, std::size_t bytes, bool host_reads_dst) {
  WINGMAN_VK_RETURN_IF_ERROR(vkResetCommandPool(device_, transfer_pool_, 0));
  VkCommandBufferBeginInfo begin{};
  begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  WINGMAN_VK_RETURN_IF_ERROR(vkBeginCommandBuffer(transfer_commands_, &begin));
  // Earlier dispatches and transfers (the barrier's first scope reaches back through the queue's
  // submission order) finish writing and reading the buffers before the copy reads or writes
  // them. Host writes (the staging buffer) are made visible by the submission itself.
  VkMemoryBarrier before{};
  before.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
  before.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  before.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  vkCmdPipelineBarrier(transfer_commands_,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &before, 0, nullptr, 0, nullptr);
  VkBufferCopy region{};
  region.srcOffset = src_offset;
  region.dstOffset = dst_offset;
  region.size = bytes;
  vkCmdCopyBuffer(transfer_commands_, src.handle(), dst.handle(), 1, &region);
  // The copy's writes before later dispatches (the second scope reaches forward into later
  // submissions on the queue) and, where the host reads the destination, before the host.
  VkMemoryBarrier after{};
  after.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
  after.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  after.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
  VkPipelineStageFlags after_stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT;
  if (host_reads_dst) {
    after.dstAccessMask |= VK_ACCESS_HOST_READ_BIT;
    after_stages |= VK_PIPELINE_STAGE_HOST_BIT;
  }
  vkCmdPipelineBarrier(transfer_commands_, VK_PIPELINE_STAGE_TRANSFER_BIT, after_stages, 0, 1,
                       &after, 0, nullptr, 0, nullptr);
  WINGMAN_VK_RETURN_IF_ERROR(vkEndCommandBuffer(transfer_commands_));
  return SubmitAndWait(transfer_commands_, transfer_fence_);
}

}  // namespace wingman::kernels::vulkan
