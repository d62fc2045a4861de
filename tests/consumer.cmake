# The library is usable by find_package(vqm CONFIG) after cmake --install, and by add_subdirectory.
foreach(mode install subdir)
  add_test(NAME consumer.${mode}
    COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DVQM_SOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DVQM_BINARY_DIR=${PROJECT_BINARY_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer-${mode}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
  set_tests_properties(consumer.${mode} PROPERTIES TIMEOUT 600 LABELS consumer)
endforeach()
