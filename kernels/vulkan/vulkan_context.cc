#include "kernels/vulkan/vulkan_context.h"

#include <cstdlib>
#include <cstring>
#include <iostream>
#include <utility>

namespace wingman::kernels::vulkan {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

bool EnvValidationRequested() {
  const char* v = std::getenv("WINGMAN_VK_VALIDATION");
  return v != nullptr && std::strcmp(v, "1") == 0;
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
}

// ---------------------------------------------------------------- VulkanContext

VulkanContext::VulkanContext() : validation_(std::make_unique<ValidationLog>()) {}

VulkanContext::~VulkanContext() {
  if (device_ != VK_NULL_HANDLE) {
    vkDeviceWaitIdle(device_);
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
  Status status = CreateInstance(options.validation || EnvValidationRequested());
  if (!status.ok()) return status;
  status = PickPhysicalDevice(options.device_index);
  if (!status.ok()) return status;
  return CreateDevice();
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

Result<Buffer> VulkanContext::CreateBuffer(std::size_t bytes) const {
  if (bytes == 0) return InvalidArgumentError("buffer size must be positive");
  if (bytes > limits().maxStorageBufferRange) {
    return InvalidArgumentError(Concat("buffer of ", bytes,
                                       " bytes exceeds the device's maxStorageBufferRange of ",
                                       limits().maxStorageBufferRange));
  }
  Buffer buffer;
  buffer.device_ = device_;
  buffer.size_ = bytes;

  VkBufferCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  info.size = bytes;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
               VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreateBuffer(device_, &info, nullptr, &buffer.buffer_));

  VkMemoryRequirements requirements;
  vkGetBufferMemoryRequirements(device_, buffer.buffer_, &requirements);
  // Host-visible + coherent is required; device-local as well is preferred (lavapipe's only
  // type, resizable-BAR memory on GPUs).
  const VkMemoryPropertyFlags required =
      VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  int type = -1;
  for (int pass = 0; pass < 2 && type < 0; ++pass) {
    const VkMemoryPropertyFlags wanted =
        pass == 0 ? required | VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT : required;
    for (std::uint32_t i = 0; i < memory_properties_.memoryTypeCount; ++i) {
      if ((requirements.memoryTypeBits & (1u << i)) == 0) continue;
      const VkMemoryType& t = memory_properties_.memoryTypes[i];
      if ((t.propertyFlags & wanted) != wanted) continue;
      // A device-local type is preferred only if its heap is large enough (small BAR windows).
      if (pass == 0 && memory_properties_.memoryHeaps[t.heapIndex].size < requirements.size) {
        continue;
      }
      type = static_cast<int>(i);
      break;
    }
  }
  if (type < 0) {
    return InternalError("the Vulkan device has no host-visible, host-coherent memory type");
  }

  VkMemoryAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  alloc.allocationSize = requirements.size;
  alloc.memoryTypeIndex = static_cast<std::uint32_t>(type);
  WINGMAN_VK_RETURN_IF_ERROR(vkAllocateMemory(device_, &alloc, nullptr, &buffer.memory_));
  WINGMAN_VK_RETURN_IF_ERROR(vkBindBufferMemory(device_, buffer.buffer_, buffer.memory_, 0));
  WINGMAN_VK_RETURN_IF_ERROR(
      vkMapMemory(device_, buffer.memory_, 0, VK_WHOLE_SIZE, 0, &buffer.mapped_));
  return buffer;
}

}  // namespace wingman::kernels::vulkan
