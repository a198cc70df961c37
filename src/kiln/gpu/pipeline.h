#pragma once
// A compute pipeline made from SPIR-V embedded in the binary at build time.
#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::gpu {

class Context;

// Uniform buffers suit small read-only data read at the same address by every invocation (CPU
// drivers load them once per SIMD batch). Texel buffers (uint or vec4 texels) suit read-only
// tables read at scattered addresses: lavapipe gathers from them faster than from storage buffers.
enum class Binding { Uniform, Storage, UintTexels, FloatTexels, Vec4Texels };

struct PipelineDesc {
  std::string kernel;             // name of compute/<kernel>.comp
  std::vector<Binding> bindings;  // bindings 0..n-1 of set 0
  std::uint32_t push_constant_bytes = 0;
  std::vector<std::uint32_t> specialization;  // constant_id 0..n-1, each a 32-bit value
};

VkDescriptorType descriptor_type(Binding b);
bool is_texel_buffer(Binding b);
VkFormat texel_format(Binding b);

class ComputePipeline {
 public:
  ComputePipeline(Context& ctx, const PipelineDesc& desc);
  ~ComputePipeline();
  ComputePipeline(const ComputePipeline&) = delete;
  ComputePipeline& operator=(const ComputePipeline&) = delete;

  VkPipeline handle() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  const std::vector<Binding>& bindings() const { return bindings_; }

 private:
  void create(const PipelineDesc& desc);
  void destroy();
  Context& ctx_;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  std::vector<Binding> bindings_;
};

}  // namespace kiln::gpu
