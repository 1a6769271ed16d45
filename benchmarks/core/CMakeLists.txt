amppi_add_benchmark(NAME core_solver_bench SOURCES solver_bench.cpp)
target_include_directories(core_solver_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
