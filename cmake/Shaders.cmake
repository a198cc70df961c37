# kiln_add_shaders(TARGET SOURCES a.comp ... INCLUDE_DIR dir)
# Compiles each compute shader to SPIR-V with glslangValidator (its depfile makes an edit to an
# included .glsl rebuild every kernel that includes it), then embeds the words in a C++ source that
# defines kiln::gpu::embedded_spirv(name). The result is a static library TARGET.
function(kiln_add_shaders target)
  cmake_parse_arguments(ARG "" "INCLUDE_DIR" "SOURCES" ${ARGN})
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/spirv)
  file(MAKE_DIRECTORY ${out_dir})
  set(embedded_sources "")
  set(names "")
  foreach(src ${ARG_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    set(spv ${out_dir}/${name}.spv)
    set(cpp ${out_dir}/${name}.spv.cpp)
    add_custom_command(
      OUTPUT ${spv}
      COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 -I${ARG_INCLUDE_DIR}
              --depfile ${spv}.d -o ${spv} ${CMAKE_CURRENT_SOURCE_DIR}/${src}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${src}
      DEPFILE ${spv}.d
      COMMENT "glslangValidator ${src}"
      VERBATIM)
    add_custom_command(
      OUTPUT ${cpp}
      COMMAND ${CMAKE_COMMAND} -DSPV=${spv} -DOUT=${cpp} -DNAME=${name}
              -P ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/embed_spirv.cmake
      DEPENDS ${spv} ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/embed_spirv.cmake
      VERBATIM)
    list(APPEND embedded_sources ${cpp})
    list(APPEND names ${name})
  endforeach()
  # The index that maps a kernel's name to its words.
  set(index ${out_dir}/spirv_index.cpp)
  set(decls "")
  set(rows "")
  foreach(name ${names})
    string(APPEND decls "extern const std::uint32_t spv_${name}[];\nextern const std::size_t spv_${name}_words;\n")
    string(APPEND rows "    {\"${name}\", {spv_${name}, spv_${name}_words}},\n")
  endforeach()
  file(WRITE ${index}.in
"#include <cstddef>\n#include <cstdint>\n#include <span>\n#include <string_view>\n
namespace kiln::gpu {\n${decls}
struct EmbeddedKernel { std::string_view name; std::span<const std::uint32_t> words; };
std::span<const std::uint32_t> embedded_spirv(std::string_view name) {
  static const EmbeddedKernel kernels[] = {\n${rows}  };
  for (const auto& k : kernels) if (k.name == name) return k.words;
  return {};
}
}  // namespace kiln::gpu\n")
  configure_file(${index}.in ${index} COPYONLY)
  add_library(${target} STATIC ${embedded_sources} ${index})
endfunction()
