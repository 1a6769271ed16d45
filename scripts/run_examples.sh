#!/usr/bin/env bash
# The README's main command: installs what is missing, builds the examples, runs the
# free-flight, door, valve and valve-disturbance examples, renders their plots with
# scripts/plot.py and the door and valve runs' 3-D replay pages and Fig. 4 snapshots with
# scripts/replay.py. Logs, pages and PNGs land in results/ (or $1); it exits 1 if any failed.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
out=${1:-results}
mkdir -p "$out"
# Its own build folder, so that this never switches the test build's options off.
build=build/examples
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DAMPPI_BUILD_TESTS=OFF \
      -DAMPPI_BUILD_BENCHMARKS=OFF -DAMPPI_BUILD_DOCS=OFF
cmake --build "$build" -j "$(nproc)"
status=0
for example in free_flight door valve valve_disturbance; do
  exe=$build/examples/$example/amppi_$example
  if [ -x "$exe" ]; then
    echo "== $example"
    "$exe" --output "$out/$example.csv" || status=1
  fi
done
if [ -f scripts/plot.py ]; then
  /usr/bin/python3 scripts/plot.py "$out" || status=1
fi
# The 3-D replay page of each interaction run, and its Fig. 4 snapshots (docs/viewer.md).
for example in door valve valve_disturbance; do
  if [ -f "$out/$example.csv" ]; then
    /usr/bin/python3 scripts/replay.py "$out/$example.csv" --snapshots auto \
      --snapshot-dir "$out/snapshots" || status=1
  fi
done
exit $status
