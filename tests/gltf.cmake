# glTF models (vqm_gltf): the loader on tests/data's sample models and on broken models the tests
# write, sampling and posing against double 4x4 matrix code, skinning with the CPU reference
# (test_gltf, suites gltf_*); with Vulkan, poses and skinned vertices on the device against the
# CPU (test_gltf_gpu, suite gltf_gpu, on lavapipe in CI; it fails, never skips, without a device).
find_package(nlohmann_json REQUIRED)
vqm_add_test(test_gltf SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gltf.cpp
  LIBS vqm::gltf nlohmann_json::nlohmann_json PROPERTIES TIMEOUT 300)
# `vqm pose` and `vqm skin` in process (suites cli_pose, cli_skin; `ctest -R cli` selects them).
if(TARGET vqm_cli)
  vqm_add_test(test_cli_skin SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_cli_skin.cpp
    LIBS vqm_cli_commands vqm::gltf nlohmann_json::nlohmann_json PROPERTIES TIMEOUT 300)
  if(TARGET vqm_gpu)
    target_compile_definitions(test_cli_skin PRIVATE VQM_TEST_GPU=1)
  endif()
endif()
if(TARGET vqm_gpu)
  vqm_add_test(test_gltf_gpu SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_gltf_gpu.cpp LIBS vqm::gltf vqm::gpu
    PROPERTIES TIMEOUT 300 LABELS gpu)
endif()
