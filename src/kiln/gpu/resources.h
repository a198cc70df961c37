#pragma once
// RAII Vulkan objects: host-visible buffers, the list of every buffer a bake allocates (checked
// against the memory budget before it runs), result bands, and a recorder that submits dispatches
// and times them with timestamp queries.
#include <vulkan/vulkan.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "kiln/gpu/pipeline.h"

namespace kiln::gpu {

class Context;
struct DeviceLimits;
struct DeviceProfile;

class HostImport;

// What the host does with a buffer's memory: read results back (host-cached memory where the
// device offers it) or only write inputs into it.
enum class Memory { Readback, Upload };

// A storage, uniform or texel buffer in host-visible, coherent memory, mapped for its whole life.
class Buffer {
 public:
  Buffer(Context& ctx, std::uint64_t bytes, const std::string& what, Memory memory = Memory::Readback);
  // A buffer over `bytes` of imported host memory at `offset` (which it does not own).
  Buffer(Context& ctx, const HostImport& memory, std::uint64_t offset, std::uint64_t bytes);
  ~Buffer();
  Buffer(Buffer&& o) noexcept;
  Buffer& operator=(Buffer&&) = delete;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  std::uint64_t size() const { return size_; }
  void* data() const { return mapped_; }

 private:
  Context* ctx_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  std::uint64_t size_ = 0;
  void* mapped_ = nullptr;
  bool owns_memory_ = true;
};

// Host memory the device reads and writes in place (VK_EXT_external_memory_host), so a result is
// baked straight into the host image that holds it: no read-back copy, no second allocation.
class HostImport {
 public:
  // Whether a device can import `bytes` of kiln's pixel memory (io::Pixels: large arrays are 2 MiB
  // aligned and sized), known before the memory exists: the extension is there and the size fits.
  static bool possible(const DeviceProfile& device, std::uint64_t bytes);
  // ... and this memory: its pointer aligns too.
  static bool possible(const Context& ctx, const void* data, std::uint64_t bytes);
  HostImport(Context& ctx, void* data, std::uint64_t bytes);
  ~HostImport();
  HostImport(const HostImport&) = delete;
  HostImport& operator=(const HostImport&) = delete;
  VkDeviceMemory memory() const { return memory_; }
  char* data() const { return data_; }
  std::uint32_t memory_type_bits() const { return type_bits_; }

 private:
  Context& ctx_;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  char* data_;
  std::uint64_t bytes_;
  std::uint32_t type_bits_ = 0;
};

// Rows of an image split into bands: a result larger than one storage-buffer binding (or than
// the context's band size, which tests lower to probe band edges) is written band by band, and a
// long render is dispatched band by band.
struct BandLayout {
  std::uint64_t row_bytes = 0;  // bytes per row
  int rows = 0;                 // rows in all
  int rows_per_band = 1;
  int count() const { return rows_per_band > 0 ? (rows + rows_per_band - 1) / rows_per_band : 0; }
  int first_row(int band) const { return band * rows_per_band; }
  int rows_in(int band) const { return std::min(rows_per_band, rows - band * rows_per_band); }
  std::uint64_t bytes() const { return row_bytes * std::uint64_t(rows); }
};

// The bands of `rows` rows of `row_bytes`, each within one binding and `band_bytes`, rounded so
// that every band starts at an offset a buffer may be bound at (for results imported in place).
BandLayout plan_bands(const DeviceLimits& limits, std::uint64_t band_bytes, std::uint64_t row_bytes, int rows);
// `rows` in bands of at most `max_rows` (dispatch ranges over buffers that are not split).
BandLayout split_rows(int rows, int max_rows);

// Every device buffer one phase of a bake allocates, listed before it runs: the plan's memory is
// their sum, checked against the budget before the first bake, and the run allocates them from
// this list alone (Workspace), so the check cannot drift from the allocations.
class BufferList {
 public:
  struct Spec {
    std::string what;
    std::uint64_t bytes;
    Memory memory;
  };
  using Id = std::size_t;
  Id add(std::string what, std::uint64_t bytes, Memory memory = Memory::Readback);
  // Memory the run allocates itself (an input imported in place), counted in device_bytes().
  void reserve(std::uint64_t bytes) { reserved_ += bytes; }
  // The result: written by the device in `bands` into the host image that holds it.
  void set_result(const BandLayout& bands, std::string what);
  const std::vector<Spec>& specs() const { return specs_; }
  const BandLayout& result() const { return result_; }
  const std::string& result_what() const { return result_what_; }
  std::uint64_t device_bytes() const;

 private:
  std::vector<Spec> specs_;
  std::uint64_t reserved_ = 0;
  BandLayout result_;
  std::string result_what_;
};

// The buffers of a BufferList, allocated together (the budget checked once for all of them), and
// the result's bands: imported in place into `result` where the device can, else separate buffers
// copied into it by finish().
class Workspace {
 public:
  Workspace(Context& ctx, const BufferList& list, void* result = nullptr);
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;

  Buffer& operator[](BufferList::Id id) { return buffers_.at(id); }
  // Copies `bytes` of host data into buffer `id`.
  void upload(BufferList::Id id, const void* data, std::uint64_t bytes) {
    std::memcpy(buffers_.at(id).data(), data, bytes);
  }
  const BandLayout& bands() const { return bands_; }
  Buffer& result_band(int band) { return result_bands_.at(band); }
  void finish();  // after the device is done: the result is in the host image

 private:
  std::vector<Buffer> buffers_;
  BandLayout bands_;
  void* result_ = nullptr;
  std::unique_ptr<HostImport> import_;
  std::vector<Buffer> result_bands_;  // declared after import_: destroyed before the memory they are bound to
};

// Records compute dispatches into one command buffer, submits them once, waits, and reports the
// device time between the first and last dispatch.
class CommandRecorder {
 public:
  explicit CommandRecorder(Context& ctx, std::uint32_t max_dispatches = 256);
  ~CommandRecorder();
  CommandRecorder(const CommandRecorder&) = delete;
  CommandRecorder& operator=(const CommandRecorder&) = delete;

  // Binds `buffers` to bindings 0..n-1 of the kernel's set 0, pushes `push`, and runs as many
  // workgroups as cover `invocations_x` x `invocations_y` invocations.
  template <typename Push>
  void dispatch(const Kernel<Push>& kernel, std::span<const Buffer* const> buffers, const Push& push,
                std::uint32_t invocations_x, std::uint32_t invocations_y = 1) {
    record(kernel, buffers, &push, sizeof push, (invocations_x + kernel.group_x() - 1) / kernel.group_x(),
           (invocations_y + kernel.group_y() - 1) / kernel.group_y());
  }
  // Makes earlier dispatches' writes visible to later ones.
  void barrier();
  // Submits, waits, and returns the device time in milliseconds (0 if timestamps are unsupported).
  double submit_and_wait();

 private:
  void record(const ComputePipeline& pipeline, std::span<const Buffer* const> buffers, const void* push,
              std::uint32_t push_bytes, std::uint32_t groups_x, std::uint32_t groups_y);
  void create();
  void destroy();
  void begin();
  Context& ctx_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkDescriptorPool descriptors_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  std::vector<VkBufferView> views_;  // texel-buffer views of this submission
  std::uint32_t max_dispatches_;
  std::uint32_t dispatches_ = 0;
  bool recording_ = false;
};

// Copies bands (in order, each whole) back into one contiguous host array.
void read_bands(const std::vector<Buffer>& bands, void* dst);

}  // namespace kiln::gpu
