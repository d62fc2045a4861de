# Fault tests (test_faults: suites faults, faults_gpu): a device out of memory (the
# VQM_TEST_FAIL_DEVICE_ALLOCATION hook of host/gpu/src/buffer.cpp), no Vulkan driver or loader, a full
# disk, SIGKILL mid-transform, and inputs at the limits, on the built vqm binary and in process.
# `ctest -R faults` selects them.
if(TARGET vqm_cli)
  set(vqm_faults_libs vqm_cli_commands vqm::io)
  if(TARGET vqm_gltf)
    list(APPEND vqm_faults_libs vqm::gltf)
  endif()
  vqm_add_test(test_faults SOURCES test_faults.cpp LIBS ${vqm_faults_libs} PROPERTIES TIMEOUT 300)
  target_compile_definitions(test_faults PRIVATE VQM_CLI_PATH="$<TARGET_FILE:vqm_cli>"
    VQM_TEST_GLTF=$<BOOL:$<TARGET_EXISTS:vqm_gltf>>)
  add_dependencies(test_faults vqm_cli)
  if(TARGET vqm_gpu)
    target_compile_definitions(test_faults PRIVATE VQM_TEST_GPU=1)
  endif()
endif()
