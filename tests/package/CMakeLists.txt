# Packaging tests: amppi installed into a temporary prefix and found with find_package (core and
# the bullet component), and amppi taken by add_subdirectory. Each builds and runs a consumer,
# which also checks amppi/version.hpp against the version CMake has; the install holds LICENSE.
set(prefix ${CMAKE_CURRENT_BINARY_DIR}/install)
set(consumer ${CMAKE_CURRENT_SOURCE_DIR}/consumer)

add_test(NAME package_install
  COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${prefix})
set_tests_properties(package_install PROPERTIES FIXTURES_SETUP amppi_installed)

# The license travels with the package (share/doc/amppi/LICENSE), unchanged.
add_test(NAME package_installs_license
  COMMAND ${CMAKE_COMMAND} -E compare_files ${PROJECT_SOURCE_DIR}/LICENSE
          ${prefix}/${CMAKE_INSTALL_DOCDIR}/LICENSE)
set_tests_properties(package_installs_license PROPERTIES FIXTURES_REQUIRED amppi_installed)

add_test(NAME package_find_package
  COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer}
          ${CMAKE_CURRENT_BINARY_DIR}/find_package
          --build-generator ${CMAKE_GENERATOR}
          --build-options -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
          --test-command ${CMAKE_CURRENT_BINARY_DIR}/find_package/consumer)
set_tests_properties(package_find_package PROPERTIES FIXTURES_REQUIRED amppi_installed)

if(TARGET amppi_bullet)
  add_test(NAME package_find_package_bullet
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer}
            ${CMAKE_CURRENT_BINARY_DIR}/find_package_bullet
            --build-generator ${CMAKE_GENERATOR}
            --build-options -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
                            -DAMPPI_CONSUMER_WITH_BULLET=ON
            --test-command ${CMAKE_CURRENT_BINARY_DIR}/find_package_bullet/consumer)
  set_tests_properties(package_find_package_bullet PROPERTIES FIXTURES_REQUIRED amppi_installed)
endif()

add_test(NAME package_add_subdirectory
  COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer}
          ${CMAKE_CURRENT_BINARY_DIR}/add_subdirectory
          --build-generator ${CMAKE_GENERATOR}
          --build-options -DAMPPI_CONSUME=add_subdirectory -DAMPPI_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                          -DAMPPI_EXPECTED_VERSION=${PROJECT_VERSION} -DCMAKE_BUILD_TYPE=Release
          --test-command ${CMAKE_CURRENT_BINARY_DIR}/add_subdirectory/consumer)

# A version the package does not offer is refused with CMake's version message.
add_test(NAME package_rejects_wrong_version
  COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer}
          ${CMAKE_CURRENT_BINARY_DIR}/wrong_version
          --build-generator ${CMAKE_GENERATOR}
          --build-options -DCMAKE_PREFIX_PATH=${prefix} -DAMPPI_REQUIRED_VERSION=1.0)
set_tests_properties(package_rejects_wrong_version PROPERTIES
  FIXTURES_REQUIRED amppi_installed
  PASS_REGULAR_EXPRESSION "requested version \"1\\.0\".*amppiConfig\\.cmake, version: 0\\.1\\.0")
