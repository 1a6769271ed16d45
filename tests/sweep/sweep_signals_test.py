#!/usr/bin/python3
"""scripts/sweep.py run under Ctrl-C and SIGTERM, and its resume: the queue stops, the running
examples (and what they started) end, every finished row stays in the CSV, the exit code is
128 + the signal; a rerun runs only the scenes without a row, with the same commands; a rerun
of another sweep (count, seed) in the same folder is refused without --force. The examples are
fakes (sweep_support.FAKE_EXAMPLE) that sleep; a test takes a few seconds.

usage: sweep_signals_test.py REPOSITORY_ROOT
"""
import csv
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sweep_support as support  # noqa: E402

ROOT = support.root_from_argv()
SCRIPT = os.path.join(ROOT, "scripts", "sweep.py")


def wait_for(predicate, seconds, what):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"not within {seconds} s: {what}")


class SweepSignalsTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="sweep_signals_")
        self.dir = self.tmp.name
        self.build = support.make_fake_build(self.dir)
        self.log = os.path.join(self.dir, "log")
        os.makedirs(self.log)
        self.out = os.path.join(self.dir, "out")
        self.file = support.write_families(
            self.dir, {"fam": {"example": "door", "params": {"door.mass": {"uniform": [1, 2]}}}})
        self.procs = []

    def tearDown(self):
        # Whatever a failed test left running: the sweep's group and every fake's.
        for proc in self.procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for r in support.started(self.log):
            for pid in (r["pid"], r["child"]):
                if pid and support.alive(pid):
                    os.kill(pid, signal.SIGKILL)
        self.tmp.cleanup()

    def args(self, count=6, seed=1, *more):
        return ["run", "--file", self.file, "--build", self.build, "--out", self.out,
                "--count", str(count), "--seed", str(seed), "--jobs", "2", "--timeout", "100",
                *more]

    def env(self, fast, ignore_term=False):
        env = dict(os.environ, FAKE_LOG=self.log, FAKE_FAST=fast)
        if ignore_term:
            env["FAKE_IGNORE_TERM"] = "1"
        return env

    def start(self, args, env):
        # A session of its own, as a shell's job: the test signals it as a terminal would
        # (its whole process group) and cleans up after a failure.
        proc = subprocess.Popen([sys.executable, SCRIPT, *args], env=env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True)
        self.procs.append(proc)
        return proc

    def rows(self):
        path = os.path.join(self.out, "scenes_shard1of1.csv")
        if not os.path.exists(path):
            return []
        with open(path, newline="") as f:
            return list(csv.DictReader(f))

    def listed(self, count=6, seed=1):
        """scene -> argv, as `sweep.py list` gives them."""
        code, out, err = support.run_sweep(ROOT, ["list"] + self.args(count, seed)[1:7] +
                                           ["--count", str(count), "--seed", str(seed)])
        self.assertEqual(code, 0, err)
        return {line.split(" ", 1)[0]: shlex.split(line.split(" ", 1)[1])
                for line in out.splitlines()}

    def interrupt(self, sig, ignore_term=False):
        """Runs 6 scenes 2 at a time, fam_000 and fam_001 fast, the others 60 s; signals the
        sweep while fam_002 and fam_003 run. Returns (exit code, stderr, seconds to exit)."""
        proc = self.start(self.args(), self.env("fam_000,fam_001", ignore_term))
        wait_for(lambda: len(self.rows()) == 2 and
                 {r["scene"] for r in support.started(self.log)} >= {"fam_002", "fam_003"},
                 20, "two rows written and two slow scenes running")
        time.sleep(0.2)
        sent = time.monotonic()
        os.killpg(proc.pid, sig)  # the terminal's Ctrl-C reaches the foreground group
        try:
            _, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.fail(f"sweep.py still runs 20 s after {sig.name}")
        return proc.returncode, err, time.monotonic() - sent

    def check_stopped(self):
        records = support.started(self.log)
        self.assertEqual(sorted(r["scene"] for r in records),
                         ["fam_000", "fam_001", "fam_002", "fam_003"],
                         "the queue goes on after the signal")
        wait_for(lambda: not any(support.alive(r["pid"]) or (r["child"] and
                                                             support.alive(r["child"]))
                                 for r in records), 3, "the examples and their children end")
        self.assertEqual(sorted(r["scene"] for r in self.rows()), ["fam_000", "fam_001"])
        return records

    def test_sigint_stops_keeps_rows_and_resumes(self):
        code, err, seconds = self.interrupt(signal.SIGINT)
        self.assertEqual(code, 130, err)
        self.assertNotIn("Traceback", err)
        self.assertLess(seconds, 4.0, "the examples end on SIGTERM, no grace period needed")
        self.check_stopped()
        before = {r["scene"]: r for r in self.rows()}

        # The same command resumes: only the four scenes without a row run, with the commands
        # `list` gives them (the same seeds).
        for name in os.listdir(self.log):
            os.remove(os.path.join(self.log, name))
        code, out, err = support.run_sweep(ROOT, self.args(), env=self.env("all"))
        self.assertEqual(code, 0, out + err)
        listed = self.listed()
        records = support.started(self.log)
        self.assertEqual(sorted(r["scene"] for r in records),
                         ["fam_002", "fam_003", "fam_004", "fam_005"])
        for r in records:
            self.assertEqual(r["argv"][1:], listed[r["scene"]][1:], r["scene"])
        rows = self.rows()
        self.assertEqual(sorted(r["scene"] for r in rows), sorted(listed))
        for r in rows:
            self.assertEqual(r["command"], shlex.join(listed[r["scene"]]))
            if r["scene"] in before:
                self.assertEqual(r, before[r["scene"]], "a finished row is kept as it was")

        # Done: a rerun runs nothing.
        for name in os.listdir(self.log):
            os.remove(os.path.join(self.log, name))
        code, out, err = support.run_sweep(ROOT, self.args(), env=self.env("all"))
        self.assertEqual(code, 0, out + err)
        self.assertEqual(support.started(self.log), [])
        self.assertEqual(len(self.rows()), 6)

    def test_another_sweep_is_refused_without_force(self):
        code, out, err = support.run_sweep(ROOT, self.args(count=2), env=self.env("all"))
        self.assertEqual(code, 0, out + err)
        rows = self.rows()
        for args in (self.args(count=3), self.args(count=2, seed=2),
                     self.args(2, 1, "--set", "solver.iterations=2")):
            code, out, err = support.run_sweep(ROOT, args, env=self.env("all"))
            self.assertEqual(code, 2, out + err)
            self.assertIn("--force", err)
            self.assertNotIn("Traceback", err)
            self.assertEqual(self.rows(), rows, "a refused run leaves the rows as they were")
        code, out, err = support.run_sweep(ROOT, self.args(3, 1, "--force"), env=self.env("all"))
        self.assertEqual(code, 0, out + err)
        self.assertEqual(sorted(r["scene"] for r in self.rows()),
                         ["fam_000", "fam_001", "fam_002"])

    def test_sigterm_ends_examples_that_ignore_it(self):
        code, err, seconds = self.interrupt(signal.SIGTERM, ignore_term=True)
        self.assertEqual(code, 143, err)
        self.assertNotIn("Traceback", err)
        self.check_stopped()
        self.assertLess(seconds, 15.0)

    def test_a_partial_last_row_is_run_again(self):
        code, out, err = support.run_sweep(ROOT, self.args(count=2), env=self.env("all"))
        self.assertEqual(code, 0, out + err)
        path = os.path.join(self.out, "scenes_shard1of1.csv")
        with open(path, newline="") as f:
            text = f.read()
        lines = text.splitlines(keepends=True)
        with open(path, "w", newline="") as f:  # as if killed while it wrote the last row
            f.write("".join(lines[:-1]) + lines[-1][:20])
        last = list(csv.DictReader(lines))[-1]["scene"]
        for name in os.listdir(self.log):
            os.remove(os.path.join(self.log, name))
        code, out, err = support.run_sweep(ROOT, self.args(count=2), env=self.env("all"))
        self.assertEqual(code, 0, out + err)
        self.assertEqual([r["scene"] for r in support.started(self.log)], [last])
        self.assertEqual(sorted(r["scene"] for r in self.rows()), ["fam_000", "fam_001"])


if __name__ == "__main__":
    unittest.main()
