# The vqm command-line tool.
#
#   vqm_cli_options   the transform options every command shares (no main(), no I/O): for
#                     commands, tests and fuzzers
#   vqm_cli_commands  the commands (vqm apply), the point text reader/writer and the PointEngine
#                     seam where a --device choice plugs in
#   vqm_cli           the executable `vqm`

add_library(vqm_cli_options STATIC transform_options.cpp)
target_include_directories(vqm_cli_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vqm_cli_options PUBLIC vqm::vqm vqm_sanitizers PRIVATE vqm_warnings)

add_library(vqm_cli_commands STATIC apply.cpp point_text.cpp help.cpp)
target_link_libraries(vqm_cli_commands PUBLIC vqm_cli_options PRIVATE vqm_warnings)
target_compile_definitions(vqm_cli_commands PRIVATE VQM_VERSION="${PROJECT_VERSION}")

add_executable(vqm_cli main.cpp)
set_target_properties(vqm_cli PROPERTIES OUTPUT_NAME vqm)
target_link_libraries(vqm_cli PRIVATE vqm_cli_commands vqm_warnings vqm_sanitizers)

install(TARGETS vqm_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
