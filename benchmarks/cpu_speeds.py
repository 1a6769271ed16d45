#!/usr/bin/env python3
"""How fast each CPU of this machine is right now: one single-threaded benchmark pinned to each
CPU in turn, in interleaved rounds.

On a shared virtual machine the CPUs need not be equally fast: a virtual CPU whose physical core
is busy with another tenant runs slower, for minutes at a time. A single-threaded figure then
depends on which CPU the run landed on, and a two-threaded one is bounded by the slower CPU
(the pool shares the work, so two CPUs at speeds a and b give at best a + b, not twice the
faster). Run this before and after a benchmark whose figure you report, and report the spread
with it: a multi-threaded target "on a quiet machine" means CPUs within a few per cent of each
other.

    python3 benchmarks/cpu_speeds.py --build build/release
    python3 benchmarks/cpu_speeds.py --filter 'BM_PaperUpdate/threads:1/grip:1/snapshots:1' \\
        --binary benchmarks/bullet/bullet_bench

Never a test: it measures the machine, not the code.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys


def run_pinned(binary, bench_filter, cpu, min_time):
    """One run of `binary` restricted to `cpu`; the benchmark's real time (its own unit)."""
    out = subprocess.run(
        [binary, f"--benchmark_filter={bench_filter}", f"--benchmark_min_time={min_time}",
         "--benchmark_format=json"],
        check=True, capture_output=True, text=True,
        preexec_fn=lambda: os.sched_setaffinity(0, {cpu}))
    runs = [b for b in json.loads(out.stdout)["benchmarks"] if b.get("run_type") == "iteration"]
    if not runs:
        raise SystemExit(f"cpu_speeds.py: no benchmark matches {bench_filter!r} in {binary}")
    return runs[0]["real_time"], runs[0]["time_unit"]


def speedup_bound(times):
    """The best speed-up over the fastest CPU alone that all the CPUs allow together, from each
    CPU's time for the same work ({cpu: time}): their rates add."""
    fastest = min(times.values())
    return sum(fastest / t for t in times.values())


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", default="build/release", help="the build folder")
    parser.add_argument("--binary", default="benchmarks/core/core_solver_bench",
                        help="benchmark binary, relative to the build folder")
    parser.add_argument("--filter", default="BM_Pendulum/K:1000/threads:1/",
                        help="a single-threaded benchmark (regular expression)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds per CPU")
    parser.add_argument("--min-time", type=float, default=0.5, help="seconds per run")
    args = parser.parse_args()
    if args.rounds < 1 or args.min_time <= 0:
        parser.error("--rounds must be at least 1 and --min-time positive")
    binary = os.path.join(args.build, args.binary)
    if not os.access(binary, os.X_OK):
        raise SystemExit(f"cpu_speeds.py: {binary} is not an executable (build it first)")
    cpus = sorted(os.sched_getaffinity(0))
    times = {cpu: [] for cpu in cpus}
    unit = ""
    for _ in range(args.rounds):
        for cpu in cpus:
            t, unit = run_pinned(binary, args.filter, cpu, args.min_time)
            times[cpu].append(t)
    medians = {cpu: statistics.median(v) for cpu, v in times.items()}
    fastest = min(medians.values())
    print(f"{args.filter} pinned per CPU, median of {args.rounds} rounds:")
    for cpu in cpus:
        print(f"  CPU {cpu}: {medians[cpu]:.4g} {unit} ({medians[cpu] / fastest:.2f}x the fastest)"
              f"  rounds: {', '.join(f'{t:.4g}' for t in times[cpu])}")
    slowest = max(medians.values())
    spread = slowest / fastest - 1.0
    print(f"spread: {100 * spread:.0f} %")
    if len(cpus) > 1:
        best = speedup_bound(medians)
        print(f"best possible speed-up over the fastest CPU alone with {len(cpus)} threads: "
              f"{best:.2f}x")
    if spread > 0.10:
        print("the CPUs differ by more than 10 %: multi-threaded figures measure the machine now",
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
