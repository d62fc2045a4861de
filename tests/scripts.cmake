# The project's check scripts on fixtures: scripts/function-lengths.sh (the function-length limit
# of docs/STYLE.md) on functions of known length. `ctest -R scripts` selects them.
add_test(NAME scripts_function_lengths
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/function_lengths_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(scripts_function_lengths PROPERTIES TIMEOUT 60)
