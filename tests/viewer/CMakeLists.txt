# The replay viewer (scripts/replay.py, viewer/): each case of viewer_test.py writes its own
# small synthetic logs, writes their pages and loads them in headless Chromium (software WebGL),
# so no C++ run is needed. scripts/install_deps.sh installs chromium, nodejs, npm and three.js
# (npm ci in viewer/). About 15-60 s each on 2 busy cores.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SYSTEM_PYTHON3)
  amppi_missing_test_dependency(TESTS "the viewer tests" NEEDS "/usr/bin/python3 (python3)")
  return()
endif()
foreach(case loads old_log snapshot door_pixels bad_log hostile huge_spokes)
  add_test(NAME viewer_${case}
    COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.py ${case}
            ${CMAKE_CURRENT_BINARY_DIR}/${case})
  set_tests_properties(viewer_${case} PROPERTIES TIMEOUT 600 LABELS viewer)
endforeach()
# The tests share viewer/dist/three-bundle.js, which replay.py may rebuild: one at a time.
set_tests_properties(viewer_loads viewer_old_log viewer_snapshot viewer_door_pixels
  viewer_bad_log viewer_hostile viewer_huge_spokes PROPERTIES RESOURCE_LOCK amppi_viewer)
# replay.py on hostile, damaged and huge input (replay_input_test.py): no Chromium and no npm
# (a stand-in replaces the three.js bundle), so they run wherever python3 does. fuzz is a
# seeded property test (2000 logs and meta files from a grammar, 3-10 s); decimation
# writes and reads a 1 000 000-row log (about 70 MB in its work folder, 10-20 s).
foreach(case errors decimation fuzz)
  add_test(NAME replay_${case}
    COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/replay_input_test.py ${case}
            ${CMAKE_CURRENT_BINARY_DIR}/replay_${case})
  set_tests_properties(replay_${case} PROPERTIES TIMEOUT 300 LABELS replay)
endforeach()
