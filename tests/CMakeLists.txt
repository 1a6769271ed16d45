# amppi's tests: one folder per part of include/amppi, plus the packaging tests.
foreach(part core lie control models costs bullet runtime examples experiments sweep docs viewer)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
add_subdirectory(package)
amppi_report_tests_left_out()
