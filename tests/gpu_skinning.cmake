# The GPU skinning job (gpu::run of a SkinningJob, SkinnedMesh, skinInto) against the reference and
# the double 4x4 oracle, with the Khronos validation layer on (any message fails a test, and so
# does a missing device).
if(TARGET vqm_gpu)
  vqm_add_test(test_gpu_skinning SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gpu_skinning.cpp LIBS vqm::gpu
    PROPERTIES TIMEOUT 300 LABELS gpu)
endif()
