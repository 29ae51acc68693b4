# A consumer of the fivebar package, built both ways by embedded/ci.sh:
#   -DFIVEBAR_SOURCE_DIR=<repo>   add_subdirectory (in-tree)
#   -DCMAKE_PREFIX_PATH=<prefix>  find_package (installed)
cmake_minimum_required(VERSION 3.16)
project(fivebar_consumer LANGUAGES C)

if(FIVEBAR_SOURCE_DIR)
  add_subdirectory("${FIVEBAR_SOURCE_DIR}" fivebar)
else()
  find_package(fivebar 0.2 REQUIRED)
endif()

add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE fivebar::fivebar)
