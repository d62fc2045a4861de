# The core library's suite: one test program per module of vqm/include/vqm.
vqm_add_test(test_vqm SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_vqm.cpp)
vqm_add_test(test_paper SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_paper.cpp)
vqm_add_test(test_hierarchy SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_hierarchy.cpp)
vqm_add_test(test_jobs SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_jobs.cpp)
vqm_add_test(test_blending SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_blending.cpp)
vqm_add_test(test_std430 SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_std430.cpp)
