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

A log with missing or malformed columns, or metadata whose geometry the examples would refuse
or the page cannot draw, still gives a page, which shows what is wrong, and the command exits 2
naming the column or key; so does any input that cannot be read, never with a traceback. A
long log is decimated to about MAX_VALUES numbers (or --max-rows rows), read row by row, and
the page and the command say so. Python 3 standard library only. See docs/viewer.md.
"""

import argparse
import array
import collections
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
import urllib.parse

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


class LogError(Exception):
    """A problem with the log or its metadata; the message names the column or key."""


# What the page can draw and hold. A log of the examples passes all of these by far; they keep
# a hand-made or damaged file from freezing the browser (a million spokes) or from making a
# page no browser opens (a million rows of numbers are about 280 MB of JSON).
MAX_LENGTH = 100.0       # m: any width, radius or length drawn
MAX_POSITION = 1000.0    # m: any coordinate of the hinge or the valve's centre
MAX_SPOKES = 64
MAX_COST_COLUMNS = 256
MAX_VALUES = 2_000_000   # numbers in the page's log, about 16 MB of page
MAX_META_BYTES = 16 << 20
MAX_LINE_BYTES = 64 << 20


def meta_path(log):
    stem = log[:-4] if log.endswith(".csv") else log
    return stem + "_meta.json"


def _clip(text, limit=80):
    """A string from the log or the metadata as a message shows it: control characters
    escaped (a terminal would act on them), at most `limit` characters."""
    text = str(text)
    if len(text) > limit:
        text = text[:limit] + "... (%d characters)" % len(text)
    return re.sub(r"[\x00-\x1f\x7f-\x9f\ud800-\udfff]",
                  lambda m: "\\x%02x" % ord(m.group()) if ord(m.group()) < 256
                  else "\\u%04x" % ord(m.group()), text)


def _show(value):
    """A metadata value as a message quotes it (JSON, clipped)."""
    try:
        text = json.dumps(value)
    except (ValueError, TypeError, RecursionError):
        text = type(value).__name__
    return _clip(text)


def _real(value):
    """`value` as a finite float when it is a JSON number (not a bool), else None. An integer
    too large for a float is None, not an OverflowError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        value = float(value)
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


def _check(kind, value):
    """(the value the page draws, None) or (None, what it should be) for a metadata value."""
    if kind == "side":
        ok = value in ("right", "left")
        return (value, None) if ok else (None, '"right" or "left"')
    if kind == "point":
        what = "[x, y, z], each within %g m of the origin" % MAX_POSITION
        if not isinstance(value, list) or len(value) != 3:
            return None, what
        xyz = [_real(v) for v in value]
        if any(v is None or abs(v) > MAX_POSITION for v in xyz):
            return None, what
        return xyz, None
    if kind == "spokes":
        v = _real(value)
        if v is None or v != int(v) or not 1 <= v <= MAX_SPOKES:
            return None, "a whole number from 1 to %d" % MAX_SPOKES
        return int(v), None
    v = _real(value)
    if kind == "length":
        if v is None or not 0 < v <= MAX_LENGTH:
            return None, "a length in (0, %g] m" % MAX_LENGTH
    elif kind == "offset":
        if v is None or not 0 <= v <= MAX_LENGTH:
            return None, "a length in [0, %g] m" % MAX_LENGTH
    elif kind == "opening":
        if v is None or not 0 < v < math.pi:
            return None, "an angle in (0, pi) rad"
    elif v is None:  # "angle"
        return None, "a finite number"
    return v, None


# Each key the page draws: its default (the paper's) and what it must be.
AM_KEYS = {"body_radius": (0.2, "length"), "body_height": (0.3, "length"),
           "rod_length": (0.6, "length"), "hook_length": (0.05, "length"),
           "rod_radius": (0.0075, "length")}
DOOR_KEYS = {"hinge": ([0.0, 0.0, 0.5], "point"), "heading": (0.0, "angle"),
             "hinge_side": ("right", "side"), "width": (0.36, "length"),
             "height": (0.75, "length"), "thickness": (0.018, "length"),
             "max_angle": (math.pi / 2, "opening")}
