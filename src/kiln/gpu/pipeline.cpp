#include "kiln/gpu/pipeline.h"

#include <span>

#include "kiln/core/error.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/spirv.h"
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

Specialization& Specialization::set(int id, std::uint32_t value) {
  for (auto& [k, v] : values_)
    if (k == static_cast<std::uint32_t>(id)) {
      v = value;
      return *this;
    }
  values_.emplace_back(static_cast<std::uint32_t>(id), value);
  return *this;
}

ComputePipeline::ComputePipeline(Context& ctx, const char* kernel, std::vector<Binding> bindings,
                                 std::uint32_t push_bytes, std::uint32_t group_x, std::uint32_t group_y,
                                 const Specialization& specialization)
    : bindings_(std::move(bindings)), group_x_(group_x), group_y_(group_y) {
  std::string key = concat(kernel, "/", push_bytes);
  for (Binding b : bindings_) key += concat(",", int(b));
  for (const auto& [id, value] : specialization.values()) key += concat(";", id, "=", value);
  objects_ =
      ctx.pipeline(key, [&] { return make_pipeline(ctx.device(), kernel, bindings_, push_bytes, specialization); });
}

namespace {

ShaderBindingKind shader_kind(Binding b) {
  switch (b) {
    case Binding::Uniform: return ShaderBindingKind::UniformBlock;
    case Binding::Storage: return ShaderBindingKind::StorageBlock;
    case Binding::UintTexels: return ShaderBindingKind::UintTexels;
    default: return ShaderBindingKind::FloatTexels;  // FloatTexels, Vec4Texels: the format is the host's
  }
}

}  // namespace

void require_bindings_match(const char* kernel, const std::vector<Binding>& host,
                            const std::map<std::uint32_t, ShaderBindingKind>& shader) {
  // Every binding the kernel declares is the host's, of its kind, at its place; a host binding
  // the kernel does not declare (an optional input left out by a specialisation) is allowed.
  for (const auto& [index, kind] : shader) {
    if (index >= host.size())
      throw Error(ExitCode::DeviceFailure, concat("kernel ", kernel, " declares binding ", index, " (",
                                                  shader_binding_kind_name(kind), "), but its host lists ", host.size(),
                                                  " binding", host.size() == 1 ? "" : "s", " (its KernelDesc)"));
    if (shader_kind(host[index]) != kind)
      throw Error(ExitCode::DeviceFailure,
                  concat("kernel ", kernel, "'s binding ", index, " is ", shader_binding_kind_name(kind),
                         ", but its host binds ", shader_binding_kind_name(shader_kind(host[index])), " there"));
  }
}

std::shared_ptr<const PipelineObjects> make_pipeline(VkDevice dev, const char* kernel,
                                                     const std::vector<Binding>& binding_kinds,
                                                     std::uint32_t push_bytes, const Specialization& specialization) {
  auto words = embedded_spirv(kernel);
  if (words.empty()) throw Error(ExitCode::DeviceFailure, concat("no embedded SPIR-V for kernel '", kernel, "'"));
  require_bindings_match(kernel, binding_kinds, spirv_bindings(words));
  auto p = std::make_shared<PipelineObjects>();
  p->device = dev;  // from here on its destructor frees whatever was made, on a throw too

  std::vector<VkDescriptorSetLayoutBinding> bindings(binding_kinds.size());
  for (std::uint32_t i = 0; i < bindings.size(); ++i)
    bindings[i] = {i, descriptor_type(binding_kinds[i]), 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set_info.bindingCount = static_cast<std::uint32_t>(bindings.size());
  set_info.pBindings = bindings.data();
  KILN_VK(vkCreateDescriptorSetLayout, dev, &set_info, nullptr, &p->set_layout);

  VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes};
  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &p->set_layout;
  layout_info.pushConstantRangeCount = push_bytes ? 1 : 0;
  layout_info.pPushConstantRanges = &push;
  KILN_VK(vkCreatePipelineLayout, dev, &layout_info, nullptr, &p->layout);

  VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  module_info.codeSize = words.size() * sizeof(std::uint32_t);
  module_info.pCode = words.data();
  KILN_VK(vkCreateShaderModule, dev, &module_info, nullptr, &p->module);

  const auto& values = specialization.values();
  std::vector<VkSpecializationMapEntry> entries(values.size());
  std::vector<std::uint32_t> data(values.size());
  for (std::uint32_t i = 0; i < entries.size(); ++i) {
    entries[i] = {values[i].first, i * std::uint32_t(sizeof(std::uint32_t)), sizeof(std::uint32_t)};
    data[i] = values[i].second;
  }
  VkSpecializationInfo spec{static_cast<std::uint32_t>(entries.size()), entries.data(),
                            data.size() * sizeof(std::uint32_t), data.data()};
  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = p->module;
  info.stage.pName = "main";
  info.stage.pSpecializationInfo = entries.empty() ? nullptr : &spec;
  info.layout = p->layout;
  KILN_VK(vkCreateComputePipelines, dev, VK_NULL_HANDLE, 1, &info, nullptr, &p->pipeline);
  return p;
}

PipelineObjects::~PipelineObjects() {
  if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
  if (module) vkDestroyShaderModule(device, module, nullptr);
  if (layout) vkDestroyPipelineLayout(device, layout, nullptr);
  if (set_layout) vkDestroyDescriptorSetLayout(device, set_layout, nullptr);
}

}  // namespace kiln::gpu
