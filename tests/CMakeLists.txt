find_package(GTest REQUIRED)
include(GoogleTest)

# What the test binaries share (support/test_support.h).
add_library(kiln_test_support INTERFACE)
target_include_directories(kiln_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kiln_test_support INTERFACE kiln_lib kiln_warnings)

# Unit tests: no device needed.
add_executable(kiln_unit_tests
  unit/test_schema.cpp
  unit/test_job.cpp
  unit/test_noise_host.cpp
  unit/test_plan.cpp
  unit/test_fuzz_corpus.cpp
  unit/test_hash.cpp
  unit/test_cache_protocol.cpp
  unit/test_exr_channels.cpp
  unit/test_openexr_images.cpp
  unit/test_output_log.cpp
  unit/test_spirv.cpp
  unit/test_parallel.cpp
  unit/test_settings_keys.cpp)
# OpenEXR directly: the luminance-chroma file kiln's own writer never makes, and the reference reads of
# the OpenEXR project's test images.
target_link_libraries(kiln_unit_tests PRIVATE kiln_test_support GTest::gtest_main OpenEXR::OpenEXR)
target_compile_definitions(kiln_unit_tests PRIVATE KILN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(kiln_unit_tests DISCOVERY_TIMEOUT 60)

# Bakers on the device (lavapipe in CI), against independent references, validation layer on.
add_executable(kiln_gpu_tests
  gpu/gpu_environment.cpp
  gpu/perlin_reference.cpp
  gpu/test_noise.cpp
  gpu/test_noise_more.cpp
  gpu/test_bake.cpp
  gpu/test_bump.cpp
  gpu/test_envmap.cpp
  gpu/test_ibl.cpp
  gpu/test_rd.cpp
  gpu/test_preview.cpp
  gpu/test_limits.cpp
  gpu/test_plans.cpp)
# OpenEXR's own ImfEnvmap functions are a reference for the openexr convention.
target_link_libraries(kiln_gpu_tests PRIVATE kiln_test_support GTest::gtest OpenEXR::OpenEXR)
target_compile_definitions(kiln_gpu_tests PRIVATE KILN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")  # samples/courtyard.exr
gtest_discover_tests(kiln_gpu_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "KILN_VALIDATION=1")

# The kiln binary: arguments, exit codes, messages, and what is (not) written.
add_executable(kiln_cli_tests cli/test_cli.cpp cli/test_scenes.cpp cli/test_cache.cpp cli/test_trust.cpp
  cli/test_openexr_images.cpp cli/test_input_selection.cpp)
# OpenEXR directly, to write the multi-part and multi-view inputs kiln's writer never makes.
target_link_libraries(kiln_cli_tests PRIVATE kiln_test_support GTest::gtest_main OpenEXR::OpenEXR)
target_compile_definitions(kiln_cli_tests PRIVATE
  KILN_BINARY="$<TARGET_FILE:kiln>"
  KILN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(kiln_cli_tests kiln)
gtest_discover_tests(kiln_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "KILN_VALIDATION=1")

# The Python module (pytest): against the kiln binary and numpy references, validation layer on.
# Python's test tools are python3-pytest and python3-numpy; where the interpreter lacks them the
# suite is reported skipped, with the reason (python/run_pytest.py exits 77), not left out.
if(KILN_PYTHON)
  add_test(NAME python.pytest
           COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/run_pytest.py -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.pytest PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;KILN_EXE=$<TARGET_FILE:kiln>;KILN_VALIDATION=1;PYTHONDONTWRITEBYTECODE=1")
  # Which interpreter configure chooses where the first python3 on the PATH lacks numpy (a pyenv's).
  add_test(NAME cmake.PythonChoice
           COMMAND ${CMAKE_COMMAND} -DGOOD=${Python_EXECUTABLE} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DSCRATCH=${CMAKE_CURRENT_BINARY_DIR}/python_choice -P
                   ${CMAKE_CURRENT_SOURCE_DIR}/cmake/python_choice.cmake)
  set_tests_properties(cmake.PythonChoice PROPERTIES
    PASS_REGULAR_EXPRESSION "python choice: all cases as expected"
    SKIP_REGULAR_EXPRESSION "SKIP: "
    FAIL_REGULAR_EXPRESSION "CMake Error")
  kiln_python_lacks(${Python_EXECUTABLE} 1 kiln_python_lacks_now)
  if(kiln_python_lacks_now)
    message(WARNING "${Python_EXECUTABLE} lacks ${kiln_python_lacks_now}: ctest reports python.pytest skipped")
  endif()
endif()