HANDLE_KEYS = {"length": (0.16, "length"), "standoff": (0.057, "length"),
               "radius": (0.01, "length"), "leg_radius": (0.008, "length"),
               "leg_inset": (0.045, "offset"), "edge_offset": (0.04, "length"),
               "height": (0.375, "offset")}
VALVE_KEYS = {"centre": ([0.0, 0.0, 1.0], "point"), "heading": (0.0, "angle"),
              "radius": (0.11, "length"), "rim_section_radius": (0.01, "length"),
              "spokes": (3, "spokes"), "spoke_radius": (0.01, "length"),
              "hub_radius": (0.02, "length"), "hub_height": (0.03, "length")}
AM_DEFAULTS = {k: v[0] for k, v in AM_KEYS.items()}
DOOR_DEFAULTS = {k: v[0] for k, v in DOOR_KEYS.items()}
HANDLE_DEFAULTS = {k: v[0] for k, v in HANDLE_KEYS.items()}
VALVE_DEFAULTS = {k: v[0] for k, v in VALVE_KEYS.items()}


def _relations(geometry):
    """What the examples' Params::validate require between the keys (door.hpp, valve.hpp,
    aerial_manipulator.hpp), as (key, requirement) for each one that fails."""
    out = []
    am = geometry["am"]
    if not am["rod_length"] > am["body_radius"] + 2 * am["rod_radius"]:
        out.append(("am.rod_length", "greater than am.body_radius + 2 am.rod_radius = %g, so "
                    "that the hook is outside the platform" %
                    (am["body_radius"] + 2 * am["rod_radius"])))
    if not 2 * am["rod_radius"] < am["body_height"]:
        out.append(("am.rod_radius", "less than am.body_height / 2 = %g" %
                    (0.5 * am["body_height"])))
    if geometry["object"] == "door":
        h = geometry["handle"]
        if not h["standoff"] > h["radius"]:
            out.append(("handle.standoff", "greater than handle.radius = %g" % h["radius"]))
        if not h["edge_offset"] < geometry["width"]:
            out.append(("handle.edge_offset", "less than width = %g" % geometry["width"]))
        if not h["leg_inset"] < 0.5 * h["length"]:
            out.append(("handle.leg_inset", "less than handle.length / 2 = %g" %
                        (0.5 * h["length"])))
        half = 0.5 * h["length"] + max(h["radius"], h["leg_radius"])
        if not half <= h["height"] <= geometry["height"] - half:
            out.append(("handle.height", "in [%g, %g], so that the handle lies on the panel" %
                        (half, geometry["height"] - half)))
    else:
        if not geometry["hub_radius"] + geometry["rim_section_radius"] < geometry["radius"]:
            out.append(("hub_radius", "less than radius - rim_section_radius = %g" %
                        (geometry["radius"] - geometry["rim_section_radius"])))
    return out


