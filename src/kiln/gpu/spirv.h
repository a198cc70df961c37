#pragma once
// What a kernel's SPIR-V declares, read from the module itself: its descriptor bindings and their
// kinds. The host lists each kernel's bindings once (gpu::KernelDesc); the pipeline checks that
// list against the module, so that a kernel and its host cannot disagree on a binding's place or
// kind without an error that names both.
#include <cstdint>
#include <map>
#include <span>
#include <string>

namespace kiln::gpu {

enum class ShaderBindingKind {
  UniformBlock,  // layout(std140) uniform
  StorageBlock,  // layout(std430) buffer
  UintTexels,    // usamplerBuffer, utextureBuffer
  FloatTexels,   // samplerBuffer, textureBuffer (one float or vec4 texels: the format is the host's)
  Other,         // anything else (images, samplers): kiln's kernels use none
};
const char* shader_binding_kind_name(ShaderBindingKind kind);

// Binding number -> kind, of descriptor set 0. Throws (exit 4) where the words are no SPIR-V.
std::map<std::uint32_t, ShaderBindingKind> spirv_bindings(std::span<const std::uint32_t> words);

}  // namespace kiln::gpu
