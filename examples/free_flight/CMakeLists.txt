# MPPI flies the AM in free flight from hover to a goal pose (issue 3).
add_executable(amppi_free_flight main.cpp)
target_link_libraries(amppi_free_flight PRIVATE amppi::core amppi_examples_common
                      amppi_project_warnings)
