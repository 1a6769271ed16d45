#!/usr/bin/env python3
"""Writes the 3-D replay page of one run, and optionally PNG snapshots of it.

    python3 scripts/replay.py LOG.csv [-o OUT.html]
    python3 scripts/replay.py LOG.csv --snapshots 2,6.5,12,20 --snapshot-dir DIR
    python3 scripts/replay.py LOG.csv --snapshots auto --snapshot-dir DIR

Reads the run's CSV log and its LOG_meta.json (the geometry the run used) and writes one
self-contained HTML page (default: LOG.html next to the log) that opens from disk with no
server and no network: the log as JSON, three.js (viewer/dist/three-bundle.js, built from the
npm package in viewer/) and the viewer (viewer/src/app.js) are all inlined. With --snapshots,
headless Chromium renders the page at those times from a fixed camera (DIR/STEM_<t>s.png);
--snapshots auto picks the paper's Fig. 4 instants from the log's modes and object angle
(DIR/STEM_approach.png, _insertion, _pull, _retreat).

A log with missing or malformed columns still gives a page, which shows what is wrong, and the
command exits 2 naming the column. Python 3 standard library only. See docs/viewer.md.
"""

import argparse
import csv
import json
import math
import html
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VIEWER = os.path.join(ROOT, "viewer")
TEMPLATE = os.path.join(VIEWER, "template.html")
APP = os.path.join(VIEWER, "src", "app.js")
BUNDLE = os.path.join(VIEWER, "dist", "three-bundle.js")
BUNDLE_SOURCES = [os.path.join(VIEWER, "src", "vendor.js"), os.path.join(VIEWER, "package.json")]

MODES = ("approach", "interaction", "retreat", "done")  # runtime::to_string(Mode)
REQUIRED = ("time", "mode", "x", "y", "z", "roll", "pitch", "yaw", "object_angle", "hook_force")
# Columns that come as a whole or not at all.
GROUPS = {
    "reference pose": ("ref_x", "ref_y", "ref_z", "ref_roll", "ref_pitch", "ref_yaw"),
    "end effector": ("ee_x", "ee_y", "ee_z"),
    "hook force vector": ("hook_fx", "hook_fy", "hook_fz"),
    "disturbance force": ("disturbance_fx", "disturbance_fy", "disturbance_fz"),
    "wrench": ("wrench_fx", "wrench_fy", "wrench_fz"),
}
OPTIONAL = ("object_reference", "hook_contact", "unwanted_contact", "disturbed")
FLAGS = ("hook_contact", "unwanted_contact", "disturbed")

AM_DEFAULTS = {"body_radius": 0.2, "body_height": 0.3, "rod_length": 0.6, "hook_length": 0.05,
               "rod_radius": 0.0075}
DOOR_DEFAULTS = {"hinge": [0.0, 0.0, 0.5], "heading": 0.0, "hinge_side": "right", "width": 0.36,
                 "height": 0.75, "thickness": 0.018, "max_angle": math.pi / 2}
HANDLE_DEFAULTS = {"length": 0.16, "standoff": 0.057, "radius": 0.01, "leg_radius": 0.008,
                   "leg_inset": 0.045, "edge_offset": 0.04, "height": 0.375}
VALVE_DEFAULTS = {"centre": [0.0, 0.0, 1.0], "heading": 0.0, "radius": 0.11,
                  "rim_section_radius": 0.01, "spokes": 3, "spoke_radius": 0.01,
                  "hub_radius": 0.02, "hub_height": 0.03}


class LogError(Exception):
    """A problem with the log or its metadata; the message names the column or key."""


def meta_path(log):
    stem = log[:-4] if log.endswith(".csv") else log
    return stem + "_meta.json"


