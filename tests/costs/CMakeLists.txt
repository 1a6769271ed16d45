# Tests of the cost terms (include/amppi/costs).
amppi_add_test(NAME costs_term_cost_test SOURCES term_cost_test.cpp TIMEOUT 60)
amppi_add_test(NAME costs_pose_test SOURCES pose_test.cpp TIMEOUT 60)
amppi_add_test(NAME costs_interaction_test SOURCES interaction_test.cpp TIMEOUT 60)
