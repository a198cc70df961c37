// A kernel's bindings read from its SPIR-V (gpu/spirv.h), against what its GLSL source declares,
// and the pipeline's check of a host list against them: no device needed.
#include <gtest/gtest.h>

#include <filesystem>
#include <span>
#include <string_view>

#include "kiln/core/error.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/spirv.h"

namespace kiln::gpu {
std::span<const std::uint32_t> embedded_spirv(std::string_view name);  // generated at build time
}

namespace {

using kiln::gpu::Binding;
using Kind = kiln::gpu::ShaderBindingKind;

// compute/preview_shade.comp's layout(binding = N) declarations, read off its source: the
// uniform scene, four storage inputs, two samplerBuffers, three storage outputs, three samplerBuffers.
TEST(Spirv, PreviewShadesBindingsAreWhatItsSourceDeclares) {
  const auto bindings = kiln::gpu::spirv_bindings(kiln::gpu::embedded_spirv("preview_shade"));
  const std::vector<Kind> source = {Kind::UniformBlock, Kind::StorageBlock, Kind::StorageBlock, Kind::StorageBlock,
                                    Kind::StorageBlock, Kind::FloatTexels,  Kind::FloatTexels,  Kind::StorageBlock,
                                    Kind::StorageBlock, Kind::StorageBlock, Kind::FloatTexels,  Kind::FloatTexels,
                                    Kind::FloatTexels};
  ASSERT_EQ(bindings.size(), source.size());
  for (std::uint32_t i = 0; i < source.size(); ++i) EXPECT_EQ(int(bindings.at(i)), int(source[i])) << "binding " << i;
}

// noise.comp: a std140 uniform block, its lattice as utextureBuffer words, a storage buffer out.
TEST(Spirv, UintTexelsAreToldFromFloatTexels) {
  const auto bindings = kiln::gpu::spirv_bindings(kiln::gpu::embedded_spirv("noise"));
  ASSERT_EQ(bindings.size(), 3u);
  EXPECT_EQ(int(bindings.at(0)), int(Kind::UniformBlock));
  EXPECT_EQ(int(bindings.at(1)), int(Kind::UintTexels));
  EXPECT_EQ(int(bindings.at(2)), int(Kind::StorageBlock));
}

// Every kernel of compute/ is embedded and read: each binding one of the kinds kiln binds (the
// pipeline then checks each host list against it whenever a kernel is made, in every GPU test).
TEST(Spirv, EveryKernelsBindingsAreRead) {
  int kernels = 0;
  for (const auto& f : std::filesystem::directory_iterator(std::filesystem::path(KILN_SOURCE_DIR) / "compute")) {
    if (f.path().extension() != ".comp") continue;
    const std::string name = f.path().stem().string();
    const auto words = kiln::gpu::embedded_spirv(name);
    ASSERT_FALSE(words.empty()) << name;
    const auto bindings = kiln::gpu::spirv_bindings(words);
    EXPECT_FALSE(bindings.empty()) << name;
    for (const auto& [index, kind] : bindings) EXPECT_NE(int(kind), int(Kind::Other)) << name << " binding " << index;
    ++kernels;
  }
  EXPECT_GE(kernels, 14);  // compute/ holds 14 today
}

TEST(Spirv, AHostListThatDisagreesIsRefusedNamingTheBinding) {
  const std::map<std::uint32_t, Kind> shader = {{0, Kind::UniformBlock}, {1, Kind::StorageBlock}};
  EXPECT_NO_THROW(kiln::gpu::require_bindings_match("k", {Binding::Uniform, Binding::Storage}, shader));
  EXPECT_NO_THROW(  // a host binding the kernel leaves unused
      kiln::gpu::require_bindings_match("k", {Binding::Uniform, Binding::Storage, Binding::Vec4Texels}, shader));
  try {
    kiln::gpu::require_bindings_match("k", {Binding::Storage, Binding::Storage}, shader);
    FAIL() << "a swapped kind was accepted";
  } catch (const kiln::Error& e) {
    EXPECT_EQ(e.code(), kiln::ExitCode::DeviceFailure);
    EXPECT_STREQ(e.what(), "kernel k's binding 0 is a uniform block, but its host binds a storage buffer there");
  }
  try {
    kiln::gpu::require_bindings_match("k", {Binding::Uniform}, shader);
    FAIL() << "a binding the host does not list was accepted";
  } catch (const kiln::Error& e) {
    EXPECT_STREQ(e.what(),
                 "kernel k declares binding 1 (a storage buffer), but its host lists 1 binding (its KernelDesc)");
  }
  const std::uint32_t garbage[] = {1, 2, 3, 4, 5, 6};
  EXPECT_THROW(kiln::gpu::spirv_bindings(garbage), kiln::Error);
}

}  // namespace
