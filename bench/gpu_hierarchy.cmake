# GPU hierarchy benchmarks (bench_gpu_hierarchy.cpp): gpu::run of a LocalToModelJob by levels and by
# pointer jumping, timed by the device's timestamps (manual time), beside the CPU reference.
if(TARGET vqm_gpu)
  add_executable(vqm_bench_gpu_hierarchy ${CMAKE_CURRENT_LIST_DIR}/bench_gpu_hierarchy.cpp)
  target_link_libraries(vqm_bench_gpu_hierarchy PRIVATE vqm::gpu benchmark::benchmark vqm_warnings)
endif()
