# vqm as a renderer's back end: a context adopted from the test's own instance and device, jobs
# recorded into the test's own command buffers, frames in flight, refusals of the caller's
# objects; validation and synchronization validation on (any message fails a test).
if(TARGET vqm_gpu)
  vqm_add_test(test_gpu_backend SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gpu_backend.cpp
    LIBS vqm::gpu ${CMAKE_DL_LIBS} PROPERTIES TIMEOUT 300 LABELS gpu)
endif()
if(TARGET test_gpu_backend)
  # Vulkan C structs value-initialised from their sType, as in host/gpu (host/gpu/CMakeLists.txt).
  target_compile_options(test_gpu_backend PRIVATE -Wno-missing-field-initializers)
endif()
