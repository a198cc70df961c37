#include "kiln/gpu/resources.h"

#include <algorithm>

#include "kiln/core/error.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/vk_check.h"

namespace kiln::gpu {

constexpr std::uint32_t kMaxBindings = 16;  // buffers one dispatch binds at most (the preview's shading binds 13)

Buffer::Buffer(Context& ctx, std::uint64_t bytes, const std::string& what, Memory memory) : ctx_(&ctx), size_(bytes) {
  if (bytes > ctx.info().limits.max_storage_buffer_range)
    throw Error(ExitCode::Unsupported,
                concat(what, ": a ", human_bytes(double(bytes)), " buffer exceeds the device's ",
                       human_bytes(double(ctx.info().limits.max_storage_buffer_range)), " storage-buffer limit"));
  ctx.require_budget(bytes, what);
  VkDevice dev = ctx.device();
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = bytes;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT |
               VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
               VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  KILN_VK(vkCreateBuffer, dev, &info, nullptr, &buffer_);
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(dev, buffer_, &req);
  VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  alloc.allocationSize = req.size;
  try {
    alloc.memoryTypeIndex = ctx.memory_type(req.memoryTypeBits, memory == Memory::Readback);
    KILN_VK(vkAllocateMemory, dev, &alloc, nullptr, &memory_);
    KILN_VK(vkBindBufferMemory, dev, buffer_, memory_, 0);
    KILN_VK(vkMapMemory, dev, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_);
  } catch (...) {
    if (memory_) vkFreeMemory(dev, memory_, nullptr);
    vkDestroyBuffer(dev, buffer_, nullptr);
    throw;
  }
  ctx.account(static_cast<std::int64_t>(bytes));
}

Buffer::Buffer(Context& ctx, const HostImport& memory, std::uint64_t offset, std::uint64_t bytes)
    : ctx_(&ctx), size_(bytes), owns_memory_(false) {
  VkDevice dev = ctx.device();
  VkExternalMemoryBufferCreateInfo external{VK_STRUCTURE_TYPE_EXTERNAL_MEMORY_BUFFER_CREATE_INFO};
  external.handleTypes = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO, &external};
  info.size = bytes;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
               VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  KILN_VK(vkCreateBuffer, dev, &info, nullptr, &buffer_);
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(dev, buffer_, &req);
  if (offset % req.alignment != 0 || !(req.memoryTypeBits & memory.memory_type_bits())) {
    vkDestroyBuffer(dev, buffer_, nullptr);
    throw Error(ExitCode::DeviceFailure, "internal: imported host memory does not fit a band buffer");
  }
  VkResult r = vkBindBufferMemory(dev, buffer_, memory.memory(), offset);
  if (r != VK_SUCCESS) {
    vkDestroyBuffer(dev, buffer_, nullptr);
    vk_check(r, "vkBindBufferMemory");
  }
  mapped_ = memory.data() + offset;
}

Buffer::Buffer(Buffer&& o) noexcept
    : ctx_(o.ctx_),
      buffer_(o.buffer_),
      memory_(o.memory_),
      size_(o.size_),
      mapped_(o.mapped_),
      owns_memory_(o.owns_memory_) {
  o.buffer_ = VK_NULL_HANDLE;
  o.memory_ = VK_NULL_HANDLE;
  o.mapped_ = nullptr;
  o.size_ = 0;
}

Buffer::~Buffer() {
  if (!buffer_) return;
  VkDevice dev = ctx_->device();
  vkDestroyBuffer(dev, buffer_, nullptr);
  if (!owns_memory_) return;
  if (mapped_) vkUnmapMemory(dev, memory_);
  vkFreeMemory(dev, memory_, nullptr);
  ctx_->account(-static_cast<std::int64_t>(size_));
}

namespace {

std::uint64_t round_up(std::uint64_t v, std::uint64_t a) { return (v + a - 1) / a * a; }

// Band buffers bound inside one allocation start where the device allows; 256 bytes suits every
// device kiln has met (lavapipe asks 16 or 64), and ResultBands checks the actual requirement.
constexpr std::uint64_t kBandAlignment = 256;

}  // namespace

