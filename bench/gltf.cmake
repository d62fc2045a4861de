# Posing glTF skeletons (bench_gltf_pose.cpp): 10,000 CesiumMan instances, sampling, the
# hierarchy on the device and on the CPU, and poseNodesGpu end to end.
if(TARGET vqm_gpu AND TARGET vqm_gltf)
  add_executable(vqm_bench_gltf_pose ${CMAKE_CURRENT_LIST_DIR}/bench_gltf_pose.cpp)
  target_link_libraries(vqm_bench_gltf_pose PRIVATE vqm::gpu vqm::gltf benchmark::benchmark vqm_warnings)
  target_compile_definitions(vqm_bench_gltf_pose PRIVATE VQM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
