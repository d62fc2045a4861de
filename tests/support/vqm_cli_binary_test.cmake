# vqm_add_cli_binary_test(NAME SOURCES... [LIBS targets...] [PROPERTIES ...]): a test binary (as
# vqm_add_test) that starts the built vqm tool: it gets the tool's path as VQM_CLI_PATH, is built
# after it, and has VQM_TEST_GPU=1 when vqm is built with Vulkan (its GPU cases then fail, never
# skip, without a device). Included by the tests/*.cmake areas that need it.
include_guard(GLOBAL)

function(vqm_add_cli_binary_test name)
  vqm_add_test(${name} ${ARGN})
  target_compile_definitions(${name} PRIVATE VQM_CLI_PATH="$<TARGET_FILE:vqm_cli>")
  add_dependencies(${name} vqm_cli)
  if(TARGET vqm_gpu)
    target_compile_definitions(${name} PRIVATE VQM_TEST_GPU=1)
  endif()
endfunction()
