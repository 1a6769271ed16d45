#!/usr/bin/env python3
"""replay.py on hostile, damaged and huge input, without Chromium or npm (ctest label replay).

    python3 tests/viewer/replay_input_test.py CASE WORKDIR [SEED [COUNT]]

CASE is one of:
  errors      each input of issue 30 item 5 (markup and placeholders in names, columns, meta
              values and cells; absurd geometry; NaN and 1e999; the output over its input;
              output errors; non-UTF-8; huge fields; deep nesting; bad --snapshots): a page
              whose inlined data is intact, or exit 2 with a message; never a traceback.
  decimation  a 1 000 000-row log: read in bounded memory, the page decimated and saying so,
              the mode changes kept; and the kept rows of smaller logs, row for row.
  fuzz        a seeded property test: logs and meta files drawn from a grammar (valid,
              truncated, hostile strings, control characters, non-UTF-8 bytes, NaN / inf /
              1e999, wrong types, deep nesting, huge numbers) through write_page and main.
Exits 0 when the case passes. replay.py's three.js bundle is replaced by a stand-in here
(write_page inlines it as it is), so npm is not needed. Python 3 standard library only.
"""

import contextlib
import html
import io
import json
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import replay  # noqa: E402
import synth  # noqa: E402
from viewer_test import Failure, check  # noqa: E402  (the viewer tests' own)

# A stand-in for viewer/dist/three-bundle.js, with the characters a real script has.
BUNDLE = "/* three.js stand-in */ var THREE = { REVISION: '0' }; if (1 < 2 && 3 > 2) {}"
replay.three_bundle = lambda: BUNDLE
HOSTILE = ["<!--<script>", "<!--", "<script", "</script", "</SCRIPT >", "-->", "<!--<SCRIPT ",
           "@DATA@", "@APP@", "@THREE@", "@TITLE@", "@DATA@@APP@@THREE@@TITLE@", "&amp;",
           "&lt;", "]]>", "\u2028", "\u2029", "\x1b[2J", "\x07", "\x7f", "'", '"', "\\",
           "\\u003c", "\U0001f6aa", "`${x}`"]


def run_main(argv):
    """replay.main in-process: (exit status, stdout, stderr); an exception is a Failure with
    its traceback (what a user would have seen)."""
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = replay.main(argv)
            except SystemExit as e:  # argparse's usage errors
                rc = e.code
    except Exception:
        raise Failure("replay.py %s: traceback:\n%s" % (argv, traceback.format_exc()))
    return rc, out.getvalue(), err.getvalue()


def template_pieces():
    """The template's text between its placeholders, and the placeholders in order."""
    with open(replay.TEMPLATE, encoding="utf-8", newline="") as f:
        template = f.read()
    placeholders = re.compile(r"@(TITLE|DATA|THREE|APP)@")
    return placeholders.split(template)[0::2], placeholders.findall(template)


PIECES, ORDER = template_pieces()
with open(replay.APP, encoding="utf-8", newline="") as f:
    APP = f.read()


def _not_json(constant):
    raise ValueError(constant + " is not JSON (the page's JSON.parse refuses it)")


def read_page(page):
    """The page taken apart against the template: {placeholder: text put there}. A Failure
    unless the page is exactly the template with one text per placeholder."""
    with open(page, encoding="utf-8", newline="") as f:
        text = f.read()
    check(text.startswith(PIECES[0]), page + ": does not start as the template does")
    pos, parts = len(PIECES[0]), {}
    for name, piece in zip(ORDER, PIECES[1:]):
        if name == "THREE":
            end = pos + len(BUNDLE)
        elif name == "APP":
            end = pos + len(APP)
        else:
            end = text.find(piece, pos)  # TITLE and DATA hold no "<"; each piece starts with one
        check(end >= pos and text.startswith(piece, end),
              "%s: the template's text after @%s@ is not where it belongs" % (page, name))
        parts[name] = text[pos:end]
        pos = end + len(piece)
    check(pos == len(text), page + ": text after the template's end")
    check(parts["THREE"] == BUNDLE and parts["APP"] == APP,
          page + ": the bundle or app.js is not inlined as it is")
    check(text.count(BUNDLE) == 1 and text.count(APP) == 1,
          page + ": the bundle or app.js is in the page more than once")
    for name in ("TITLE", "DATA"):
        check("<" not in parts[name], "%s: a \"<\" in the text at @%s@: %r" %
              (page, name, parts[name][:200]))
    try:
        parts["data"] = json.loads(parts["DATA"], parse_constant=_not_json)
    except ValueError as e:
        raise Failure("%s: the inlined data is not JSON: %s" % (page, e))
    return parts


