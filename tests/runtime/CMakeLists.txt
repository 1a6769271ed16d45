# Tests of the planning-and-control runtime (include/amppi/runtime).
amppi_add_test(NAME runtime_test SOURCES runtime_test.cpp)
