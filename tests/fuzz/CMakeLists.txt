# Fuzz harnesses (tests/fuzz/fuzz_*.cpp), each an LLVMFuzzerTestOneInput() over one reader or
# parser with a seed corpus in tests/fuzz/corpus/<name>/.
#
# vqm_add_fuzzer(NAME SOURCES ... [LIBS ...])
#   -DVQM_BUILD_FUZZERS=ON with clang (scripts/fuzz.sh): a libFuzzer binary, linked with
#   -fsanitize=fuzzer,address,undefined (the libraries it links are instrumented through
#   vqm_sanitizers), part of the target vqm_fuzzers.
#   Otherwise: the harness with replay_main.cpp, registered as the ctest test fuzz_replay_NAME
#   that runs it over every file of its corpus, so that the seeds and every input that ever
#   crashed it are regression tests of the normal suite (and of scripts/sanitize.sh).
if(NOT TARGET vqm_fuzzers)
  add_custom_target(vqm_fuzzers)
endif()

function(vqm_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(VQM_BUILD_FUZZERS)
    add_executable(${name} ${ARG_SOURCES})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    add_dependencies(vqm_fuzzers ${name})
  else()
    add_executable(${name} ${ARG_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
    add_test(NAME fuzz_replay_${name} COMMAND ${name} ${corpus})
    set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 300 LABELS fuzz
      ENVIRONMENT "VQM_VALIDATION=1")
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} vqm_warnings vqm_sanitizers)
endfunction()

vqm_add_fuzzer(fuzz_ply SOURCES fuzz_ply.cpp LIBS vqm::io)
vqm_add_fuzzer(fuzz_xyz SOURCES fuzz_xyz.cpp LIBS vqm::io)
vqm_add_fuzzer(fuzz_raw SOURCES fuzz_raw.cpp LIBS vqm::io)
vqm_add_fuzzer(fuzz_hierarchy SOURCES fuzz_hierarchy.cpp LIBS vqm::vqm)
if(TARGET vqm_cli_options)
  vqm_add_fuzzer(fuzz_transform_options SOURCES fuzz_transform_options.cpp LIBS vqm_cli_options)
endif()
vqm_add_fuzzer(fuzz_las SOURCES fuzz_las.cpp LIBS vqm::io)
vqm_add_fuzzer(fuzz_pcd SOURCES fuzz_pcd.cpp LIBS vqm::io)
if(TARGET vqm_gltf)
  vqm_add_fuzzer(fuzz_gltf SOURCES fuzz_gltf.cpp LIBS vqm::gltf)
endif()
