vqm_library(vqm_core vqm vqm
  src/result.cpp
  src/hierarchy.cpp
  src/jobs.cpp
  src/blending.cpp
  src/skinning.cpp
  src/std430.cpp
  src/native.cpp
  src/native_pool.cpp
  src/native_portable.cpp
  src/native_avx2.cpp
  src/native_avx512.cpp)
# GLM's configuration is pinned once, here, for vqm and everything that links it: members are
# value-initialised (no garbage default quaternions) and the memory order stays GLM's default.
target_compile_definitions(vqm_core PUBLIC GLM_FORCE_CTOR_INIT GLM_FORCE_SILENT_WARNINGS)
target_link_libraries(vqm_core PUBLIC glm::glm Threads::Threads)
install(DIRECTORY include/vqm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