def check_page(page, log, errors, columns, modes, decimation):
    """The page's data is what write_page returned, and its title the log's name."""
    parts = read_page(page)
    data = parts["data"]
    source = os.path.basename(log)
    check(data["source"] == source, "%s: source %r, not %r" % (page, data["source"], source))
    title = source.encode("utf-8", "replace").decode("utf-8")
    check(html.unescape(parts["TITLE"]) == title,
          "%s: title %r, not %r" % (page, parts["TITLE"], title))
    check(data["errors"] == errors, "%s: errors %r, not %r" % (page, data["errors"], errors))
    check(list(data["columns"]) == list(columns),
          "%s: columns %r, not %r" % (page, list(data["columns"]), list(columns)))
    check(data["mode"] == list(modes), page + ": the modes differ")
    check(data.get("decimation") == decimation, page + ": the decimation differs")
    for name, values in columns.items():
        got = data["columns"][name]
        check(len(got) == len(values), "%s: column %r has %d values, not %d" %
              (page, name, len(got), len(values)))
        for a, b in zip(got, values):
            if name in replay.FLAGS:
                ok = a == (1 if b > 0.5 else 0)
            elif not math.isfinite(b):
                ok = a is None
            else:
                ok = a is not None and abs(a - b) <= 1e-4 * max(1.0, abs(b))
            check(ok, "%s: column %r: %r for %r" % (page, name, a, b))
    if errors:
        check(data["geometry"] is None, page + ": geometry given with errors")
    return data


def write_page(log, page, max_rows=None):
    """replay.write_page's (errors, columns, modes, decimation)."""
    result = replay.write_page(log, page, *([max_rows] if max_rows else []))
    return tuple(result) + (None,) * (4 - len(result))


def write_log(path, header, rows, newline="\n"):
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(newline.join(",".join(r) for r in [header] + rows) + newline)


def door_log(work, name, meta=None, rows=12, **options):
    """A good synthetic door log at work/name (and its meta); returns its path."""
    path = os.path.join(work, name)
    synth.write(path, meta or synth.door_meta(), rows=rows, **options)
    return path


def lines_of(path):
    with open(path, encoding="utf-8") as f:
        return f.read().splitlines()


def rewrite(path, lines):
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def meta_text(path, text):
    stem = path[:-4] if path.endswith(".csv") else path
    with open(stem + "_meta.json", "w", encoding="utf-8") as f:
        f.write(text)


# ---- errors: each input of the issue ----

def expect(argv, rc, needles=(), page=None, log=None):
    """Runs main(argv): its exit status rc, its stderr naming each needle, and the page (when
    it is written) intact, showing the same errors."""
    got, out, err = run_main(argv)
    check(got == rc, "replay.py %s exited %s, not %d:\n%s%s" % (argv, got, rc, out, err))
    for needle in needles:
        check(needle in err, "replay.py %s: the message does not name %s:\n%s" %
              (argv, needle, err))
    if rc == 2:
        check(err.startswith("replay.py: error: ") or err.startswith("usage:"),
              "replay.py %s: no message:\n%s" % (argv, err))
    if page is not None:
        data = check_page(page, log, *write_page(log, page))
        for needle in needles:
            check(any(needle in e for e in data["errors"]),
                  "%s: the page's errors %s do not name %s" % (page, data["errors"], needle))
    return out, err


RESULTS = []


@contextlib.contextmanager
def section(name):
    """One input of the issue: its failure is recorded and the next one runs."""
    try:
        yield
    except Failure as e:
        RESULTS.append((name, str(e)))
    except Exception:
        RESULTS.append((name, "the test itself raised:\n" + traceback.format_exc()))
    else:
        RESULTS.append((name, None))