def _number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def resolve_geometry(meta, meta_name):
    """The geometry the page draws: the metadata's keys, the paper's defaults for the rest.

    Returns (geometry, note, errors)."""
    errors = []
    defaulted = []

    def take(source, defaults, prefix):
        out = {}
        for key, default in defaults.items():
            if key in source:
                value = source[key]
                if key == "hinge_side":
                    ok = value in ("right", "left")
                elif isinstance(default, list):
                    ok = isinstance(value, list) and len(value) == 3 and all(map(_number, value))
                elif key == "spokes":
                    ok = _number(value) and value == int(value) and value >= 1
                else:
                    ok = _number(value)
                if not ok:
                    errors.append("%s: key \"%s%s\" is malformed: %s" %
                                  (meta_name, prefix, key, json.dumps(value)))
                out[key] = value
            else:
                out[key] = default
                defaulted.append(prefix + key)
        return out

    obj = meta.get("object")
    if obj not in ("door", "valve"):
        errors.append("%s: key \"object\" must be \"door\" or \"valve\", not %s" %
                      (meta_name, json.dumps(obj)))
        return None, "", errors
    if obj == "door":
        source = dict(meta)
        # The first logs' names: closed_yaw for heading, opening_sign -1 for a left hinge.
        if "heading" not in source and _number(source.get("closed_yaw")):
            source["heading"] = source["closed_yaw"]
        if "hinge_side" not in source and source.get("opening_sign") == -1:
            source["hinge_side"] = "left"
        geometry = take(source, DOOR_DEFAULTS, "")
        handle = meta.get("handle", {})
        if not isinstance(handle, dict):
            errors.append("%s: key \"handle\" is not an object" % meta_name)
            handle = {}
        geometry["handle"] = take(handle, HANDLE_DEFAULTS, "handle.")
    else:
        geometry = take(meta, VALVE_DEFAULTS, "")
        geometry["spokes"] = int(geometry["spokes"]) if _number(geometry["spokes"]) else 3
    am = meta.get("am", {})
    if not isinstance(am, dict):
        errors.append("%s: key \"am\" is not an object" % meta_name)
        am = {}
    geometry["am"] = take(am, AM_DEFAULTS, "am.")
    geometry["object"] = obj
    if defaulted:
        note = "geometry: defaults (old log)"
        geometry["defaulted"] = defaulted  # the page lists them in the note's tooltip
    else:
        note = "geometry: from " + os.path.basename(meta_name)
    return geometry, note, errors


def read_log(path):
    """The log's columns: {name: [float]} and the modes; raises LogError naming the column."""
    name = os.path.basename(path)
    try:
        handle = open(path, newline="")
    except OSError as e:
        raise LogError("%s: cannot read the log: %s" % (path, e.strerror))
    with handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if not header:
            raise LogError("%s: the log is empty (no header line)" % name)
        header = [h.strip() for h in header]
        duplicates = sorted({h for h in header if header.count(h) > 1})
        if duplicates:
            raise LogError("%s: column \"%s\" appears more than once" % (name, duplicates[0]))
        missing = [c for c in REQUIRED if c not in header]
        for group, columns in GROUPS.items():
            present = [c for c in columns if c in header]
            if present and len(present) < len(columns):
                missing += [c for c in columns if c not in header]
        if missing:
            raise LogError("%s: missing column%s %s" % (
                name, "s" if len(missing) > 1 else "", ", ".join('"%s"' % c for c in missing)))
        wanted = [c for c in header if c in REQUIRED or c in OPTIONAL or c.startswith("cost_")
                  or any(c in g for g in GROUPS.values())]
        index = {c: header.index(c) for c in wanted}
        columns = {c: [] for c in wanted if c != "mode"}
        modes = []
        for row in reader:
            line = reader.line_num
            if not row or all(not f.strip() for f in row):
                continue
            if len(row) != len(header):
                raise LogError("%s line %d: %d fields, the header has %d" %
                               (name, line, len(row), len(header)))
            mode = row[index["mode"]].strip()
            if mode not in MODES:
                raise LogError("%s line %d: column \"mode\" is \"%s\", not one of %s" %
                               (name, line, mode, ", ".join(MODES)))
            modes.append(mode)
            for c, values in columns.items():
                text = row[index[c]].strip()
                try:
                    value = float(text)
                except ValueError:
                    raise LogError("%s line %d: column \"%s\" is not a number: \"%s\"" %
                                   (name, line, c, text)) from None
                if not math.isfinite(value) and not c.startswith("cost_"):
                    raise LogError("%s line %d: column \"%s\" is not finite: \"%s\"" %
                                   (name, line, c, text))
                values.append(value)
        if not modes:
            raise LogError("%s: the log has a header but no rows" % name)
        time = columns["time"]
        for i in range(1, len(time)):
            if time[i] < time[i - 1]:
                raise LogError("%s: column \"time\" goes back at row %d (%g after %g)" %
                               (name, i + 1, time[i], time[i - 1]))
    return columns, modes


