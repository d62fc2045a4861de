# CPU benchmarks (bench_cpu.cpp): memcpy / STREAM copy rooflines, the reference and native jobs
# on every path, GLM and Eigen loops, and the hierarchy. Built for the baseline target like the
# library itself: the native path picks its instruction set at run time.
find_package(Eigen3 3.3 CONFIG QUIET)
add_executable(vqm_bench_cpu ${CMAKE_CURRENT_LIST_DIR}/bench_cpu.cpp)
target_link_libraries(vqm_bench_cpu PRIVATE vqm::vqm benchmark::benchmark vqm_warnings)
if(TARGET Eigen3::Eigen)
  target_link_libraries(vqm_bench_cpu PRIVATE Eigen3::Eigen)
  target_compile_definitions(vqm_bench_cpu PRIVATE VQM_BENCH_HAVE_EIGEN=1)
else()
  message(STATUS "vqm bench: Eigen 3 not found, the Eigen rows are left out")
endif()
# PCL's transformPointCloud beside the other peers, where libpcl-dev is installed (not part of
# scripts/setup.sh: CI stays lean, and the suite builds without it).
find_package(PCL 1.10 QUIET COMPONENTS common)
if(PCL_FOUND)
  target_sources(vqm_bench_cpu PRIVATE ${CMAKE_CURRENT_LIST_DIR}/bench_pcl.cpp)
  target_include_directories(vqm_bench_cpu SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(vqm_bench_cpu PRIVATE ${PCL_COMMON_LIBRARIES})
  target_compile_definitions(vqm_bench_cpu PRIVATE VQM_BENCH_HAVE_PCL=1)
  message(STATUS "vqm bench: PCL ${PCL_VERSION} found, the PCL rows are in vqm_bench_cpu")
else()
  message(STATUS "vqm bench: PCL not found (libpcl-dev), the PCL rows are left out")
endif()
