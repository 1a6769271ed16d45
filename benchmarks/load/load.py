#!/usr/bin/env python3
"""Real time on a shared computer: the paper's experiments with --realtime, alone and beside
competing processes, and the solver pool's speed-up under the same loads.

For each load (`--loads`) the script starts the competing processes (busy loops `sh -c 'while :;
do :; done'`, at the nice value the load names, each killed after the run and bounded by
`timeout` in any case), runs each experiment in real time and reads off its summary: plans
released / superseded / late, controller periods overrun and skipped, the scheduling obtained,
optimisation-time percentiles, the task's verdict, the CPU time the experiment's process got
(a process starved by the others shows it here) and, from its plans record, the slow plans (see
slow_plans). Then, per load, the pool's speed-up of 2 threads over 1 from `core_solver_bench`
(BM_Pendulum at K = 1000 and 10000); with no load, also each CPU's speed, pinned, just before
and after (on a shared virtual machine the CPUs can differ for minutes, which bounds what two
threads can gain; see benchmarks/cpu_speeds.py), and the speed-up measured interleaved
(BM_PendulumInterleaved: 1 thread pinned to each CPU and 2 threads in alternating segments of a
few milliseconds, so that both see the machine in the same state). Results: one row per run in
`load.csv`, a Markdown table in `load.md`, each run's output in the out folder.

Never a timed test: a benchmark, for a machine you know is otherwise quiet. Typical use:

    python3 benchmarks/load/load.py --build build/release --out /tmp/load
    python3 benchmarks/load/load.py --loads alone,busy --experiments door --repeat 3
"""
import argparse
import csv
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from cpu_speeds import run_pinned, speedup_bound  # noqa: E402  (benchmarks/cpu_speeds.py)

# Competing loads: name -> list of nice values, one busy loop each.
LOADS = {
    "alone": [],
    "busy": [0],                 # one busy loop at nice 0: a core taken by another program
    "nice19x2": [19, 19],        # two low-priority jobs
    "busy+nice19x2": [0, 19, 19],  # the combination that starved the door example once
}
EXPERIMENTS = ["door", "valve", "valve_disturbance"]
SUMMARY = re.compile(r"^\S+: ([\d.]+) s in real time, (\d+) plans \((\d+) released, (\d+) superseded, "
                     r"(\d+) late, (\d+) rejected\)")
REALTIME = re.compile(r"^  real time: (.*); (\d+) controller periods, (\d+) overran \(([\d.]+) %\), "
                      r"(\d+) skipped")
OPTIMIZATION = re.compile(r"^  optimization time: median ([\d.nan]+) s, 95% ([\d.nan]+) s, max ([\d.nan]+) s")
FIELDS = ["load", "experiment", "repeat", "passed", "exit_code", "released", "superseded", "late",
          "plans", "late_percent", "control_periods", "control_overruns", "overrun_percent",
          "control_skipped", "optimization_median_s", "optimization_p95_s", "optimization_max_s",
          "slow_plans", "slow_plan_interval_s", "cpu_seconds", "wall_seconds", "scheduling",
          "failed_criteria"]
SLOW_FACTOR = 2.0   # an optimisation this many times its neighbours' median is "slow"
NEIGHBOURS = 10     # plans on each side that make the median


def slow_plans(plans_csv):
    """Optimisations that took SLOW_FACTOR times the median of their NEIGHBOURS plans on either
    side, from the run's <log>_plans.csv: (count, median seconds between them, or None). Load
    alone makes every optimisation slower; an isolated slow one is something else stopping the
    planner, and a steady interval between them names a clock: the planner thread under the
    controller's SCHED_FIFO, stopped by the kernel's real-time throttling, showed as one every
    ~1.02 s."""
    try:
        with open(plans_csv, newline="") as f:
            records = list(csv.DictReader(f))
    except OSError:
        return None, None
    seconds = [float(r["optimization_seconds"]) for r in records]
    starts = [float(r["start_time"]) for r in records]
    slow = []
    for i, t in enumerate(seconds):
        around = seconds[max(0, i - NEIGHBOURS):i] + seconds[i + 1:i + 1 + NEIGHBOURS]
        if around and t > SLOW_FACTOR * statistics.median_high(around):
            slow.append(starts[i])
    gaps = [b - a for a, b in zip(slow, slow[1:])]
    return len(slow), (statistics.median_high(gaps) if gaps else None)


