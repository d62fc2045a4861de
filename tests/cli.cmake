# The vqm command line: the option parser and the commands in process (test_cli), and the built
# binary end to end (test_cli_apply). Test suites are named cli_* (lower case) so that
# `ctest -R cli` selects them.
include(${CMAKE_CURRENT_LIST_DIR}/support/vqm_cli_binary_test.cmake)
if(TARGET vqm_cli)
  vqm_add_test(test_cli SOURCES test_cli.cpp LIBS vqm_cli_commands PROPERTIES TIMEOUT 120)
  vqm_add_cli_binary_test(test_cli_apply SOURCES test_cli_apply.cpp PROPERTIES TIMEOUT 120)
endif()
# --device, --verify and `vqm devices` in process; with Vulkan, on this machine's lavapipe with
# the validation layer on (the GPU cases fail, not skip, without lavapipe).
if(TARGET vqm_cli)
  vqm_add_test(test_cli_device SOURCES test_cli_device.cpp LIBS vqm_cli_commands PROPERTIES TIMEOUT 300)
endif()
# Golden files (tests/golden): every help text, --version, deterministic runs and bad usages,
# byte for byte, in process. VQM_GOLDEN_UPDATE=1 rewrites the files and fails (see the test).
if(TARGET vqm_cli)
  vqm_add_test(test_cli_golden SOURCES test_cli_golden.cpp LIBS vqm_cli_commands PROPERTIES TIMEOUT 120)
endif()