def _format(name, values):
    """A column as a JSON array, at the precision the page needs (keeps the page small)."""
    if name in FLAGS:
        return "[" + ",".join("1" if v > 0.5 else "0" for v in values) + "]"
    pattern = "%.10g" if name == "time" else "%.5g" if name.startswith("cost_") else "%.6g"
    return "[" + ",".join(pattern % v if math.isfinite(v) else "null" for v in values) + "]"


def data_json(source, columns, modes, geometry, note, errors):
    parts = ['"source":' + json.dumps(source), '"geometry":' + json.dumps(geometry),
             '"geometry_note":' + json.dumps(note), '"errors":' + json.dumps(errors),
             '"mode":' + json.dumps(modes, separators=(",", ":"))]
    cols = ",".join(json.dumps(c) + ":" + _format(c, v) for c, v in columns.items())
    parts.append('"columns":{' + cols + "}")
    return "{" + ",".join(parts) + "}"


def three_bundle():
    """viewer/dist/three-bundle.js, built first (npm run build) when missing or stale."""
    stale = (not os.path.exists(BUNDLE) or
             any(os.path.getmtime(s) > os.path.getmtime(BUNDLE) for s in BUNDLE_SOURCES))
    if stale:
        if not os.path.isdir(os.path.join(VIEWER, "node_modules", "three")):
            raise LogError("three.js is not installed in viewer/: run scripts/install_deps.sh "
                           "(it runs npm ci in viewer/)")
        npm = shutil.which("npm")
        if npm is None:
            raise LogError("npm is not installed: run scripts/install_deps.sh")
        result = subprocess.run([npm, "run", "--silent", "build"], cwd=VIEWER,
                                capture_output=True, text=True)
        if result.returncode != 0 or not os.path.exists(BUNDLE):
            raise LogError("building viewer/dist/three-bundle.js failed:\n" + result.stderr)
    with open(BUNDLE, encoding="utf-8") as f:
        return f.read()


def write_page(log, out):
    """Writes the page; returns (problems, columns, modes), no problems when the log is good."""
    source = os.path.basename(log)
    errors = []
    geometry, note = None, ""
    columns, modes = {}, []
    meta_file = meta_path(log)
    try:
        with open(meta_file, encoding="utf-8") as f:
            meta = json.load(f)
        if not isinstance(meta, dict):
            raise ValueError("not a JSON object")
        geometry, note, meta_errors = resolve_geometry(meta, os.path.basename(meta_file))
        errors += meta_errors
    except OSError as e:
        errors.append("%s: cannot read the metadata: %s" % (meta_file, e.strerror))
    except ValueError as e:
        errors.append("%s: the metadata is not valid JSON: %s" % (os.path.basename(meta_file), e))
    try:
        columns, modes = read_log(log)
    except LogError as e:
        errors.append(str(e))
        columns, modes = {}, []
    data = data_json(source, columns, modes, geometry, note, errors)
    with open(TEMPLATE, encoding="utf-8") as f:
        template = f.read()
    with open(APP, encoding="utf-8") as f:
        app = f.read()
    bundle = three_bundle()
    # Nothing inlined may close its <script> early.
    data = data.replace("</", "<\\/")
    for name, text in (("three-bundle.js", bundle), ("app.js", app)):
        if "</script" in text.lower():
            raise LogError("viewer/%s contains </script and cannot be inlined" % name)
    page = template.replace("@TITLE@", source.replace("&", "&amp;").replace("<", "&lt;"))
    pieces = page.split("@DATA@")
    page = pieces[0] + data + pieces[1]
    pieces = page.split("@THREE@")
    page = pieces[0] + bundle + pieces[1]
    pieces = page.split("@APP@")
    page = pieces[0] + app + pieces[1]
    with open(out, "w", encoding="utf-8") as f:
        f.write(page)
    return errors, columns, modes


