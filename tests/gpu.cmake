# The Vulkan runtime and the GPU jobs, checked against the CPU reference on the Vulkan device
# found (Mesa lavapipe in CI), with the Khronos validation layer on: any validation message fails
# a test, and so does a missing device (they never skip). Suites are named gpu_* so that
# `ctest -R gpu` selects them.
if(TARGET vqm_gpu)
  vqm_add_test(test_gpu_context SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gpu_context.cpp LIBS vqm::gpu
    PROPERTIES TIMEOUT 120 LABELS gpu)
  vqm_add_test(test_gpu_transform SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gpu_transform.cpp LIBS vqm::gpu
    PROPERTIES TIMEOUT 300 LABELS gpu)
endif()
