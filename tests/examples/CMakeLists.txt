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

# --print-config (issue 14): every key each example reads has a meaning, the shipped sample
# configuration examples/configs/NAME.json is what it prints now, and a short run with that
# file is byte for byte the run without it. A few seconds each.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SYSTEM_PYTHON3)
  foreach(example door valve valve_disturbance free_flight)
    if(TARGET amppi_${example})
      add_test(NAME examples_print_config_${example}
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/print_config_test.py
                $<TARGET_FILE:amppi_${example}> ${PROJECT_SOURCE_DIR} ${example})
      set_tests_properties(examples_print_config_${example} PROPERTIES TIMEOUT 300)
    else()
      amppi_missing_test_dependency(TESTS "examples_print_config_${example}"
                                    NEEDS "amppi_${example} (the examples need libbullet-dev)")
    endif()
  endforeach()
else()
  amppi_missing_test_dependency(TESTS "examples_print_config_*" NEEDS "/usr/bin/python3 (python3)")
endif()

# scripts/plot.py's Fig. 9 names its clock and latency model, labels its axes and lines and
# shades contact (Debian's python3 with matplotlib, as scripts/run_examples.sh runs it).
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SYSTEM_PYTHON3)
  execute_process(COMMAND ${SYSTEM_PYTHON3} -c "import matplotlib"
                  RESULT_VARIABLE amppi_no_matplotlib OUTPUT_QUIET ERROR_QUIET)
endif()
if(SYSTEM_PYTHON3 AND amppi_no_matplotlib EQUAL 0)
  add_test(NAME examples_plot_timing
    COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/plot_timing_test.py ${PROJECT_SOURCE_DIR})
  set_tests_properties(examples_plot_timing PROPERTIES TIMEOUT 120)
else()
  amppi_missing_test_dependency(TESTS "examples_plot_timing"
                                NEEDS "/usr/bin/python3 with matplotlib (python3-matplotlib)")
endif()

# The examples under misuse (issue 30): SIGINT and SIGTERM end a run with whole rows, its plans
# and a meta file marked as interrupted (exit 130 / 143), on either clock; an output that takes
# no data fails before the run; settings no machine can run are refused naming the key; no
# escape sequence from a configuration reaches the terminal. A few seconds to a minute each.
if(SYSTEM_PYTHON3 AND TARGET amppi_door AND TARGET amppi_valve AND TARGET amppi_free_flight)
  foreach(case signal_simulated signal_realtime signal_free_flight output huge_values escapes)
    add_test(NAME examples_robustness_${case}
      COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/robustness_test.py ${case}
              ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/robustness_${case})
    set_tests_properties(examples_robustness_${case} PROPERTIES TIMEOUT 600 LABELS robustness)
  endforeach()
else()
  amppi_missing_test_dependency(TESTS "examples_robustness_*"
                                NEEDS "/usr/bin/python3 and the examples (python3, libbullet-dev)")
endif()
