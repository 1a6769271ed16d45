# Tests of the generic optimizer (include/amppi/core).
amppi_add_test(NAME core_solver_test SOURCES solver_test.cpp)
target_include_directories(core_solver_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
amppi_add_test(NAME core_rng_test SOURCES rng_test.cpp)
amppi_add_test(NAME core_savgol_test SOURCES savgol_test.cpp)
amppi_add_test(NAME core_thread_pool_test SOURCES thread_pool_test.cpp)
amppi_add_test(NAME core_templated_model_test SOURCES templated_model_test.cpp)
target_include_directories(core_templated_model_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)

# A type that is not a Model (or not a Cost for it) fails with a readable one-line message.
get_target_property(eigen_includes Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
list(GET eigen_includes 0 eigen_include)
foreach(case IN ITEMS
    "not_a_model|a Model needs `void step(const Input&, double dt)`"
    "not_a_cost|a Cost needs `double terminal(const State&) const`"
    "dynamic_input|Model::Input must be a fixed-size Eigen column vector")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 expect)
  add_test(NAME core_compile_fail_${name}
    COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER}
            -DINCLUDE=${PROJECT_SOURCE_DIR}/include -DEIGEN=${eigen_include}
            -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/${name}.cpp
            "-DEXPECT=${expect}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/check.cmake)
endforeach()
