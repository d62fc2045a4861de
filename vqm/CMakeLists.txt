add_library(vqm_core
  src/result.cpp
  src/hierarchy.cpp
  src/jobs.cpp
  src/skinning.cpp
  src/std430.cpp
  src/native.cpp
  src/native_pool.cpp
  src/native_portable.cpp
  src/native_avx2.cpp
  src/native_avx512.cpp)
add_library(vqm::vqm ALIAS vqm_core)
set_target_properties(vqm_core PROPERTIES EXPORT_NAME vqm OUTPUT_NAME vqm POSITION_INDEPENDENT_CODE ON)
target_compile_features(vqm_core PUBLIC cxx_std_20)
target_include_directories(vqm_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# GLM's configuration is pinned once, here, for vqm and everything that links it: members are
# value-initialised (no garbage default quaternions) and the memory order stays GLM's default.
target_compile_definitions(vqm_core PUBLIC GLM_FORCE_CTOR_INIT GLM_FORCE_SILENT_WARNINGS)
target_link_libraries(vqm_core PUBLIC glm::glm Threads::Threads PRIVATE $<BUILD_INTERFACE:vqm_warnings>
  $<BUILD_INTERFACE:vqm_sanitizers>)

install(TARGETS vqm_core EXPORT vqmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/vqm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