def resolve_geometry(meta, meta_name):
    """The geometry the page draws: the metadata's keys, the paper's defaults for the rest,
    each checked as the examples check theirs, with an upper bound the page can draw.

    Returns (geometry, note, errors); geometry is None when there are errors, so that nothing
    malformed reaches the page."""
    errors = []
    defaulted = []
    meta_name = _clip(meta_name, 200)

    def take(source, keys, prefix):
        out = {}
        for key, (default, kind) in keys.items():
            if key in source:
                value, want = _check(kind, source[key])
                if want is not None:
                    errors.append('%s: key "%s%s" is malformed: %s (must be %s)' %
                                  (meta_name, prefix, key, _show(source[key]), want))
                out[key] = value
            else:
                out[key] = default
                defaulted.append(prefix + key)
        return out

    obj = meta.get("object")
    if obj not in ("door", "valve") or not isinstance(obj, str):
        errors.append('%s: key "object" must be "door" or "valve", not %s' %
                      (meta_name, _show(obj)))
        return None, "", errors
    if obj == "door":
        source = dict(meta)
        # The first logs' names: closed_yaw for heading, opening_sign -1 for a left hinge.
        if "heading" not in source and _real(source.get("closed_yaw")) is not None:
            source["heading"] = source["closed_yaw"]
        if "hinge_side" not in source and _real(source.get("opening_sign")) == -1:
            source["hinge_side"] = "left"
        geometry = take(source, DOOR_KEYS, "")
        handle = meta.get("handle", {})
        if not isinstance(handle, dict):
            errors.append('%s: key "handle" is not an object' % meta_name)
            handle = {}
        geometry["handle"] = take(handle, HANDLE_KEYS, "handle.")
    else:
        geometry = take(meta, VALVE_KEYS, "")
    am = meta.get("am", {})
    if not isinstance(am, dict):
        errors.append('%s: key "am" is not an object' % meta_name)
        am = {}
    geometry["am"] = take(am, AM_KEYS, "am.")
    geometry["object"] = obj
    if errors:
        return None, "", errors
    for key, want in _relations(geometry):
        errors.append('%s: key "%s" must be %s' % (meta_name, key, want))
    if errors:
        return None, "", errors
    if defaulted:
        note = "geometry: defaults (old log)"
        geometry["defaulted"] = defaulted  # the page lists them in the note's tooltip
    else:
        note = "geometry: from " + os.path.basename(meta_name)
    return geometry, note, errors


def read_meta(path):
    """(geometry, note, errors) from the metadata file; never raises for its content."""
    name = _clip(os.path.basename(path), 200)
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_META_BYTES + 1)
    except OSError as e:
        return None, "", ["%s: cannot read the metadata: %s" % (_clip(path, 200), e.strerror)]
    if len(raw) > MAX_META_BYTES:
        return None, "", ["%s: the metadata is over %d MB" % (name, MAX_META_BYTES >> 20)]
    try:
        meta = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        line = raw.count(b"\n", 0, e.start) + 1
        return None, "", ["%s line %d: not UTF-8 text (byte 0x%02x)" % (name, line,
                                                                       raw[e.start])]
    except RecursionError:
        return None, "", ["%s: the metadata is nested too deeply to read" % name]
    except ValueError as e:
        return None, "", ["%s: the metadata is not valid JSON: %s" % (name, _clip(e, 200))]
    if not isinstance(meta, dict):
        return None, "", ["%s: the metadata is not valid JSON: not a JSON object" % name]
    return resolve_geometry(meta, os.path.basename(path))


def _lines(handle, name):
    """The log's lines as text, for csv.reader: a byte that is not UTF-8 is a LogError that
    names its line (a text file would report it for the 8 kB chunk, not the line)."""
    number = 0
    while True:
        raw = handle.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        number += 1
        if len(raw) > MAX_LINE_BYTES:
            raise LogError("%s line %d: over %d MB" % (name, number, MAX_LINE_BYTES >> 20))
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise LogError("%s line %d: not UTF-8 text (byte 0x%02x at byte %d of the line)" %
                           (name, number, raw[e.start], e.start + 1)) from None
        if number == 1 and text.startswith("\ufeff"):
            text = text[1:]  # a byte-order mark, as spreadsheets write
        yield text


