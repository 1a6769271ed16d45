# Tests of what the examples share (configuration files and settings).
if(TARGET amppi_examples_common)
  amppi_add_test(NAME examples_config_test SOURCES config_test.cpp LIBS amppi_examples_common)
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
  message(STATUS "amppi: no /usr/bin/python3 with matplotlib; examples_plot_timing is not a test")
endif()
