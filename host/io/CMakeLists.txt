# vqm_io: streaming readers and writers of point files (PLY, XYZ text, raw .f32/.f64, LAS, PCD).
# No Vulkan, no transforms: the vqm command and tests (and fuzzers) link it. PCD's
# binary_compressed is LZF by liblzf (Debian liblzf-dev, scripts/setup.sh).
find_package(liblzf CONFIG REQUIRED)
add_library(vqm_io STATIC src/byte_stream.cpp src/point_file.cpp src/ply.cpp src/xyz.cpp src/raw.cpp
  src/las.cpp src/pcd.cpp)
add_library(vqm::io ALIAS vqm_io)
target_include_directories(vqm_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vqm_io PUBLIC vqm::vqm vqm_sanitizers PRIVATE vqm_warnings liblzf::liblzf)
# A LAS output under a transform (offset fitting, the summary's notes), kept apart from the
# readers and writers.
target_sources(vqm_io PRIVATE src/las_transform.cpp)
