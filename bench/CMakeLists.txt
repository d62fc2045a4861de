# The developers' Google Benchmark suite. Each area owns one bench/<area>.cmake file.
find_package(benchmark REQUIRED)
file(GLOB vqm_bench_areas CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(area IN LISTS vqm_bench_areas)
  include(${area})
endforeach()
