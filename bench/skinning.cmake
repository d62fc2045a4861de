# Skinning benchmarks (bench_skinning.cpp): 1,000 CesiumMan instances skinned on the device
# (timestamps, manual time) beside a CPU 4x4-matrix LBS loop and the CPU reference, one binary.
if(TARGET vqm_gpu AND TARGET vqm_gltf)
  add_executable(vqm_bench_skinning ${CMAKE_CURRENT_LIST_DIR}/bench_skinning.cpp)
  target_link_libraries(vqm_bench_skinning PRIVATE vqm::gpu vqm::gltf benchmark::benchmark vqm_warnings)
  target_compile_definitions(vqm_bench_skinning PRIVATE VQM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