def case_errors(work):
    hostile = "<!--<script>@DATA@@APP@@THREE@@TITLE@"
    with section("file name with <!--<script> and every placeholder"):
        log = door_log(work, "a" + hostile + "b.csv")
        page = os.path.join(work, "named.html")
        expect([log, "-o", page], 0)
        check_page(page, log, *write_page(log, page))
    with section("cost_ column name with <!--<script> and every placeholder"):
        log = door_log(work, "cost.csv")
        lines = lines_of(log)
        header = lines[0].split(",")
        header[header.index("cost_pose")] = "cost_" + hostile
        lines[0] = ",".join(header)
        rewrite(log, lines)
        page = os.path.join(work, "cost.html")
        expect([log, "-o", page], 0)
        data = check_page(page, log, *write_page(log, page))
        check("cost_" + hostile in data["columns"], "the cost column is not in the page")
    with section("meta value with <!--<script>: exit 2 naming it, the page intact"):
        log = door_log(work, "meta.csv", meta_overrides={"hinge_side": hostile})
        expect([log, "-o", os.path.join(work, "meta.html")], 2,
               ['"hinge_side"', "<!--<script>"], os.path.join(work, "meta.html"), log)
    with section("cell with <!--<script>: exit 2 naming it, the page intact"):
        log = door_log(work, "cell.csv")
        lines = lines_of(log)
        fields = lines[5].split(",")
        fields[2] = hostile
        lines[5] = ",".join(fields)
        rewrite(log, lines)
        expect([log, "-o", os.path.join(work, "cell.html")], 2,
               ['"x"', "line 6", "<!--<script>"], os.path.join(work, "cell.html"), log)
    for p in ("@DATA@", "@APP@", "@THREE@", "@TITLE@", "@DATA@@DATA@"):
        with section("file name %s" % p):
            log = door_log(work, p + ".csv")
            page = os.path.join(work, "p.html")
            expect([log, "-o", page], 0)
            check_page(page, log, *write_page(log, page))

    # Geometry: what the examples refuse, and what the page cannot draw.
    bad = [("spokes", 1e9, "valve"), ("spokes", 0, "valve"), ("spokes", -3, "valve"),
           ("spokes", 2.5, "valve"), ("spokes", 65, "valve"), ("width", 0, "door"),
           ("width", -0.36, "door"), ("width", 1e9, "door"), ("height", 101, "door"),
           ("thickness", 0.0, "door"), ("radius", 0, "valve"), ("radius", 1e300, "valve"),
           ("hub_radius", 0.2, "valve"), ("max_angle", 4.0, "door"),
           ("hinge", [0, 0, 1e6], "door"), ("centre", [0, 0], "valve"),
           ("heading", "north", "door")]
    for key, value, obj in bad:
        with section("meta %s %s = %s" % (obj, key, json.dumps(value))):
            meta = synth.door_meta() if obj == "door" else synth.valve_meta()
            log = door_log(work, "geo.csv", synth.door_meta())
            meta[key] = value
            with open(os.path.join(work, "geo_meta.json"), "w") as f:
                json.dump(meta, f)
            expect([log, "-o", os.path.join(work, "geo.html")], 2, ['"%s"' % key],
                   os.path.join(work, "geo.html"), log)
    for key, value, needle in (("rod_length", 0.2, '"am.rod_length"'),
                               ("rod_radius", 0.2, '"am.rod_radius"'),
                               ("body_radius", -1, '"am.body_radius"'),
                               ("edge_offset", 0.5, '"handle.edge_offset"'),
                               ("height", 0.01, '"handle.height"')):
        with section("meta %s = %s" % (needle, value)):
            meta = synth.door_meta()
            group = "handle" if needle.startswith('"handle') else "am"
            meta[group][key] = value
            log = door_log(work, "rel.csv", synth.door_meta(),
                           meta_overrides={group: meta[group]})
            expect([log, "-o", os.path.join(work, "rel.html")], 2, [needle])
    # NaN, 1e999 and an integer no float holds: named (the page's JSON stays JSON).
    for literal in ("NaN", "Infinity", "-Infinity", "1e999", "-1e999", "1" + "0" * 4000):
        with section("meta width = %s" % (literal if len(literal) < 20 else "10^4000")):
            log = door_log(work, "nan.csv")
            text = json.dumps(synth.door_meta()).replace('"width": 0.36',
                                                         '"width": ' + literal)
            meta_text(log, text)
            expect([log, "-o", os.path.join(work, "nan.html")], 2, ['"width"'],
                   os.path.join(work, "nan.html"), log)

    # The output over the input, or its metadata (by name, by another path, by a link).
    log = door_log(work, "door.csv")
    link = os.path.join(work, "link.html")
    if os.path.lexists(link):
        os.remove(link)
    os.symlink(log, link)
    for out, what in ((log, "the log"), (os.path.join(work, ".", "door.csv"), "./the log"),
                      (log[:-4] + "_meta.json", "its meta"), (link, "a link to the log")):
        with section("-o %s" % what):
            before = [open(p, "rb").read() for p in (log, log[:-4] + "_meta.json")]
            try:
                expect([log, "-o", out], 2, ["would overwrite"])
            finally:
                after = [open(p, "rb").read() for p in (log, log[:-4] + "_meta.json")]
                if before != after:  # put them back for the next ones
                    for p, b in zip((log, log[:-4] + "_meta.json"), before):
                        with open(p, "wb") as f:
                            f.write(b)
            check(before == after, "the log or its meta was changed")
    with section("-o the viewer's app.js"):
        # A copy stands in for viewer/src/app.js, so that a failure damages nothing.
        copy = os.path.join(work, "app_copy.js")
        shutil.copyfile(replay.APP, copy)
        saved, replay.APP = replay.APP, copy
        try:
            expect([log, "-o", copy], 2, ["would overwrite"])
            check(open(copy).read() == APP, "app.js was overwritten")
        finally:
            replay.APP = saved
    # Output errors.
    for out, needle in (("/dev/full", "/dev/full"),
                        (os.path.join(work, "nodir", "x.html"), "nodir"),
                        (work, "cannot write")):
        with section("-o %s" % out.replace(work, "WORK")):
            expect([log, "-o", out], 2, [needle, "cannot write"])
    with section("--snapshot-dir /dev/full"):
        expect([log, "--snapshots", "1", "--snapshot-dir", "/dev/full"], 2,
               ["/dev/full", "not a folder"])
    for value in ("-5", "nan", "inf", "1,x"):
        with section("--snapshots %s" % value):
            expect([log, "--snapshots", value], 2, ["--snapshots"])
    for value in ("0,0", "100000,100"):
        with section("--window-size %s" % value):
            expect([log, "--window-size", value, "--snapshots", "1"], 2, ["--window-size"])
    with section("--snapshots 1e20: the page's URL keeps the + of 1e+20"):
        url = replay.page_url(os.path.join(work, "x.html"), t="%.10g" % 1e20)
        check(url.endswith("#t=1e%2B20"), "the URL's + is not percent-encoded: " + url)

    # The log's bytes: not UTF-8, a field over csv's limit, an open quote, a BOM.
    log = door_log(work, "bytes.csv")
    lines = lines_of(log)
    page = os.path.join(work, "bytes.html")
    with section("a CSV that is not UTF-8"):
        with open(log, "wb") as f:
            f.write(("\n".join(lines[:4]) + "\n").encode() + b"\xff\xfe" +
                    ("\n".join(lines[4:]) + "\n").encode())
        expect([log, "-o", page], 2, ["line 5", "UTF-8"], page, log)
    with section("a field of 140000 characters"):
        fields = lines[3].split(",")
        fields[4] = "1" * 140000
        rewrite(log, lines[:3] + [",".join(fields)] + lines[4:])
        expect([log, "-o", page], 2, ["line 4", "131072"], page, log)
    with section("a quote left open"):
        rewrite(log, lines[:3] + ['"1,' + lines[3]] + lines[4:])
        expect([log, "-o", page], 2, ["bytes.csv line"], page, log)
    with section("a byte-order mark"):
        rewrite(log, ["\ufeff" + lines[0]] + lines[1:])
        expect([log, "-o", page], 0)
    # The meta's bytes: nested 100000 deep, not UTF-8, not an object, truncated.
    log = door_log(work, "deep.csv")
    page = os.path.join(work, "deep.html")
    for what, text, needle in (
            ("meta nested 100000 deep", '{"object": "door", "am": ' + "[" * 100000 +
             "]" * 100000 + "}", "nested too deeply"),
            ("meta opened 100000 deep", '{"object": "door", "x": ' + "[" * 100000,
             "nested too deeply"),
            ("meta not an object", "[1, 2]", "not a JSON object"),
            ("meta truncated", '{"object": "door",', "not valid JSON")):
        with section(what):
            meta_text(log, text)
            expect([log, "-o", page], 2, [needle], page, log)
    with section("meta not UTF-8"):
        with open(os.path.join(work, "deep_meta.json"), "wb") as f:
            f.write(b'{"object": "door",\n "x": "\xff"}')
        expect([log, "-o", page], 2, ["line 2", "UTF-8"], page, log)
    with section("300 cost columns"):
        log = door_log(work, "costs.csv")
        lines = lines_of(log)
        lines = [lines[0] + "".join(",cost_%d" % k for k in range(300))] + \
                [line + ",1" * 300 for line in lines[1:]]
        rewrite(log, lines)
        expect([log, "-o", os.path.join(work, "costs.html")], 2, ["cost_ columns"])

    failed = [(name, why) for name, why in RESULTS if why]
    for name, why in RESULTS:
        print("%s  %s" % ("FAIL" if why else "ok  ", name))
    for name, why in failed:
        print("\n--- %s:\n%s" % (name, why[:1500]), file=sys.stderr)
    check(not failed, "%d of %d inputs failed" % (len(failed), len(RESULTS)))


