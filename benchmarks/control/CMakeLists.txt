# Speed of the control layer and of MPPI on the free-flight model (issue 3's targets).
amppi_add_benchmark(NAME control_benchmark SOURCES control_benchmark.cpp)
target_include_directories(control_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
