#!/usr/bin/env python3
"""The replay viewer's tests (ctest label viewer), on small synthetic logs in headless Chromium.

    python3 tests/viewer/viewer_test.py CASE WORKDIR

CASE is one of: loads, old_log, snapshot, door_pixels, bad_log, hostile, huge_spokes. Exits 0 when the case passes.
Python 3 standard library only; the PNGs are decoded here (zlib).
"""

import html
import json
import math
import os
import re
import struct
import subprocess
import sys
import time
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import replay  # noqa: E402
import synth  # noqa: E402

REPLAY = os.path.join(ROOT, "scripts", "replay.py")
SIZE = (800, 600)


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


# ---- PNG (8-bit RGB or RGBA, not interlaced: what Chromium writes) ----

def read_png(path):
    """(width, height, rows) with rows a list of bytes, 3 or 4 bytes per pixel."""
    with open(path, "rb") as f:
        data = f.read()
    check(data[:8] == b"\x89PNG\r\n\x1a\n", path + ": not a PNG")
    pos, idat, header = 8, [], None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    check(depth == 8 and colour in (2, 6) and interlace == 0,
          "%s: PNG depth %d colour type %d interlace %d not read here" %
          (path, depth, colour, interlace))
    bpp = 3 if colour == 2 else 4
    raw = zlib.decompress(b"".join(idat))
    stride = width * bpp
    rows, previous = [], bytearray(stride)
    for y in range(height):
        start = y * (stride + 1)
        kind = raw[start]
        line = bytearray(raw[start + 1:start + 1 + stride])
        if kind == 1:
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 255
        elif kind == 2:
            for i in range(stride):
                line[i] = (line[i] + previous[i]) & 255
        elif kind == 3:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + previous[i]) >> 1)) & 255
        elif kind == 4:
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = previous[i]
                c = previous[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else b if pb <= pc else c
                line[i] = (line[i] + pred) & 255
        rows.append(bytes(line))
        previous = line
    return width, height, bpp, rows


def pixel(png, x, y):
    _, _, bpp, rows = png
    return rows[y][x * bpp:x * bpp + 3]


# ---- running the page ----

def dump(page, **fragment):
    """Headless Chromium's DOM of the page; returns (report dict, dom text, console lines)."""
    url = replay.page_url(page, **fragment)
    result = replay.run_chromium(url, SIZE[0], SIZE[1],
                                 ["--enable-logging=stderr", "--v=0", "--dump-dom"])
    check(result.returncode == 0, "chromium --dump-dom exited %d:\n%s" %
          (result.returncode, result.stderr[-3000:]))
    dom = result.stdout
    match = re.search(r'<pre id="amppi-report"[^>]*>(.*?)</pre>', dom, re.S)
    check(match is not None, "the page has no report element:\n" + dom[:2000])
    text = html.unescape(match.group(1)).strip()
    check(text != "", "the page wrote no report (its script did not run); console:\n" +
          "\n".join(console_lines(result.stderr)))
    return json.loads(text), dom, console_lines(result.stderr)


def console_lines(stderr):
    """The page's console messages as Chromium logs them (...:CONSOLE...] "text", source: ...)."""
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


def replay_page(log, out=None, *extra):
    command = [sys.executable, REPLAY, log] + (["-o", out] if out else []) + list(extra)
    return subprocess.run(command, capture_output=True, text=True, timeout=300)


def expect_clean(report, console, what):
    check(report["status"] == "ready", "%s: status %s, errors %s" %
          (what, report["status"], report["errors"]))
    check(report["errors"] == [], "%s: errors %s" % (what, report["errors"]))
    check(report["console_errors"] == [], "%s: console errors %s" %
          (what, report["console_errors"]))
    check(report["console_warnings"] == [], "%s: console warnings %s" %
          (what, report["console_warnings"]))
    check(console == [], "%s: the console has messages:\n%s" % (what, "\n".join(console)))


# ---- the cases ----

def case_loads(work):
    """Door (right and left hinge) and valve pages load with no console error or warning."""
    logs = [("door", synth.door_meta(), {}), ("door_left", synth.door_meta("left", 0.7), {}),
            ("valve", synth.valve_meta(4), {"final_angle": 3.0})]
    for name, meta, options in logs:
        log = os.path.join(work, name + ".csv")
        synth.write(log, meta, **options)
        result = replay_page(log)
        check(result.returncode == 0, "replay.py %s exited %d:\n%s" %
              (name, result.returncode, result.stderr))
        page = os.path.join(work, name + ".html")
        report, dom, console = dump(page)
        expect_clean(report, console, name)
        check(report["object"] == meta["object"] and report["rows"] == 40,
              "%s: report %s" % (name, report))
        check("geometry: from %s_meta.json" % name in dom, name + ": no geometry note")
        print("%s: loads clean (%d ms to the first frame)" % (name, report["timing_ms"][-1]))
    # Playing from t = 2 s at 4x: the page poses itself without error.
    report, _, console = dump(os.path.join(work, "door.html"), t="2", play="1", speed="4")
    expect_clean(report, console, "door playing")
    check(abs(report["time"] - 2.0) < 0.25, "door: t=2 gave time %s" % report["time"])


def case_old_log(work):
    """A log of today's format (no force vectors) with the first meta keys only: the page
    draws it from the paper's defaults and says so."""
    log = os.path.join(work, "old.csv")
    # write() needs the full geometry to place the AM; the meta is then rewritten as the
    # first runs wrote it.
    synth.write(log, synth.door_meta(), vectors=False)
    with open(os.path.join(work, "old_meta.json"), "w") as f:
        json.dump({"object": "door", "hinge": [0.0, 0.0, 0.5], "width": 0.36,
                   "closed_yaw": 0.0, "opening_sign": 1}, f)
    result = replay_page(log)
    check(result.returncode == 0, "replay.py exited %d:\n%s" % (result.returncode, result.stderr))
    report, dom, console = dump(os.path.join(work, "old.html"))
    expect_clean(report, console, "old log")
    check("geometry: defaults (old log)" in dom, "the page does not say it used the defaults")
    check("force vector not logged" in dom, "the legend does not say the force is not logged")
    print("old log: drawn from the defaults, said so")


def _spread(png):
    """Over a sample of pixels: the distinct colours, the luminance standard deviation and the
    fraction of coloured pixels (the floor and the sky are grey; the AM, door and valve not)."""
    width, height, _, _ = png
    colours, values, coloured = set(), [], 0
    for y in range(0, height, 4):
        for x in range(0, width, 4):
            r, g, b = pixel(png, x, y)
            colours.add((r, g, b))
            values.append(0.299 * r + 0.587 * g + 0.114 * b)
            coloured += max(r, g, b) - min(r, g, b) > 40
    mean = sum(values) / len(values)
    return (len(colours), math.sqrt(sum((v - mean) ** 2 for v in values) / len(values)),
            coloured / len(values))


def case_snapshot(work):
    """replay.py --snapshots auto renders the four Fig. 4 phases, and --snapshots T a chosen
    time, as PNGs that are not blank."""
    log = os.path.join(work, "door.csv")
    times = synth.write(log, synth.door_meta())
    folder = os.path.join(work, "snapshots")
    for which in ("auto", "%g" % times[2]):
        result = replay_page(log, None, "--snapshots", which, "--snapshot-dir", folder,
                             "--window-size", "%d,%d" % SIZE)
        check(result.returncode == 0, "replay.py --snapshots %s exited %d:\n%s" %
              (which, result.returncode, result.stderr))
    names = ["approach", "insertion", "pull", "retreat", "%.2fs" % times[2]]
    for name in names:
        path = os.path.join(folder, "door_%s.png" % name)
        check(os.path.exists(path), "no snapshot " + path)
        png = read_png(path)
        check(png[:2] == SIZE, "%s is %dx%d, not %dx%d" % ((path,) + png[:2] + SIZE))
        colours, spread, coloured = _spread(png)
        check(colours > 50 and spread > 5.0 and coloured > 0.01,
              "%s looks blank: %d colours, luminance spread %.1f, %.1f %% coloured" %
              (path, colours, spread, 100 * coloured))
        print("%s: %d colours, luminance spread %.1f, %.1f %% coloured" %
              (os.path.basename(path), colours, spread, 100 * coloured))


def case_door_pixels(work):
    """The door at 0 and at 90 deg gives different pixels where the closed panel is."""
    log = os.path.join(work, "door.csv")
    synth.write(log, synth.door_meta(), final_angle=math.pi / 2)
    page = os.path.join(work, "door.html")
    check(replay_page(log).returncode == 0, "replay.py failed")
    pngs = {}
    for t, angle in ((0.0, 0), (8.0, 90)):
        png = os.path.join(work, "door_%d.png" % angle)
        replay.snapshot(page, t, png, SIZE[0], SIZE[1], hud=False)
        pngs[angle] = read_png(png)
    report, _, console = dump(page, t="0", snapshot="1", size="%d,%d" % SIZE)
    expect_clean(report, console, "door snapshot page")
    x0, y0, x1, y1 = report["panel_rect"]
    check(0 <= x0 < x1 <= SIZE[0] and 0 <= y0 < y1 <= SIZE[1] and (x1 - x0) * (y1 - y0) > 400,
          "the closed panel is not on screen: %s" % report["panel_rect"])
    # Inside the panel's screen rectangle at 0 deg (shrunk by 10 % to stay off its edges).
    dx, dy = (x1 - x0) // 10, (y1 - y0) // 10
    changed = total = 0
    for y in range(y0 + dy, y1 - dy):
        for x in range(x0 + dx, x1 - dx):
            a, b = pixel(pngs[0], x, y), pixel(pngs[90], x, y)
            total += 1
            changed += sum(abs(a[i] - b[i]) for i in range(3)) > 30
    check(total > 0 and changed > 0.3 * total,
          "only %d of %d pixels of the panel changed between 0 and 90 deg" % (changed, total))
    print("panel %s: %d of %d pixels changed between 0 and 90 deg" %
          (report["panel_rect"], changed, total))


def _page_error(page, needle):
    report, dom, _ = dump(page)
    check(report["status"] == "error", "the page's status is %s, not error" % report["status"])
    check(any(needle in e for e in report["errors"]),
          "the page's errors %s do not name %s" % (report["errors"], needle))
    box = re.search(r'<div id="error"([^>]*)>', dom)
    check(box is not None and "display: block" in box.group(1), "the error box is not shown")
    check(needle in html.unescape(dom), "the error box does not name " + needle)


def case_bad_log(work):
    """Missing or malformed columns, or bad metadata: the command exits 2 naming the problem,
    and the page it writes shows the same in its error box."""
    cases = [
        ("missing", {"drop": ("object_angle",)}, None, '"object_angle"'),
        ("partial", {"drop": ("hook_fy",)}, None, '"hook_fy"'),
        ("malformed", {}, ("x", "1.2.3"), '"x"'),
        ("mode", {}, ("mode", "hover"), '"mode"'),
        ("meta", {"meta_overrides": {"width": "wide"}}, None, '"width"'),
    ]
    for name, options, corrupt, needle in cases:
        log = os.path.join(work, name + ".csv")
        synth.write(log, synth.door_meta(), **options)
        if corrupt:
            with open(log) as f:
                lines = f.read().splitlines()
            header = lines[0].split(",")
            fields = lines[7].split(",")
            fields[header.index(corrupt[0])] = corrupt[1]
            lines[7] = ",".join(fields)
            with open(log, "w") as f:
                f.write("\n".join(lines) + "\n")
        result = replay_page(log)
        check(result.returncode == 2, "%s: replay.py exited %d, not 2" % (name, result.returncode))
        check(needle in result.stderr, "%s: replay.py's message does not name %s:\n%s" %
              (name, needle, result.stderr))
        if corrupt:
            check("line 8" in result.stderr, "%s: the message gives no line:\n%s" %
                  (name, result.stderr))
        _page_error(os.path.join(work, name + ".html"), needle)
        print("%s: %s" % (name, result.stderr.splitlines()[0]))
    # The page checks what it is given too: a page whose data lost a column says so.
    log = os.path.join(work, "good.csv")
    synth.write(log, synth.door_meta())
    check(replay_page(log).returncode == 0, "replay.py failed on a good log")
    page = os.path.join(work, "good.html")
    with open(page, encoding="utf-8") as f:
        text = f.read()
    edited = re.sub(r'"hook_force":\[[^\]]*\],', "", text, count=1)
    check(edited != text, "could not remove hook_force from the page")
    tampered = os.path.join(work, "tampered.html")
    with open(tampered, "w", encoding="utf-8") as f:
        f.write(edited)
    _page_error(tampered, '"hook_force"')
    print("tampered page: the page names the column itself")
    # No log at all: a message, no traceback.
    result = replay_page(os.path.join(work, "absent.csv"), os.path.join(work, "absent.html"))
    check(result.returncode == 2 and "absent.csv" in result.stderr and
          "Traceback" not in result.stderr, "absent log:\n" + result.stderr)


HOSTILE = "<!--<script>@DATA@@APP@@THREE@@TITLE@"


def case_hostile(work):
    """Markup and the template's placeholders in the file name, a cost column, a meta value
    and a cell: the page comes up ready, or shows its error box, never stays "loading"; a
    decimated page says so; --snapshots 1e9 renders the last row."""
    log = os.path.join(work, HOSTILE + ".csv")
    synth.write(log, synth.door_meta())
    with open(log) as f:
        lines = f.read().splitlines()
    lines[0] = lines[0].replace("cost_pose", "cost_" + HOSTILE)
    with open(log, "w") as f:
        f.write("\n".join(lines) + "\n")
    page = os.path.join(work, "named.html")
    result = replay_page(log, page)
    check(result.returncode == 0, "replay.py exited %d:\n%s" % (result.returncode, result.stderr))
    report, dom, console = dump(page)
    expect_clean(report, console, "markup in the name and a cost column")
    text = html.unescape(dom)
    check("door \u2014 " + HOSTILE + ".csv" in text, "the title does not show the file name")
    check(">" + HOSTILE + "</td>" in dom.replace("&lt;", "<").replace("&gt;", ">"),
          "the cost row does not show its name")
    print("name and cost column %r: ready" % HOSTILE)
    # A meta value and a cell: the error box names them.
    for what, options, corrupt, needle in (
            ("meta", {"meta_overrides": {"hinge_side": HOSTILE}}, None, '"hinge_side"'),
            ("cell", {}, HOSTILE, '"x"')):
        log = os.path.join(work, HOSTILE + what + ".csv")
        synth.write(log, synth.door_meta(), **options)
        if corrupt:
            with open(log) as f:
                lines = f.read().splitlines()
            fields = lines[7].split(",")
            fields[lines[0].split(",").index("x")] = corrupt
            lines[7] = ",".join(fields)
            with open(log, "w") as f:
                f.write("\n".join(lines) + "\n")
        page = os.path.join(work, what + ".html")
        result = replay_page(log, page)
        check(result.returncode == 2 and needle in result.stderr,
              "%s: replay.py exited %d:\n%s" % (what, result.returncode, result.stderr))
        _page_error(page, needle)
        check(HOSTILE in html.unescape(dump(page)[1]), what + ": the box does not quote it")
        print("%s %r: the error box names %s" % (what, HOSTILE, needle))
    # Decimated: the page says so.
    log = os.path.join(work, "long.csv")
    synth.write(log, synth.valve_meta(), rows=400)
    page = os.path.join(work, "long.html")
    result = replay_page(log, page, "--max-rows", "50")
    check(result.returncode == 0 and "decimated" in result.stdout,
          "replay.py --max-rows 50 on 400 rows:\n%s%s" % (result.stdout, result.stderr))
    report, dom, console = dump(page)
    expect_clean(report, console, "decimated page")
    check(report.get("decimation", {}).get("every") == 8 and
          "decimated: 1 row in 8 of 400" in dom, "the page does not say it is decimated")
    print("400 rows, --max-rows 50: the page says \"decimated: 1 row in 8 of 400\"")
    # A time past the log's end: the last row, said so.
    folder = os.path.join(work, "shots")
    result = replay_page(log, None, "--snapshots", "1e9", "--snapshot-dir", folder,
                         "--window-size", "%d,%d" % SIZE)
    check(result.returncode == 0, "--snapshots 1e9 exited %d:\n%s" %
          (result.returncode, result.stderr))
    check("outside the log" in result.stdout, "no note on 1e9:\n" + result.stdout)
    png = os.path.join(folder, "long_8.00s.png")
    check(os.path.exists(png), "no " + png)
    print("--snapshots 1e9: %s" % os.path.basename(png))


def case_huge_spokes(work):
    """"spokes": 1e9 (or an absurd width) in a meta file, or edited into a page, shows an
    error instead of freezing the tab (Chromium's virtual time and a timeout bound it)."""
    log = os.path.join(work, "valve.csv")
    synth.write(log, synth.valve_meta(4), meta_overrides={"spokes": 1e9})
    result = replay_page(log)
    check(result.returncode == 2 and '"spokes"' in result.stderr,
          "replay.py exited %d:\n%s" % (result.returncode, result.stderr))
    _page_error(os.path.join(work, "valve.html"), '"spokes"')
    print("meta spokes 1e9: replay.py exits 2, the page names it")
    synth.write(log, synth.valve_meta(4))
    check(replay_page(log).returncode == 0, "replay.py failed on a good valve log")
    with open(os.path.join(work, "valve.html"), encoding="utf-8") as f:
        text = f.read()
    for key, value, needle in (("spokes", "1000000000", '"spokes"'),
                               ("radius", "1e9", '"radius"'),
                               ("hub_height", "-1", '"hub_height"')):
        edited = re.sub(r'"%s":\s*[-0-9.e]+' % key, '"%s": %s' % (key, value), text, count=1)
        check(edited != text, "could not edit %s in the page" % key)
        page = os.path.join(work, "edited_%s.html" % key)
        with open(page, "w", encoding="utf-8") as f:
            f.write(edited)
        started = time.time()
        _page_error(page, needle)
        print("page edited to %s %s: the page names it (%.0f s)" %
              (key, value, time.time() - started))


CASES = {"loads": case_loads, "old_log": case_old_log, "snapshot": case_snapshot,
         "door_pixels": case_door_pixels, "bad_log": case_bad_log, "hostile": case_hostile,
         "huge_spokes": case_huge_spokes}


def main():
    if len(sys.argv) != 3 or sys.argv[1] not in CASES:
        print("usage: viewer_test.py {%s} WORKDIR" % ",".join(CASES), file=sys.stderr)
        return 64
    work = sys.argv[2]
    os.makedirs(work, exist_ok=True)
    try:
        CASES[sys.argv[1]](work)
    except Failure as e:
        print("FAILED: " + str(e), file=sys.stderr)
        return 1
    except replay.LogError as e:
        print("FAILED: " + str(e), file=sys.stderr)
        return 1
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