# ---- decimation ----

WRAPPER = ("import sys, resource; sys.path.insert(0, %r); import replay; "
           "replay.three_bundle = lambda: ''; rc = replay.main(sys.argv[1:]); "
           "print('maxrss_kb', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); "
           "sys.exit(rc)" % os.path.join(ROOT, "scripts"))


def case_decimation(work):
    # A million rows (the required columns and the hook contact): bounded memory, a page
    # under 20 MB, saying it was decimated; the rows where the mode changes kept.
    log = os.path.join(work, "million.csv")
    header = list(replay.REQUIRED) + ["hook_contact"]
    n = 1_000_000
    modes = ["approach"] * 300_000 + ["interaction"] * 400_001 + ["retreat"] * 299_998 + \
            ["done"]
    with open(log, "w") as f:
        f.write(",".join(header) + "\n")
        for i in range(n):
            t = i * 0.002
            f.write("%.3f,%s,%.4f,0.5,1,0,0,0.1,%.4f,%.2f,%d\n" %
                    (t, modes[i], 0.001 * (i % 997), 1e-6 * i, 2.0 * (i % 13),
                     1 if 300_000 <= i < 700_001 else 0))
    meta_text(log, json.dumps(synth.door_meta()))
    page = os.path.join(work, "million.html")
    started = time.time()
    result = subprocess.run([sys.executable, "-c", WRAPPER, log, "-o", page],
                            capture_output=True, text=True, timeout=600)
    seconds = time.time() - started
    check(result.returncode == 0, "replay.py on 1M rows exited %d:\n%s" %
          (result.returncode, result.stderr[-3000:]))
    rss = int(re.search(r"maxrss_kb (\d+)", result.stdout).group(1)) / 1024
    size = os.path.getsize(page) / 1e6
    print("1M rows: %.1f s, %.0f MB of memory at most, a %.1f MB page" % (seconds, rss, size))
    print("  " + result.stdout.splitlines()[1])
    check("decimated" in result.stdout and "every 8th" in result.stdout and
          "1000000 rows" in result.stdout,
          "replay.py does not say it decimated:\n" + result.stdout)
    check(size < 20, "the page is %.1f MB" % size)
    check(rss < 250, "replay.py used %.0f MB of memory for 1M rows" % rss)
    with open(page, encoding="utf-8") as f:
        text = f.read()
    data = json.loads(re.search(r'id="amppi-data">(.*?)</script>', text, re.S).group(1))
    d = data["decimation"]
    check(d["rows"] == n and d["every"] == 8 and d["kept"] == len(data["mode"]),
          "decimation %s" % d)
    time_of = dict(zip(data["columns"]["time"], data["mode"]))
    for row in (300_000, 700_001, 999_999):  # the first interaction, retreat and done rows
        t = round(row * 0.002, 3)
        check(time_of.get(t) == modes[row], "row %d (t = %g, %s) is not kept" %
              (row, t, modes[row]))
    check(data["mode"][-1] == "done", "the last row is not kept")

    # Smaller logs, row for row against what should be kept.
    rng = random.Random(5)
    for trial in range(40):
        rows = rng.randrange(2, 400)
        budget = rng.randrange(2, 60)
        states = []
        lines = []
        for i in range(rows):
            mode = rng.choice(replay.MODES)
            flag = rng.random() < 0.1
            states.append((mode, flag))
            lines.append("%d,%s,%d,0,0,0,0,0,0,0,%d" % (i, mode, i, flag))
        small = os.path.join(work, "small.csv")
        with open(small, "w") as f:
            f.write(",".join(header) + "\n" + "\n".join(lines) + "\n")
        columns, kept_modes, info = replay.read_log(small, budget)
        kept = [int(t) for t in columns["time"]]
        check(kept == sorted(set(kept)), "rows kept out of order or twice: %s" % kept)
        check(kept_modes == [states[i][0] for i in kept], "modes do not match the rows")
        check(list(columns["x"]) == [float(i) for i in kept], "values do not match the rows")
        check(kept[0] == 0 and kept[-1] == rows - 1, "first or last row not kept: %s" % kept)
        if info is None:
            check(kept == list(range(rows)) and rows <= budget, "rows lost: %s" % kept)
            continue
        every = info["every"]
        changes = [i for i in range(1, rows) if states[i] != states[i - 1]]
        off_grid = [i for i in changes if i % every]
        check(set(range(0, rows, every)) <= set(kept), "grid rows lost")
        # The last row is kept whether or not its change fitted under the cap.
        kept_changes = (set(kept) & set(off_grid)) - {rows - 1}
        check(len(kept_changes) in (info["changes"], info["changes"] - 1) and
              len(off_grid) == info["changes"] + info["changes_left_out"],
              "changes %s, info %s, off the grid %s" % (kept_changes, info, off_grid))
        check(info["changes_left_out"] == 0 or info["changes"] == max(2, budget) // 4,
              "changes left out below the cap: %s" % info)
        check(set(kept) <= set(range(0, rows, every)) | set(off_grid) | {rows - 1},
              "rows kept that are neither grid nor change: %s" % kept)
        check(len(range(0, rows, every)) <= max(2, budget), "more grid rows than the budget")
    print("40 small logs: the grid, the changes and the last row kept, row for row")


