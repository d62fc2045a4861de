# vqm_gltf: glTF 2.0 models (tinygltf, Debian libtinygltf-dev) read into a plain data model,
# animation sampling and posing on the CPU and, with Vulkan, on the device. No files are written.
find_package(TinyGLTF CONFIG REQUIRED)  # Debian's shared build (libtinygltf2d), nlohmann-json inside
add_library(vqm_gltf STATIC src/model.cpp src/pose.cpp)
add_library(vqm::gltf ALIAS vqm_gltf)
target_include_directories(vqm_gltf PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vqm_gltf PUBLIC vqm::vqm vqm_sanitizers PRIVATE TinyGLTF::TinyGLTF vqm_warnings)
if(TARGET vqm_gpu)
  target_sources(vqm_gltf PRIVATE src/gpu_pose.cpp)
  target_link_libraries(vqm_gltf PUBLIC vqm::gpu)
  target_compile_definitions(vqm_gltf PUBLIC VQM_GLTF_GPU=1)
else()
  target_compile_definitions(vqm_gltf PUBLIC VQM_GLTF_GPU=0)
endif()
