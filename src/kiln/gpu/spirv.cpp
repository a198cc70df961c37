#include "kiln/gpu/spirv.h"

#include <unordered_map>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/core/text.h"

namespace kiln::gpu {

namespace {

// The opcodes, decorations and storage classes read here (the SPIR-V specification, 3.x).
enum : std::uint32_t {
  kOpTypeInt = 21,
  kOpTypeFloat = 22,
  kOpTypeImage = 25,
  kOpTypeSampledImage = 27,
  kOpTypeStruct = 30,
  kOpTypePointer = 32,
  kOpVariable = 59,
  kOpDecorate = 71,
  kDecorationBlock = 2,
  kDecorationBufferBlock = 3,
  kDecorationBinding = 33,
  kDecorationDescriptorSet = 34,
  kStorageUniformConstant = 0,
  kStorageUniform = 2,
  kStorageStorageBuffer = 12,
  kDimBuffer = 5,
};

}  // namespace

const char* shader_binding_kind_name(ShaderBindingKind kind) {
  switch (kind) {
    case ShaderBindingKind::UniformBlock: return "a uniform block";
    case ShaderBindingKind::StorageBlock: return "a storage buffer";
    case ShaderBindingKind::UintTexels: return "a uint texel buffer (usamplerBuffer)";
    case ShaderBindingKind::FloatTexels: return "a float texel buffer (samplerBuffer)";
    default: return "another kind of descriptor";
  }
}

std::map<std::uint32_t, ShaderBindingKind> spirv_bindings(std::span<const std::uint32_t> words) {
  if (words.size() < 5 || words[0] != 0x07230203u)
    throw Error(ExitCode::DeviceFailure, "a kernel's SPIR-V does not start with SPIR-V's magic number");
  struct Pointer {
    std::uint32_t storage = 0, type = 0;
  };
  std::unordered_map<std::uint32_t, std::uint32_t> binding, set, block_kind;  // id -> value
  std::unordered_map<std::uint32_t, Pointer> pointers;
  std::unordered_map<std::uint32_t, std::uint32_t> sampled_image;  // sampled image -> image
  struct Image {
    std::uint32_t scalar = 0, dim = 0, sampled = 0;  // sampled: 1 read through a sampler or texelFetch, 2 storage
  };
  std::unordered_map<std::uint32_t, Image> images;
  std::unordered_map<std::uint32_t, bool> scalar_is_int;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> variables;  // (id, pointer type)
  for (std::size_t at = 5; at < words.size();) {
    const std::uint32_t count = words[at] >> 16, op = words[at] & 0xffffu;
    if (count == 0 || at + count > words.size())
      throw Error(ExitCode::DeviceFailure, concat("a kernel's SPIR-V has a malformed instruction at word ", at));
    const std::uint32_t* w = &words[at];
    if (op == kOpDecorate && count >= 3) {
      if (w[2] == kDecorationBinding && count >= 4) binding[w[1]] = w[3];
      if (w[2] == kDecorationDescriptorSet && count >= 4) set[w[1]] = w[3];
      if (w[2] == kDecorationBlock || w[2] == kDecorationBufferBlock) block_kind[w[1]] = w[2];
    } else if (op == kOpTypePointer && count >= 4) {
      pointers[w[1]] = {w[2], w[3]};
    } else if (op == kOpTypeSampledImage && count >= 3) {
      sampled_image[w[1]] = w[2];
    } else if (op == kOpTypeImage && count >= 9) {
      images[w[1]] = {w[2], w[3], w[7]};
    } else if ((op == kOpTypeInt || op == kOpTypeFloat) && count >= 2) {
      scalar_is_int[w[1]] = op == kOpTypeInt;
    } else if (op == kOpVariable && count >= 4) {
      variables.emplace_back(w[2], w[1]);
    }
    at += count;
  }
  std::map<std::uint32_t, ShaderBindingKind> out;
  for (const auto& [id, type] : variables) {
    if (!binding.count(id) || (set.count(id) && set[id] != 0)) continue;
    ShaderBindingKind kind = ShaderBindingKind::Other;
    const auto p = pointers.find(type);
    if (p != pointers.end()) {
      const Pointer& ptr = p->second;
      const auto block = block_kind.find(ptr.type);
      if (ptr.storage == kStorageStorageBuffer) {
        kind = ShaderBindingKind::StorageBlock;
      } else if (ptr.storage == kStorageUniform && block != block_kind.end()) {
        kind =
            block->second == kDecorationBufferBlock ? ShaderBindingKind::StorageBlock : ShaderBindingKind::UniformBlock;
      } else if (ptr.storage == kStorageUniformConstant) {
        // samplerBuffer (an image with a sampler) and textureBuffer (the image alone) alike
        const auto combined = sampled_image.find(ptr.type);
        const auto image = images.find(combined != sampled_image.end() ? combined->second : ptr.type);
        if (image != images.end() && image->second.dim == kDimBuffer && image->second.sampled == 1)
          kind = scalar_is_int[image->second.scalar] ? ShaderBindingKind::UintTexels : ShaderBindingKind::FloatTexels;
      }
    }
    out[binding[id]] = kind;
  }
  return out;
}

}  // namespace kiln::gpu
