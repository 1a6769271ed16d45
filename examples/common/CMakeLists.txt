# What the examples share: configuration files (nlohmann/json), command line, settings, logs.
find_package(nlohmann_json 3.10 REQUIRED)
add_library(amppi_examples_common INTERFACE)
target_include_directories(amppi_examples_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(amppi_examples_common INTERFACE amppi::core nlohmann_json::nlohmann_json)

# The commit the examples are built from (amppi_build_info.hpp, AMPPI_BUILD_COMMIT), refreshed
# at every build; each run writes it into its _meta.json.
find_package(Git QUIET)
set(amppi_build_info_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_target(amppi_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DGIT=${GIT_EXECUTABLE}
          -DOUTPUT=${amppi_build_info_dir}/amppi_build_info.hpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/build_info.cmake
  BYPRODUCTS ${amppi_build_info_dir}/amppi_build_info.hpp
  COMMENT "amppi: the commit for the runs' _meta.json")
target_include_directories(amppi_examples_common INTERFACE ${amppi_build_info_dir})
add_dependencies(amppi_examples_common amppi_build_info)
