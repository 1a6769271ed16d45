# scripts/sweep.py's own tests (no example is built or run: the signal tests use fake
# examples): the families file's expressions are parsed, never run; every malformed input is a
# clean error naming the family and the field; Ctrl-C / SIGTERM stop a sweep keeping its rows,
# and a rerun resumes; a seeded property test of the families file; --set through `list`.
# Each file is one ctest entry, a few seconds each; each exits non-zero on any failure.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SYSTEM_PYTHON3)
  foreach(test list_set expressions inputs signals fuzz)
    add_test(NAME sweep_${test}
      COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/sweep_${test}_test.py
              ${PROJECT_SOURCE_DIR})
    set_tests_properties(sweep_${test} PROPERTIES LABELS "sweep_script" TIMEOUT 120)
  endforeach()
else()
  amppi_missing_test_dependency(TESTS "the sweep_script tests" NEEDS "/usr/bin/python3 (python3)")
endif()
