#include "kiln/gpu/context.h"

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "kiln/core/error.h"
#include "kiln/core/text.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/vk_check.h"

namespace kiln::gpu {

const char* vk_result_name(VkResult r) {
  switch (r) {
#define KILN_CASE(x) \
  case x: return #x
    KILN_CASE(VK_SUCCESS);
    KILN_CASE(VK_NOT_READY);
    KILN_CASE(VK_TIMEOUT);
    KILN_CASE(VK_INCOMPLETE);
    KILN_CASE(VK_ERROR_OUT_OF_HOST_MEMORY);
    KILN_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY);
    KILN_CASE(VK_ERROR_INITIALIZATION_FAILED);
    KILN_CASE(VK_ERROR_DEVICE_LOST);
    KILN_CASE(VK_ERROR_MEMORY_MAP_FAILED);
    KILN_CASE(VK_ERROR_LAYER_NOT_PRESENT);
    KILN_CASE(VK_ERROR_EXTENSION_NOT_PRESENT);
    KILN_CASE(VK_ERROR_FEATURE_NOT_PRESENT);
    KILN_CASE(VK_ERROR_INCOMPATIBLE_DRIVER);
    KILN_CASE(VK_ERROR_TOO_MANY_OBJECTS);
    KILN_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED);
    KILN_CASE(VK_ERROR_FRAGMENTED_POOL);
    KILN_CASE(VK_ERROR_UNKNOWN);
    KILN_CASE(VK_ERROR_OUT_OF_POOL_MEMORY);
    KILN_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE);
    KILN_CASE(VK_ERROR_FRAGMENTATION);
    KILN_CASE(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS);
    KILN_CASE(VK_PIPELINE_COMPILE_REQUIRED);
#undef KILN_CASE
    default: return "VkResult(unknown)";
  }
}

VkResult injected_fault(const char* call) {
  static const std::string spec = [] {
    const char* v = std::getenv("KILN_INJECT_FAULT");
    return std::string(v ? v : "");
  }();
  if (spec.empty()) return VK_SUCCESS;
  const auto colon = spec.find(':');
  if (spec.compare(0, colon, call) != 0) return VK_SUCCESS;
  static std::atomic<long> calls{0};
  const long nth = colon == std::string::npos ? 1 : std::atol(spec.c_str() + colon + 1);
  if (++calls != nth) return VK_SUCCESS;
  const std::string name = call;
  if (name.find("Allocate") != std::string::npos) return VK_ERROR_OUT_OF_DEVICE_MEMORY;
  if (name.find("Submit") != std::string::npos || name.find("Wait") != std::string::npos) return VK_ERROR_DEVICE_LOST;
  return VK_ERROR_INITIALIZATION_FAILED;
}

void vk_check(VkResult r, const char* call) {
  if (r == VK_SUCCESS) return;
  const bool oom = r == VK_ERROR_OUT_OF_HOST_MEMORY || r == VK_ERROR_OUT_OF_DEVICE_MEMORY;
  const char* injected = std::getenv("KILN_INJECT_FAULT") ? " (injected by KILN_INJECT_FAULT)" : "";
  throw Error(
      ExitCode::DeviceFailure,
      concat(call, " failed: ", vk_result_name(r), injected,
             oom ? "; the device ran out of memory: lower the memory budget (--memory-budget; in Python "
                   "kiln.configure(memory_budget=...)) or the size"
             : r == VK_ERROR_DEVICE_LOST ? "; the device was lost (a driver reset or a GPU fault); the task's outputs "
                                           "were not written"
                                         : ""));
}

namespace {

const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr const char* kNoDeviceHelp =
    "no usable Vulkan device. kiln runs on any Vulkan 1.1 device; on a machine without a GPU install "
    "Mesa's CPU driver lavapipe (Debian/Ubuntu: apt-get install mesa-vulkan-drivers), then check "
    "with `kiln devices`";

VKAPI_ATTR VkBool32 VKAPI_CALL on_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                     VkDebugUtilsMessageTypeFlagsEXT type,
                                                     const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  // GENERAL messages are the loader's own chatter; only validation and performance count.
  if (!(type & (VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT)))
    return VK_FALSE;
  const char* level = severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT ? "error" : "warning";
  std::string text = concat("validation ", level, ": ", data->pMessage ? data->pMessage : "");
  std::fprintf(stderr, "kiln: %s\n", text.c_str());
  auto* log = static_cast<ValidationLog*>(user);
  std::lock_guard lock(log->mutex);
  log->messages.push_back(std::move(text));
  return VK_FALSE;
}

