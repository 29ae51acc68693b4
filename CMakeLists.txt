# The generated fivebar library as a CMake package.  Two ways to use it:
#
#   add_subdirectory(path/to/hmgen)          # in-tree
#   target_link_libraries(app PRIVATE fivebar::fivebar)
#
#   cmake -S . -B build-cmake && cmake --build build-cmake && cmake --install build-cmake --prefix /opt/fivebar
#   find_package(fivebar 0.2 REQUIRED)       # installed (CMAKE_PREFIX_PATH=/opt/fivebar)
#   target_link_libraries(app PRIVATE fivebar::fivebar)
#
# pkg-config: the install also writes lib/pkgconfig/fivebar.pc.
# Only generated/ is compiled; no Python is needed.  -DFIVEBAR_BATCH_SIMD=OFF
# builds the batch API as plain C99.
cmake_minimum_required(VERSION 3.16)

# The version is the one the generator wrote into the header, so the package
# and FIVEBAR_VERSION_* cannot disagree.
file(STRINGS "${CMAKE_CURRENT_LIST_DIR}/generated/fivebar/fivebar_common.h" _fivebar_version_lines
     REGEX "^#define FIVEBAR_VERSION_(MAJOR|MINOR|PATCH) ")
foreach(_part MAJOR MINOR PATCH)
  string(REGEX MATCH "FIVEBAR_VERSION_${_part} ([0-9]+)" _m "${_fivebar_version_lines}")
  if(NOT _m)
    message(FATAL_ERROR "generated/fivebar/fivebar_common.h has no FIVEBAR_VERSION_${_part}")
  endif()
  set(_fivebar_${_part} "${CMAKE_MATCH_1}")
endforeach()

project(fivebar VERSION ${_fivebar_MAJOR}.${_fivebar_MINOR}.${_fivebar_PATCH} LANGUAGES C)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Every translation unit of generated/ (one per precision); the bodies are
# .inc files included by them.  CONFIGURE_DEPENDS re-globs when generated/ changes.
file(GLOB FIVEBAR_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_LIST_DIR}/generated/fivebar/*.c")
file(GLOB FIVEBAR_PUBLIC_HEADERS CONFIGURE_DEPENDS "${CMAKE_CURRENT_LIST_DIR}/generated/fivebar/*.h")

add_library(fivebar ${FIVEBAR_SOURCES})

# The batch unit (fivebar_batch.c) vectorises its state loops with the flags
# the generator wrote into its header (codegen/cbuild.py owns them); without
# them it is plain C99 and runs one state at a time.
option(FIVEBAR_BATCH_SIMD "Vectorise the batch API (GCC or Clang; libmvec through libm)" ON)
set(_fivebar_batch "${CMAKE_CURRENT_LIST_DIR}/generated/fivebar/fivebar_batch.c")
if(FIVEBAR_BATCH_SIMD AND EXISTS "${_fivebar_batch}" AND CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  file(STRINGS "${CMAKE_CURRENT_LIST_DIR}/generated/fivebar/fivebar_batch.h" _fivebar_batch_flags
       REGEX "^#define FIVEBAR_BATCH_CFLAGS ")
  string(REGEX REPLACE "^#define FIVEBAR_BATCH_CFLAGS \"(.*)\"$" "\\1" _fivebar_batch_flags "${_fivebar_batch_flags}")
  separate_arguments(_fivebar_batch_flags UNIX_COMMAND "${_fivebar_batch_flags}")
  set_source_files_properties("${_fivebar_batch}" PROPERTIES COMPILE_OPTIONS "${_fivebar_batch_flags}")
endif()
add_library(fivebar::fivebar ALIAS fivebar)
target_include_directories(fivebar PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_LIST_DIR}/generated>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
set_target_properties(fivebar PROPERTIES
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden   # only FIVEBAR_API functions leave a shared build
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
find_library(FIVEBAR_LIBM m)
if(FIVEBAR_LIBM)
  target_link_libraries(fivebar PUBLIC ${FIVEBAR_LIBM})
  set(FIVEBAR_PC_LIBM "-lm")
else()
  set(FIVEBAR_PC_LIBM "")
endif()

# Installing (and the package files) only when this is the top project, so an
# add_subdirectory user does not install our files with theirs.
if(PROJECT_IS_TOP_LEVEL OR CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  install(TARGETS fivebar EXPORT fivebarTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES ${FIVEBAR_PUBLIC_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT fivebarTargets NAMESPACE fivebar:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fivebar)
  configure_package_config_file(cmake/fivebarConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/fivebarConfig.cmake"
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fivebar)
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/fivebarConfigVersion.cmake"
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/fivebarConfig.cmake" "${CMAKE_CURRENT_BINARY_DIR}/fivebarConfigVersion.cmake"
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fivebar)

  # A static archive needs libm on the consumer's link line; a shared one
  # carries the dependency itself.
  if(BUILD_SHARED_LIBS)
    set(FIVEBAR_PC_LIBS "")
    set(FIVEBAR_PC_LIBS_PRIVATE "${FIVEBAR_PC_LIBM}")
  else()
    set(FIVEBAR_PC_LIBS "${FIVEBAR_PC_LIBM}")
    set(FIVEBAR_PC_LIBS_PRIVATE "")
  endif()
  # Relocatable: the prefix is found from the .pc file's own location, so
  # `cmake --install --prefix` anywhere gives a working file.
  file(RELATIVE_PATH FIVEBAR_PC_TO_PREFIX "/root/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/root")
  configure_file(fivebar.pc.in "${CMAKE_CURRENT_BINARY_DIR}/fivebar.pc" @ONLY)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/fivebar.pc" DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
