# The Vulkan runtime and the GPU jobs: vqm_gpu (vqm::gpu).
find_package(Vulkan REQUIRED)  # the headers; the loader itself is opened at run time by volk
find_path(VQM_VOLK_INCLUDE_DIR volk.h REQUIRED DOC "volk, the Vulkan meta-loader (Debian: libvulkan-volk-dev)")

vqm_library(vqm_gpu gpu vqm_gpu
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
# The public headers use Vulkan types (the compute helpers are for other jobs too).
target_link_libraries(vqm_gpu PUBLIC vqm::vqm Vulkan::Headers ${CMAKE_DL_LIBS}
  PRIVATE $<BUILD_INTERFACE:vqm_shaders>)
# `VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};` value-initialises every other
# member, the idiom of Vulkan C code; -Wextra would flag each one.
target_compile_options(vqm_gpu PRIVATE -Wno-missing-field-initializers)

install(DIRECTORY include/vqm/gpu DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vqm)