# ---- fuzz ----

def random_string(rng, length=12):
    """A string of hostile pieces, ASCII, controls and other planes."""
    parts = []
    for _ in range(rng.randrange(1, 4)):
        kind = rng.random()
        if kind < 0.5:
            parts.append(rng.choice(HOSTILE))
        elif kind < 0.7:
            parts.append("".join(chr(rng.randrange(0, 32)) for _ in range(rng.randrange(1, 4))))
        elif kind < 0.85:
            parts.append("".join(chr(rng.randrange(32, 127)) for _ in range(length)))
        else:
            parts.append("".join(chr(rng.choice([rng.randrange(0xa0, 0xd7ff),
                                                 rng.randrange(0xe000, 0x10ffff)]))
                                 for _ in range(3)))
    return "".join(parts)


def file_name(rng):
    """A name a file can have: no "/" or NUL, under 255 bytes with _meta.json; sometimes a
    byte that is not UTF-8 (a surrogate to Python)."""
    name = random_string(rng).replace("/", "|").replace("\x00", "0")
    if rng.random() < 0.15:
        name += "\udcff"
    name = name.encode("utf-8", "surrogateescape")[:150].decode("utf-8", "ignore")
    if name in ("", ".", ".."):
        name = "x"
    return name + (".csv" if rng.random() < 0.85 else "")


