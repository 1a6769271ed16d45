# Tests of the analytic closed-loop models (include/amppi/models).
amppi_add_test(NAME models_free_flight_test SOURCES free_flight_test.cpp TIMEOUT 300)
