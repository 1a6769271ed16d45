#!/usr/bin/python3
"""Renders the paper's figures from the examples' logs (Debian's python3-matplotlib).

usage: plot.py RESULTS_DIR [--runs NAME,...]

For each run of --runs (default: door,valve,valve_disturbance) it reads NAME.csv (one row
per logged controller period), NAME_plans.csv (one row per plan) and NAME_meta.json (geometry;
"clock" and "latency_model" name the run's clock and latency model, "unknown" on the timing
figure when they are absent) and writes:
  door_path.png          top-down path of the AM and the door (Fig. 5)
  door_costs.png         cost terms and door angle tracking (Fig. 6)
  valve_angle.png        valve angle tracking with alternating references (Fig. 7)
  valve_disturbance.png  continuous rotation with disturbances (Fig. 8)
  NAME_timing.png        optimization times, applied latencies and times between releases,
                         hook contact shaded, clock and latency model named (Fig. 9)
A run's missing log, plans or meta file is an error naming it (exit 1), as is a figure that was
not written: a figure must never vanish quietly.
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    columns = {k: [] for k in rows[0]}
    for r in rows:
        for k, v in r.items():
            try:
                columns[k].append(float(v))
            except ValueError:
                columns[k].append(v)
    return columns


def spans(times, flags):
    """[start, end) intervals where flags is true."""
    out, start = [], None
    for t, f in zip(times, flags):
        if f and start is None:
            start = t
        if not f and start is not None:
            out.append((start, t))
            start = None
    if start is not None:
        out.append((start, times[-1]))
    return out


def shade(ax, intervals, color, label):
    for i, (a, b) in enumerate(intervals):
        ax.axvspan(a, b, color=color, alpha=0.15, lw=0, label=label if i == 0 else None)


def interaction_spans(log):
    return spans(log["time"], [m == "interaction" for m in log["mode"]])


def plot_path(log, meta, out):
    fig, ax = plt.subplots(figsize=(6, 5.5))
    t = log["time"]
    modes = log["mode"]
    inter = [i for i, m in enumerate(modes) if m == "interaction"]
    t0 = t[inter[0]] if inter else 0.0
    for mode, style, color, label in (("approach", "--", "tab:purple", "approach"),
                                      ("retreat", "--", "tab:red", "retreat")):
        idx = [i for i, m in enumerate(modes) if m == mode]
        if idx:
            ax.plot([log["x"][i] for i in idx], [log["y"][i] for i in idx], style, color=color,
                    label=label)
    if inter:
        sc = ax.scatter([log["x"][i] for i in inter], [log["y"][i] for i in inter],
                        c=[t[i] - t0 for i in inter], s=3, cmap="viridis", label="interaction (body)")
        ax.scatter([log["ee_x"][i] for i in inter], [log["ee_y"][i] for i in inter],
                   c=[t[i] - t0 for i in inter], s=1, cmap="viridis", marker=".")
        fig.colorbar(sc, ax=ax, label="time since interaction start [s]")
    if meta and meta.get("object") == "door":
        hx, hy = meta["hinge"][:2]
        w = meta["width"]
        for angle, ls, lab in ((log["object_angle"][0], "-", "door, start"),
                               (log["object_angle"][-1], ":", "door, end")):
            yaw = meta["closed_yaw"] + meta["opening_sign"] * angle
            ax.plot([hx, hx + w * math.cos(yaw)], [hy, hy + w * math.sin(yaw)], ls, color="k",
                    lw=3, label=lab)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Door: top-down view (Fig. 5)")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


def plot_costs_and_angle(log, out, title, angle_unit_deg):
    cost_cols = [k for k in log if k.startswith("cost_")]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    t = log["time"]
    for k in cost_cols:
        a1.plot(t, log[k], label=k[5:])
    a1.set_ylabel("stage cost")
    a1.set_yscale("symlog", linthresh=1.0)
    a1.legend(fontsize=8, ncol=3)
    shade(a1, interaction_spans(log), "tab:blue", "interaction")
    scale = 180.0 / math.pi if angle_unit_deg else 1.0
    a2.plot(t, [v * scale for v in log["object_angle"]], label="angle")
    a2.plot(t, [v * scale for v in log["object_reference"]], "--", label="reference")
    a2.set_ylabel("door angle [deg]" if angle_unit_deg else "angle [rad]")
    a2.set_xlabel("time [s]")
    shade(a2, interaction_spans(log), "tab:blue", "interaction")
    a2.legend(fontsize=8)
    a1.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


def plot_angle(log, out, title, disturbance):
    fig, ax = plt.subplots(figsize=(8, 3.8))
    t = log["time"]
    ax.plot(t, log["object_angle"], label="valve angle")
    ax.plot(t, log["object_reference"], "--", label="reference")
    shade(ax, interaction_spans(log), "tab:blue", "interaction")
    if disturbance:
        shade(ax, spans(t, [d > 0.5 for d in log["disturbed"]]), "tab:red", "disturbance")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("angle [rad]")
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


def clock_description(meta):
    """Which clock and latency model made the run, from NAME_meta.json ("unknown" if absent)."""
    clock = meta.get("clock") or "unknown"
    latency = meta.get("latency_model") or "unknown"
    text = "clock: %s, latency model: %s" % (clock, latency)
    if clock == "simulated" and latency == "fixed":
        text += (r" (a plan is ready its fixed latency after its start, whatever its"
                 r" $\Delta t_{opt}$)")
    return text


def most_common(values, digits=6):
    """The most frequent value, rounded to `digits` decimals (None when there are none)."""
    counts = {}
    for v in values:
        counts[round(v, digits)] = counts.get(round(v, digits), 0) + 1
    return max(counts, key=counts.get) if counts else None


def plot_timing(plans, log, meta, out, title):
    """Fig. 9: optimization times, the latency the runtime used and the times between releases,
    with contact shaded and the clock and latency model named."""
    fig, ax = plt.subplots(figsize=(8, 4.7))
    start = plans["start_time"]
    if log and "hook_contact" in log:
        shade(ax, spans(log["time"], [c > 0.5 for c in log["hook_contact"]]), "tab:green",
              "hook in contact")
    ax.plot(start, plans["optimization_seconds"], ".", ms=3, color="tab:blue",
            label=r"$\Delta t_{opt}$: optimization time of each plan (measured)")
    if "ready_time" in plans:
        ax.plot(start, [r - s for s, r in zip(start, plans["ready_time"])], "_", ms=4,
                color="tab:orange", label="latency the runtime applied (ready $-$ start)")
    released = sorted(r for r, o in zip(plans["release_time"], plans["outcome"])
                      if o == "released")
    period = None
    if len(released) > 1:
        between = [b - a for a, b in zip(released, released[1:])]
        ax.step(released[1:], between, where="post", color="tab:purple",
                label=r"$\Delta t_r$: time between releases")
        period = most_common(between)
    late = [s for s, o in zip(start, plans["outcome"]) if o == "late"]
    if late:
        ax.plot(late, [0.0] * len(late), "rx", label="late plan (dropped), at its start")
    if period:
        ax.axhline(period, color="gray", ls=":", lw=1,
                   label="release period, %.3g s" % period)
    ax.set_xlabel("time [s] (plans at their start, releases at their release)")
    ax.set_ylabel("duration [s]")
    ax.set_ylim(bottom=-0.02)
    # Below the axes, where it hides no point.
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2,
              frameon=False)
    ax.set_title(title + "\n" + clock_description(meta), fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


RUNS = ("door", "valve", "valve_disturbance")


def figures_of(name):
    """The figures a run's logs give."""
    main = {"door": ["door_path.png", "door_costs.png"], "valve": ["valve_angle.png"],
            "valve_disturbance": ["valve_disturbance.png"]}[name]
    return main + [name + "_timing.png"]


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    runs = list(RUNS)
    if len(argv) == 3 and argv[1] == "--runs":
        runs = [r for r in argv[2].split(",") if r]
        argv = argv[:1]
    if len(argv) != 1 or not runs or any(r not in RUNS for r in runs):
        print(__doc__, file=sys.stderr)
        return 2
    d = argv[0]
    missing = [os.path.join(d, name + suffix) for name in runs
               for suffix in (".csv", "_plans.csv", "_meta.json")
               if not os.path.isfile(os.path.join(d, name + suffix))]
    if missing:
        print("plot.py: missing " + ", ".join(missing) + " (run the examples first: "
              "scripts/run_examples.sh)", file=sys.stderr)
        return 1
    made = []
    for name in runs:
        log = read_csv(os.path.join(d, name + ".csv"))
        plans = read_csv(os.path.join(d, name + "_plans.csv"))
        with open(os.path.join(d, name + "_meta.json"), encoding="utf-8") as f:
            meta = json.load(f)
        for path, rows in ((name + ".csv", log), (name + "_plans.csv", plans)):
            if not rows:
                print("plot.py: %s has no rows" % os.path.join(d, path), file=sys.stderr)
                return 1
        if name == "door":
            plot_path(log, meta, os.path.join(d, "door_path.png"))
            plot_costs_and_angle(log, os.path.join(d, "door_costs.png"),
                                 "Door: cost terms and angle (Fig. 6)", True)
        elif name == "valve":
            plot_angle(log, os.path.join(d, "valve_angle.png"),
                       "Valve: alternating references (Fig. 7)", False)
        else:
            plot_angle(log, os.path.join(d, "valve_disturbance.png"),
                       "Valve: continuous rotation with disturbances (Fig. 8)", True)
        plot_timing(plans, log, meta, os.path.join(d, name + "_timing.png"),
                    name + ": optimization and release times (Fig. 9)")
        made += figures_of(name)
    absent = [f for f in made if not os.path.isfile(os.path.join(d, f))
              or os.path.getsize(os.path.join(d, f)) == 0]
    if absent:
        print("plot.py: not written: " + ", ".join(absent), file=sys.stderr)
        return 1
    print("plot.py: wrote " + ", ".join(made) + " in " + d)
    return 0


if __name__ == "__main__":
    sys.exit(main())