bool HostImport::possible(const DeviceProfile& device, std::uint64_t bytes) {
  const std::uint64_t a = device.host_import_alignment, huge = std::uint64_t(2) << 20;
  // The host allocation must cover the size rounded up to the alignment: kiln's large pixel
  // arrays are 2 MiB aligned and sized, so they do; smaller ones are copied instead.
  return a != 0 && bytes >= huge && huge % a == 0;
}

bool HostImport::possible(const Context& ctx, const void* data, std::uint64_t bytes) {
  return possible(ctx.profile(), bytes) && reinterpret_cast<std::uintptr_t>(data) % (std::uint64_t(2) << 20) == 0;
}

HostImport::HostImport(Context& ctx, void* data, std::uint64_t bytes)
    : ctx_(ctx), data_(static_cast<char*>(data)), bytes_(round_up(bytes, ctx.host_import_alignment())) {
  VkDevice dev = ctx.device();
  VkMemoryHostPointerPropertiesEXT props{VK_STRUCTURE_TYPE_MEMORY_HOST_POINTER_PROPERTIES_EXT};
  vk_check(ctx.host_pointer_properties()(dev, VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT, data, &props),
           "vkGetMemoryHostPointerPropertiesEXT");
  type_bits_ = props.memoryTypeBits;
  VkImportMemoryHostPointerInfoEXT import{VK_STRUCTURE_TYPE_IMPORT_MEMORY_HOST_POINTER_INFO_EXT};
  import.handleType = VK_EXTERNAL_MEMORY_HANDLE_TYPE_HOST_ALLOCATION_BIT_EXT;
  import.pHostPointer = data;
  VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO, &import};
  alloc.allocationSize = bytes_;
  alloc.memoryTypeIndex = ctx.memory_type(type_bits_, true);
  ctx.require_budget(bytes_, "imported result");
  KILN_VK(vkAllocateMemory, dev, &alloc, nullptr, &memory_);
  ctx.account(static_cast<std::int64_t>(bytes_));
}

HostImport::~HostImport() {
  vkFreeMemory(ctx_.device(), memory_, nullptr);
  ctx_.account(-static_cast<std::int64_t>(bytes_));
}

BandLayout plan_bands(const DeviceLimits& limits, std::uint64_t band_bytes, std::uint64_t row_bytes, int rows) {
  BandLayout b;
  b.row_bytes = row_bytes;
  b.rows = rows;
  const std::uint64_t limit = std::min<std::uint64_t>(limits.max_storage_buffer_range, band_bytes);
  b.rows_per_band = static_cast<int>(std::max<std::uint64_t>(1, limit / std::max<std::uint64_t>(1, row_bytes)));
  if (b.rows_per_band >= rows) {
    b.rows_per_band = std::max(rows, 1);
    return b;
  }
  // Bands bound inside one imported allocation start at aligned offsets: a whole number of steps.
  int step = 1;
  while ((row_bytes * step) % kBandAlignment != 0) ++step;
  if (b.rows_per_band >= step) b.rows_per_band -= b.rows_per_band % step;
  return b;
}

BandLayout split_rows(int rows, int max_rows) {
  BandLayout b;
  b.rows = rows;
  b.rows_per_band = std::max(1, std::min(rows, max_rows));
  return b;
}

BufferList::Id BufferList::add(std::string what, std::uint64_t bytes, Memory memory) {
  specs_.push_back({std::move(what), bytes, memory});
  return specs_.size() - 1;
}

void BufferList::set_result(const BandLayout& bands, std::string what) {
  result_ = bands;
  result_what_ = std::move(what);
}

std::uint64_t BufferList::device_bytes() const {
  std::uint64_t total = result_.bytes() + reserved_;
  for (const auto& s : specs_) total += s.bytes;
  return total;
}

