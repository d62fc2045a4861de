# The vqm command-line tool.
#
#   vqm_cli_options   the option parser and --help formatter (option_table), the options every
#                     command shares, --device and the transform chain (no main(), no I/O, no
#                     Vulkan): for commands, tests and fuzzers
#   vqm_cli_commands  the command table (command_table.cpp) and one file per command (apply,
#                     transform, devices, bench, pose, skin, render), the point text reader/writer, the
#                     PointEngine seam and its engines: the CPU reference, the native CPU path
#                     and, with VQM_BUILD_GPU=ON, the Vulkan engine
#   vqm_cli           the executable `vqm`

add_library(vqm_cli_options STATIC option_table.cpp transform_options.cpp device_option.cpp)
target_include_directories(vqm_cli_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vqm_cli_options PUBLIC vqm::vqm vqm_sanitizers PRIVATE vqm_warnings)

add_library(vqm_cli_commands STATIC command_table.cpp output.cpp apply.cpp point_text.cpp
  reference_engine.cpp engines.cpp devices.cpp native_engine.cpp transform.cpp bench_command.cpp pose.cpp
  skin.cpp render.cpp)
find_package(nlohmann_json REQUIRED)
target_link_libraries(vqm_cli_commands PUBLIC vqm_cli_options vqm::io vqm::gltf Threads::Threads PRIVATE vqm_warnings
  nlohmann_json::nlohmann_json)
target_compile_definitions(vqm_cli_commands PRIVATE VQM_VERSION="${PROJECT_VERSION}")
if(TARGET vqm_gpu)
  # vqm bench's device copy roofline comes from bench/ (no raw Vulkan buffers in the CLI).
  target_sources(vqm_cli_commands PRIVATE gpu_engine.cpp ${PROJECT_SOURCE_DIR}/bench/device_copy.cpp)
  target_include_directories(vqm_cli_commands PRIVATE ${PROJECT_SOURCE_DIR}/bench)
  target_link_libraries(vqm_cli_commands PUBLIC vqm::gpu)
  target_compile_definitions(vqm_cli_commands PUBLIC VQM_CLI_GPU=1)
else()
  target_compile_definitions(vqm_cli_commands PUBLIC VQM_CLI_GPU=0)
endif()
# vqm render draws through host/render (built with VQM_BUILD_RENDER); without it the command
# says so and fails.
if(TARGET vqm_render)
  target_link_libraries(vqm_cli_commands PUBLIC vqm::render)
  target_compile_definitions(vqm_cli_commands PRIVATE VQM_CLI_RENDER=1)
else()
  target_compile_definitions(vqm_cli_commands PRIVATE VQM_CLI_RENDER=0)
endif()

add_executable(vqm_cli main.cpp)
set_target_properties(vqm_cli PROPERTIES OUTPUT_NAME vqm)
target_link_libraries(vqm_cli PRIVATE vqm_cli_commands vqm_warnings vqm_sanitizers)

install(TARGETS vqm_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