def fig4_times(columns, modes):
    """The paper's Fig. 4 instants: [(name, t)] for the approach (its middle), the insertion
    (the first interaction period), the pull (the object halfway to its largest angle in the
    interaction) and the retreat (its middle); phases the log lacks are left out."""
    time, angle = columns["time"], columns["object_angle"]
    rows = {m: [i for i, mode in enumerate(modes) if mode == m] for m in MODES}
    out = []
    if rows["approach"]:
        a = rows["approach"]
        out.append(("approach", 0.5 * (time[a[0]] + time[a[-1]])))
    inter = rows["interaction"]
    if inter:
        out.append(("insertion", time[inter[0]]))
        start = angle[inter[0]]
        peak = max(inter, key=lambda i: abs(angle[i] - start))
        half = next(i for i in inter if abs(angle[i] - start) >= 0.5 * abs(angle[peak] - start))
        out.append(("pull", time[half] if half != inter[0] else
                    0.5 * (time[inter[0]] + time[inter[-1]])))
    if rows["retreat"]:
        r = rows["retreat"]
        out.append(("retreat", 0.5 * (time[r[0]] + time[r[-1]])))
    return out


def chromium_command(url, width, height, extra, budget_ms=4000):
    """Headless Chromium on `url` with software WebGL; `extra` adds --screenshot= etc."""
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    command = [chromium, "--headless", "--hide-scrollbars", "--mute-audio", "--no-first-run",
               "--disable-extensions", "--disable-background-networking",
               "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
               "--window-size=%d,%d" % (width, height),
               "--virtual-time-budget=%d" % budget_ms,
               # Chromium refuses its sandbox as root, and containers often lack the user
               # namespaces it needs; it only ever opens our own page here, offline.
               "--no-sandbox"]
    return command + list(extra) + [url]


def run_chromium(url, width, height, extra, budget_ms=4000, timeout=120):
    """Runs chromium_command in a fresh profile; returns the CompletedProcess."""
    with tempfile.TemporaryDirectory(prefix="amppi-chromium-") as profile:
        command = chromium_command(url, width, height,
                                   ["--user-data-dir=" + profile] + list(extra), budget_ms)
        return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def page_url(page, **fragment):
    url = pathlib.Path(os.path.abspath(page)).as_uri()
    if fragment:
        url += "#" + "&".join("%s=%s" % kv for kv in fragment.items())
    return url


def page_report(page, width=1200, height=800, **fragment):
    """The page's own report (status, errors, console errors) after loading in Chromium."""
    result = run_chromium(page_url(page, **fragment), width, height, ["--dump-dom"])
    match = re.search(r'<pre id="amppi-report"[^>]*>(.*?)</pre>', result.stdout, re.S)
    try:
        return json.loads(html.unescape(match.group(1)))
    except (AttributeError, ValueError):
        raise LogError("chromium could not load %s (exit %d):\n%s" %
                       (page, result.returncode, result.stderr[-2000:])) from None


