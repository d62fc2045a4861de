# vqm_library(<target> <export name> <output name> <source>...): one of vqm's installed libraries.
# It is vqm::<export name> to its users, C++20, position-independent, has its public headers in
# include/ beside the calling CMakeLists.txt, builds with the project's warnings and sanitizers,
# and installs into the vqmTargets export. The caller adds its own dependencies and headers.
function(vqm_library target export_name output_name)
  add_library(${target} ${ARGN})
  add_library(vqm::${export_name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name} OUTPUT_NAME ${output_name}
    POSITION_INDEPENDENT_CODE ON)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:vqm_warnings>
    $<BUILD_INTERFACE:vqm_sanitizers>)
  install(TARGETS ${target} EXPORT vqmTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()
