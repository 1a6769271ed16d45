if(TARGET amppi::bullet)
  add_executable(amppi_door main.cpp)
  target_link_libraries(amppi_door PRIVATE amppi::bullet amppi_examples_common amppi_project_warnings)
endif()
