# End-to-end file transform (bench_transform.cpp): `vqm transform` on a packed .f32 file in the
# page cache, run as the built vqm binary, beside read()+write() and copy_file_range copies of
# the same file in the same run. The GPU row only where the Vulkan engine is built.
# It runs the vqm binary, so it exists only when the CLI is built (VQM_BUILD_CLI).
if(NOT TARGET vqm_cli)
  return()
endif()
add_executable(vqm_bench_transform ${CMAKE_CURRENT_LIST_DIR}/bench_transform.cpp)
target_link_libraries(vqm_bench_transform PRIVATE benchmark::benchmark vqm_warnings)
add_dependencies(vqm_bench_transform vqm_cli)
target_compile_definitions(vqm_bench_transform PRIVATE VQM_CLI_PATH="$<TARGET_FILE:vqm_cli>")
if(VQM_BUILD_GPU AND TARGET vqm_gpu)
  target_compile_definitions(vqm_bench_transform PRIVATE VQM_BENCH_TRANSFORM_GPU=1)
endif()
