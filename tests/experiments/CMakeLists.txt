# The paper's three experiments as tests, on the simulated clock (fixed latency: the same run
# on every machine of this kind), each judged by its own success criteria (exit code). The
# defaults are the paper's; the valve runs check all six alternating references and all three
# disturbances, cut short only where a passing run does not need the time: a reference not
# reached gives up after 15 s (default 25 s), and the disturbance run's interaction ends about
# 3 s after the third resume window (35 s; default 40 s). About 30-60 s each on 2 cores.
# The door runs at two solver seeds: 0, and 4, where the door stopped at 82 deg before the
# fixes of docs/tuning.md (its log is not plotted).
set(out ${CMAKE_CURRENT_BINARY_DIR})
if(TARGET amppi_door)
  add_test(NAME experiment_door
    COMMAND amppi_door --quiet --output ${out}/door.csv)
  add_test(NAME experiment_door_seed4
    COMMAND amppi_door --quiet --output ${out}/door_seed4.csv --set solver.seed=4)
  add_test(NAME experiment_valve
    COMMAND amppi_valve --quiet --output ${out}/valve.csv
            --set task.rotation_timeout=15)
  add_test(NAME experiment_valve_disturbance
    COMMAND amppi_valve_disturbance --quiet --output ${out}/valve_disturbance.csv
            --set task.interaction_duration=35)
  set_tests_properties(experiment_door experiment_valve experiment_valve_disturbance
    PROPERTIES TIMEOUT 1200 LABELS experiment FIXTURES_SETUP experiment_logs)
  set_tests_properties(experiment_door_seed4 PROPERTIES TIMEOUT 1200 LABELS experiment)
  # The plot script renders the figures from those logs.
  find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(SYSTEM_PYTHON3)
    add_test(NAME experiment_plots
      COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/plot_outputs_test.py
              ${PROJECT_SOURCE_DIR} ${out})
    set_tests_properties(experiment_plots PROPERTIES FIXTURES_REQUIRED experiment_logs
      LABELS experiment TIMEOUT 300)
  else()
    amppi_missing_test_dependency(TESTS "experiment_plots" NEEDS "/usr/bin/python3 (python3)")
  endif()
else()
  amppi_missing_test_dependency(TESTS "the paper's experiments (experiment_*)"
                                NEEDS "the examples, which need amppi::bullet (libbullet-dev)")
endif()

# The scenario sweep's smoke run (docs/sweeps.md): one randomized scene of each family of
# sweeps/families.json with a measured rate (seed 1), two at a time; every scene must reach a
# verdict and at least 80 % must pass. About 10 min of CPU on 2 cores. The full sweep (20 per
# family) is the README's command, not a test. --force: each ctest run sweeps again (a rerun
# would otherwise resume, finding every scene done). The push families (door_push*,
# valve_push*) are not in it yet: they are issue 35's targets, short of their rates until the
# task re-engages after a push (docs/sweeps.md).
set(amppi_smoke_families
    door_physics,door_sensing,door_placement,door_geometry,door_rod_length,door_mismatch,door_all,valve_physics,valve_disturbance,valve_geometry,valve_rod_length,valve_mismatch,valve_all)
if(TARGET amppi_door AND TARGET amppi_valve AND TARGET amppi_valve_disturbance AND SYSTEM_PYTHON3)
  add_test(NAME sweep_smoke
    COMMAND ${SYSTEM_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/sweep.py run --count 1 --seed 1
            --families ${amppi_smoke_families}
            --jobs 2 --build ${CMAKE_BINARY_DIR} --out ${out}/sweep --min-success 0.8 --force)
  set_tests_properties(sweep_smoke PROPERTIES TIMEOUT 2400 LABELS "sweep" PROCESSORS 2)
else()
  amppi_missing_test_dependency(TESTS "sweep_smoke"
                                NEEDS "/usr/bin/python3 and the examples (python3, libbullet-dev)")
endif()

# sweep.py's own tests (no example run) are in tests/sweep.
