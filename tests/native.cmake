# The native CPU path (vqm/native.hpp) against the reference jobs, on every path this CPU runs.
vqm_add_test(test_native SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_native.cpp)
