# Runnable scenarios, one folder each.
foreach(example common free_flight door valve valve_disturbance)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${example}/CMakeLists.txt)
    add_subdirectory(${example})
  endif()
endforeach()
