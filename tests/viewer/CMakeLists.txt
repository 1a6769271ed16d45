# The replay viewer (scripts/replay.py, viewer/): each case of viewer_test.py writes its own
# small synthetic logs, writes their pages and loads them in headless Chromium (software WebGL),
# so no C++ run is needed. scripts/install_deps.sh installs chromium, nodejs, npm and three.js
# (npm ci in viewer/). About 15-60 s each on 2 busy cores.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SYSTEM_PYTHON3)
  amppi_missing_test_dependency(TESTS "the viewer tests" NEEDS "/usr/bin/python3 (python3)")
  return()
endif()
foreach(case loads old_log snapshot door_pixels bad_log)
  add_test(NAME viewer_${case}
    COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.py ${case}
            ${CMAKE_CURRENT_BINARY_DIR}/${case})
  set_tests_properties(viewer_${case} PROPERTIES TIMEOUT 600 LABELS viewer)
endforeach()
# The tests share viewer/dist/three-bundle.js, which replay.py may rebuild: one at a time.
set_tests_properties(viewer_loads viewer_old_log viewer_snapshot viewer_door_pixels
  viewer_bad_log PROPERTIES RESOURCE_LOCK amppi_viewer)
