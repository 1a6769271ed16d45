#!/usr/bin/env python3
"""Scenario sweep: runs the door and valve examples over randomized scenes, in parallel.

Families of scenes are data (sweeps/families.json; docs/sweeps.md explains the format). For a
seed and a count per family the scene list is fixed, so a sweep can be split into shards
(--shard 3/8) that separate machines run, and `summarize` merges what they wrote.

    python3 scripts/sweep.py run --count 20 --seed 1 --out results/sweep
    python3 scripts/sweep.py run --families door_physics,door_sensing --count 5 --jobs 2
    python3 scripts/sweep.py run --count 20 --shard 3/8 --out results/sweep   # one of 8 shards
    python3 scripts/sweep.py summarize results/sweep   # table + plots from every shard's rows
    python3 scripts/sweep.py list --count 2            # the scenes, without running them

Each scene runs `amppi_<example> --quiet --output DIR/<family>/<scene>.csv --set KEY=VALUE...`;
its row (scenes*.csv) holds the parameters, pass/fail, the failed criteria with their details,
the exit code and the times. The summary (summary.md) has one line per family; the plots
(success_<family>.png, matplotlib when available) show pass/fail against each parameter.
Python 3 standard library only, plus matplotlib for the plots.
"""

import argparse
import concurrent.futures
import csv
import json
import math
import os
import random
import re
import shlex
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_FAMILIES = os.path.join(ROOT, "sweeps", "families.json")
DEFAULT_BUILD = os.path.join(ROOT, "build", "release")
EXAMPLES = {"door": "door", "valve": "valve", "valve_disturbance": "valve_disturbance"}
CRITERION = re.compile(r"^\s*\[(PASS|FAIL)\] ([^:]+): (.*)$")
SIMULATED = re.compile(r"^\S+: ([0-9.]+) s simulated")
ROW_FIELDS = ["family", "index", "scene", "example", "passed", "failed_criteria", "details",
              "exit_code", "wall_seconds", "simulated_seconds", "parameters", "command"]


class SweepError(Exception):
    """A malformed families file or command line: the message names what is wrong."""


def _evaluate(expr, drawn, where):
    if isinstance(expr, (int, float)):
        return float(expr)
    if not isinstance(expr, str):
        raise SweepError(f"{where}: expected a number or an expression, got {expr!r}")
    names = {"p": drawn, "pi": math.pi, "sqrt": math.sqrt, "min": min, "max": max,
             "abs": abs}
    try:
        value = eval(expr, {"__builtins__": {}}, names)  # noqa: S307 (our own data file)
    except Exception as e:  # the message names the expression
        raise SweepError(f"{where}: cannot evaluate {expr!r}: {e}") from None
    return float(value)


def draw(spec, rng, drawn, where):
    """One value of a parameter spec (see sweeps/families.json's _comment)."""
    if not isinstance(spec, dict):
        return spec
    if len(spec) == 0:
        raise SweepError(f"{where}: empty spec")
    if "uniform" in spec:
        lo, hi = (_evaluate(v, drawn, where) for v in spec["uniform"])
        if not lo <= hi:
            raise SweepError(f"{where}: uniform range [{lo}, {hi}] is empty")
        return rng.uniform(lo, hi)
    if "int" in spec:
        lo, hi = (int(_evaluate(v, drawn, where)) for v in spec["int"])
        if not lo <= hi:
            raise SweepError(f"{where}: int range [{lo}, {hi}] is empty")
        return rng.randint(lo, hi)
    if "choice" in spec:
        if not spec["choice"]:
            raise SweepError(f"{where}: empty choice")
        return rng.choice(spec["choice"])
    if "factor" in spec:
        lo, hi = (_evaluate(v, drawn, where) for v in spec["factor"])
        return _evaluate(spec.get("of", 1.0), drawn, where) * rng.uniform(lo, hi)
    if "vector" in spec:
        return [draw(s, rng, drawn, f"{where}[{i}]") for i, s in enumerate(spec["vector"])]
    if "direction" in spec:
        lo, hi = (_evaluate(v, drawn, where) for v in spec["direction"])
        while True:  # uniform on the sphere
            v = [rng.gauss(0.0, 1.0) for _ in range(3)]
            n = math.sqrt(sum(c * c for c in v))
            if n > 1e-9:
                break
        norm = rng.uniform(lo, hi)
        return [norm * c / n for c in v]
    raise SweepError(f"{where}: unknown spec {json.dumps(spec)} (uniform, int, choice, factor, "
                     "vector or direction)")


