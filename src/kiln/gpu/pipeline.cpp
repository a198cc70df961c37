#include "kiln/gpu/pipeline.h"

#include <span>

#include "kiln/core/error.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/vk_check.h"

namespace kiln::gpu {

std::span<const std::uint32_t> embedded_spirv(std::string_view name);  // generated at build time

VkDescriptorType descriptor_type(Binding b) {
  switch (b) {
    case Binding::Uniform: return VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    case Binding::UintTexels:
    case Binding::FloatTexels:
    case Binding::Vec4Texels: return VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    default: return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
  }
}

bool is_texel_buffer(Binding b) {
  return b == Binding::UintTexels || b == Binding::FloatTexels || b == Binding::Vec4Texels;
}

VkFormat texel_format(Binding b) {
  return b == Binding::Vec4Texels    ? VK_FORMAT_R32G32B32A32_SFLOAT
         : b == Binding::FloatTexels ? VK_FORMAT_R32_SFLOAT
                                     : VK_FORMAT_R32_UINT;
}

ComputePipeline::ComputePipeline(Context& ctx, const PipelineDesc& desc) : ctx_(ctx), bindings_(desc.bindings) {
  try {
    create(desc);
  } catch (...) {
    destroy();  // the destructor does not run for a constructor that throws
    throw;
  }
}

void ComputePipeline::create(const PipelineDesc& desc) {
  auto words = embedded_spirv(desc.kernel);
  if (words.empty()) throw Error(ExitCode::DeviceFailure, cat("no embedded SPIR-V for kernel '", desc.kernel, "'"));
  VkDevice dev = ctx_.device();

  std::vector<VkDescriptorSetLayoutBinding> bindings(desc.bindings.size());
  for (std::uint32_t i = 0; i < bindings.size(); ++i)
    bindings[i] = {i, descriptor_type(desc.bindings[i]), 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set_info.bindingCount = static_cast<std::uint32_t>(bindings.size());
  set_info.pBindings = bindings.data();
  KILN_VK(vkCreateDescriptorSetLayout, dev, &set_info, nullptr, &set_layout_);

  VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc.push_constant_bytes};
  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &set_layout_;
  layout_info.pushConstantRangeCount = desc.push_constant_bytes ? 1 : 0;
  layout_info.pPushConstantRanges = &push;
  KILN_VK(vkCreatePipelineLayout, dev, &layout_info, nullptr, &layout_);

  VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  module_info.codeSize = words.size() * sizeof(std::uint32_t);
  module_info.pCode = words.data();
  KILN_VK(vkCreateShaderModule, dev, &module_info, nullptr, &module_);

  std::vector<VkSpecializationMapEntry> entries(desc.specialization.size());
  for (std::uint32_t i = 0; i < entries.size(); ++i)
    entries[i] = {i, i * std::uint32_t(sizeof(std::uint32_t)), sizeof(std::uint32_t)};
  VkSpecializationInfo spec{static_cast<std::uint32_t>(entries.size()), entries.data(),
                            desc.specialization.size() * sizeof(std::uint32_t), desc.specialization.data()};
  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module_;
  info.stage.pName = "main";
  info.stage.pSpecializationInfo = entries.empty() ? nullptr : &spec;
  info.layout = layout_;
  KILN_VK(vkCreateComputePipelines, dev, VK_NULL_HANDLE, 1, &info, nullptr, &pipeline_);
}

ComputePipeline::~ComputePipeline() { destroy(); }

void ComputePipeline::destroy() {
  VkDevice dev = ctx_.device();
  if (pipeline_) vkDestroyPipeline(dev, pipeline_, nullptr);
  if (module_) vkDestroyShaderModule(dev, module_, nullptr);
  if (layout_) vkDestroyPipelineLayout(dev, layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
}

}  // namespace kiln::gpu
