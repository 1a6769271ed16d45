amppi_add_benchmark(NAME core_solver_bench SOURCES solver_bench.cpp)
target_include_directories(core_solver_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
# Not a Google Benchmark: the solver's quality on the pendulum per weighting setting (a table).
add_executable(pendulum_quality pendulum_quality.cpp)
target_link_libraries(pendulum_quality PRIVATE amppi::core amppi_project_warnings)
target_include_directories(pendulum_quality PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
