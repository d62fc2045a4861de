# Big-endian PLY against an independent packer and unpacker (tests/ply_big_endian.py, Python's
# struct): `vqm transform` reads what Python packed and Python unpacks what vqm wrote, so a reader
# and a writer wrong in the same way cannot pass (test io_ply.BigEndianAgainstPythonStruct).
if(TARGET vqm_cli)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME io_ply.BigEndianAgainstPythonStruct
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_LIST_DIR}/ply_big_endian.py
            $<TARGET_FILE:vqm_cli> ${CMAKE_CURRENT_BINARY_DIR}/ply_big_endian)
  set_tests_properties(io_ply.BigEndianAgainstPythonStruct PROPERTIES TIMEOUT 120)
endif()
