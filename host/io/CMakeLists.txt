# vqm_io: streaming readers and writers of point files (PLY, XYZ text, raw .f32/.f64). No
# Vulkan, no transforms: the vqm command and tests (and fuzzers) link it.
add_library(vqm_io STATIC src/byte_stream.cpp src/point_file.cpp)
add_library(vqm::io ALIAS vqm_io)
target_include_directories(vqm_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vqm_io PUBLIC vqm::vqm vqm_sanitizers PRIVATE vqm_warnings)
