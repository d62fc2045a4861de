# A downstream project, built by the consumer tests in two ways: against an installed vqm
# (find_package) and with vqm's sources added as a subdirectory.
cmake_minimum_required(VERSION 3.25)
project(vqm_consumer LANGUAGES CXX)

option(VQM_CONSUMER_SUBDIR "Use add_subdirectory(VQM_SOURCE) instead of find_package" OFF)
if(VQM_CONSUMER_SUBDIR)
  add_subdirectory(${VQM_SOURCE} vqm)
else()
  find_package(vqm CONFIG REQUIRED)
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE vqm::vqm)
