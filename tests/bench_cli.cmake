# `vqm bench` end to end: the built binary on every device (lavapipe under the validation layer
# with Vulkan) at a tiny size, its JSON checked for the fields (speed is never asserted), and
# bad options exiting 2.
include(${CMAKE_CURRENT_LIST_DIR}/support/vqm_cli_binary_test.cmake)
if(TARGET vqm_cli)
  find_package(nlohmann_json REQUIRED)
  vqm_add_cli_binary_test(test_cli_bench SOURCES test_cli_bench.cpp LIBS nlohmann_json::nlohmann_json
    PROPERTIES TIMEOUT 300)
endif()
# bench/chart.py (run by its #!/usr/bin/python3, which needs python3-matplotlib) on the JSON of
# `vqm bench` and, with the benchmark suite, of a short vqm_bench_cpu run.
if(TARGET vqm_cli)
  vqm_add_cli_binary_test(test_bench_chart SOURCES test_bench_chart.cpp
    LIBS nlohmann_json::nlohmann_json PROPERTIES TIMEOUT 300)
  if(VQM_BUILD_BENCH)
    target_compile_definitions(test_bench_chart PRIVATE
      VQM_BENCH_CPU_PATH="$<TARGET_FILE:vqm_bench_cpu>")
    add_dependencies(test_bench_chart vqm_bench_cpu)
  endif()
endif()
