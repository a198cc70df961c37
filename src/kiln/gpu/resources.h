#pragma once
// RAII Vulkan objects: host-visible storage buffers, and a recorder that submits dispatches and
// times them with timestamp queries.
#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace kiln::gpu {

class Context;
class ComputePipeline;

class HostImport;

// A storage or uniform buffer in host-visible, coherent memory, mapped for its whole life.
class Buffer {
 public:
  Buffer(Context& ctx, std::uint64_t bytes, const std::string& what, bool readback = true);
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
  // Whether `ctx` can import these bytes: the extension is there and the pointer and size align.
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

// The bands of a result of `rows` rows of `row_bytes`, to be written by the device into `dst`:
// imported in place where the device can, else separate buffers copied into `dst` by finish().
class ResultBands {
 public:
  ResultBands(Context& ctx, void* dst, std::uint64_t row_bytes, int rows, const std::string& what);
  int rows_per_band() const { return rows_per_band_; }
  int count() const { return static_cast<int>(bands_.size()); }
  Buffer& band(int b) { return bands_[b]; }
  const std::vector<Buffer>& bands() const { return bands_; }
  void finish();  // after the device is done: the results are in `dst`

 private:
  void* dst_;
  std::unique_ptr<HostImport> import_;
  std::vector<Buffer> bands_;
  int rows_per_band_ = 1;
};

// Records compute dispatches into one command buffer, submits them once, waits, and reports the
// device time between the first and last dispatch.
class CommandRecorder {
 public:
  explicit CommandRecorder(Context& ctx, std::uint32_t max_dispatches = 256);
  ~CommandRecorder();
  CommandRecorder(const CommandRecorder&) = delete;
  CommandRecorder& operator=(const CommandRecorder&) = delete;

  // Binds `buffers` to bindings 0..n-1 of the pipeline's set 0, pushes `push`, and dispatches.
  void dispatch(const ComputePipeline& pipeline, std::span<const Buffer* const> buffers, const void* push,
                std::uint32_t push_bytes, std::uint32_t groups_x, std::uint32_t groups_y, std::uint32_t groups_z = 1);
  // Makes earlier dispatches' writes visible to later ones.
  void barrier();
  // Submits, waits, and returns the device time in milliseconds (0 if timestamps are unsupported).
  double submit_and_wait();

 private:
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

// Images larger than one storage-buffer binding are baked in bands of rows, each band a buffer of
// at most 64 MiB (or the device's binding limit): how many rows of `bytes_per_row` one band holds.
int rows_per_band(const Context& ctx, std::uint64_t bytes_per_row);

// Copies bands (in order, each whole) back into one contiguous host array.
void read_bands(const std::vector<Buffer>& bands, void* dst);

}  // namespace kiln::gpu