bool has_layer(const char* name) {
  std::uint32_t n = 0;
  KILN_VK(vkEnumerateInstanceLayerProperties, &n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  KILN_VK(vkEnumerateInstanceLayerProperties, &n, layers.data());
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
    default: return "other";
  }
}

int type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

std::int32_t compute_queue_family(VkPhysicalDevice pd, bool* timestamps) {
  std::uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> families(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, families.data());
  for (std::uint32_t i = 0; i < n; ++i) {
    if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
      *timestamps = families[i].timestampValidBits > 0;
      return static_cast<std::int32_t>(i);
    }
  }
  return -1;
}

bool has_device_extension(VkPhysicalDevice pd, const char* name) {
  std::uint32_t n = 0;
  KILN_VK(vkEnumerateDeviceExtensionProperties, pd, nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> available(n);
  KILN_VK(vkEnumerateDeviceExtensionProperties, pd, nullptr, &n, available.data());
  for (const auto& e : available)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

DeviceInfo describe(VkPhysicalDevice pd, std::uint32_t index) {
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &driver};
  vkGetPhysicalDeviceProperties2(pd, &props);
  const auto& p = props.properties;
  DeviceInfo d;
  d.index = index;
  d.name = p.deviceName;
  d.type = type_name(p.deviceType);
  d.driver = concat(driver.driverName, " ", driver.driverInfo);
  d.api_version = concat(VK_API_VERSION_MAJOR(p.apiVersion), ".", VK_API_VERSION_MINOR(p.apiVersion), ".",
                         VK_API_VERSION_PATCH(p.apiVersion));
  d.limits.max_storage_buffer_range = p.limits.maxStorageBufferRange;
  d.limits.max_texel_buffer_elements = p.limits.maxTexelBufferElements;
  d.limits.max_workgroup_invocations = p.limits.maxComputeWorkGroupInvocations;
  d.limits.max_push_constants = p.limits.maxPushConstantsSize;
  d.limits.max_image_dimension_2d = p.limits.maxImageDimension2D;
  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(pd, &mem);
  for (std::uint32_t h = 0; h < mem.memoryHeapCount; ++h)
    if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      d.limits.device_local_heap = std::max<std::uint64_t>(d.limits.device_local_heap, mem.memoryHeaps[h].size);
  bool host_visible = false;
  for (std::uint32_t t = 0; t < mem.memoryTypeCount; ++t) {
    auto f = mem.memoryTypes[t].propertyFlags;
    if ((f & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) && (f & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT)) host_visible = true;
  }
  bool timestamps = false;
  std::int32_t family = compute_queue_family(pd, &timestamps);
  if (timestamps && p.limits.timestampComputeAndGraphics) d.limits.timestamp_period_ns = p.limits.timestampPeriod;
  if (has_device_extension(pd, VK_EXT_EXTERNAL_MEMORY_HOST_EXTENSION_NAME)) {
    VkPhysicalDeviceExternalMemoryHostPropertiesEXT host{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_EXTERNAL_MEMORY_HOST_PROPERTIES_EXT};
    VkPhysicalDeviceProperties2 with_host{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &host};
    vkGetPhysicalDeviceProperties2(pd, &with_host);
    d.limits.host_import_alignment = host.minImportedHostPointerAlignment;
  }

  // Each requirement that fails says so; the first one found is the reason reported.
  if (p.apiVersion < VK_API_VERSION_1_1)
    d.why_unusable = concat("supports Vulkan ", d.api_version, " only; kiln needs 1.1");
  else if (family < 0)
    d.why_unusable = "has no queue family with compute";
  else if (!host_visible)
    d.why_unusable = "has no host-visible, host-coherent memory type";
  else if (p.limits.maxStorageBufferRange < (16u << 20))
    d.why_unusable =
        concat("storage buffers are limited to ", human_bytes(p.limits.maxStorageBufferRange), "; kiln needs 16 MiB");
  else if (p.limits.maxComputeWorkGroupInvocations < 64)
    d.why_unusable = "allows fewer than 64 invocations per workgroup";
  else if (p.limits.maxPerStageDescriptorStorageBuffers < 8 || p.limits.maxPerStageDescriptorSampledImages < 4)
    d.why_unusable = concat("binds at most ", p.limits.maxPerStageDescriptorStorageBuffers, " storage and ",
                            p.limits.maxPerStageDescriptorSampledImages,
                            " texel buffers per kernel; kiln's kernels bind up to 8 and 4");
  d.usable = d.why_unusable.empty();
  d.rank = type_rank(p.deviceType);
  return d;
}

}  // namespace

