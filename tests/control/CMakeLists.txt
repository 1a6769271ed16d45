# Tests of the SE(3) control layer (include/amppi/control).
amppi_add_test(NAME control_rigid_body_test SOURCES rigid_body_test.cpp TIMEOUT 60)
amppi_add_test(NAME control_reference_test SOURCES reference_test.cpp TIMEOUT 60)
amppi_add_test(NAME control_impedance_test SOURCES impedance_test.cpp TIMEOUT 120)
amppi_add_test(NAME control_trajectory_test SOURCES trajectory_test.cpp TIMEOUT 60)
