#pragma once
// The Vulkan context of a process: one instance, one device, one compute queue.
// Device choice prefers discrete, then integrated, virtual and CPU (lavapipe) devices, and every
// device passed over says why.
#include <vulkan/vulkan.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace kiln::gpu {

struct PipelineObjects;  // gpu/pipeline.h

struct ContextOptions {
  std::string device;               // "" = best device; else an index or a name substring
  std::string device_spelled;       // how it was given, for messages: "--device 1" or "KILN_DEVICE=1"
  bool validation = false;          // enable VK_LAYER_KHRONOS_validation and count its messages
  std::uint64_t memory_budget = 0;  // bytes kiln may allocate on the device; 0 = default
  std::uint64_t band_bytes = 0;     // largest band of a banded result; 0 = 64 MiB (or the binding limit)
  // When set and true, the next submission (and the next task) stops with kStopped: the Python
  // module's Ctrl-C (the CLI's signals end the process instead). What finished stays, whole.
  const std::atomic<bool>* stop = nullptr;
};

inline constexpr const char* kStopped = "stopped (interrupted)";

// Device limits kiln relies on, as reported.
struct DeviceLimits {
  std::uint64_t max_storage_buffer_range = 0;   // bytes per storage-buffer binding
  std::uint64_t max_texel_buffer_elements = 0;  // texels per texel-buffer view
  std::uint32_t max_workgroup_invocations = 0;
  std::uint32_t max_push_constants = 0;      // bytes
  std::uint32_t max_image_dimension_2d = 0;  // texels
  double timestamp_period_ns = 0;            // 0 = no compute timestamps
  std::uint64_t device_local_heap = 0;       // bytes of the largest device-local heap
  std::uint64_t host_import_alignment = 0;   // VK_EXT_external_memory_host's, 0 without it
};

// What a bake's plan needs of a device: its limits, the band size results are split at, and
// whether kiln's large host images can be imported in place (VK_EXT_external_memory_host).
struct DeviceProfile {
  DeviceLimits limits;
  std::uint64_t band_bytes = std::uint64_t(64) << 20;
  std::uint64_t host_import_alignment = 0;  // 0: no import
  std::uint64_t memory_budget = 0;          // the budget (memory_budget()): what an input image may take as float
};

struct DeviceInfo {
  std::uint32_t index = 0;
  std::string name, type, driver, api_version;
  DeviceLimits limits;
  bool usable = false;
  std::string why_unusable;  // empty when usable
  int rank = 0;              // higher is preferred
};

// Validation-layer messages seen so far (warnings and errors of the validation and performance
// types; GENERAL loader chatter is ignored).
struct ValidationLog {
  std::mutex mutex;
  std::vector<std::string> messages;
};

class Instance {
 public:
  explicit Instance(bool validation);
  ~Instance();
  Instance(const Instance&) = delete;
  Instance& operator=(const Instance&) = delete;

  VkInstance handle() const { return instance_; }
  std::vector<DeviceInfo> devices() const;  // every physical device, with why any is unusable
  VkPhysicalDevice physical(std::uint32_t index) const;
  ValidationLog& validation_log() { return *log_; }
  bool validation() const { return messenger_ != VK_NULL_HANDLE; }

 private:
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  std::unique_ptr<ValidationLog> log_ = std::make_unique<ValidationLog>();
};

class Context {
 public:
  explicit Context(const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkDevice device() const { return device_; }
  VkPhysicalDevice physical() const { return physical_; }
  VkQueue queue() const { return queue_; }
  std::uint32_t queue_family() const { return queue_family_; }
  const DeviceInfo& info() const { return info_; }
  std::uint32_t memory_type(std::uint32_t type_bits, bool readback) const;

  // Memory accounting: kiln refuses (exit 5) a bake whose need exceeds the budget, before it
  // allocates, because lavapipe never refuses an allocation itself.
  std::uint64_t memory_budget() const { return budget_; }
  DeviceProfile profile() const;  // device_profile() of this device and options
  std::uint64_t memory_in_use() const { return in_use_; }
  // The most memory_in_use() has been since the last reset_peak(): what a bake held at most.
  std::uint64_t peak_memory() const { return peak_; }
  void reset_peak() { peak_ = in_use_; }
  void require_budget(std::uint64_t bytes, const std::string& what) const;
  void account(std::int64_t delta) {
    in_use_ += delta;
    peak_ = std::max(peak_, in_use_);
  }

  // VK_EXT_external_memory_host: the alignment of importable host pointers, 0 without it.
  std::uint64_t host_import_alignment() const { return info_.limits.host_import_alignment; }
  PFN_vkGetMemoryHostPointerPropertiesEXT host_pointer_properties() const { return host_pointer_properties_; }

  // The pipeline made for `key` (kernel, bindings, push size, specialisation), made by `make` the
  // first time; kept until the Context closes.
  std::shared_ptr<const PipelineObjects> pipeline(const std::string& key,
                                                  const std::function<std::shared_ptr<const PipelineObjects>()>& make);

  bool stop_requested() const { return options_.stop && *options_.stop; }
  // Whether a caller may stop a bake midway (the Python module): long bakes then submit band by band.
  bool interruptible() const { return options_.stop != nullptr; }

  std::size_t validation_message_count();
  std::vector<std::string> validation_messages();

 private:
  Instance instance_;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::uint32_t queue_family_ = 0;
  DeviceInfo info_;
  VkPhysicalDeviceMemoryProperties memory_{};
  ContextOptions options_;
  std::uint64_t budget_ = 0;
  std::uint64_t in_use_ = 0, peak_ = 0;
  std::map<std::string, std::shared_ptr<const PipelineObjects>> pipelines_;  // destroyed before the device
  PFN_vkGetMemoryHostPointerPropertiesEXT host_pointer_properties_ = nullptr;
};

// The device a bake uses when none is named: the usable one of highest rank; null if none is usable.
const DeviceInfo* preferred_device(const std::vector<DeviceInfo>& devices);

// The device a Context with `options` would open, from the instance alone: no device is opened
// (its name is in every recipe, and its limits shape every plan).
DeviceInfo chosen_device(const ContextOptions& options);

// What a plan may assume of `device` under `options`, and the memory a bake may use there: the
// same whether or not a Context is open, so that planning needs no device.
DeviceProfile device_profile(const DeviceInfo& device, const ContextOptions& options);
std::uint64_t memory_budget(const DeviceInfo& device, const ContextOptions& options);

// Default memory budget: 4 GiB, or half the largest device-local heap if that is smaller (half the
// host's physical memory for CPU devices).
std::uint64_t default_memory_budget(const DeviceInfo& device);

// Refuses (exit 5, naming `what` and how to raise the budget) a need over the budget.
void require_budget(std::uint64_t bytes, std::uint64_t in_use, std::uint64_t budget, const std::string& what);

}  // namespace kiln::gpu
