# Tests of what the examples share (configuration files and settings).
if(TARGET amppi_examples_common)
  amppi_add_test(NAME examples_config_test SOURCES config_test.cpp LIBS amppi_examples_common)
  # Seeded property test ("fuzz") of the configuration reader and the command line: a fixed,
  # bounded set of inputs (about 60000, a few seconds), part of every ctest run.
  amppi_add_test(NAME examples_config_fuzz_test SOURCES config_fuzz_test.cpp
                 LIBS amppi_examples_common LABELS fuzz TIMEOUT 300)
endif()
