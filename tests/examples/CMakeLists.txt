# Tests of what the examples share (configuration files and settings).
if(TARGET amppi_examples_common)
  amppi_add_test(NAME examples_config_test SOURCES config_test.cpp LIBS amppi_examples_common)
  # Seeded property test ("fuzz") of the configuration reader and the command line: a fixed,
  # bounded set of inputs (about 60000, a few seconds), part of every ctest run.
  amppi_add_test(NAME examples_config_fuzz_test SOURCES config_fuzz_test.cpp
                 LIBS amppi_examples_common LABELS fuzz TIMEOUT 300)
endif()

# libFuzzer target of the same properties (Clang only, off by default): see config_fuzzer.cpp.
option(AMPPI_BUILD_FUZZERS "Build the libFuzzer targets (needs Clang)" OFF)
if(AMPPI_BUILD_FUZZERS AND TARGET amppi_examples_common)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AMPPI_BUILD_FUZZERS needs Clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_executable(examples_config_fuzzer config_fuzzer.cpp)
  target_link_libraries(examples_config_fuzzer PRIVATE amppi_examples_common amppi_project_warnings)
  target_compile_options(examples_config_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(examples_config_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  # A bounded run in ctest (label fuzz): a fixed seed and number of inputs.
  add_test(NAME examples_config_fuzzer COMMAND examples_config_fuzzer -seed=1 -runs=20000
           -max_len=4096)
  set_tests_properties(examples_config_fuzzer PROPERTIES LABELS fuzz TIMEOUT 600)
endif()
