# What the examples share: configuration files (nlohmann/json), command line, settings, logs.
find_package(nlohmann_json 3.10 REQUIRED)
add_library(amppi_examples_common INTERFACE)
target_include_directories(amppi_examples_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(amppi_examples_common INTERFACE amppi::core nlohmann_json::nlohmann_json)