def bad_value(rng, depth_limit=100000):
    r = rng.random()
    choices = [float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 0, -1, 0.0, 1e9,
               10 ** rng.randrange(20, 4000), -(10 ** 400), True, False, None, "wide", [], {},
               [1, 2, 3], [float("nan"), 0, 0], {"a": 1}, 2.5, 65, 1e-300]
    if r < 0.6:
        return rng.choice(choices)
    if r < 0.8:
        return random_string(rng)
    depth = rng.choice([5, 50, 500, 5000, depth_limit])
    return "DEEP%d" % depth  # written as nested brackets by meta_file_text


def meta_file_text(meta, rng):
    """The meta as JSON text, with NaN / Infinity as json writes them, a DEEPn string as n
    nested lists, and sometimes truncated."""
    text = json.dumps(meta)
    text = re.sub(r'"DEEP(\d+)"', lambda m: "[" * int(m.group(1)) + "]" * int(m.group(1)), text)
    if rng.random() < 0.05:
        text = text.replace("0.36", "1e999", 1)
    if rng.random() < 0.05:
        text = text[:rng.randrange(0, len(text) + 1)]
    return text


def draw_meta(rng):
    """(meta text or bytes or None (no file), valid)."""
    meta = synth.door_meta() if rng.random() < 0.5 else synth.valve_meta(rng.randrange(3, 7))
    if rng.random() < 0.2:
        meta["clock"] = random_string(rng)  # a key the page does not draw: still valid
    valid = True
    r = rng.random()
    if r < 0.4:
        for _ in range(rng.randrange(1, 3)):
            target = meta
            if rng.random() < 0.3 and isinstance(meta.get("am"), dict):
                target = meta["am"]
            if rng.random() < 0.2 and isinstance(meta.get("handle"), dict):
                target = meta["handle"]
            if not target:  # an "am" made {} by the last draw
                continue
            key = rng.choice(list(target))
            target[key] = bad_value(rng)
            valid = False
    elif r < 0.45:
        meta = rng.choice([[], "door", 1, None, [meta]])
        valid = False
    elif r < 0.5:
        meta["object"] = bad_value(rng)
        valid = False
    elif r < 0.53:
        return None, False
    elif r < 0.56:
        return b'{"object": "door", "width": "\xff\xfe"}', False
    text = meta_file_text(meta, rng)
    try:
        parsed = json.loads(text)
        if valid and parsed != meta:
            valid = False
    except (ValueError, RecursionError):
        valid = False
    return text, valid


