if(TARGET amppi::bullet)
  add_executable(amppi_valve_disturbance main.cpp)
  target_link_libraries(amppi_valve_disturbance PRIVATE amppi::bullet amppi_examples_common amppi_project_warnings)
endif()
