# The GoogleTest suite. Each area owns one tests/<area>.cmake file that calls vqm_add_test();
# every test case becomes its own ctest test through gtest_discover_tests.
find_package(GTest REQUIRED)
include(GoogleTest)

# Shared helpers (tolerances, random generators) for every test binary.
add_library(vqm_test_support INTERFACE)
target_include_directories(vqm_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(vqm_test_support INTERFACE GTest::gtest GTest::gtest_main vqm_warnings vqm_sanitizers)

# vqm_add_test(NAME SOURCES... [LIBS targets...] [PROPERTIES ...])
function(vqm_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE vqm::vqm vqm_test_support ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    VQM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" VQM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # VQM_VALIDATION=1: every vqm process a test starts runs Vulkan under the Khronos validation
  # layer and fails on any message (in-process GPU tests turn validation on themselves).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "VQM_VALIDATION=1" ${ARG_PROPERTIES})
endfunction()

file(GLOB vqm_test_areas CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(area IN LISTS vqm_test_areas)
  include(${area})
endforeach()

# Fuzz harnesses: libFuzzer binaries under VQM_BUILD_FUZZERS, otherwise corpus replay tests.
add_subdirectory(fuzz)
