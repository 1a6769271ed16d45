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

# amppi_add_test(NAME name SOURCES a.cpp ... [LIBS lib ...] [LABELS l ...] [ARGS arg ...])
# ARGS go to the test's command (a --gtest_filter, say).
function(amppi_add_test)
  cmake_parse_arguments(arg "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS;ARGS" ${ARGN})
  find_package(GTest REQUIRED)
  add_executable(${arg_NAME} ${arg_SOURCES})
  target_link_libraries(${arg_NAME} PRIVATE amppi::core ${arg_LIBS} GTest::gtest GTest::gtest_main
                        amppi_project_warnings)
  add_test(NAME ${arg_NAME} COMMAND ${arg_NAME} ${arg_ARGS})
  if(NOT arg_TIMEOUT)
    set(arg_TIMEOUT 600)
  endif()
  # A GTEST_SKIP exits 0, which ctest would count as Passed: the pattern GoogleTest prints for
  # a skipped test makes ctest report it as skipped (Not Run) instead, so a test that could not
  # check what it is for never reads as a pass.
  set_tests_properties(${arg_NAME} PROPERTIES TIMEOUT ${arg_TIMEOUT} LABELS "${arg_LABELS}"
                       SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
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

# A group of tests whose dependency is missing must not vanish from a green ctest run: with
# AMPPI_REQUIRE_ALL_TESTS (on in the release preset, the README's test command) it is a
# configure error naming the dependency and the package that brings it; with it off (an
# explicit opt-out) the group is left out, named at the end of the configure and by the test
# amppi_tests_left_out, which ctest reports as skipped.
option(AMPPI_REQUIRE_ALL_TESTS
       "Fail the configure when a group of tests lacks its dependency (OFF: leave it out, named)"
       OFF)
set_property(GLOBAL PROPERTY amppi_tests_left_out "")

# amppi_missing_test_dependency(TESTS "what is left out" NEEDS "dependency (Debian package)")
function(amppi_missing_test_dependency)
  cmake_parse_arguments(arg "" "TESTS;NEEDS" "" ${ARGN})
  if(AMPPI_REQUIRE_ALL_TESTS)
    message(FATAL_ERROR "amppi: ${arg_TESTS} need ${arg_NEEDS}, which was not found. "
            "scripts/install_deps.sh installs it; -DAMPPI_REQUIRE_ALL_TESTS=OFF leaves these "
            "tests out instead.")
  endif()
  message(WARNING "amppi: ${arg_TESTS} left out: no ${arg_NEEDS} (AMPPI_REQUIRE_ALL_TESTS=OFF)")
  set_property(GLOBAL APPEND PROPERTY amppi_tests_left_out "${arg_TESTS} (no ${arg_NEEDS})")
endfunction()

# Called once all tests are declared: names what was left out, and makes it a skipped test.
function(amppi_report_tests_left_out)
  get_property(left_out GLOBAL PROPERTY amppi_tests_left_out)
  if(NOT left_out)
    return()
  endif()
  list(JOIN left_out "; " text)
  message(WARNING "amppi: tests left out (AMPPI_REQUIRE_ALL_TESTS=OFF): ${text}")
  list(JOIN left_out "\n" lines)
  set(file ${PROJECT_BINARY_DIR}/amppi_tests_left_out.txt)
  file(WRITE ${file} "tests left out (AMPPI_REQUIRE_ALL_TESTS=OFF):\n${lines}\n")
  add_test(NAME amppi_tests_left_out COMMAND sh -c "cat \"$1\"; exit 77" sh ${file})
  set_tests_properties(amppi_tests_left_out PROPERTIES SKIP_RETURN_CODE 77)
endfunction()