Instance::Instance(bool validation) {
  if (validation && !has_layer(kValidationLayer))
    throw Error(ExitCode::DeviceFailure,
                concat("validation was requested but ", kValidationLayer,
                       " is not installed (Debian/Ubuntu: apt-get install vulkan-validationlayers)"));
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "kiln";
  app.pEngineName = "kiln";
  app.apiVersion = VK_API_VERSION_1_1;
  std::vector<const char*> layers, extensions;
  if (validation) {
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkDebugUtilsMessengerCreateInfoEXT messenger_info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messenger_info.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger_info.pfnUserCallback = on_validation_message;
  messenger_info.pUserData = log_.get();

  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  info.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  if (validation) info.pNext = &messenger_info;  // also catches messages from vkCreateInstance itself
  VkResult r = vkCreateInstance(&info, nullptr, &instance_);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER) throw Error(ExitCode::DeviceFailure, kNoDeviceHelp);
  vk_check(r, "vkCreateInstance");
  if (validation) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) {
      vkDestroyInstance(instance_, nullptr);
      throw Error(ExitCode::DeviceFailure, "vkCreateDebugUtilsMessengerEXT is not available");
    }
    r = create(instance_, &messenger_info, nullptr, &messenger_);
    if (r != VK_SUCCESS) {
      vkDestroyInstance(instance_, nullptr);
      vk_check(r, "vkCreateDebugUtilsMessengerEXT");
    }
  }
}

Instance::~Instance() {
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

std::vector<DeviceInfo> Instance::devices() const {
  std::uint32_t n = 0;
  KILN_VK(vkEnumeratePhysicalDevices, instance_, &n, nullptr);
  std::vector<VkPhysicalDevice> pds(n);
  KILN_VK(vkEnumeratePhysicalDevices, instance_, &n, pds.data());
  std::vector<DeviceInfo> out;
  for (std::uint32_t i = 0; i < n; ++i) out.push_back(describe(pds[i], i));
  return out;
}

VkPhysicalDevice Instance::physical(std::uint32_t index) const {
  std::uint32_t n = 0;
  KILN_VK(vkEnumeratePhysicalDevices, instance_, &n, nullptr);
  std::vector<VkPhysicalDevice> pds(n);
  KILN_VK(vkEnumeratePhysicalDevices, instance_, &n, pds.data());
  return pds.at(index);
}

std::uint64_t default_memory_budget(const DeviceInfo& device) {
  const std::uint64_t four_gib = 4ull << 30;
  // A CPU device's memory is the host's, whatever heap size it reports (lavapipe says 2 GiB and
  // enforces nothing), so its budget comes from physical memory instead.
  std::uint64_t heap = device.limits.device_local_heap;
  if (device.type == "CPU" || heap == 0)
    heap = std::uint64_t(::sysconf(_SC_PHYS_PAGES)) * std::uint64_t(::sysconf(_SC_PAGE_SIZE));
  return std::min(four_gib, heap / 2);
}

namespace {

// Picks the device named by `selector` (an index or a name substring), or the best usable one.
const DeviceInfo& choose_device(const std::vector<DeviceInfo>& devices, const std::string& selector,
                                const std::string& spelled) {
  auto reasons = [&] {
    std::string s;
    for (const auto& d : devices)
      s += concat("\n  [", d.index, "] ", d.name, " (", d.type, "): ", d.usable ? "usable" : d.why_unusable);
    return s;
  };
  if (devices.empty()) throw Error(ExitCode::DeviceFailure, kNoDeviceHelp);
  if (!selector.empty()) {
    const DeviceInfo* match = nullptr;
    bool numeric = selector.find_first_not_of("0123456789") == std::string::npos;
    for (const auto& d : devices) {
      bool hit = numeric ? std::to_string(d.index) == selector : d.name.find(selector) != std::string::npos;
      if (hit) {
        match = &d;
        break;
      }
    }
    if (!match) throw Error(ExitCode::DeviceFailure, concat(spelled, ": no such device; devices are:", reasons()));
    if (!match->usable)
      throw Error(ExitCode::DeviceFailure, concat(spelled, ": ", match->name, " is unusable: ", match->why_unusable));
    return *match;
  }
  const DeviceInfo* best = preferred_device(devices);
  if (!best) throw Error(ExitCode::DeviceFailure, concat(kNoDeviceHelp, ". Devices found:", reasons()));
  return *best;
}

}  // namespace

namespace {

std::string spelled_device(const ContextOptions& options) {
  return options.device_spelled.empty() ? concat("--device ", options.device) : options.device_spelled;
}

}  // namespace

const DeviceInfo* preferred_device(const std::vector<DeviceInfo>& devices) {
  const DeviceInfo* best = nullptr;
  for (const auto& d : devices)
    if (d.usable && (!best || d.rank > best->rank)) best = &d;
  return best;
}

DeviceInfo chosen_device(const ContextOptions& options) {
  const Instance instance(false);
  return choose_device(instance.devices(), options.device, spelled_device(options));
}

DeviceProfile device_profile(const DeviceInfo& device, const ContextOptions& options) {
  return {device.limits, options.band_bytes ? options.band_bytes : (std::uint64_t(64) << 20),
          device.limits.host_import_alignment, memory_budget(device, options)};
}

std::uint64_t memory_budget(const DeviceInfo& device, const ContextOptions& options) {
  return options.memory_budget ? options.memory_budget : default_memory_budget(device);
}

Context::Context(const ContextOptions& options) : instance_(options.validation) {
  info_ = choose_device(instance_.devices(), options.device, spelled_device(options));
  physical_ = instance_.physical(info_.index);
  bool timestamps = false;
  queue_family_ = static_cast<std::uint32_t>(compute_queue_family(physical_, &timestamps));
  vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);
  budget_ = gpu::memory_budget(info_, options);
  options_ = options;

  float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = queue_family_;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;
  // Where the device can import host memory, results are baked straight into host images.
  std::vector<const char*> extensions;
  if (info_.limits.host_import_alignment) extensions.push_back(VK_EXT_EXTERNAL_MEMORY_HOST_EXTENSION_NAME);
  VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue_info;
  info.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  KILN_VK(vkCreateDevice, physical_, &info, nullptr, &device_);
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
  if (!extensions.empty())
    host_pointer_properties_ = reinterpret_cast<PFN_vkGetMemoryHostPointerPropertiesEXT>(
        vkGetDeviceProcAddr(device_, "vkGetMemoryHostPointerPropertiesEXT"));
  if (!host_pointer_properties_) info_.limits.host_import_alignment = 0;  // plans must not count on it
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    pipelines_.clear();
    vkDestroyDevice(device_, nullptr);
  }
}