Workspace::Workspace(Context& ctx, const BufferList& list, void* result) : bands_(list.result()), result_(result) {
  ctx.require_budget(list.device_bytes(), list.result_what().empty() ? "a bake's buffers" : list.result_what());
  buffers_.reserve(list.specs().size());
  for (const auto& spec : list.specs()) buffers_.emplace_back(ctx, spec.bytes, spec.what, spec.memory);
  if (bands_.rows == 0) return;
  const std::uint64_t row_bytes = bands_.row_bytes;
  // In place where every band starts at an aligned offset of one import of the whole result.
  bool aligned = true;
  for (int b = 0; b < bands_.count(); ++b) aligned = aligned && (row_bytes * bands_.first_row(b)) % kBandAlignment == 0;
  if (result && aligned && HostImport::possible(ctx, result, bands_.bytes())) {
    import_ = std::make_unique<HostImport>(ctx, result, bands_.bytes());
    for (int b = 0; b < bands_.count(); ++b)
      result_bands_.emplace_back(ctx, *import_, row_bytes * std::uint64_t(bands_.first_row(b)),
                                 row_bytes * std::uint64_t(bands_.rows_in(b)));
    return;
  }
  for (int b = 0; b < bands_.count(); ++b)
    result_bands_.emplace_back(ctx, row_bytes * std::uint64_t(bands_.rows_in(b)), list.result_what());
}

void Workspace::finish() {
  if (!import_ && result_) read_bands(result_bands_, result_);
}

CommandRecorder::CommandRecorder(Context& ctx, std::uint32_t max_dispatches)
    : ctx_(ctx), max_dispatches_(max_dispatches) {
  try {
    create();
  } catch (...) {
    destroy();  // the destructor does not run for a constructor that throws
    throw;
  }
}

void CommandRecorder::create() {
  Context& ctx = ctx_;
  VkDevice dev = ctx.device();
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = ctx.queue_family();
  KILN_VK(vkCreateCommandPool, dev, &pool_info, nullptr, &pool_);
  VkCommandBufferAllocateInfo cb_info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cb_info.commandPool = pool_;
  cb_info.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cb_info.commandBufferCount = 1;
  KILN_VK(vkAllocateCommandBuffers, dev, &cb_info, &cmd_);

  // Each dispatch takes one set of at most kMaxBindings buffers.
  VkDescriptorPoolSize sizes[3] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, max_dispatches_ * kMaxBindings},
                                   {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, max_dispatches_ * kMaxBindings},
                                   {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, max_dispatches_ * kMaxBindings}};
  VkDescriptorPoolCreateInfo dp_info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dp_info.maxSets = max_dispatches_;
  dp_info.poolSizeCount = 3;
  dp_info.pPoolSizes = sizes;
  KILN_VK(vkCreateDescriptorPool, dev, &dp_info, nullptr, &descriptors_);

  if (ctx.info().limits.timestamp_period_ns > 0) {
    VkQueryPoolCreateInfo q_info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    q_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    q_info.queryCount = 2;
    KILN_VK(vkCreateQueryPool, dev, &q_info, nullptr, &queries_);
  }
  VkFenceCreateInfo f_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  KILN_VK(vkCreateFence, dev, &f_info, nullptr, &fence_);
}

CommandRecorder::~CommandRecorder() { destroy(); }

void CommandRecorder::destroy() {
  VkDevice dev = ctx_.device();
  if (recording_) vkEndCommandBuffer(cmd_);
  if (!views_.empty()) vkDeviceWaitIdle(dev);  // a failed submission may still use them
  for (VkBufferView v : views_) vkDestroyBufferView(dev, v, nullptr);
  if (fence_) vkDestroyFence(dev, fence_, nullptr);
  if (queries_) vkDestroyQueryPool(dev, queries_, nullptr);
  if (descriptors_) vkDestroyDescriptorPool(dev, descriptors_, nullptr);
  if (pool_) vkDestroyCommandPool(dev, pool_, nullptr);
}

void CommandRecorder::begin() {
  VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  KILN_VK(vkBeginCommandBuffer, cmd_, &info);
  if (queries_) {
    vkCmdResetQueryPool(cmd_, queries_, 0, 2);
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
  }
  recording_ = true;
}

