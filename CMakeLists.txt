# The repository's top as a CMake project: the default mechanism, the
# five-bar, whose package lives in generated/fivebar/ (every mechanism's
# folder generated/<p>/ builds on its own the same way).
#
#   add_subdirectory(path/to/hmgen)            # or path/to/hmgen/generated/fivebar
#   target_link_libraries(app PRIVATE fivebar::fivebar)
#
#   cmake -S . -B build-cmake && cmake --build build-cmake && cmake --install build-cmake --prefix /opt/fivebar
#   find_package(fivebar 0.2 REQUIRED)         # installed (CMAKE_PREFIX_PATH=/opt/fivebar)
cmake_minimum_required(VERSION 3.16)
project(hmgen_fivebar LANGUAGES C)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  # as the top project: Release unless asked otherwise, and install the package
  get_property(_multi GLOBAL PROPERTY GENERATOR_IS_MULTI_CONFIG)
  if(NOT _multi AND NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type (default Release)" FORCE)
  endif()
  set(FIVEBAR_INSTALL ON)
endif()
add_subdirectory(generated/fivebar)
