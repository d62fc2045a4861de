# The GPU hierarchy job (vqm::gpu::run of a LocalToModelJob) against job.run() and a double matrix
# chain, on the Vulkan device found (Mesa lavapipe in CI) with the Khronos validation layer on:
# any validation message fails a test, and so does a missing device (never a skip).
if(TARGET vqm_gpu)
  vqm_add_test(test_gpu_hierarchy SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gpu_hierarchy.cpp LIBS vqm::gpu
    PROPERTIES TIMEOUT 300 LABELS gpu)
endif()
