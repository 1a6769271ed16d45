# Tests of the analytic closed-loop models (include/amppi/models).
amppi_add_test(NAME models_free_flight_test SOURCES free_flight_test.cpp TIMEOUT 60)
# MPPI in closed loop: ~0.5 s in Release, minutes in an unoptimised Debug build (label: mppi).
amppi_add_test(NAME models_free_flight_mppi_test SOURCES free_flight_mppi_test.cpp TIMEOUT 900
               LABELS mppi)
amppi_add_test(NAME models_free_flight_batch_test SOURCES free_flight_batch_test.cpp TIMEOUT 120)
foreach(test models_free_flight_test models_free_flight_batch_test)
  target_include_directories(${test} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
endforeach()