def snapshot(page, t, png, width=1200, height=800, hud=True, ghost=True):
    """Renders `page` at time t from the fixed camera into `png`; raises LogError."""
    if shutil.which("chromium") is None and not os.path.exists("/usr/bin/chromium"):
        raise LogError("chromium is not installed: run scripts/install_deps.sh")
    if os.path.exists(png):
        os.remove(png)
    fragment = {"t": "%.10g" % t,  # the log's precision: t picks its row exactly
                "snapshot": "1", "size": "%d,%d" % (width, height)}
    if not hud:
        fragment["hud"] = "0"
    if not ghost:
        fragment["ghost"] = "0"
    result = run_chromium(page_url(page, **fragment), width, height,
                          ["--screenshot=" + os.path.abspath(png)])
    if result.returncode != 0 or not os.path.exists(png):
        raise LogError("chromium did not write %s (exit %d):\n%s" %
                       (png, result.returncode, result.stderr[-2000:]))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("log", help="the run's CSV log (its LOG_meta.json beside it)")
    parser.add_argument("-o", "--output", help="the page (default: LOG.html beside the log)")
    parser.add_argument("--snapshots",
                        help="times [s], comma-separated, to render as PNG, or auto (Fig. 4)")
    parser.add_argument("--snapshot-dir", help="folder for the PNGs (default: the page's)")
    parser.add_argument("--window-size", default="1200,800", help="snapshot size W,H [px]")
    parser.add_argument("--no-caption", action="store_true", help="snapshots without caption")
    parser.add_argument("--no-ghost", action="store_true",
                        help="snapshots without the reference pose's ghost")
    args = parser.parse_args(argv)

    log = args.log
    out = args.output or ((log[:-4] if log.endswith(".csv") else log) + ".html")
    try:
        times = []
        if args.snapshots and args.snapshots != "auto":
            try:
                times = [float(t) for t in args.snapshots.split(",") if t.strip()]
            except ValueError:
                raise LogError("--snapshots: not a comma-separated list of times: " +
                               args.snapshots) from None
        try:
            width, height = (int(v) for v in args.window_size.split(","))
        except ValueError:
            raise LogError("--window-size: not W,H: " + args.window_size) from None
        errors, columns, modes = write_page(log, out)
        size = os.path.getsize(out)
        if errors:
            for e in errors:
                print("replay.py: error: " + e, file=sys.stderr)
            print("replay.py: wrote %s (%.0f kB), which shows the error" % (out, size / 1e3),
                  file=sys.stderr)
            return 2
        print("replay.py: wrote %s (%.0f kB)" % (out, size / 1e3))
        stem = os.path.splitext(os.path.basename(log))[0]
        shots = [("%.2fs" % t, t) for t in times]
        if args.snapshots == "auto":
            shots = fig4_times(columns, modes)
        if shots:
            if shutil.which("chromium") is None and not os.path.exists("/usr/bin/chromium"):
                raise LogError("chromium is not installed: run scripts/install_deps.sh")
            # The page must come up in this browser (WebGL and all) before its pictures count.
            report = page_report(out, width, height, t="%g" % shots[0][1], snapshot="1",
                                 size="%d,%d" % (width, height))
            problems = report.get("errors", []) + report.get("console_errors", [])
            if report.get("status") != "ready" or problems:
                raise LogError("the page does not render in headless chromium: " +
                               "; ".join(problems or [str(report.get("status"))]))
            folder = args.snapshot_dir or os.path.dirname(os.path.abspath(out))
            os.makedirs(folder, exist_ok=True)
            for name, t in shots:
                png = os.path.join(folder, "%s_%s.png" % (stem, name))
                snapshot(out, t, png, width, height, hud=not args.no_caption,
                         ghost=not args.no_ghost)
                print("replay.py: wrote %s (t = %.2f s)" % (png, t))
    except LogError as e:
        print("replay.py: error: " + str(e), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
