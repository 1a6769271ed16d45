#!/usr/bin/env bash
# Builds and runs the threaded tests (solver, thread pool, runtime) under a sanitizer preset:
#   scripts/run_sanitizer_tests.sh tsan   # ThreadSanitizer: data races, lock-order inversions
#   scripts/run_sanitizer_tests.sh asan   # AddressSanitizer + UBSan
# Only those three test targets are built. JOBS (default: nproc) sets the parallelism.
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-}
case "$preset" in
  tsan | asan) ;;
  *)
    echo "usage: $0 tsan|asan" >&2
    exit 2
    ;;
esac
jobs=${JOBS:-$(nproc)}
targets=(core_solver_test core_thread_pool_test runtime_test)
cmake --preset "$preset"
cmake --build --preset "$preset" -j "$jobs" --target "${targets[@]}"
# TSan: stop at the first report, so that a race fails the run (the preset sets the same).
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1 second_deadlock_stack=1}
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1 halt_on_error=1}
ctest --preset "$preset" -j "$jobs" \
  -R '^(core_solver_test|core_thread_pool_test|runtime_test|runtime_sched_fifo_test)$'
