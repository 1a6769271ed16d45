# A separate project that consumes amppi, either installed (find_package) or as a subproject
# (add_subdirectory), the two ways a user takes it.
cmake_minimum_required(VERSION 3.21)
project(amppi_consumer LANGUAGES CXX)

set(AMPPI_CONSUME "find_package" CACHE STRING "find_package or add_subdirectory")
set(AMPPI_SOURCE_DIR "" CACHE PATH "amppi's source tree, for add_subdirectory")
set(AMPPI_REQUIRED_VERSION "0.1" CACHE STRING "Version asked of find_package")
option(AMPPI_CONSUMER_WITH_BULLET "Also link amppi::bullet" OFF)

if(AMPPI_CONSUME STREQUAL "find_package")
  if(AMPPI_CONSUMER_WITH_BULLET)
    find_package(amppi ${AMPPI_REQUIRED_VERSION} REQUIRED COMPONENTS bullet)
  else()
    find_package(amppi ${AMPPI_REQUIRED_VERSION} REQUIRED)
  endif()
else()
  add_subdirectory(${AMPPI_SOURCE_DIR} amppi)
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE amppi::core)
# amppi/version.hpp must say the version CMake knows amppi by: found, the package's version
# file's; as a subproject, the one the caller passes (project() sets amppi_VERSION in amppi's
# own scope only).
set(AMPPI_EXPECTED_VERSION "" CACHE STRING "amppi's version according to CMake (subproject)")
if(AMPPI_CONSUME STREQUAL "find_package")
  set(expected_version ${amppi_VERSION})
else()
  set(expected_version ${AMPPI_EXPECTED_VERSION})
endif()
if(NOT expected_version)
  message(FATAL_ERROR "amppi_consumer: no version to check amppi/version.hpp against")
endif()
target_compile_definitions(consumer PRIVATE AMPPI_CONSUMER_EXPECTED_VERSION="${expected_version}")
if(AMPPI_CONSUMER_WITH_BULLET)
  target_link_libraries(consumer PRIVATE amppi::bullet)
  target_compile_definitions(consumer PRIVATE AMPPI_CONSUMER_WITH_BULLET)
endif()