std::shared_ptr<const PipelineObjects> Context::pipeline(
    const std::string& key, const std::function<std::shared_ptr<const PipelineObjects>()>& make) {
  auto& slot = pipelines_[key];
  if (!slot) slot = make();  // a throw leaves the slot empty: the next try makes it again
  return slot;
}

std::uint32_t Context::memory_type(std::uint32_t type_bits, bool readback) const {
  // Host-visible coherent memory is required (results are read by mapping); among those prefer
  // device-local (lavapipe, integrated GPUs, resizable BAR) and, for read-back, host-cached.
  int best = -1, best_score = -1;
  for (std::uint32_t t = 0; t < memory_.memoryTypeCount; ++t) {
    if (!(type_bits & (1u << t))) continue;
    auto f = memory_.memoryTypes[t].propertyFlags;
    if (!(f & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) || !(f & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT)) continue;
    int score = 0;
    if (f & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT) score += 2;
    if (readback && (f & VK_MEMORY_PROPERTY_HOST_CACHED_BIT)) score += 1;
    if (score > best_score) best = static_cast<int>(t), best_score = score;
  }
  if (best < 0) throw Error(ExitCode::DeviceFailure, "no host-visible, host-coherent memory type fits this buffer");
  return static_cast<std::uint32_t>(best);
}

void require_budget(std::uint64_t bytes, std::uint64_t in_use, std::uint64_t budget, const std::string& what) {
  if (in_use + bytes <= budget) return;
  const auto [need, have] = human_bytes_apart(double(in_use + bytes), double(budget));
  throw Error(ExitCode::Unsupported,
              concat(what, " needs ", in_use ? human_bytes(double(bytes)) : need, " of device memory, ",
                     in_use ? concat("with ", human_bytes(double(in_use)), " already in use (", need, " in all), ")
                            : std::string(),
                     "over the memory budget of ", have,
                     "; raise it with --memory-budget (in Python kiln.configure(memory_budget=...); or "
                     "KILN_MEMORY_BUDGET) or bake a smaller size"));
}

DeviceProfile Context::profile() const { return device_profile(info_, options_); }

void Context::require_budget(std::uint64_t bytes, const std::string& what) const {
  gpu::require_budget(bytes, in_use_, budget_, what);
}

std::size_t Context::validation_message_count() {
  std::lock_guard lock(instance_.validation_log().mutex);
  return instance_.validation_log().messages.size();
}

std::vector<std::string> Context::validation_messages() {
  std::lock_guard lock(instance_.validation_log().mutex);
  return instance_.validation_log().messages;
}

}  // namespace kiln::gpu
