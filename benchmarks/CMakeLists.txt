# Google Benchmark binaries: every speed or memory target of amppi is checked here.
foreach(part core control bullet runtime)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
