# The Vulkan runtime and the GPU jobs: vqm_gpu (vqm::gpu).
find_package(Vulkan REQUIRED)  # the headers; the loader itself is opened at run time by volk
find_path(VQM_VOLK_INCLUDE_DIR volk.h REQUIRED DOC "volk, the Vulkan meta-loader (Debian: libvulkan-volk-dev)")

add_library(vqm_gpu
  src/vk.cpp
  src/volk.cpp
  src/context.cpp
  src/pipeline_cache.cpp
  src/buffer.cpp
  src/compute.cpp
  src/shaders.cpp
  src/transform_points.cpp
  src/transform_points_record.cpp
  src/local_to_model.cpp
  src/local_to_model_record.cpp
  src/skinning.cpp)
add_library(vqm::gpu ALIAS vqm_gpu)
set_target_properties(vqm_gpu PROPERTIES EXPORT_NAME gpu OUTPUT_NAME vqm_gpu POSITION_INDEPENDENT_CODE ON)
target_compile_features(vqm_gpu PUBLIC cxx_std_20)
target_include_directories(vqm_gpu PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The public headers use Vulkan types (the compute helpers are for other jobs too).
target_link_libraries(vqm_gpu PUBLIC vqm::vqm Vulkan::Headers ${CMAKE_DL_LIBS}
  PRIVATE $<BUILD_INTERFACE:vqm_shaders> $<BUILD_INTERFACE:vqm_warnings> $<BUILD_INTERFACE:vqm_sanitizers>)
# `VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};` value-initialises every other
# member, the idiom of Vulkan C code; -Wextra would flag each one.
target_compile_options(vqm_gpu PRIVATE -Wno-missing-field-initializers)

install(TARGETS vqm_gpu EXPORT vqmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/vqm/gpu DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vqm)
