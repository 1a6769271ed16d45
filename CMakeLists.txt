# amppi: sampling-based planning and control for aerial manipulation of articulated objects.
cmake_minimum_required(VERSION 3.21)  # PROJECT_IS_TOP_LEVEL
project(amppi VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "MPPI planning and SE(3) impedance control for aerial manipulators")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(AMPPI_BUILD_TESTS "Build amppi's tests" ${PROJECT_IS_TOP_LEVEL})
option(AMPPI_BUILD_EXAMPLES "Build amppi's examples" ${PROJECT_IS_TOP_LEVEL})
option(AMPPI_BUILD_BENCHMARKS "Build amppi's benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(AMPPI_WITH_BULLET "Provide the amppi::bullet component (needs Bullet 3.24, double precision)" ON)
option(AMPPI_WARNINGS_AS_ERRORS "Treat warnings as errors in amppi's own targets" OFF)
set(AMPPI_ARCH "" CACHE STRING
    "If set, amppi's own tests, examples and benchmarks are built with -march=<value> (e.g. x86-64-v3)")

if(NOT TARGET Eigen3::Eigen)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
endif()

# ---- amppi::core: the generic optimizer, control layer and analytic models (Eigen only) ----
add_library(amppi_core INTERFACE)
add_library(amppi::core ALIAS amppi_core)
set_target_properties(amppi_core PROPERTIES EXPORT_NAME core)
target_include_directories(amppi_core INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(amppi_core INTERFACE cxx_std_20)
find_package(Threads REQUIRED)
target_link_libraries(amppi_core INTERFACE Eigen3::Eigen Threads::Threads)

set(amppi_export_targets amppi_core)

# ---- amppi::bullet: Bullet-backed door and valve worlds (optional component) ----
if(AMPPI_WITH_BULLET)
  include(cmake/amppiBullet.cmake)
  amppi_find_bullet()
  if(AMPPI_BULLET_FOUND)
    add_library(amppi_bullet INTERFACE)
    add_library(amppi::bullet ALIAS amppi_bullet)
    set_target_properties(amppi_bullet PROPERTIES EXPORT_NAME bullet)
    target_link_libraries(amppi_bullet INTERFACE amppi_core amppi_bullet_physics)
    list(APPEND amppi_export_targets amppi_bullet amppi_bullet_physics)
  else()
    message(STATUS "amppi: Bullet (pkg-config bullet-float64) not found; amppi::bullet is not built")
  endif()
endif()

# ---- install and export ----
install(TARGETS ${amppi_export_targets} EXPORT amppiTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})  # share/doc/amppi
install(EXPORT amppiTargets NAMESPACE amppi:: DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/amppi)
if(TARGET amppi_bullet)
  set(AMPPI_HAS_BULLET TRUE)
else()
  set(AMPPI_HAS_BULLET FALSE)
endif()
configure_package_config_file(cmake/amppiConfig.cmake.in
  ${PROJECT_BINARY_DIR}/amppiConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/amppi)
# Header-only: the version file need not check the architecture.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/amppiConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES
  ${PROJECT_BINARY_DIR}/amppiConfig.cmake
  ${PROJECT_BINARY_DIR}/amppiConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/amppi)

# ---- the project's own builds ----
if(AMPPI_BUILD_TESTS OR AMPPI_BUILD_EXAMPLES OR AMPPI_BUILD_BENCHMARKS)
  include(cmake/amppiProjectOptions.cmake)
endif()
include(cmake/amppiDocs.cmake)
# The tests run the examples (the paper's experiments are tests too), so they need them built.
if(AMPPI_BUILD_EXAMPLES OR AMPPI_BUILD_TESTS)
  add_subdirectory(examples)
endif()
if(AMPPI_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AMPPI_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
