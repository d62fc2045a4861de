# cmake -DMODE=install|subdir -DVQM_SOURCE_DIR=.. -DVQM_BINARY_DIR=.. -DWORK=.. -P run_consumer.cmake
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()

if(MODE STREQUAL "install")
  run(${CMAKE_COMMAND} --install ${VQM_BINARY_DIR} --prefix ${WORK}/prefix)
  run(${CMAKE_COMMAND} -S ${VQM_SOURCE_DIR}/tests/consumer -B ${WORK}/build
      -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_BUILD_TYPE=Release)
else()
  run(${CMAKE_COMMAND} -S ${VQM_SOURCE_DIR}/tests/consumer -B ${WORK}/build
      -DVQM_CONSUMER_SUBDIR=ON -DVQM_SOURCE=${VQM_SOURCE_DIR} -DCMAKE_BUILD_TYPE=Release)
endif()
run(${CMAKE_COMMAND} --build ${WORK}/build -j2)
run(${WORK}/build/consumer)
