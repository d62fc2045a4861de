cmake_minimum_required(VERSION 3.25)
project(vqm VERSION 0.1.0 DESCRIPTION "VQM transforms (translation, quaternion, scale matrix) on Vulkan compute" LANGUAGES CXX)

# Options default to ON only when vqm is the top-level project, so that a consumer using
# add_subdirectory() gets the library and nothing else.
option(VQM_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(VQM_BUILD_BENCH "Build the Google Benchmark suite" ${PROJECT_IS_TOP_LEVEL})
option(VQM_BUILD_GPU "Build the Vulkan runtime, shaders and the GPU jobs" ON)
option(VQM_BUILD_CLI "Build the vqm command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(VQM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VQM_WARNINGS_AS_ERRORS "Treat warnings in vqm's own code as errors" OFF)
option(VQM_BUILD_FUZZERS "Build the libFuzzer harnesses of tests/fuzz (clang; scripts/fuzz.sh)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(VqmLibrary)

find_package(glm CONFIG REQUIRED)
find_package(Threads REQUIRED)

# Warnings live on an interface target that vqm's own targets link PRIVATE, never on the tree.
add_library(vqm_warnings INTERFACE)
target_compile_options(vqm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
  $<$<BOOL:${VQM_WARNINGS_AS_ERRORS}>:-Werror>)

add_library(vqm_sanitizers INTERFACE)
if(VQM_SANITIZE)
  target_compile_options(vqm_sanitizers INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=all)
  target_link_options(vqm_sanitizers INTERFACE -fsanitize=address,undefined)
endif()
# Fuzzers: every vqm target gets libFuzzer's coverage instrumentation with ASan and UBSan; the
# harnesses themselves link -fsanitize=fuzzer (tests/fuzz/CMakeLists.txt).
if(VQM_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VQM_BUILD_FUZZERS needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  target_compile_options(vqm_sanitizers INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(vqm_sanitizers INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(vqm)
if(VQM_BUILD_GPU)
  add_subdirectory(shaders)
  add_subdirectory(host/gpu)
endif()
add_subdirectory(host/io)
add_subdirectory(host/gltf)
add_subdirectory(host/render)
if(VQM_BUILD_CLI)
  add_subdirectory(host/cli)
endif()
if(VQM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(VQM_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Package config so that find_package(vqm CONFIG) works after cmake --install.
include(CMakePackageConfigHelpers)
install(EXPORT vqmTargets NAMESPACE vqm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vqm)
configure_package_config_file(cmake/vqmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/vqmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vqm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vqmConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vqmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/vqmConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vqm)
