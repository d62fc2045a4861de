# GPU benchmarks (bench_gpu.cpp): the point transform and the hierarchy on the Vulkan device
# found, beside memcpy rows in the same binary; kernel rows timed by timestamp queries.
# bench/gpu-check.sh builds and runs them (and the GPU tests) on a machine with a real GPU.
if(TARGET vqm_gpu)
  add_executable(vqm_bench_gpu ${CMAKE_CURRENT_LIST_DIR}/bench_gpu.cpp)
  target_link_libraries(vqm_bench_gpu PRIVATE vqm::gpu benchmark::benchmark Threads::Threads
    vqm_warnings)
  # The hierarchy rows need the GPU LocalToModelJob: only when vqm_gpu builds it.
  get_target_property(vqm_gpu_sources vqm_gpu SOURCES)
  list(FILTER vqm_gpu_sources INCLUDE REGEX "local_to_model\\.cpp$")
  if(vqm_gpu_sources)
    target_compile_definitions(vqm_bench_gpu PRIVATE VQM_BENCH_HAVE_GPU_HIERARCHY=1)
  endif()
endif()
