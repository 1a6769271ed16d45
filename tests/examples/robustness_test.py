#!/usr/bin/env python3
"""The examples under misuse (issue 30): a signal ends a run cleanly, an output that takes no data
fails before the run, settings no machine can run are refused, no escape sequence reaches the
terminal.

    python3 tests/examples/robustness_test.py CASE BUILD_DIR SOURCE_DIR WORKDIR

CASE is one of: signal_simulated, signal_realtime, signal_free_flight, output, huge_values,
escapes. Exits 0 when the case passes. Python 3 standard library only.
"""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def example(build, name):
    return os.path.join(build, "examples", name, "amppi_" + name)


def rows_of(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


def wait_for_rows(path, count, proc, limit=120.0):
    """Waits until `path` has `count` lines (the run is under way); fails if the run ends first."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        check(proc.poll() is None, "the run ended before it was signalled (exit %s)" % proc.returncode)
        try:
            with open(path, "rb") as f:
                if f.read().count(b"\n") >= count:
                    return
        except OSError:
            pass
        time.sleep(0.1)
    raise Failure("%s did not reach %d lines in %.0f s" % (path, count, limit))


def whole_rows(path, least):
    """Every row of the CSV at `path` has the header's fields; at least `least` rows."""
    rows = rows_of(path)
    check(len(rows) >= 1 + least, "%s: %d rows, expected at least %d" % (path, len(rows) - 1, least))
    widths = {len(r) for r in rows[1:]}
    check(widths == {len(rows[0])}, "%s: rows of %s fields, the header has %d (a torn row)" %
          (path, sorted(widths), len(rows[0])))
    return rows


def signal_run(build, source, work, name, extra, sig, meta=True):
    out = os.path.join(work, "run", name + ".csv")  # the folder does not exist yet
    proc = subprocess.Popen([example(build, name), "--output", out] + extra,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_rows(out, 200, proc)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    expected = 128 + sig
    signame = signal.Signals(sig).name
    check(proc.returncode == expected, "exit %s, expected %d after %s\n%s" %
          (proc.returncode, expected, signame, stderr[-2000:]))
    check("interrupted by " + signame in stderr, "the message does not say so:\n" + stderr[-2000:])
    rows = whole_rows(out, 200)
    if not meta:
        return rows
    plans = whole_rows(out[:-4] + "_plans.csv", 1)
    with open(out[:-4] + "_meta.json", encoding="utf-8") as f:
        data = json.load(f)
    check(data.get("interrupted", {}).get("signal") == signame,
          "the meta file is not marked as interrupted: %r" % data.get("interrupted"))
    last_time = float(rows[-1][0])
    check(abs(data["interrupted"]["time"] - last_time) < 1e-6,
          "interrupted at %r, the log ends at %r" % (data["interrupted"]["time"], last_time))
    check(data["run"]["plans"] >= len(plans) - 1,
          "the meta file counts %d plans, the plans log has %d" % (data["run"]["plans"],
                                                                   len(plans) - 1))
    # The replay of an interrupted run is a page like any other.
    page = os.path.join(work, name + ".html")
    replay = subprocess.run([sys.executable, os.path.join(source, "scripts", "replay.py"), out,
                             "-o", page], capture_output=True, text=True, timeout=300)
    check(replay.returncode == 0 and os.path.getsize(page) > 0,
          "replay.py on the interrupted run: exit %d\n%s" % (replay.returncode, replay.stderr))
    return rows


def case_signal_simulated(build, source, work):
    signal_run(build, source, work, "door", ["--quiet"], signal.SIGINT)
    shutil.rmtree(os.path.join(work, "run"))
    signal_run(build, source, work, "valve", ["--quiet"], signal.SIGTERM)


def case_signal_realtime(build, source, work):
    signal_run(build, source, work, "door", ["--quiet", "--realtime"], signal.SIGTERM)


def case_signal_free_flight(build, source, work):
    signal_run(build, source, work, "free_flight",
               ["--quiet", "--set", "duration=1000"], signal.SIGINT, meta=False)


def case_output(build, source, work):
    for name in ("free_flight", "door"):
        # /dev/full takes no data: the example says so before it runs (no progress line).
        result = subprocess.run([example(build, name), "--output", "/dev/full"],
                                capture_output=True, text=True, timeout=120)
        check(result.returncode == 2, "%s --output /dev/full: exit %d" % (name, result.returncode))
        check("/dev/full: writing the file failed" in result.stderr, result.stderr)
        check("t = " not in result.stdout, "%s ran before failing:\n%s" % (name, result.stdout))
    # A folder that does not exist is made.
    log = os.path.join(work, "new", "folder", "ff.csv")
    result = subprocess.run([example(build, "free_flight"), "--quiet", "--output", log],
                            capture_output=True, text=True, timeout=300)
    check(result.returncode == 0, "free_flight into a new folder: exit %d\n%s" %
          (result.returncode, result.stderr))
    whole_rows(log, 300)


def case_huge_values(build, source, work):
    # Each is refused before the run, naming the key; none may hang (the time-out is a failure).
    cases = [
        ("door", "physics.substeps=1000000000", "physics.substeps = 1000000000"),
        ("door", "rates.plant=1000000000", "rates.plant = 1000000000"),
        ("valve", "rates.plant=1e9", "rates.plant = 1000000000"),
        ("door", "door.width=1e300", "width = 1e+300"),
        ("valve", "valve.rim_radius=1e300", "rim_radius = 1e+300"),
        ("door", "solver.dt=1e6", "solver.dt = 1000000"),
        ("door", "physics.substeps=1000", "Bullet steps per plan"),
        ("door", "task.duration=1000000", "task.duration x rates.plant"),
        ("free_flight", "model.controller_substeps=1000000000", "model.controller_substeps"),
    ]
    for name, setting, expected in cases:
        if setting == "task.duration=1000000":
            extra = ["--set", "rates.plant=10000"]
        else:
            extra = []
        try:
            result = subprocess.run([example(build, name), "--quiet", "--output",
                                     os.path.join(work, "h.csv"), "--set", setting] + extra,
                                    capture_output=True, text=True, timeout=60)
        except subprocess.TimeoutExpired:
            raise Failure("%s --set %s: no verdict in 60 s" % (name, setting)) from None
        check(result.returncode == 2, "%s --set %s: exit %d, expected 2\n%s" %
              (name, setting, result.returncode, result.stdout[-1000:] + result.stderr))
        check(expected in result.stderr, "%s --set %s: the message lacks %r:\n%s" %
              (name, setting, expected, result.stderr))


def case_escapes(build, source, work):
    # A configuration's text reaches the terminal only escaped: ESC, BEL, CSI (C1) and a
    # carriage return in a key or a value are written as escapes.
    path = os.path.join(work, "hostile.json")
    with open(path, "w", encoding="utf-8") as f:
        json.dump({"door": {"hinge_side": "left\u001b]0;owned\u0007\u009b2J\r"},
                   "typo\u001b[31m": 1}, f)
    for extra in (["--config", path], ["--set", "door.hinge_side=\x1b[2J"],
                  ["--set", "\x1b[2J=1"]):
        result = subprocess.run([example(build, "door"), "--quiet", "--output",
                                 os.path.join(work, "e.csv")] + extra,
                                capture_output=True, timeout=60)
        check(result.returncode == 2, "%r: exit %d" % (extra, result.returncode))
        err = result.stderr
        for byte in (b"\x1b", b"\x07", b"\r", b"\xc2\x9b"):
            check(byte not in err, "%r: %r reached the terminal: %r" % (extra, byte, err))
        check(b"\\x1b" in err, "%r: the escape is not shown: %r" % (extra, err))


CASES = {name[5:]: f for name, f in globals().items() if name.startswith("case_")}


def main(argv):
    if len(argv) != 5 or argv[1] not in CASES:
        print(__doc__, file=sys.stderr)
        return 2
    case, build, source, work = argv[1:]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    try:
        CASES[case](build, source, work)
    except Failure as e:
        print("FAIL %s: %s" % (case, e), file=sys.stderr)
        return 1
    print("PASS %s" % case)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
