# `vqm render` end to end: the built binary on the Vulkan device (lavapipe in CI) under the
# validation layer (VQM_VALIDATION=1: any message is exit 1), its PNG read back with
# vqm::render::readPng, the --frames summary line, and bad inputs that leave no file. The cases
# fail, never skip, without a Vulkan device.
include(${CMAKE_CURRENT_LIST_DIR}/support/vqm_cli_binary_test.cmake)
if(TARGET vqm_cli AND TARGET vqm_render)
  vqm_add_cli_binary_test(test_cli_render SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_cli_render.cpp
    LIBS vqm::render PROPERTIES TIMEOUT 300 LABELS gpu)
endif()
