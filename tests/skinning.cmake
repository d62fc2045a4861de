# The CPU skinning reference (vqm/skinning.hpp) against double 4x4 matrices from the glTF formulas.
vqm_add_test(test_skinning SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_skinning.cpp)