def draw_log(rng):
    """(bytes of the CSV, valid, {column: values} and modes when valid)."""
    n = rng.choice([1, 2, 3, 5, 10, 30, 100])
    header = list(replay.REQUIRED)
    rng.shuffle(header)
    if rng.random() < 0.7:
        header += rng.sample(replay.OPTIONAL, rng.randrange(0, len(replay.OPTIONAL) + 1))
    for group in replay.GROUPS.values():
        if rng.random() < 0.4:
            header += list(group)
    costs = ["cost_" + random_string(rng) for _ in range(rng.randrange(0, 4))]
    costs = [c.replace("\r", "").replace("\n", "").strip() for c in costs]
    costs = [c for c in costs if c.startswith("cost_")]
    header += sorted(set(costs), key=costs.index)
    header += ["extra_" + str(k) for k in range(rng.randrange(0, 3))]
    mode_seq = sorted(rng.choice(replay.MODES) for _ in range(n))
    values = {c: [] for c in header if c != "mode"}
    rows = []
    for i in range(n):
        row = []
        for c in header:
            if c == "mode":
                row.append(mode_seq[i])
                continue
            if c == "time":
                v = 0.01 * i
            elif c in replay.FLAGS:
                v = float(rng.random() < 0.3)
            elif c.startswith("cost_") and rng.random() < 0.1:
                v = float(rng.choice(["nan", "inf", "-inf", "1e999", "-1e999", "NaN"]))
            else:
                v = rng.uniform(-10, 10)
            values[c].append(v)
            row.append(repr(v))
        rows.append(row)
    valid = True

    def quote(field):
        if any(ch in field for ch in ',"\r\n') or field != field.strip():
            return '"' + field.replace('"', '""') + '"'
        return field

    r = rng.random()
    if r < 0.08:  # a hostile cell in a column the page reads
        row = rng.choice(rows)
        row[rng.randrange(len(row))] = random_string(rng)
        valid = False
    elif r < 0.14:  # a number that is not finite where it must be
        row = rng.choice(rows)
        k = header.index(rng.choice([c for c in replay.REQUIRED if c != "mode"]))
        row[k] = rng.choice(["nan", "inf", "-inf", "1e999", "NaN"])
        valid = False
    elif r < 0.18:  # a field too many or too few
        row = rng.choice(rows)
        if rng.random() < 0.5:
            row.append("1")
        else:
            row.pop()
        valid = False
    elif r < 0.21:  # a column missing, or twice
        if rng.random() < 0.5:
            k = header.index(rng.choice([c for c in replay.REQUIRED if c != "time"]))
            header = header[:k] + header[k + 1:]
            rows = [row[:k] + row[k + 1:] for row in rows]
        else:
            header = header + [header[0]]
            rows = [row + [row[0]] for row in rows]
        valid = False
    elif r < 0.24:  # time back
        if n > 1:
            k = header.index("time")
            rows[-1][k] = "-1"
            valid = False
    elif r < 0.27:  # a huge field
        row = rng.choice(rows)
        row[rng.randrange(len(row))] = "9" * rng.choice([1000, 131073, 200000])
        valid = False
    text = "\n".join(",".join(quote(f) for f in line) for line in [header] + rows) + "\n"
    if rng.random() < 0.1:
        text = text.replace("\n", "\r\n")
    if rng.random() < 0.05:
        text = "\ufeff" + text
    if rng.random() < 0.05:
        text = text.replace("\n", "\n\n", 3)
    data = text.encode("utf-8")
    r = rng.random()
    if r < 0.06:  # bytes that are not UTF-8
        k = rng.randrange(0, len(data) + 1)
        data = data[:k] + rng.choice([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80\x80"]) + data[k:]
        valid = False
    elif r < 0.12:  # truncated
        data = data[:rng.randrange(0, len(data))]
        valid = False
    elif r < 0.14:
        data = b""
        valid = False
    elif r < 0.16:  # a NUL
        k = rng.randrange(0, len(data) + 1)
        data = data[:k] + b"\x00" + data[k:]
        valid = False
    return data, valid, values, mode_seq


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang()


def case_fuzz(work, seed=20240531, count=2000):
    rng = random.Random(seed)
    signal.signal(signal.SIGALRM, _alarm)
    started = time.time()
    tally = {"pages": 0, "with errors": 0, "refused": 0, "valid": 0, "main": 0,
             "decimated": 0}
    folder = os.path.join(work, "fuzz")
    for k in range(count):
        shutil.rmtree(folder, ignore_errors=True)
        os.makedirs(folder)
        name = file_name(rng)
        log = os.path.join(folder, name)
        log_bytes, log_valid, values, mode_seq = draw_log(rng)
        with open(log, "wb") as f:
            f.write(log_bytes)
        meta, meta_valid = draw_meta(rng)
        if meta is not None:
            with open(replay.meta_path(log), "wb") as f:
                f.write(meta if isinstance(meta, bytes) else meta.encode("utf-8"))
        page = os.path.join(folder, "page.html")
        if rng.random() < 0.05:  # where no page may or can be written
            page = rng.choice([log, replay.meta_path(log), "/dev/full",
                               os.path.join(folder, "nodir", "page.html"), folder])
        max_rows = rng.choice([None, None, None, 2, 3, 7, 20])
        where = "seed %d case %d (%r)" % (seed, k, name)
        meta_bytes = None
        if os.path.exists(replay.meta_path(log)):
            with open(replay.meta_path(log), "rb") as f:
                meta_bytes = f.read()

        def one_case():
            if rng.random() < 0.2:
                tally["main"] += 1
                argv = [log, "-o", page]
                if max_rows:
                    argv += ["--max-rows", str(max_rows)]
                if rng.random() < 0.3:
                    argv += ["--snapshots", rng.choice(["-5", "nan", "x", "1,,-inf", "-0.1"])]
                rc, out, err = run_main(argv)
                check(rc in (0, 2), "%s: main exited %s" % (where, rc))
                if rc == 2:
                    check(err.startswith("replay.py: error: "), "%s: no message: %r" %
                          (where, err))
                if os.path.isfile(page) and page not in (log, replay.meta_path(log)):
                    read_page(page)
                return
            try:
                errors, columns, modes, decimation = write_page(log, page, max_rows)
            except replay.LogError as e:
                tally["refused"] += 1
                check(str(e), where + ": an empty LogError")
                return
            except Exception:
                raise Failure("%s: write_page raised:\n%s" % (where, traceback.format_exc()))
            tally["pages"] += 1
            tally["with errors"] += bool(errors)
            tally["decimated"] += decimation is not None
            check_page(page, log, errors, columns, modes, decimation)
            check(all(isinstance(e, str) and e for e in errors), where + ": an empty error")
            if log_valid and meta_valid:
                tally["valid"] += 1
                check(errors == [], "%s: a valid log and meta gave errors %s" % (where, errors))
                expect_values = {c: v for c, v in values.items()
                                 if c in columns}
                check(set(columns) == {c for c in values if not c.startswith("extra_")},
                      "%s: columns %s" % (where, list(columns)))
                if decimation is None:
                    check(modes == mode_seq, where + ": the modes differ")
                    for c, v in expect_values.items():
                        check(all(a == b or (math.isnan(a) and math.isnan(b))
                                  for a, b in zip(columns[c], v)) and len(columns[c]) == len(v),
                              "%s: column %r read back differently" % (where, c))

        signal.alarm(10)
        try:
            one_case()
            with open(log, "rb") as f:
                check(f.read() == log_bytes, where + ": the log was changed")
            if meta_bytes is not None:
                with open(replay.meta_path(log), "rb") as f:
                    check(f.read() == meta_bytes, where + ": the meta file was changed")
        except Hang:
            raise Failure("%s: no answer in 10 s" % where)
        except Failure as e:
            keep = os.path.join(work, "failed_case")
            shutil.rmtree(keep, ignore_errors=True)
            shutil.copytree(folder, keep)
            raise Failure("%s (its files are in %s)" % (e, keep))
        finally:
            signal.alarm(0)
    seconds = time.time() - started
    print("fuzz seed %d: %d cases in %.1f s: %s" % (seed, count, seconds,
                                                   ", ".join("%d %s" % (v, k)
                                                             for k, v in tally.items())))
    check(tally["valid"] > count // 10 and tally["with errors"] > count // 10,
          "the grammar gave too few valid or too few bad inputs: %s" % tally)


CASES = {"errors": case_errors, "decimation": case_decimation, "fuzz": case_fuzz}


def main():
    if len(sys.argv) not in (3, 4, 5) or sys.argv[1] not in CASES:
        print("usage: replay_input_test.py {%s} WORKDIR [SEED [COUNT]]" % ",".join(CASES),
              file=sys.stderr)
        return 64
    work = sys.argv[2]
    os.makedirs(work, exist_ok=True)
    extra = [int(v) for v in sys.argv[3:]]
    if extra and sys.argv[1] != "fuzz":
        print("SEED and COUNT are for fuzz", file=sys.stderr)
        return 64
    try:
        CASES[sys.argv[1]](work, *extra)
    except (Failure, replay.LogError) as e:
        print("FAILED: " + str(e), file=sys.stderr)
        return 1
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
