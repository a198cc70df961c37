cmake_minimum_required(VERSION 3.20)
project(kiln VERSION 0.4.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# compile_commands.json, which clang-tidy (.ci/hardening) and editors read.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(KILN_BUILD_TESTS "Build the test suite" ON)
option(KILN_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)

find_package(Vulkan REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(glm REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
# Debian 12's OpenImageIO CMake package is broken on a clean machine; its pkg-config file works.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 for the shared cache's file names
find_package(nlohmann_json 3 REQUIRED)             # every JSON kiln writes and reads
find_package(CURL 7.85 REQUIRED)                   # the shared cache's remote level (http, https)
find_package(TBB REQUIRED)                         # the host's parallel loops: one pool, exceptions carried back
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_perlin.h REQUIRED)

# One set of warnings for every target, the tests included. Designated initialisers name only
# the fields that differ from their defaults, which -Wmissing-field-initializers would flag.
add_library(kiln_warnings INTERFACE)
# -Wshadow: a name that hides another (a parameter, an outer local, a capture) is renamed.
target_compile_options(kiln_warnings INTERFACE -Wall -Wextra -Wshadow -Wno-missing-field-initializers
                                               $<$<BOOL:${KILN_WERROR}>:-Werror>)

include(cmake/Shaders.cmake)

# SPIR-V is built into the build tree and embedded into the library; the source tree holds GLSL only.
kiln_add_shaders(kiln_shaders
  SOURCES compute/noise.comp compute/noise_field.comp compute/bump.comp compute/bump_surface.comp compute/spectral_row.comp compute/envmap.comp
          compute/rd.comp compute/rd_react.comp compute/rd_diffuse.comp compute/preview_geometry.comp
          compute/preview_shade.comp compute/ibl_specular.comp compute/ibl_irradiance.comp compute/ibl_brdf.comp
  INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/compute)

configure_file(src/kiln/core/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/kiln/core/version.h @ONLY)

add_library(kiln_lib STATIC
  src/kiln/core/error.cpp
  src/kiln/core/hash.cpp
  src/kiln/core/json.cpp
  src/kiln/core/text.cpp
  src/kiln/core/parallel.cpp
  src/kiln/core/temporary.cpp
  src/kiln/gpu/context.cpp
  src/kiln/gpu/resources.cpp
  src/kiln/gpu/pipeline.cpp
  src/kiln/gpu/spirv.cpp
  src/kiln/io/exr.cpp
  src/kiln/io/exr_read.cpp
  src/kiln/io/selection.cpp
  src/kiln/io/images.cpp
  src/kiln/io/text_attributes.cpp
  src/kiln/io/coefficients.cpp
  src/kiln/io/display.cpp
  src/kiln/job/schema.cpp
  src/kiln/job/job.cpp
  src/kiln/job/outputs.cpp
  src/kiln/job/graph.cpp
  src/kiln/bakers/baker.cpp
  src/kiln/bakers/registry.cpp
  src/kiln/bakers/noise/keys.cpp
  src/kiln/bakers/noise/math.cpp
  src/kiln/bakers/noise/plan.cpp
  src/kiln/bakers/noise/run.cpp
  src/kiln/bakers/noise/noise_reference.cpp
  src/kiln/bakers/bump/keys.cpp
  src/kiln/bakers/bump/math.cpp
  src/kiln/bakers/bump/plan.cpp
  src/kiln/bakers/bump/run.cpp
  src/kiln/bakers/environment/layouts.cpp
  src/kiln/bakers/environment/input.cpp
  src/kiln/bakers/environment/keys.cpp
  src/kiln/bakers/environment/resample.cpp
  src/kiln/bakers/envmap/keys.cpp
  src/kiln/bakers/envmap/plan.cpp
  src/kiln/bakers/envmap/run.cpp
  src/kiln/bakers/rd/keys.cpp
  src/kiln/bakers/rd/math.cpp
  src/kiln/bakers/rd/plan.cpp
  src/kiln/bakers/rd/run.cpp
  src/kiln/bakers/ibl/keys.cpp
  src/kiln/bakers/ibl/math.cpp
  src/kiln/bakers/ibl/plan.cpp
  src/kiln/bakers/ibl/run.cpp
  src/kiln/bakers/preview/keys.cpp
  src/kiln/bakers/preview/math.cpp
  src/kiln/bakers/preview/plan.cpp
  src/kiln/bakers/preview/run.cpp
  src/kiln/bakers/preview/teapot.cpp
  src/kiln/plan/recipe.cpp
  src/kiln/plan/planner.cpp
  src/kiln/plan/depfile.cpp
  src/kiln/plan/shard.cpp
  src/kiln/plan/stale.cpp
  src/kiln/plan/output_log.cpp
  src/kiln/session/session.cpp
  src/kiln/session/bake_run.cpp
  src/kiln/session/entry_writer.cpp
  src/kiln/session/encode_queue.cpp
  src/kiln/session/report.cpp
  src/kiln/session/thumbnails.cpp
  src/kiln/cache/http.cpp
  src/kiln/cache/remote.cpp
  src/kiln/cache/store.cpp
  src/kiln/kiln.cpp)
# `compute/` is reachable as "compute/..." so that C++ includes the headers the kernels share with it.
target_include_directories(kiln_lib PUBLIC src ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(kiln_lib
  PUBLIC Vulkan::Vulkan PkgConfig::TOMLPP Threads::Threads nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS}
  PRIVATE kiln_shaders kiln_warnings OpenEXR::OpenEXR PkgConfig::XXHASH OpenSSL::Crypto CURL::libcurl TBB::tbb)

# OpenImageIO, for formats other than EXR, in a module of its own that kiln opens with dlopen
# when such a file is read or written: loading it costs some 250 shared libraries, and most runs
# (kiln --version, check, plan, EXR-only bakes) need none of them.
include(GNUInstallDirs)
add_library(kiln_oiio MODULE src/kiln/io/oiio_module.cpp src/kiln/io/text_attributes.cpp)
set_target_properties(kiln_oiio PROPERTIES OUTPUT_NAME kiln-oiio PREFIX "" LIBRARY_OUTPUT_DIRECTORY
                                                                             ${CMAKE_BINARY_DIR})
target_include_directories(kiln_oiio PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(kiln_oiio PRIVATE PkgConfig::OIIO kiln_warnings)
install(TARGETS kiln_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/kiln)
# Where the Python package is installed: Debian's folder for packaged modules (the .deb's); a
# /usr/local install wants lib/python3.11/dist-packages, and `pip install .` sets its own.
set(KILN_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING "install folder of the Python package kiln")
# The module is found relative to the binary that holds kiln's code: the executable, or the
# Python package's extension module.
file(RELATIVE_PATH KILN_MODULE_RELATIVE_DIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/kiln)
file(RELATIVE_PATH KILN_MODULE_FROM_PYTHON ${CMAKE_INSTALL_PREFIX}/${KILN_PYTHON_INSTALL_DIR}/kiln
     ${CMAKE_INSTALL_FULL_LIBDIR}/kiln)
target_compile_definitions(kiln_lib PRIVATE KILN_MODULE_RELATIVE_DIR="${KILN_MODULE_RELATIVE_DIR}"
                                            KILN_MODULE_FROM_PYTHON="${KILN_MODULE_FROM_PYTHON}"
                                            KILN_MODULE_BUILD_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(kiln_lib kiln_oiio)

# The Python module (python/): the package kiln, its extension kiln._kiln linked with the library,
# in BUILD/python/kiln (PYTHONPATH=BUILD/python imports it). Needs pybind11-dev and python3-dev.
option(KILN_PYTHON "Build the Python module" ON)
if(KILN_PYTHON)
  include(cmake/KilnPython.cmake)
  if(NOT Python_EXECUTABLE)  # neither -DPython_EXECUTABLE=... nor chosen by an earlier configure
    string(REPLACE ":" ";" kiln_search_path "$ENV{PATH}")
    if(KILN_BUILD_TESTS)
      kiln_choose_python("${kiln_search_path}" "/usr/bin/python3;/usr/local/bin/python3" 1)
    else()
      kiln_choose_python("${kiln_search_path}" "/usr/bin/python3;/usr/local/bin/python3" 0)
    endif()
  endif()
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.6 CONFIG REQUIRED)
  set_target_properties(kiln_lib kiln_shaders PROPERTIES POSITION_INDEPENDENT_CODE ON)
  set(KILN_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/kiln)
  pybind11_add_module(kiln_python NO_EXTRAS python/_kiln.cpp)  # no LTO: the library is not built with it
  set_target_properties(kiln_python PROPERTIES OUTPUT_NAME _kiln LIBRARY_OUTPUT_DIRECTORY ${KILN_PYTHON_DIR})
  target_link_libraries(kiln_python PRIVATE kiln_lib kiln_warnings)
  configure_file(python/kiln/__init__.py ${KILN_PYTHON_DIR}/__init__.py COPYONLY)
  if(SKBUILD)  # a wheel (pyproject.toml): the package at its root, the OpenImageIO module inside it
    install(TARGETS kiln_python kiln_oiio LIBRARY DESTINATION kiln COMPONENT python)
    install(FILES python/kiln/__init__.py DESTINATION kiln COMPONENT python)
  else()
    install(TARGETS kiln_python LIBRARY DESTINATION ${KILN_PYTHON_INSTALL_DIR}/kiln COMPONENT python)
    install(FILES python/kiln/__init__.py DESTINATION ${KILN_PYTHON_INSTALL_DIR}/kiln COMPONENT python)
  endif()
endif()

# `kiln bench`: each baker's run time against its error, beside native implementations.
add_library(kiln_bench STATIC
  src/kiln/bench/noise_bench.cpp
  src/kiln/bench/bump_bench.cpp
  src/kiln/bench/envmap_bench.cpp
  src/kiln/bench/ibl_bench.cpp
  src/kiln/bench/rd_bench.cpp
  src/kiln/bench/preview_bench.cpp
  src/kiln/bench/native_peers.cpp
  src/kiln/bench/report.cpp)
# The native peers at full strength, whatever the build type (native_peers.h).
set_source_files_properties(src/kiln/bench/native_peers.cpp PROPERTIES COMPILE_OPTIONS "-O3")
target_include_directories(kiln_bench PRIVATE ${STB_INCLUDE_DIR})
# libnoise's Voronoi beside kiln's cellular noise, where it is installed (libnoise-dev).
find_library(LIBNOISE_LIBRARY noise)
find_path(LIBNOISE_INCLUDE_DIR libnoise/noise.h)
if(LIBNOISE_LIBRARY AND LIBNOISE_INCLUDE_DIR)
  target_compile_definitions(kiln_bench PRIVATE KILN_HAVE_LIBNOISE)
  target_link_libraries(kiln_bench PRIVATE ${LIBNOISE_LIBRARY})
endif()
target_link_libraries(kiln_bench PUBLIC kiln_lib PRIVATE kiln_warnings glm::glm)

add_executable(kiln
  cli/main.cpp
  cli/options.cpp
  cli/cmd_bake.cpp
  cli/cmd_check.cpp
  cli/cmd_devices.cpp
  cli/cmd_oneshot.cpp
  cli/cmd_bench.cpp
  cli/cmd_cache.cpp
  cli/cmd_verify.cpp
  cli/cmd_shell.cpp)
target_link_libraries(kiln PRIVATE kiln_lib kiln_bench kiln_warnings CLI11::CLI11)
install(TARGETS kiln RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The man page and the shell completions, generated by the built kiln from its own help text and
# schemas (kiln man, kiln completion), installed where man, bash-completion, zsh and fish look.
set(KILN_SHELL_DIR ${CMAKE_BINARY_DIR}/share)
set(KILN_SHELL_FILES ${KILN_SHELL_DIR}/kiln.1 ${KILN_SHELL_DIR}/kiln.bash ${KILN_SHELL_DIR}/_kiln
                     ${KILN_SHELL_DIR}/kiln.fish)
add_custom_command(
  OUTPUT ${KILN_SHELL_FILES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${KILN_SHELL_DIR}
  COMMAND kiln man > ${KILN_SHELL_DIR}/kiln.1
  COMMAND kiln completion bash > ${KILN_SHELL_DIR}/kiln.bash
  COMMAND kiln completion zsh > ${KILN_SHELL_DIR}/_kiln
  COMMAND kiln completion fish > ${KILN_SHELL_DIR}/kiln.fish
  DEPENDS kiln
  COMMENT "kiln man and kiln completion")
add_custom_target(kiln_shell_files ALL DEPENDS ${KILN_SHELL_FILES})
install(FILES ${KILN_SHELL_DIR}/kiln.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${KILN_SHELL_DIR}/kiln.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME kiln)
install(FILES ${KILN_SHELL_DIR}/_kiln DESTINATION ${CMAKE_INSTALL_DATADIR}/zsh/vendor-completions)
install(FILES ${KILN_SHELL_DIR}/kiln.fish DESTINATION ${CMAKE_INSTALL_DATADIR}/fish/vendor_completions.d)

# `cpack -G DEB` (from the build folder): a Debian package of the above, its library dependencies
# found by dpkg-shlibdeps (dpkg-dev), lavapipe recommended for machines without a GPU.
set(CPACK_PACKAGE_NAME kiln)
set(CPACK_PACKAGE_VENDOR "kiln")
set(CPACK_PACKAGE_CONTACT "kiln developers <kiln@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "texture baker: Vulkan compute kernels that write OpenEXR")
set(CPACK_PACKAGE_INSTALL_DIRECTORY /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION graphics)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# The Python module needs the Python it was built for, and numpy; the command line needs neither.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "mesa-vulkan-drivers")
if(KILN_PYTHON)
  set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "${CPACK_DEBIAN_PACKAGE_RECOMMENDS}, python3 (>= ${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}), python3 (<< ${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}.99), python3-numpy")
endif()
include(CPack)

if(KILN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# libFuzzer target for the job parser (clang only; configure the whole build with sanitizer flags,
# docs/HARDENING.md).
option(KILN_FUZZ "Build the libFuzzer target kiln_fuzz_job (needs clang)" OFF)
if(KILN_FUZZ)
  add_executable(kiln_fuzz_job tests/fuzz/fuzz_job.cpp)
  target_link_libraries(kiln_fuzz_job PRIVATE kiln_lib kiln_warnings)
  target_compile_options(kiln_fuzz_job PRIVATE -fsanitize=fuzzer)
  target_link_options(kiln_fuzz_job PRIVATE -fsanitize=fuzzer)
endif()
