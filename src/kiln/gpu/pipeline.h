#pragma once
// Compute pipelines made from SPIR-V embedded in the binary at build time, described by the host
// with the kernel's push-constant type (from its compute/*_shared.h), so that a dispatch with any
// other type fails to compile.
#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace kiln::gpu {

class Context;

// Uniform buffers suit small read-only data read at the same address by every invocation (CPU
// drivers load them once per SIMD batch). Texel buffers (uint or vec4 texels) suit read-only
// tables read at scattered addresses: lavapipe gathers from them faster than from storage buffers.
enum class Binding { Uniform, Storage, UintTexels, FloatTexels, Vec4Texels };

VkDescriptorType descriptor_type(Binding b);

enum class ShaderBindingKind;
// Throws (exit 4, naming the kernel and the binding) where the host's list of a kernel's
// bindings disagrees with what its SPIR-V declares (spirv_bindings): a place or a kind.
void require_bindings_match(const char* kernel, const std::vector<Binding>& host,
                            const std::map<std::uint32_t, ShaderBindingKind>& shader);
bool is_texel_buffer(Binding b);
VkFormat texel_format(Binding b);

// Specialisation constants by id: a kernel family's compute/*_shared.h names each id, which the
// kernel's `layout(constant_id = ...)` and the host's set() both use.
class Specialization {
 public:
  Specialization& set(int id, std::uint32_t value);
  Specialization& set(int id, int value) { return set(id, static_cast<std::uint32_t>(value)); }
  Specialization& set(int id, bool value) { return set(id, value ? 1u : 0u); }
  const std::vector<std::pair<std::uint32_t, std::uint32_t>>& values() const { return values_; }  // (id, value)

 private:
  std::vector<std::pair<std::uint32_t, std::uint32_t>> values_;
};

// A kernel as the host sees it: compute/<name>.comp, its bindings (set 0, in binding order), its
// workgroup size (from the shared header, as the kernel's local_size is) and its push constants.
template <typename Push>
struct KernelDesc {
  const char* name;
  std::vector<Binding> bindings;
  std::uint32_t group_x = 1, group_y = 1;
};

// The Vulkan objects of one pipeline, made once per device and kept by the Context: lavapipe
// spends some 30 ms turning a kernel into code, which a session with many tasks (a job, the
// Python module) would otherwise pay for every task.
struct PipelineObjects {
  VkDevice device = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkShaderModule module = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;
  PipelineObjects() = default;
  ~PipelineObjects();
  PipelineObjects(const PipelineObjects&) = delete;
  PipelineObjects& operator=(const PipelineObjects&) = delete;
};

// A kernel with its bindings, push-constant size and specialisation: the pipeline, from the
// Context's pipelines when it has made it before.
class ComputePipeline {
 public:
  ComputePipeline(Context& ctx, const char* kernel, std::vector<Binding> bindings, std::uint32_t push_bytes,
                  std::uint32_t group_x, std::uint32_t group_y, const Specialization& specialization);

  VkPipeline handle() const { return objects_->pipeline; }
  VkPipelineLayout layout() const { return objects_->layout; }
  VkDescriptorSetLayout set_layout() const { return objects_->set_layout; }
  const std::vector<Binding>& bindings() const { return bindings_; }
  std::uint32_t group_x() const { return group_x_; }
  std::uint32_t group_y() const { return group_y_; }

 private:
  std::shared_ptr<const PipelineObjects> objects_;
  std::vector<Binding> bindings_;
  std::uint32_t group_x_, group_y_;
};

// Makes a pipeline's Vulkan objects (Context::pipeline calls it on a miss).
std::shared_ptr<const PipelineObjects> make_pipeline(VkDevice device, const char* kernel,
                                                     const std::vector<Binding>& bindings, std::uint32_t push_bytes,
                                                     const Specialization& specialization);

// A pipeline typed by its push constants: CommandRecorder::dispatch takes exactly a `Push`.
template <typename Push>
class Kernel : public ComputePipeline {
 public:
  Kernel(Context& ctx, const KernelDesc<Push>& desc, const Specialization& specialization = {})
      : ComputePipeline(ctx, desc.name, desc.bindings, sizeof(Push), desc.group_x, desc.group_y, specialization) {}
};

}  // namespace kiln::gpu