def load_families(path):
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SweepError(f"{path}: {e}") from None
    if not isinstance(data.get("families"), dict) or not data["families"]:
        raise SweepError(f"{path}: expected an object 'families' with at least one family")
    for name, fam in data["families"].items():
        if fam.get("example") not in EXAMPLES:
            raise SweepError(f"{path}: family {name}: example must be one of "
                             f"{', '.join(EXAMPLES)}, not {fam.get('example')!r}")
        if not isinstance(fam.get("params", {}), dict):
            raise SweepError(f"{path}: family {name}: params must be an object")
    return data


def parse_settings(items):
    """--set KEY=VALUE items as a dict; VALUE is read as JSON where it is JSON, else a string."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise SweepError(f"--set {item}: expected KEY=VALUE")
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out


def scenes(data, names, count, seed, extra=None):
    """The scene list: for each family in `names`, `count` scenes drawn from (seed, family);
    `extra` (--set) is given to every scene, over the file's and the family's `set`. It may not
    name a parameter the family draws: that would be another family."""
    out = []
    extra = extra or {}
    for name in names:
        fam = data["families"][name]
        drawn_keys = sorted(set(extra) & set(fam.get("params", {})))
        if drawn_keys:
            raise SweepError(f"--set {drawn_keys[0]}: family {name} draws it; change the family "
                             "in the file instead")
        for i in range(count):
            rng = random.Random(f"{seed}:{name}:{i}")
            drawn = {}
            for key, spec in fam.get("params", {}).items():
                drawn[key] = draw(spec, rng, drawn, f"{name}.{key}")
            settings = dict(data.get("set", {}))
            settings.update(fam.get("set", {}))
            settings.update(extra)
            settings.update(drawn)
            # Each scene also gets its own solver seed: the sweep measures the planner, not one
            # lucky stream.
            settings.setdefault("solver.seed", rng.randint(0, 10**6))
            out.append({"family": name, "index": i, "scene": f"{name}_{i:03d}",
                        "example": fam["example"], "parameters": drawn, "settings": settings})
    return out


def format_value(v):
    if isinstance(v, float):
        return repr(round(v, 6))
    return json.dumps(v)


def command_for(scene, build, out):
    binary = os.path.join(build, "examples", scene["example"], "amppi_" + scene["example"])
    log = os.path.join(out, scene["family"], scene["scene"] + ".csv")
    cmd = [binary, "--quiet", "--output", log]
    for key, value in scene["settings"].items():
        cmd += ["--set", f"{key}={format_value(value)}"]
    return cmd


def run_scene(scene, build, out, timeout):
    cmd = command_for(scene, build, out)
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        text, code = proc.stdout + proc.stderr, proc.returncode
    except subprocess.TimeoutExpired as e:
        text = (e.stdout or b"").decode(errors="replace") if isinstance(e.stdout, bytes) else ""
        code = "timeout"
    except OSError as e:
        text, code = str(e), "cannot-run"
    wall = time.monotonic() - start
    failed, details, simulated = [], [], ""
    for line in text.splitlines():
        m = CRITERION.match(line)
        if m:
            if m.group(1) == "FAIL":
                failed.append(m.group(2))
            details.append(f"{m.group(1)} {m.group(2)}: {m.group(3)}")
        m = SIMULATED.match(line)
        if m:
            simulated = m.group(1)
    if code not in (0, 1) and not failed:
        # A configuration error, a crash or a time-out: the last lines say which.
        failed.append(f"exit {code}")
        details.append(" | ".join(text.strip().splitlines()[-3:]))
    with open(os.path.join(out, scene["family"], scene["scene"] + ".txt"), "w") as f:
        f.write(shlex.join(cmd) + "\n\n" + text)
    return {"family": scene["family"], "index": scene["index"], "scene": scene["scene"],
            "example": scene["example"], "passed": int(code == 0),
            "failed_criteria": "; ".join(failed), "details": " || ".join(details),
            "exit_code": code, "wall_seconds": f"{wall:.1f}",
            "simulated_seconds": simulated, "parameters": json.dumps(scene["parameters"]),
            "command": shlex.join(cmd)}


def parse_shard(text):
    m = re.fullmatch(r"(\d+)/(\d+)", text or "1/1")
    if not m or not 1 <= int(m.group(1)) <= int(m.group(2)):
        raise SweepError(f"--shard {text}: expected I/N with 1 <= I <= N, e.g. 3/8")
    return int(m.group(1)), int(m.group(2))


def selected_families(data, text):
    if not text:
        return list(data["families"])
    names = [n.strip() for n in text.split(",") if n.strip()]
    for n in names:
        if n not in data["families"]:
            raise SweepError(f"--families: no family {n!r} (there are: "
                             f"{', '.join(data['families'])})")
    return names


def command_run(args):
    data = load_families(args.file)
    names = selected_families(data, args.families)
    shard, shards = parse_shard(args.shard)
    todo = [s for k, s in enumerate(scenes(data, names, args.count, args.seed,
                                           parse_settings(args.set)))
            if k % shards == shard - 1]
    for s in todo:
        binary = command_for(s, args.build, args.out)[0]
        if not os.access(binary, os.X_OK):
            raise SweepError(f"{binary}: not built (cmake --build --preset release)")
    for name in names:
        os.makedirs(os.path.join(args.out, name), exist_ok=True)
    rows_path = os.path.join(args.out, f"scenes_shard{shard}of{shards}.csv")
    rows, lock = [], threading.Lock()
    start = time.monotonic()
    with open(rows_path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=ROW_FIELDS)
        writer.writeheader()
        with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(run_scene, s, args.build, args.out, args.timeout) for s in todo]
            for future in concurrent.futures.as_completed(futures):
                row = future.result()
                with lock:
                    rows.append(row)
                    writer.writerow(row)
                    f.flush()
                    done = len(rows)
                    passed = sum(r["passed"] for r in rows)
                    elapsed = time.monotonic() - start
                    left = elapsed / done * (len(todo) - done)
                    status = "PASS" if row["passed"] else "FAIL " + row["failed_criteria"]
                    print(f"[{done}/{len(todo)}] {row['scene']}: {status} ({row['wall_seconds']} s)"
                          f"  -  {passed} passed, {done - passed} failed, "
                          f"{elapsed / 60:.1f} min, ~{left / 60:.1f} min left", flush=True)
    print(f"rows: {rows_path}")
    return summarize(args.out, data, args.min_success)


def read_rows(out):
    rows = []
    for name in sorted(os.listdir(out)):
        if name.startswith("scenes") and name.endswith(".csv"):
            with open(os.path.join(out, name), newline="") as f:
                rows += list(csv.DictReader(f))
    if not rows:
        raise SweepError(f"{out}: no scenes*.csv rows to summarize")
    return rows


def summarize(out, data=None, min_success=None):
    rows = read_rows(out)
    families = {}
    for r in rows:
        families.setdefault(r["family"], []).append(r)
    lines = ["| family | example | scenes | passed | success | failed criteria (count) |",
             "|---|---|---|---|---|---|"]
    total = passed_total = 0
    for name, rs in families.items():
        passed = sum(int(r["passed"]) for r in rs)
        counts = {}
        for r in rs:
            for c in filter(None, r["failed_criteria"].split("; ")):
                counts[c] = counts.get(c, 0) + 1
        why = ", ".join(f"{c} ({n})" for c, n in sorted(counts.items(), key=lambda x: -x[1]))
        lines.append(f"| {name} | {rs[0]['example']} | {len(rs)} | {passed} | "
                     f"{100.0 * passed / len(rs):.0f} % | {why or '-'} |")
        total += len(rs)
        passed_total += passed
    lines.append(f"| **all** | | {total} | {passed_total} | "
                 f"{100.0 * passed_total / total:.0f} % | |")
    text = "\n".join(lines)
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write(text + "\n")
    print(text)
    plot(out, families)
    broken = [r["scene"] for r in rows if str(r["exit_code"]) not in ("0", "1")]
    if broken:
        # A crash, a configuration error or a time-out is never a task result.
        print(f"sweep: {len(broken)} scene(s) ended without a verdict (see their .txt): "
              f"{', '.join(broken)}", file=sys.stderr)
        return 2
    if min_success is not None and passed_total < min_success * total:
        print(f"sweep: {passed_total} of {total} scenes passed, below the "
              f"{100 * min_success:.0f} % asked for", file=sys.stderr)
        return 1
    return 0


def plot(out, families):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("sweep: matplotlib not found, no plots (scripts/install_deps.sh installs it)")
        return
    for name, rs in families.items():
        params = {}
        for r in rs:
            for k, v in json.loads(r["parameters"]).items():
                if isinstance(v, list):  # a vector: its norm (a force) or its entries
                    for i, c in enumerate(v):
                        params.setdefault(f"{k}[{i}]", []).append((c, int(r["passed"])))
                else:
                    params.setdefault(k, []).append((v, int(r["passed"])))
        numeric = {k: v for k, v in params.items()
                   if all(isinstance(x, (int, float)) for x, _ in v)
                   and len({x for x, _ in v}) > 1}
        categorical = {k: v for k, v in params.items() if k not in numeric
                       and len({str(x) for x, _ in v}) > 1}
        keys = list(numeric) + list(categorical)
        if not keys:
            continue
        cols = min(3, len(keys))
        rows_n = math.ceil(len(keys) / cols)
        fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 2.8 * rows_n), squeeze=False)
        for ax, key in zip(axes.flat, keys):
            pts = params[key]
            if key in numeric:
                xs = [x for x, _ in pts]
                ok = [x for x, p in pts if p]
                bad = [x for x, p in pts if not p]
                ax.scatter(ok, [1] * len(ok), marker="o", color="tab:green", label="pass")
                ax.scatter(bad, [0] * len(bad), marker="x", color="tab:red", label="fail")
                lo, hi = min(xs), max(xs)
                bins = 5
                centres, rates = [], []
                for b in range(bins):
                    a, c = lo + (hi - lo) * b / bins, lo + (hi - lo) * (b + 1) / bins
                    inside = [p for x, p in pts if a <= x < c or (b == bins - 1 and x == hi)]
                    if inside:
                        centres.append(0.5 * (a + c))
                        rates.append(sum(inside) / len(inside))
                ax.plot(centres, rates, color="tab:blue", label="success rate (5 bins)")
            else:
                labels = sorted({str(x) for x, _ in pts})
                rates = [sum(p for x, p in pts if str(x) == l) / sum(1 for x, _ in pts
                                                                      if str(x) == l)
                         for l in labels]
                ax.bar(labels, rates, color="tab:blue")
            ax.set_xlabel(key)
            ax.set_ylabel("pass (1) / fail (0)")
            ax.set_ylim(-0.1, 1.1)
        for ax in list(axes.flat)[len(keys):]:
            ax.axis("off")
        axes.flat[0].legend(fontsize=7, loc="center left")
        passed = sum(int(r["passed"]) for r in rs)
        fig.suptitle(f"{name}: {passed} of {len(rs)} scenes passed")
        fig.tight_layout()
        path = os.path.join(out, f"success_{name}.png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        print(f"plot: {path}")


def command_list(args):
    data = load_families(args.file)
    names = selected_families(data, args.families)
    shard, shards = parse_shard(args.shard)
    for k, s in enumerate(scenes(data, names, args.count, args.seed, parse_settings(args.set))):
        if k % shards == shard - 1:
            print(s["scene"], shlex.join(command_for(s, args.build, args.out)))
    return 0


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("run", "list"):
        p = sub.add_parser(name)
        p.add_argument("--file", default=DEFAULT_FAMILIES, help="families (JSON)")
        p.add_argument("--families", default="", help="comma-separated names (default: all)")
        p.add_argument("--count", type=int, default=20, help="scenes per family")
        p.add_argument("--seed", type=int, default=1, help="draws the scenes")
        p.add_argument("--shard", default="1/1", help="I/N: run every N-th scene from the I-th")
        p.add_argument("--build", default=DEFAULT_BUILD, help="build folder with the examples")
        p.add_argument("--out", default=os.path.join(ROOT, "results", "sweep"))
        p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                       help="scenes run at once (default: the cores)")
        p.add_argument("--timeout", type=float, default=1800.0, help="per scene [s]")
        p.add_argument("--min-success", type=float, default=None,
                       help="exit 1 when fewer than this share (0-1) of all scenes passed")
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="a setting for every scene (repeatable), over the file's `set`")
    p = sub.add_parser("summarize")
    p.add_argument("out", help="a sweep's --out folder (every shard's rows are merged)")
    p.add_argument("--min-success", type=float, default=None)
    args = parser.parse_args(argv)
    try:
        if args.command == "summarize":
            return summarize(args.out, None, args.min_success)
        if args.count < 1 or getattr(args, "jobs", 1) < 1:
            raise SweepError("--count and --jobs must be at least 1")
        if args.command == "list":
            return command_list(args)
        return command_run(args)
    except SweepError as e:
        print(f"sweep: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
