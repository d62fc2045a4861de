# The vqm command line: the option parser and the commands in process (test_cli), and the built
# binary end to end (test_cli_apply). Test suites are named cli_* (lower case) so that
# `ctest -R cli` selects them.
if(TARGET vqm_cli)
  vqm_add_test(test_cli SOURCES test_cli.cpp LIBS vqm_cli_commands PROPERTIES TIMEOUT 120)
  vqm_add_test(test_cli_apply SOURCES test_cli_apply.cpp PROPERTIES TIMEOUT 120)
  target_compile_definitions(test_cli_apply PRIVATE VQM_CLI_PATH="$<TARGET_FILE:vqm_cli>")
  add_dependencies(test_cli_apply vqm_cli)
endif()
