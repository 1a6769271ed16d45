# Tests of the planning-and-control runtime (include/amppi/runtime). The two cases that need the
# privilege to use SCHED_FIFO are their own ctest entry: where it is refused, that entry shows
# as skipped while every other case still runs and counts (a skipped case marks its whole
# entry skipped). Their logic is also checked with stand-ins for the system's calls, which
# need no privilege.
set(runtime_sched_fifo_cases
    "Runtime.ThePlannersThreadsNeverRunUnderTheControllersRealTimePolicy:Runtime.LeavingRealTimeSchedulingRestoresTheNormalPolicy")
amppi_add_test(NAME runtime_test SOURCES runtime_test.cpp
               ARGS "--gtest_filter=-${runtime_sched_fifo_cases}")
add_test(NAME runtime_sched_fifo_test COMMAND runtime_test
         "--gtest_filter=${runtime_sched_fifo_cases}")
set_tests_properties(runtime_sched_fifo_test PROPERTIES TIMEOUT 600
                     SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
