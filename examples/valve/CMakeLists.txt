if(TARGET amppi::bullet)
  add_executable(amppi_valve main.cpp)
  target_link_libraries(amppi_valve PRIVATE amppi::bullet amppi_examples_common amppi_project_warnings)
endif()