class Load:
    """Busy loops at the given nice values, for at most `bound` seconds each; each in a session
    of its own (as jobs started from other terminals or services are) unless `same_session`.
    With the kernel's autogroup scheduling (kernel.sched_autogroup_enabled = 1, Debian's
    default) every session is a group with an equal share of the CPU, whatever the nice values
    of the processes in it: two nice-19 loops in sessions of their own take as much CPU from
    the experiment as two at nice 0."""

    def __init__(self, nices, bound, same_session=False):
        self.processes = [subprocess.Popen(
            ["nice", "-n", str(n), "timeout", str(int(bound)), "sh", "-c", "while :; do :; done"],
            start_new_session=not same_session, process_group=0 if same_session else None)
            for n in nices]
        time.sleep(0.5 if nices else 0.0)  # let them reach the run queue

    def stop(self):
        for p in self.processes:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


def run_experiment(exe, out_dir, name, extra):
    """Runs one experiment in real time; returns (row fields, output text)."""
    os.makedirs(out_dir, exist_ok=True)
    cmd = [exe, "--realtime", "--quiet", "--output", os.path.join(out_dir, name + ".csv")] + extra
    start = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    text = p.stdout.read().decode(errors="replace")
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.monotonic() - start
    code = os.waitstatus_to_exitcode(status)
    row = {"exit_code": code, "passed": int(code == 0), "wall_seconds": f"{wall:.1f}",
           "cpu_seconds": f"{usage.ru_utime + usage.ru_stime:.1f}"}
    failed = []
    for line in text.splitlines():
        m = SUMMARY.match(line)
        if m:
            row.update(plans=int(m.group(2)), released=int(m.group(3)),
                       superseded=int(m.group(4)), late=int(m.group(5)))
            row["late_percent"] = f"{100.0 * int(m.group(5)) / max(1, int(m.group(2))):.1f}"
        m = REALTIME.match(line)
        if m:
            row.update(scheduling=m.group(1), control_periods=int(m.group(2)),
                       control_overruns=int(m.group(3)), overrun_percent=m.group(4),
                       control_skipped=int(m.group(5)))
        m = OPTIMIZATION.match(line)
        if m:
            row.update(optimization_median_s=m.group(1), optimization_p95_s=m.group(2),
                       optimization_max_s=m.group(3))
        if line.lstrip().startswith("FAIL"):
            failed.append(line.strip())
    row["failed_criteria"] = " | ".join(failed)
    count, interval = slow_plans(os.path.join(out_dir, name + "_plans.csv"))
    if count is not None:
        row["slow_plans"] = count
        row["slow_plan_interval_s"] = "" if interval is None else f"{interval:.2f}"
    return row, " ".join(cmd) + "\n\n" + text


def slow_text(row):
    """The slow-plans cell: "3 (1.02 s)", "0", or "-" without a plans record."""
    count = row.get("slow_plans", "")
    if count == "":
        return "-"
    interval = row.get("slow_plan_interval_s", "")
    return f"{count} ({interval} s)" if interval else f"{count}"


