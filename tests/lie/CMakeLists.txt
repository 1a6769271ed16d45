# Tests of the Lie-group helpers (include/amppi/lie).
amppi_add_test(NAME lie_so3_test SOURCES so3_test.cpp TIMEOUT 60)
amppi_add_test(NAME lie_small_geometry_test SOURCES small_geometry_test.cpp TIMEOUT 60)
