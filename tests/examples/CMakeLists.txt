# Tests of what the examples share (configuration files and settings).
if(TARGET amppi_examples_common)
  amppi_add_test(NAME examples_config_test SOURCES config_test.cpp LIBS amppi_examples_common)
endif()