void CommandRecorder::record(const ComputePipeline& pipeline, std::span<const Buffer* const> buffers, const void* push,
                             std::uint32_t push_bytes, std::uint32_t groups_x, std::uint32_t groups_y) {
  if (dispatches_ == max_dispatches_)
    throw Error(ExitCode::DeviceFailure, "internal: too many dispatches in one submission");
  if (buffers.size() != pipeline.bindings().size() || buffers.size() > kMaxBindings)
    throw Error(ExitCode::DeviceFailure, "internal: dispatch binds the wrong number of buffers");
  if (!recording_) begin();
  VkDevice dev = ctx_.device();
  VkDescriptorSetLayout layout = pipeline.set_layout();
  VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  alloc.descriptorPool = descriptors_;
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &layout;
  VkDescriptorSet set;
  KILN_VK(vkAllocateDescriptorSets, dev, &alloc, &set);
  VkDescriptorBufferInfo infos[kMaxBindings];
  VkBufferView views[kMaxBindings];
  VkWriteDescriptorSet writes[kMaxBindings];
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = static_cast<std::uint32_t>(i);
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = descriptor_type(pipeline.bindings()[i]);
    if (is_texel_buffer(pipeline.bindings()[i])) {
      VkBufferViewCreateInfo view_info{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
      view_info.buffer = buffers[i]->handle();
      view_info.format = texel_format(pipeline.bindings()[i]);
      view_info.range = VK_WHOLE_SIZE;
      KILN_VK(vkCreateBufferView, dev, &view_info, nullptr, &views[i]);
      views_.push_back(views[i]);
      writes[i].pTexelBufferView = &views[i];
    } else {
      infos[i] = {buffers[i]->handle(), 0, VK_WHOLE_SIZE};
      writes[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(dev, static_cast<std::uint32_t>(buffers.size()), writes, 0, nullptr);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.handle());
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout(), 0, 1, &set, 0, nullptr);
  if (push_bytes) vkCmdPushConstants(cmd_, pipeline.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
  vkCmdDispatch(cmd_, groups_x, groups_y, 1);
  ++dispatches_;
}

void CommandRecorder::barrier() {
  if (!recording_) return;
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &b, 0,
                       nullptr, 0, nullptr);
}

double CommandRecorder::submit_and_wait() {
  if (!recording_) return 0.0;
  if (ctx_.stop_requested()) throw Error(ExitCode::DeviceFailure, kStopped);  // between bands and steps
  VkDevice dev = ctx_.device();
  // Results are read on the host by mapping: make shader writes visible to host reads.
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  b.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &b, 0, nullptr, 0,
                       nullptr);
  if (queries_) vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, 1);
  KILN_VK(vkEndCommandBuffer, cmd_);
  recording_ = false;
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd_;
  KILN_VK(vkQueueSubmit, ctx_.queue(), 1, &submit, fence_);
  KILN_VK(vkWaitForFences, dev, 1, &fence_, VK_TRUE, UINT64_MAX);
  KILN_VK(vkResetFences, dev, 1, &fence_);
  double ms = 0.0;
  if (queries_) {
    std::uint64_t ticks[2] = {0, 0};
    KILN_VK(vkGetQueryPoolResults, dev, queries_, 0, 2, sizeof ticks, ticks, sizeof(std::uint64_t),
            VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT);
    ms = double(ticks[1] - ticks[0]) * ctx_.info().limits.timestamp_period_ns * 1e-6;
  }
  KILN_VK(vkResetCommandBuffer, cmd_, 0);
  KILN_VK(vkResetDescriptorPool, dev, descriptors_, 0);
  for (VkBufferView v : views_) vkDestroyBufferView(dev, v, nullptr);
  views_.clear();
  dispatches_ = 0;
  return ms;
}

void read_bands(const std::vector<Buffer>& bands, void* dst) {
  std::uint64_t offset = 0;
  for (const auto& b : bands) {
    parallel_copy(static_cast<char*>(dst) + offset, b.data(), b.size());
    offset += b.size();
  }
}

}  // namespace kiln::gpu
