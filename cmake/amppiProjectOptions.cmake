# Settings for amppi's own tests, examples and benchmarks (never imposed on consumers):
# warnings, and the helpers that declare a test or a benchmark in one line.
include_guard(GLOBAL)

add_library(amppi_project_warnings INTERFACE)
target_compile_options(amppi_project_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${AMPPI_WARNINGS_AS_ERRORS}>:-Werror>
  # Consumers choose their own flags (amppi is header-only); this is for measuring what the
  # code does with wider vector units (AVX2 for the noise, say). Not "native": on AVX-512
  # machines GCC 12's own intrinsics headers warn (-Wmaybe-uninitialized) under Eigen. Without
  # contraction: a fused a * b + c rounds once, so with FMA a lane would no longer equal the
  # scalar code to the bit, which the write-once models' tests check.
  $<$<BOOL:${AMPPI_ARCH}>:-march=${AMPPI_ARCH}>
  $<$<BOOL:${AMPPI_ARCH}>:-ffp-contract=off>)

# amppi_add_test(NAME name SOURCES a.cpp ... [LIBS lib ...] [LABELS l ...])
function(amppi_add_test)
  cmake_parse_arguments(arg "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  find_package(GTest REQUIRED)
  add_executable(${arg_NAME} ${arg_SOURCES})
  target_link_libraries(${arg_NAME} PRIVATE amppi::core ${arg_LIBS} GTest::gtest GTest::gtest_main
                        amppi_project_warnings)
  add_test(NAME ${arg_NAME} COMMAND ${arg_NAME})
  if(NOT arg_TIMEOUT)
    set(arg_TIMEOUT 600)
  endif()
  set_tests_properties(${arg_NAME} PROPERTIES TIMEOUT ${arg_TIMEOUT} LABELS "${arg_LABELS}")
endfunction()

# amppi_add_benchmark(NAME name SOURCES a.cpp ... [LIBS lib ...])
function(amppi_add_benchmark)
  cmake_parse_arguments(arg "" "NAME" "SOURCES;LIBS" ${ARGN})
  find_package(benchmark REQUIRED)
  add_executable(${arg_NAME} ${arg_SOURCES})
  target_link_libraries(${arg_NAME} PRIVATE amppi::core ${arg_LIBS} benchmark::benchmark
                        amppi_project_warnings)
  # benchmarks/support: what several benchmarks share (interleaved.hpp).
  target_include_directories(${arg_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/benchmarks/support)
endfunction()
