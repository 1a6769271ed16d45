#!/usr/bin/python3
"""scripts/plot.py on the experiments' logs: judged by its exit status and by every figure it
must write (a PNG, written by this run), and a missing run's log is an error naming it.

usage: plot_outputs_test.py REPOSITORY_ROOT LOG_DIR
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time

EXPECTED = ["door_path.png", "door_costs.png", "door_timing.png", "valve_angle.png",
            "valve_timing.png", "valve_disturbance.png", "valve_disturbance_timing.png"]


def main(root, logs):
    plot = os.path.join(root, "scripts", "plot.py")
    start = time.time() - 1.0
    result = subprocess.run([sys.executable, plot, logs], capture_output=True, text=True)
    failures = []
    if result.returncode != 0:
        failures.append("plot.py exited %d:\n%s" % (result.returncode, result.stderr))
    for name in EXPECTED:
        path = os.path.join(logs, name)
        if not os.path.isfile(path):
            failures.append(name + ": not written")
            continue
        with open(path, "rb") as f:
            head = f.read(8)
        if head != b"\x89PNG\r\n\x1a\n" or os.path.getsize(path) < 10000:
            failures.append(name + ": not a PNG of a figure (%d bytes)" % os.path.getsize(path))
        if os.path.getmtime(path) < start:
            failures.append(name + ": not written by this run (an old file)")
    # Without the valve's log, the figures do not quietly shrink to the door's.
    with tempfile.TemporaryDirectory() as only_door:
        for suffix in (".csv", "_plans.csv", "_meta.json"):
            shutil.copy(os.path.join(logs, "door" + suffix), only_door)
        partial = subprocess.run([sys.executable, plot, only_door], capture_output=True, text=True)
        if partial.returncode != 1 or "valve.csv" not in partial.stderr:
            failures.append("plot.py without the valve's log: exit %d, %r" %
                            (partial.returncode, partial.stderr))
        door_only = subprocess.run([sys.executable, plot, only_door, "--runs", "door"],
                                   capture_output=True, text=True)
        if door_only.returncode != 0:
            failures.append("plot.py --runs door: exit %d, %s" % (door_only.returncode,
                                                                 door_only.stderr))
    for f in failures:
        print("FAIL " + f, file=sys.stderr)
    print("%d figures checked, %d failures" % (len(EXPECTED), len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
