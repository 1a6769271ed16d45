#!/usr/bin/env bash
# The README's test command: installs what is missing, configures, builds and runs every test,
# then the threaded tests under ThreadSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
jobs=$(nproc)
cmake --preset release
cmake --build --preset release -j "$jobs"
ctest --preset release -j "$jobs"
# The threaded tests (solver, thread pool, runtime, real time included) under ThreadSanitizer,
# in build/tsan (about 6 min on 2 cores). AMPPI_SKIP_TSAN=1 skips it on a developer's machine.
if [ "${AMPPI_SKIP_TSAN:-0}" != 1 ]; then
  JOBS="$jobs" bash scripts/run_sanitizer_tests.sh tsan
fi