def pool_speedup(bench, repetitions):
    """Median times of BM_Pendulum at 1 and 2 threads [us]: {K: (t1, t2)}."""
    cmd = [bench, "--benchmark_filter=BM_Pendulum/K:(1000|10000)/threads:[12]/real_time$",
           f"--benchmark_repetitions={repetitions}", "--benchmark_min_time=0.3",
           "--benchmark_report_aggregates_only=true", "--benchmark_format=json"]
    data = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    times = {}
    for b in data["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        m = re.search(r"K:(\d+)/threads:(\d+)", b["name"])
        times.setdefault(int(m.group(1)), {})[int(m.group(2))] = b["real_time"]
    return {k: (v.get(1), v.get(2)) for k, v in sorted(times.items())}


def interleaved_speedup(bench):
    """BM_PendulumInterleaved's figures, from the medians over its rounds of alternating
    segments: {K: (speed-up of 2 threads over the fastest CPU, the best speed-up the CPUs
    allowed)}."""
    cmd = [bench, "--benchmark_filter=BM_PendulumInterleaved/K:(1000|10000)/threads:2/",
           "--benchmark_format=json"]
    data = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    return {int(re.search(r"K:(\d+)", b["name"]).group(1)):
            (b["speed-up over the fastest CPU"], b["the CPUs' bound"])
            for b in data["benchmarks"] if "speed-up over the fastest CPU" in b}


def cpu_speeds(bench, ks, min_time=0.3):
    """BM_Pendulum on 1 thread pinned to each CPU in turn (cpu_speeds.py's run_pinned):
    {K: {cpu: time [us]}}. On a shared virtual machine one CPU can run a fifth or a third slower
    than the other for minutes; the pool's figure is then bounded by the two CPUs' speeds added,
    and an unpinned 1-thread figure depends on which CPU the run landed on."""
    cpus = sorted(os.sched_getaffinity(0))
    return {k: {cpu: run_pinned(bench, f"BM_Pendulum/K:{k}/threads:1/real_time$", cpu, min_time)[0]
                for cpu in cpus}
            for k in ks}


def pool_ceiling(t2, per_cpu):
    """From one K's pinned times and the 2-thread time t2: (each CPU's time as text, 2 threads'
    speed-up over the fastest CPU, the best speed-up the CPUs allow over it)."""
    cpus = " / ".join(f"{t:.0f}" for t in per_cpu.values())
    return cpus, min(per_cpu.values()) / t2, speedup_bound(per_cpu)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build/release", help="the build folder (default build/release)")
    ap.add_argument("--out", default="load-results", help="where to write (default load-results)")
    ap.add_argument("--loads", default=",".join(LOADS), help=f"comma list of {', '.join(LOADS)}")
    ap.add_argument("--experiments", default=",".join(EXPERIMENTS), help="comma list of " + ", ".join(EXPERIMENTS) + ", or none (the pool only)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each experiment per load")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="passed to every experiment (e.g. realtime.scheduling=none)")
    ap.add_argument("--no-pool", action="store_true", help="skip the pool's speed-up")
    ap.add_argument("--same-session", action="store_true",
                    help="start the busy loops in this session (by default each has its own)")
    ap.add_argument("--pool-repetitions", type=int, default=5)
    args = ap.parse_args()
    loads = [s.strip() for s in args.loads.split(",") if s.strip()]
    experiments = [s.strip() for s in args.experiments.split(",") if s.strip() not in ("", "none")]
    for name in loads:
        if name not in LOADS:
            sys.exit(f"load.py: unknown load '{name}' (known: {', '.join(LOADS)})")
    for name in experiments:
        if name not in EXPERIMENTS:
            sys.exit(f"load.py: unknown experiment '{name}' (known: {', '.join(EXPERIMENTS)})")
    exes = {e: os.path.join(args.build, "examples", e, "amppi_" + e) for e in experiments}
    bench = os.path.join(args.build, "benchmarks", "core", "core_solver_bench")
    for path in list(exes.values()) + ([] if args.no_pool else [bench]):
        if not os.access(path, os.X_OK):
            sys.exit(f"load.py: {path} is not built (cmake --build {args.build})")
    extra = [a for kv in args.set for a in ("--set", kv)]
    os.makedirs(args.out, exist_ok=True)
    rows, pools, speeds, interleaved = [], {}, {}, {}
    for load in loads:
        for experiment in experiments:
            for r in range(args.repeat):
                busy = Load(LOADS[load], bound=900, same_session=args.same_session)
                try:
                    row, text = run_experiment(exes[experiment], os.path.join(args.out, load),
                                               f"{experiment}_{r}", extra)
                finally:
                    busy.stop()
                row.update(load=load, experiment=experiment, repeat=r)
                rows.append(row)
                with open(os.path.join(args.out, load, f"{experiment}_{r}.txt"), "w") as f:
                    f.write(text)
                print(f"{load:14s} {experiment:18s} {'PASS' if row['passed'] else 'FAIL'}  "
                      f"late {row.get('late', '?')}/{row.get('plans', '?')}  overran "
                      f"{row.get('overrun_percent', '?')} %  cpu {row['cpu_seconds']} s of "
                      f"{row['wall_seconds']} s  [{row.get('scheduling', '?')}]", flush=True)
        if not args.no_pool:
            busy = Load(LOADS[load], bound=900, same_session=args.same_session)
            # With nothing else running, each CPU's speed just before and just after, so that
            # the table says whether the CPUs were even while the pool ran (beside a load the
            # load's share bounds the pool, not the CPUs' speeds).
            quiet = not LOADS[load]
            try:
                before = cpu_speeds(bench, (1000, 10000)) if quiet else None
                pools[load] = pool_speedup(bench, args.pool_repetitions)
                after = cpu_speeds(bench, (1000, 10000)) if quiet else None
                if quiet:
                    interleaved[load] = interleaved_speedup(bench)
            finally:
                busy.stop()
            if quiet:
                speeds[load] = {k: {c: (before[k][c] + after[k][c]) / 2 for c in before[k]}
                                for k in before}
            for k, (t1, t2) in pools[load].items():
                line = (f"{load:14s} pool K={k}: 1 thread {t1:.0f} us, 2 threads {t2:.0f} us, "
                        f"speed-up {t1 / t2:.2f}x")
                if quiet:
                    cpus, over_fastest, bound = pool_ceiling(t2, speeds[load][k])
                    line += (f"; pinned 1 thread per CPU {cpus} us: {over_fastest:.2f}x the "
                             f"fastest CPU, which the CPUs bound at {bound:.2f}x")
                    if k in interleaved[load]:
                        line += ("; interleaved {:.2f}x of {:.2f}x".format(*interleaved[load][k]))
                print(line, flush=True)
    with open(os.path.join(args.out, "load.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for row in rows:
            w.writerow({k: row.get(k, "") for k in FIELDS})
    with open(os.path.join(args.out, "load.md"), "w") as f:
        f.write("| load | experiment | task | plans released / superseded / late | late % | "
                "controller overruns | skipped | optimisation median / p95 / max [ms] | "
                f"slow plans (> {SLOW_FACTOR}x neighbours; median interval) | CPU / wall [s] |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|\n")
        for load in loads:
            for experiment in experiments:
                for row in (x for x in rows if x["load"] == load and x["experiment"] == experiment):
                    ms = [row.get(k, "") for k in ("optimization_median_s", "optimization_p95_s",
                                                   "optimization_max_s")]
                    ms = " / ".join(f"{1000 * float(v):.0f}" if v and v != "nan" else "-" for v in ms)
                    f.write(f"| {load} | {experiment} | {'pass' if row['passed'] else 'FAIL'} | "
                            f"{row.get('released', '-')} / {row.get('superseded', '-')} / "
                            f"{row.get('late', '-')} | {row.get('late_percent', '-')} | "
                            f"{row.get('control_overruns', '-')} of {row.get('control_periods', '-')} "
                            f"({row.get('overrun_percent', '-')} %) | {row.get('control_skipped', '-')} | "
                            f"{ms} | {slow_text(row)} | {row['cpu_seconds']} / {row['wall_seconds']} |\n")
        if pools:
            f.write("\n| load | K | 1 thread [us] | 2 threads [us] | speed-up | "
                    "1 thread pinned per CPU [us] | 2 threads over the fastest CPU | "
                    "the CPUs' bound (rates added) | interleaved: over the fastest CPU / bound |\n"
                    "|---|---|---|---|---|---|---|---|---|\n")
            for load, by_k in pools.items():
                for k, (t1, t2) in by_k.items():
                    cpus, over_fastest, bound, alternating = "-", "-", "-", "-"
                    if load in speeds:
                        cpus, over, limit = pool_ceiling(t2, speeds[load][k])
                        over_fastest, bound = f"{over:.2f}x", f"{limit:.2f}x"
                    if k in interleaved.get(load, {}):
                        alternating = "{:.2f}x / {:.2f}x".format(*interleaved[load][k])
                    f.write(f"| {load} | {k} | {t1:.0f} | {t2:.0f} | {t1 / t2:.2f}x | {cpus} | "
                            f"{over_fastest} | {bound} | {alternating} |\n")
        if rows:
            f.write(f"\nScheduling obtained: {rows[0].get('scheduling', '?')}\n")
    print(f"wrote {os.path.join(args.out, 'load.md')} and load.csv")
    return 0 if all(r["passed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