class Decimation:
    """Keeps at most about `budget` rows of a log read once, in memory bounded by the budget:
    every row while they fit, then every 2nd, 4th, ... (the kept rows halve each time the
    budget is reached), plus the rows where the mode or a contact or disturbance flag changes
    (up to a quarter of the budget), and the last row."""

    def __init__(self, count, budget):
        self.budget = max(2, budget)
        self.every = 1
        self.values = [array.array("d") for _ in range(count)]  # rows 0, every, 2 every, ...
        self.modes = []
        self.changed = []  # per kept row: is it a change
        self.changes = []  # (row, mode, values) of changes off the grid
        self.changes_left_out = 0
        self.last = None
        self.total = 0

    def _change(self, row, mode, values):
        if len(self.changes) < self.budget // 4:
            self.changes.append((row, mode, array.array("d", values)))
        else:
            self.changes_left_out += 1

    def add(self, mode, values, change):
        row = self.total
        self.total += 1
        self.last = (row, mode, values)
        if row % self.every == 0:
            self.modes.append(mode)
            self.changed.append(change)
            for column, v in zip(self.values, values):
                column.append(v)
            if len(self.modes) > self.budget:
                for k in range(1, len(self.modes), 2):
                    if self.changed[k]:
                        self._change(k * self.every, self.modes[k],
                                     [column[k] for column in self.values])
                self.every *= 2
                self.values = [column[::2] for column in self.values]
                self.modes = self.modes[::2]
                self.changed = self.changed[::2]
        elif change:
            self._change(row, mode, values)

    def result(self):
        """(columns as arrays in the order given, modes, None or what was left out)."""
        if self.every == 1:
            return self.values, self.modes, None
        extra = sorted(self.changes, key=lambda c: c[0])
        row, mode, values = self.last
        if row % self.every != 0 and not (extra and extra[-1][0] == row):
            extra.append((row, mode, array.array("d", values)))
        columns = [array.array("d") for _ in self.values]
        modes = []
        grid = 0
        for row, mode, values in extra + [(None, None, None)]:
            end = len(self.modes) if row is None else min(len(self.modes),
                                                          -(-row // self.every))
            for column, source in zip(columns, self.values):
                column.extend(source[grid:end])
            modes.extend(self.modes[grid:end])
            grid = end
            if row is not None:
                for column, v in zip(columns, values):
                    column.append(v)
                modes.append(mode)
        info = {"rows": self.total, "kept": len(modes), "every": self.every,
                "changes": len(self.changes), "changes_left_out": self.changes_left_out}
        return columns, modes, info


def read_log(path, max_rows=None):
    """The log's columns {name: array of float}, the modes and None or the decimation
    ({"rows", "kept", "every", "changes", "changes_left_out"}); raises LogError naming the
    column and line. The file is read once, row by row: at most `max_rows` rows are kept
    (default: as many as make MAX_VALUES numbers)."""
    name = _clip(os.path.basename(path), 200)
    try:
        handle = open(path, "rb")
    except OSError as e:
        raise LogError("%s: cannot read the log: %s" % (_clip(path, 200), e.strerror))
    with handle:
        reader = csv.reader(_lines(handle, name))
        try:
            return _read_rows(reader, name, max_rows)
        except csv.Error as e:
            if "field larger than field limit" in str(e):
                raise LogError("%s line %d: a field is over %d characters" %
                               (name, reader.line_num, csv.field_size_limit())) from None
            raise LogError("%s line %d: not CSV: %s" % (name, reader.line_num, e)) from None
        except OSError as e:
            raise LogError("%s: cannot read the log: %s" % (name, e.strerror)) from None


def _read_rows(reader, name, max_rows):
    header = next(reader, None)
    if not header:
        raise LogError("%s: the log is empty (no header line)" % name)
    header = [h.strip() for h in header]
    counts = collections.Counter(header)
    duplicates = sorted(h for h, k in counts.items() if k > 1)
    if duplicates:
        raise LogError('%s: column "%s" appears more than once' % (name, _clip(duplicates[0])))
    missing = [c for c in REQUIRED if c not in counts]
    for group, columns in GROUPS.items():
        present = [c for c in columns if c in counts]
        if present and len(present) < len(columns):
            missing += [c for c in columns if c not in counts]
    if missing:
        raise LogError("%s: missing column%s %s" % (
            name, "s" if len(missing) > 1 else "", ", ".join('"%s"' % c for c in missing)))
    grouped = {c for g in GROUPS.values() for c in g}
    names = [c for c in header if c != "mode" and (c in REQUIRED or c in OPTIONAL or
                                                   c in grouped or c.startswith("cost_"))]
    costs = sum(c.startswith("cost_") for c in names)
    if costs > MAX_COST_COLUMNS:
        raise LogError("%s: %d cost_ columns, more than the page shows (%d)" %
                       (name, costs, MAX_COST_COLUMNS))
    position = {c: i for i, c in enumerate(header)}
    fields = [position[c] for c in names]
    mode_field = position["mode"]
    time_at = names.index("time")
    flags_at = [names.index(f) for f in FLAGS if f in position]
    may_be_infinite = [c.startswith("cost_") for c in names]
    width = len(header)
    keep = Decimation(len(names), max_rows or MAX_VALUES // len(names))
    modes = {m: m for m in MODES}
    previous_state = None
    previous_time = None
    for row in reader:
        if len(row) != width or not row[0].strip():
            if all(not f.strip() for f in row):
                continue
            if len(row) != width:
                raise LogError("%s line %d: %d fields, the header has %d" %
                               (name, reader.line_num, len(row), width))
        mode = modes.get(row[mode_field].strip())
        if mode is None:
            raise LogError('%s line %d: column "mode" is "%s", not one of %s' %
                           (name, reader.line_num, _clip(row[mode_field].strip()),
                            ", ".join(MODES)))
        try:
            values = [float(row[i]) for i in fields]
        except ValueError:
            for c, i in zip(names, fields):
                try:
                    float(row[i])
                except ValueError:
                    raise LogError('%s line %d: column "%s" is not a number: "%s"' %
                                   (name, reader.line_num, _clip(c),
                                    _clip(row[i].strip()))) from None
        if not all(map(math.isfinite, values)):
            for c, v, ok, i in zip(names, values, may_be_infinite, fields):
                if not ok and not math.isfinite(v):
                    raise LogError('%s line %d: column "%s" is not finite: "%s"' %
                                   (name, reader.line_num, c, _clip(row[i].strip())))
        t = values[time_at]
        if previous_time is not None and t < previous_time:
            raise LogError('%s line %d: column "time" goes back (%g after %g)' %
                           (name, reader.line_num, t, previous_time))
        previous_time = t
        state = (mode,) + tuple(values[k] > 0.5 for k in flags_at)
        keep.add(mode, values, previous_state is not None and state != previous_state)
        previous_state = state
    columns, kept_modes, decimation = keep.result()
    if not kept_modes:
        raise LogError("%s: the log has a header but no rows" % name)
    return dict(zip(names, columns)), kept_modes, decimation


def _format(name, values):
    """A column as a JSON array, at the precision the page needs (keeps the page small)."""
    if name in FLAGS:
        return "[" + ",".join("1" if v > 0.5 else "0" for v in values) + "]"
    pattern = "%.10g" if name == "time" else "%.5g" if name.startswith("cost_") else "%.6g"
    return "[" + ",".join(pattern % v if math.isfinite(v) else "null" for v in values) + "]"


def data_json(source, columns, modes, geometry, note, errors, decimation=None):
    """The page's data as JSON text (ASCII: ensure_ascii escapes the rest)."""
    dump = lambda v: json.dumps(v, allow_nan=False)  # noqa: E731 (NaN is not JSON)
    parts = ['"source":' + dump(source), '"geometry":' + dump(geometry),
             '"geometry_note":' + dump(note), '"errors":' + dump(errors),
             '"decimation":' + dump(decimation),
             '"mode":' + json.dumps(modes, separators=(",", ":"))]
    cols = ",".join(dump(c) + ":" + _format(c, v) for c, v in columns.items())
    parts.append('"columns":{' + cols + "}")
    return "{" + ",".join(parts) + "}"


def script_safe(text):
    """JSON text that an HTML <script> element holds as it is: with no "<" at all, neither
    "</script" nor "<!--" (which with "<script" after it makes the tokenizer run past the
    element's end tag) can occur. \\u003c is the same string to JSON.parse."""
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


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


PLACEHOLDERS = re.compile(r"@(TITLE|DATA|THREE|APP)@")


def fill_template(template, parts):
    """The template with each placeholder replaced by parts[name], in one pass, so that a
    placeholder inside a part (a column named @APP@) is left as it is."""
    found = sorted(PLACEHOLDERS.findall(template))
    if found != sorted(parts):
        raise LogError("viewer/template.html must hold each of %s once, not %s" %
                       (", ".join("@%s@" % p for p in sorted(parts)),
                        ", ".join("@%s@" % p for p in found) or "none"))
    return PLACEHOLDERS.sub(lambda m: parts[m.group(1)], template)


def _same_file(a, b):
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def write_page(log, out, max_rows=None):
    """Writes the page; returns (problems, columns, modes, decimation), no problems when the
    log is good. Raises LogError when the page cannot be written (or would overwrite the
    log, its metadata or the viewer's files)."""
    source = os.path.basename(log)
    meta_file = meta_path(log)
    for given in (log, meta_file, TEMPLATE, APP, BUNDLE):
        if os.path.exists(given) and _same_file(out, given):
            raise LogError("%s: the page would overwrite %s; give another -o" %
                           (_clip(out, 200), _clip(given, 200)))
    geometry, note, errors = read_meta(meta_file)
    decimation = None
    try:
        columns, modes, decimation = read_log(log, max_rows)
    except LogError as e:
        errors.append(str(e))
        columns, modes = {}, []
    if errors:
        geometry, note, decimation = None, "", None
    data = data_json(source, columns, modes, geometry, note, errors, decimation)
    with open(TEMPLATE, encoding="utf-8") as f:
        template = f.read()
    with open(APP, encoding="utf-8") as f:
        app = f.read()
    bundle = three_bundle()
    # Nothing inlined may end its <script> early or start the tokenizer's escaped states.
    for name, text in (("three-bundle.js", bundle), ("app.js", app)):
        if "</script" in text.lower() or "<!--" in text:
            raise LogError("viewer/%s contains </script or <!-- and cannot be inlined" % name)
    # A file name may hold bytes that are not UTF-8 (surrogates here): "?" in the title.
    title = html.escape(source.encode("utf-8", "replace").decode("utf-8"))
    page = fill_template(template, {"TITLE": title, "DATA": script_safe(data),
                                    "THREE": bundle, "APP": app})
    try:
        with open(out, "w", encoding="utf-8") as f:
            f.write(page)
    except OSError as e:
        raise LogError("%s: cannot write the page: %s" %
                       (_clip(out, 200), e.strerror or e)) from None
    return errors, columns, modes, decimation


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
        try:
            return subprocess.run(command, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise LogError("chromium did not finish with %s in %d s" % (url, timeout)) from None
        except OSError as e:
            raise LogError("cannot run chromium: %s" % e) from None


def page_url(page, **fragment):
    url = pathlib.Path(os.path.abspath(page)).as_uri()
    if fragment:
        # Percent-encoded: URLSearchParams reads the "+" of t=1e+20 as a space.
        url += "#" + "&".join("%s=%s" % (k, urllib.parse.quote(str(v), safe=","))
                              for k, v in fragment.items())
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


def _say(text, stream):
    """Prints a message whose paths may hold bytes that are not UTF-8 (surrogates here)."""
    print(text.encode("utf-8", "surrogateescape").decode("utf-8", "replace"), file=stream)


def _times(text):
    """--snapshots T1,T2,...: seconds from the log's start, finite, not negative."""
    times = []
    for item in text.split(","):
        if not item.strip():
            continue
        try:
            t = float(item)
        except ValueError:
            raise LogError("--snapshots: not a comma-separated list of times: " +
                           _clip(text)) from None
        if not math.isfinite(t) or t < 0:
            raise LogError("--snapshots: %s is not a time (seconds from the log's start, "
                           "0 or more)" % _clip(item.strip()))
        times.append(t)
    return times


def _ordinal(k):
    return "%d%s" % (k, "th" if 10 <= k % 100 <= 20 else
                     {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th"))


def decimation_note(d):
    """What the page says, and replay.py prints, about a decimated log."""
    text = "decimated: the log has %d rows, the page every %s (%d rows, with %d more where " \
           "the mode or a flag changes" % (d["rows"], _ordinal(d["every"]), d["kept"],
                                           d["changes"])
    if d["changes_left_out"]:
        text += "; %d such changes left out" % d["changes_left_out"]
    text += ")"
    return text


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
    parser.add_argument("--max-rows", type=int, default=None,
                        help="keep at most about this many rows of a long log (default: "
                             "%d numbers in all)" % MAX_VALUES)
    args = parser.parse_args(argv)

    log = args.log
    out = args.output or ((log[:-4] if log.endswith(".csv") else log) + ".html")
    try:
        times = []
        if args.snapshots and args.snapshots != "auto":
            times = _times(args.snapshots)
        try:
            width, height = (int(v) for v in args.window_size.split(","))
        except ValueError:
            raise LogError("--window-size: not W,H: " + _clip(args.window_size)) from None
        if not (16 <= width <= 8192 and 16 <= height <= 8192):
            raise LogError("--window-size: %d,%d is not W,H from 16 to 8192 px" %
                           (width, height))
        if args.max_rows is not None and args.max_rows < 2:
            raise LogError("--max-rows: %d, not 2 or more" % args.max_rows)
        errors, columns, modes, decimation = write_page(log, out, args.max_rows)
        try:
            size = os.path.getsize(out)
        except OSError:
            size = 0
        if errors:
            for e in errors:
                _say("replay.py: error: " + e, sys.stderr)
            _say("replay.py: wrote %s (%.0f kB), which shows the error" % (out, size / 1e3),
                 sys.stderr)
            return 2
        _say("replay.py: wrote %s (%.0f kB)" % (out, size / 1e3), sys.stdout)
        if decimation:
            _say("replay.py: " + decimation_note(decimation), sys.stdout)
        stem = os.path.splitext(os.path.basename(log))[0]
        t0, t1 = columns["time"][0], columns["time"][-1]
        shots = []
        for t in times:
            if not t0 <= t <= t1:
                _say("replay.py: t = %g s is outside the log (%g to %g s): its %s row" %
                     (t, t0, t1, "first" if t < t0 else "last"), sys.stdout)
                t = min(max(t, t0), t1)
            shots.append(("%.2fs" % t, t))
        if args.snapshots == "auto":
            shots = fig4_times(columns, modes)
        if shots:
            folder = args.snapshot_dir or os.path.dirname(os.path.abspath(out))
            if os.path.exists(folder) and not os.path.isdir(folder):
                raise LogError("--snapshot-dir %s: not a folder" % _clip(folder, 200))
            try:
                os.makedirs(folder, exist_ok=True)
            except OSError as e:
                raise LogError("--snapshot-dir %s: %s" % (_clip(folder, 200),
                                                          e.strerror or e)) from None
            if not os.access(folder, os.W_OK | os.X_OK):
                raise LogError("--snapshot-dir %s: not writable" % _clip(folder, 200))
            if shutil.which("chromium") is None and not os.path.exists("/usr/bin/chromium"):
                raise LogError("chromium is not installed: run scripts/install_deps.sh")
            # The page must come up in this browser (WebGL and all) before its pictures count.
            report = page_report(out, width, height, t="%.10g" % shots[0][1], snapshot="1",
                                 size="%d,%d" % (width, height))
            problems = report.get("errors", []) + report.get("console_errors", [])
            if report.get("status") != "ready" or problems:
                raise LogError("the page does not render in headless chromium: " +
                               "; ".join(problems or [str(report.get("status"))]))
            for name, t in shots:
                png = os.path.join(folder, "%s_%s.png" % (stem, name))
                snapshot(out, t, png, width, height, hud=not args.no_caption,
                         ghost=not args.no_ghost)
                _say("replay.py: wrote %s (t = %.2f s)" % (png, t), sys.stdout)
    except LogError as e:
        _say("replay.py: error: " + str(e), sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
