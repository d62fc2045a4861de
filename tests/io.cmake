# Point files: the vqm_io readers and writers in process (test_io_ply, test_io_xyz, test_io_las, test_io_pcd: suites io_*),
# and `vqm transform` end to end on the built binary (test_cli_transform: suite cli_transform),
# on the CPU paths and, where vqm is built with Vulkan, on lavapipe (those cases fail, never
# skip, without a device). `ctest -R 'io|transform'` selects them.
vqm_add_test(test_io_ply SOURCES test_io_ply.cpp LIBS vqm::io PROPERTIES TIMEOUT 120)
vqm_add_test(test_io_xyz SOURCES test_io_xyz.cpp LIBS vqm::io PROPERTIES TIMEOUT 120)
# LAS and PCD: generated files of every version, format and encoding, and the real samples in
# tests/data, checked also by python3 tests/data/validate/{las,pcd}check.py.
vqm_add_test(test_io_las SOURCES test_io_las.cpp LIBS vqm::io PROPERTIES TIMEOUT 300)
vqm_add_test(test_io_pcd SOURCES test_io_pcd.cpp LIBS vqm::io PROPERTIES TIMEOUT 300)
include(${CMAKE_CURRENT_LIST_DIR}/support/vqm_cli_binary_test.cmake)
if(TARGET vqm_cli)
  vqm_add_cli_binary_test(test_cli_transform SOURCES test_cli_transform.cpp LIBS vqm::io
    PROPERTIES TIMEOUT 300)
endif()
