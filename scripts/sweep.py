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
the exit code and the times. Rows are appended as scenes finish; a rerun of the same sweep
resumes (the scenes without a row), another sweep in the same folder needs --force. Ctrl-C
(SIGINT) or SIGTERM stops the queue and ends the running scenes; the finished rows stay.
The summary (summary.md) has one line per family; the plots (success_<family>.png,
matplotlib when available) show pass/fail against each parameter.
Python 3 standard library only, plus matplotlib for the plots.
"""

import argparse
import ast
import csv
import functools
import json
import math
import os
import random
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections import deque

try:
    import fcntl
except ImportError:  # not POSIX: no lock against two runs writing one shard's rows
    fcntl = None

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_FAMILIES = os.path.join(ROOT, "sweeps", "families.json")
DEFAULT_BUILD = os.path.join(ROOT, "build", "release")
EXAMPLES = {"door": "door", "valve": "valve", "valve_disturbance": "valve_disturbance"}
CRITERION = re.compile(r"^\s*\[(PASS|FAIL)\] ([^:]+): (.*)$")
SIMULATED = re.compile(r"^\S+: ([0-9.]+) s simulated")
# What a scene's log says of its safety (safety_of): the largest distance of the reference from
# the AM and its lowest height, how long it was outside its envelope, how long the AM touched
# the floor and whether it landed (rested on it for LANDING_SECONDS at a stretch), and how long
# the wrench was at the platform's bound. Empty where the log has no such columns.
SAFETY_FIELDS = ["max_reference_distance", "min_reference_height", "outside_envelope_seconds",
                 "floor_contact_seconds", "landed", "saturated_seconds"]
LANDING_SECONDS = 0.5
ROW_FIELDS = ["family", "index", "scene", "example", "passed", "failed_criteria", "details",
              "exit_code", "wall_seconds", "simulated_seconds"] + SAFETY_FIELDS + [
              "parameters", "command"]

# A family's name becomes a folder and file names under --out: no separators, no "..".
FAMILY_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,99}")
# A configuration key becomes `--set KEY=VALUE`: dotted words, nothing the example would split.
SETTING_KEY = re.compile(r"[A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*")
SPEC_KINDS = ("uniform", "int", "choice", "factor", "vector", "direction")
FAMILY_FIELDS = ("example", "params", "set")
FILE_FIELDS = ("families", "set")

# Bounds of the expression language. Every value is a float no larger than MAX_MAGNITUDE, so
# nothing can grow without limit or run long; a power's exponent is bounded besides, and the
# text's length bounds the parser's work and the evaluator's recursion.
MAX_MAGNITUDE = 1e15
MAX_EXPONENT = 64.0
MAX_EXPRESSION_LENGTH = 500
FUNCTIONS = {"sqrt": (math.sqrt, 1, 1), "abs": (abs, 1, 1), "min": (min, 2, None),
             "max": (max, 2, None)}
CONSTANTS = {"pi": math.pi}
OPERATORS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
             ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b,
             ast.FloorDiv: lambda a, b: a // b, ast.Mod: lambda a, b: a % b}
OPERATOR_TEXT = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "//",
                 ast.Mod: "%", ast.Pow: "**"}
EXPRESSION_HELP = ("numbers, + - * / // % **, p['key'] (a parameter drawn before this one), "
                   "pi, sqrt(x), abs(x), min(x, y, ...), max(x, y, ...)")

# How long a scene's example gets to end after SIGTERM before its process group is killed.
TERMINATE_GRACE_SECONDS = 5.0


class SweepError(Exception):
    """A malformed families file or command line: the message names what is wrong."""


class _ExpressionError(Exception):
    """Why an expression is refused; SweepError adds where it is."""


@functools.lru_cache(maxsize=4096)
def _parse_expression(text):
    """The checked syntax tree of `text`, or _ExpressionError: only EXPRESSION_HELP's forms."""
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise _ExpressionError(f"longer than {MAX_EXPRESSION_LENGTH} characters")
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as e:
        raise _ExpressionError(f"not an expression ({type(e).__name__}: "
                               f"{getattr(e, 'msg', e)})") from None
    _check_node(tree.body)
    return tree.body


def _subscript_key(node):
    index = node.slice
    if hasattr(ast, "Index") and isinstance(index, ast.Index):  # Python < 3.9
        index = index.value
    if (isinstance(node.value, ast.Name) and node.value.id == "p"
            and isinstance(index, ast.Constant) and isinstance(index.value, str)):
        return index.value
    raise _ExpressionError("only p['key'] may be indexed, with a quoted key")


def _check_node(node):
    if isinstance(node, ast.Constant):
        if type(node.value) not in (int, float):
            raise _ExpressionError(f"{node.value!r}: only numbers are constants")
        if not abs(node.value) <= MAX_MAGNITUDE:  # also NaN
            raise _ExpressionError(f"{node.value!r} is beyond {MAX_MAGNITUDE:g}")
    elif isinstance(node, ast.Name):
        if node.id not in CONSTANTS:
            raise _ExpressionError(f"unknown name {node.id!r}")
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, (ast.UAdd, ast.USub)):
            raise _ExpressionError(f"operator {type(node.op).__name__} is not arithmetic")
        _check_node(node.operand)
    elif isinstance(node, ast.BinOp):
        if type(node.op) not in OPERATOR_TEXT:
            raise _ExpressionError(f"operator {type(node.op).__name__} is not arithmetic")
        _check_node(node.left)
        _check_node(node.right)
    elif isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in FUNCTIONS:
            raise _ExpressionError("only sqrt, abs, min and max may be called")
        _, least, most = FUNCTIONS[name]
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            raise _ExpressionError(f"{name}() takes plain arguments")
        if len(node.args) < least or (most is not None and len(node.args) > most):
            raise _ExpressionError(f"{name}() takes {least}" +
                                   (" argument" if most == 1 else " or more arguments"))
        for a in node.args:
            _check_node(a)
    elif isinstance(node, ast.Subscript):
        _subscript_key(node)
    else:
        raise _ExpressionError(f"{type(node).__name__} is not part of the expression language")


def _references(node):
    """The keys p['key'] that the checked tree reads."""
    return [_subscript_key(n) for n in ast.walk(node) if isinstance(n, ast.Subscript)]


def _bounded(value):
    if not (isinstance(value, float) and abs(value) <= MAX_MAGNITUDE):  # also NaN and inf
        raise _ExpressionError(f"a value ({value!r}) is beyond {MAX_MAGNITUDE:g} or not a "
                               "number")
    return value


def _value_of(node, drawn):
    if isinstance(node, ast.Constant):
        return _bounded(float(node.value))
    if isinstance(node, ast.Name):
        return CONSTANTS[node.id]
    if isinstance(node, ast.Subscript):
        key = _subscript_key(node)
        if key not in drawn:
            raise _ExpressionError(f"p[{key!r}] is not a parameter drawn before this one")
        v = drawn[key]
        if type(v) not in (int, float):
            raise _ExpressionError(f"p[{key!r}] is {json.dumps(v)}, not a number")
        return _bounded(float(v))
    if isinstance(node, ast.UnaryOp):
        v = _value_of(node.operand, drawn)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        a, b = _value_of(node.left, drawn), _value_of(node.right, drawn)
        try:
            if isinstance(node.op, ast.Pow):
                if abs(b) > MAX_EXPONENT:
                    raise _ExpressionError(f"exponent {b!r} is beyond {MAX_EXPONENT:g}")
                return _bounded(math.pow(a, b))
            return _bounded(float(OPERATORS[type(node.op)](a, b)))
        except (ZeroDivisionError, OverflowError, ValueError) as e:
            raise _ExpressionError(f"{a!r} {OPERATOR_TEXT[type(node.op)]} {b!r}: {e}") from None
    if isinstance(node, ast.Call):
        function = FUNCTIONS[node.func.id][0]
        args = [_value_of(a, drawn) for a in node.args]
        try:
            return _bounded(float(function(*args)))
        except ValueError as e:
            raise _ExpressionError(f"{node.func.id}({', '.join(map(repr, args))}): {e}") \
                from None
    raise _ExpressionError(f"{type(node).__name__} is not part of the expression language")


def check_expression(text, where, earlier=None):
    """Refuses (SweepError) an expression outside the language, or one reading a key that is
    not in `earlier` (the parameters drawn before it) when that is given."""
    try:
        tree = _parse_expression(text)
        if earlier is not None:
            for key in _references(tree):
                if key not in earlier:
                    raise _ExpressionError(f"p[{key!r}] is not a parameter drawn before this one")
    except _ExpressionError as e:
        raise SweepError(f"{where}: expression {text!r}: {e} (allowed: {EXPRESSION_HELP})") \
            from None
    except RecursionError:
        raise SweepError(f"{where}: expression {text!r}: nested too deeply") from None


def evaluate(text, drawn, where):
    """The value of an expression over the parameters drawn so far, a finite float."""
    check_expression(text, where)
    try:
        return _value_of(_parse_expression(text), drawn)
    except _ExpressionError as e:
        raise SweepError(f"{where}: expression {text!r}: {e}") from None
    except RecursionError:
        raise SweepError(f"{where}: expression {text!r}: nested too deeply") from None


class _Object(dict):
    """A JSON object that remembers the keys it held more than once (json keeps the last),
    and for the file's top level, the file's name (scenes() names it in its errors)."""
    duplicates = ()
    source = None


def _object_pairs(pairs):
    obj = _Object(pairs)
    if len(obj) < len(pairs):
        seen, duplicates = set(), []
        for key, _ in pairs:
            if key in seen:
                duplicates.append(key)
            seen.add(key)
        obj.duplicates = duplicates
    return obj


def _check_duplicates(value, path, source):
    if isinstance(value, _Object):
        if value.duplicates:
            if len(path) >= 2 and path[0] == "families":  # name the family as the others do
                where = f"family {path[1]}" + "".join(f": {k}" for k in path[2:])
            else:
                where = ".".join(path) or "top level"
            raise SweepError(f"{source}: {where}: key {value.duplicates[0]!r} appears more than "
                             "once (JSON keeps the last; give each once)")
        for key, v in value.items():
            _check_duplicates(v, path + [key], source)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_duplicates(v, path + [f"[{i}]"], source)


def _is_number(v):
    return type(v) in (int, float)


def _check_value(v, where, objects=False):
    """A value given as is to the example: a string, true/false, a finite number or a list of
    those (and objects of those, in settings, where no object is a spec). null, NaN and
    infinities are refused (the examples would be given `NaN`)."""
    if isinstance(v, float) and not math.isfinite(v):
        raise SweepError(f"{where}: {v} is not a finite number")
    if isinstance(v, list):
        for i, c in enumerate(v):
            _check_value(c, f"{where}[{i}]", objects)
    elif isinstance(v, dict) and objects:
        for k, c in v.items():
            _check_value(c, f"{where}.{k}", objects)
    elif isinstance(v, dict):
        raise SweepError(f"{where}: an object is not a value (a spec has one of "
                         f"{', '.join(SPEC_KINDS)})")
    elif v is None:
        raise SweepError(f"{where}: null is not a value")
    elif not isinstance(v, (str, bool, int, float)):
        raise SweepError(f"{where}: {v!r} is not a value")


def _check_bound(b, where, earlier, whole=False):
    if _is_number(b):
        if not abs(b) <= MAX_MAGNITUDE:
            raise SweepError(f"{where}: {b!r} is not a finite number within {MAX_MAGNITUDE:g}")
        if whole and b != math.floor(b):
            raise SweepError(f"{where}: {b!r} is not a whole number")
    elif isinstance(b, str):
        check_expression(b, where, earlier)
    else:
        raise SweepError(f"{where}: expected a number or an expression (a string), got "
                         f"{json.dumps(b)}")


def _check_spec(spec, where, earlier):
    """Refuses a spec that draw() would not draw as its text says (docs/sweeps.md)."""
    if not isinstance(spec, dict):
        _check_value(spec, where)
        return
    kinds = [k for k in spec if k in SPEC_KINDS]
    unknown = [k for k in spec if k not in SPEC_KINDS and k != "of"]
    if unknown:
        raise SweepError(f"{where}: unknown field {unknown[0]!r} in a spec (one of "
                         f"{', '.join(SPEC_KINDS)}; 'of' goes with factor)")
    if not kinds:
        raise SweepError(f"{where}: empty spec (one of {', '.join(SPEC_KINDS)})")
    if len(kinds) > 1:
        raise SweepError(f"{where}: {kinds[0]} and {kinds[1]} in one spec (give one)")
    kind = kinds[0]
    if "of" in spec and kind != "factor":
        raise SweepError(f"{where}: 'of' goes with factor, not {kind}")
    arg = spec[kind]
    if kind in ("uniform", "int", "factor", "direction"):
        if not isinstance(arg, list) or len(arg) != 2:
            raise SweepError(f"{where}: {kind} takes [lo, hi], not {json.dumps(arg)}")
        for i, b in enumerate(arg):
            _check_bound(b, f"{where}: {kind}[{i}]", earlier, whole=kind == "int")
        if all(_is_number(b) for b in arg) and not arg[0] <= arg[1]:
            raise SweepError(f"{where}: {kind} range {json.dumps(arg)} is empty")
        if kind == "direction" and _is_number(arg[0]) and arg[0] < 0:
            raise SweepError(f"{where}: direction's norm {arg[0]!r} is negative")
        if kind == "factor" and "of" in spec:
            _check_bound(spec["of"], f"{where}: of", earlier)
    elif kind == "choice":
        if not isinstance(arg, list) or not arg:
            raise SweepError(f"{where}: choice takes a non-empty list, not {json.dumps(arg)}")
        for i, v in enumerate(arg):
            _check_value(v, f"{where}: choice[{i}]")
    else:  # vector
        if not isinstance(arg, list) or not arg:
            raise SweepError(f"{where}: vector takes a non-empty list of specs or numbers, "
                             f"not {json.dumps(arg)}")
        for i, s in enumerate(arg):
            if isinstance(s, dict):
                _check_spec(s, f"{where}[{i}]", earlier)
            elif _is_number(s):
                _check_value(s, f"{where}[{i}]")
            else:
                raise SweepError(f"{where}[{i}]: a vector's entry is a spec or a number, not "
                                 f"{json.dumps(s)}")


def _check_settings(settings, where):
    if not isinstance(settings, dict):
        raise SweepError(f"{where}: expected an object of settings, not {json.dumps(settings)}")
    for key, v in settings.items():
        if not SETTING_KEY.fullmatch(key):
            raise SweepError(f"{where}: {key!r} is not a configuration key (dotted words)")
        _check_value(v, f"{where}: {key}", objects=True)


def _bound(b, drawn, where):
    if isinstance(b, str):
        return evaluate(b, drawn, where)
    return float(b)


def _range(spec, kind, drawn, where):
    lo, hi = (_bound(b, drawn, f"{where}: {kind}[{i}]") for i, b in enumerate(spec[kind]))
    if not lo <= hi:
        raise SweepError(f"{where}: {kind} range [{lo!r}, {hi!r}] is empty")
    return lo, hi


def draw(spec, rng, drawn, where):
    """One value of a parameter spec, checked by _check_spec (see docs/sweeps.md)."""
    if not isinstance(spec, dict):
        return spec
    if "uniform" in spec:
        lo, hi = _range(spec, "uniform", drawn, where)
        return rng.uniform(lo, hi)
    if "int" in spec:
        lo, hi = _range(spec, "int", drawn, where)
        # The whole numbers in [lo, hi]; literal bounds are whole (checked), expressions may
        # not be.
        lo, hi = math.ceil(lo), math.floor(hi)
        if lo > hi:
            raise SweepError(f"{where}: no whole number in the int range")
        return rng.randint(lo, hi)
    if "choice" in spec:
        return rng.choice(spec["choice"])
    if "factor" in spec:
        lo, hi = _range(spec, "factor", drawn, where)
        return _bound(spec.get("of", 1.0), drawn, f"{where}: of") * rng.uniform(lo, hi)
    if "vector" in spec:
        return [draw(s, rng, drawn, f"{where}[{i}]") for i, s in enumerate(spec["vector"])]
    if "direction" in spec:
        lo, hi = _range(spec, "direction", drawn, where)
        if lo < 0:
            raise SweepError(f"{where}: direction's norm {lo!r} is negative")
        while True:  # uniform on the sphere
            v = [rng.gauss(0.0, 1.0) for _ in range(3)]
            n = math.sqrt(sum(c * c for c in v))
            if n > 1e-9:
                break
        norm = rng.uniform(lo, hi)
        return [norm * c / n for c in v]
    raise SweepError(f"{where}: unknown spec {json.dumps(spec)}")


def parse_families(text, source="<text>"):
    """The families of a JSON text, checked: every error names the family and the key."""
    try:
        data = json.loads(text, object_pairs_hook=_object_pairs)
    except (json.JSONDecodeError, ValueError, RecursionError) as e:
        # ValueError: an integer of more digits than Python converts; RecursionError: nesting.
        raise SweepError(f"{source}: not JSON: {e}") from None
    _check_duplicates(data, [], source)
    if not isinstance(data, dict):
        raise SweepError(f"{source}: expected an object with 'families', not "
                         f"{type(data).__name__}")
    for field in data:
        if field not in FILE_FIELDS and not field.startswith("_"):
            raise SweepError(f"{source}: unknown field {field!r} (families, set; names starting "
                             "with _ are comments)")
    families = data.get("families")
    if not isinstance(families, dict) or not families:
        raise SweepError(f"{source}: expected an object 'families' with at least one family")
    _check_settings(data.get("set", {}), f"{source}: set")
    for name, fam in families.items():
        where = f"{source}: family {name}"
        if not FAMILY_NAME.fullmatch(name):
            raise SweepError(f"{where}: a family's name is letters, digits, _ and - (it names "
                             "folders and files)")
        if not isinstance(fam, dict):
            raise SweepError(f"{where}: expected an object with example and params, not "
                             f"{json.dumps(fam)}")
        for field in fam:
            if field not in FAMILY_FIELDS and not field.startswith("_"):
                raise SweepError(f"{where}: unknown field {field!r} ({', '.join(FAMILY_FIELDS)})")
        if fam.get("example") not in EXAMPLES:
            raise SweepError(f"{where}: example must be one of {', '.join(EXAMPLES)}, not "
                             f"{json.dumps(fam.get('example'))}")
        if not isinstance(fam.get("params"), dict):
            raise SweepError(f"{where}: params must be an object (may be empty: the same scene "
                             "at other solver seeds)")
        _check_settings(fam.get("set", {}), f"{where}: set")
        earlier = set()
        for key, spec in fam["params"].items():
            if not SETTING_KEY.fullmatch(key):
                raise SweepError(f"{where}: {key!r} is not a configuration key (dotted words)")
            _check_spec(spec, f"{where}: {key}", earlier)
            earlier.add(key)
    data.source = source
    return data


def load_families(path):
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, ValueError) as e:  # ValueError: not UTF-8
        raise SweepError(f"{path}: {e}") from None
    return parse_families(text, path)


def parse_settings(items):
    """--set KEY=VALUE items as a dict; VALUE is read as JSON where it is JSON, else a string."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not SETTING_KEY.fullmatch(key):
            raise SweepError(f"--set {item}: expected KEY=VALUE, KEY a dotted configuration key")
        try:
            out[key] = json.loads(text)
        except (json.JSONDecodeError, ValueError, RecursionError):
            out[key] = text
        _check_value(out[key], f"--set {key}", objects=True)
    return out


def scenes(data, names, count, seed, extra=None):
    """The scene list: for each family in `names`, `count` scenes drawn from (seed, family);
    `extra` (--set) is given to every scene, over the file's and the family's `set`. It may not
    name a parameter the family draws: that would be another family."""
    out = []
    extra = extra or {}
    source = f"{data.source}: " if getattr(data, "source", None) else ""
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
                drawn[key] = draw(spec, rng, drawn, f"{source}family {name}: {key}")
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
    # The shortest text that reads back as the same double: the scene runs the value its row
    # records (a rounded text would run 1e-9 as 0).
    if isinstance(v, float):
        return repr(v)
    return json.dumps(v)


def command_for(scene, build, out):
    binary = os.path.join(build, "examples", scene["example"], "amppi_" + scene["example"])
    log = os.path.join(out, scene["family"], scene["scene"] + ".csv")
    cmd = [binary, "--quiet", "--output", log]
    for key, value in scene["settings"].items():
        cmd += ["--set", f"{key}={format_value(value)}"]
    return cmd


def _signal_group(proc, sig):
    # Each scene runs in its own process group (start_new_session), so that the terminal's
    # Ctrl-C reaches sweep.py alone and one signal ends the example with anything it started.
    if proc.returncode is None:
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass


class _Scenes:
    """The running scenes' processes, and the request to stop (a signal, or an error)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.running = {}
        self.signalled = set()
        self.stop = threading.Event()

    def start(self, cmd):
        # Under the lock, so that stop() either sees the new process or it is never started.
        with self.lock:
            if self.stop.is_set():
                return None
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True, errors="replace",
                                    start_new_session=True)
            self.running[proc.pid] = proc
            return proc

    def finished(self, proc):
        with self.lock:
            self.running.pop(proc.pid, None)

    def signal_all(self, sig):
        with self.lock:
            self.stop.set()
            for proc in self.running.values():
                self.signalled.add(proc.pid)
                _signal_group(proc, sig)

    def was_signalled(self, proc):
        with self.lock:
            return proc.pid in self.signalled


def _end(proc):
    """Ends a scene's process group: SIGTERM, then SIGKILL after the grace period."""
    _signal_group(proc, signal.SIGTERM)
    try:
        return proc.communicate(timeout=TERMINATE_GRACE_SECONDS)
    except subprocess.TimeoutExpired:
        _signal_group(proc, signal.SIGKILL)
    try:
        return proc.communicate(timeout=TERMINATE_GRACE_SECONDS)
    except subprocess.TimeoutExpired:  # a process that left the group holds the pipes
        proc.kill()
        proc.wait()
        return "", ""


def _envelope_of(meta_path):
    """(envelope distance, lowest height) the run used, from its _meta.json's resolved config;
    None for either that it does not give."""
    try:
        with open(meta_path, encoding="utf-8") as f:
            task = json.load(f).get("config", {}).get("task", {})
    except (OSError, ValueError, RecursionError, AttributeError):
        return None, None
    if not isinstance(task, dict):
        return None, None
    values = [task.get(k) for k in ("envelope_distance", "envelope_min_height")]
    return tuple(v if _is_number(v) else None for v in values)


def safety_of(log_path):
    """SAFETY_FIELDS of a scene's log (a dict of strings; empty where the log lacks a column)."""
    empty = {k: "" for k in SAFETY_FIELDS}
    try:
        with open(log_path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            fields = set(reader.fieldnames or [])
            pose = {"time", "x", "y", "z", "ref_x", "ref_y", "ref_z"}
            if not pose <= fields:
                return empty
            stem = log_path[:-4] if log_path.endswith(".csv") else log_path
            distance_bound, height_bound = _envelope_of(stem + "_meta.json")
            largest, lowest = 0.0, math.inf
            outside = floor = saturated = 0.0
            landed, stretch = False, None
            previous = None
            for r in reader:
                try:
                    t = float(r["time"])
                    body = [float(r[k]) for k in ("x", "y", "z")]
                    ref = [float(r[k]) for k in ("ref_x", "ref_y", "ref_z")]
                except (TypeError, ValueError):
                    return empty
                dt = t - previous if previous is not None else 0.0
                previous = t
                d = math.dist(body, ref)
                largest, lowest = max(largest, d), min(lowest, ref[2])
                if ((distance_bound is not None and d > distance_bound + 1e-9) or
                        (height_bound is not None and ref[2] < height_bound - 1e-9)):
                    outside += dt
                on_floor = r.get("floor_contact") == "1"
                if on_floor:
                    floor += dt
                    stretch = t if stretch is None else stretch
                    landed = landed or t - stretch >= LANDING_SECONDS
                else:
                    stretch = None
                if r.get("saturated") == "1":
                    saturated += dt
    except (OSError, ValueError, csv.Error):
        return empty
    if previous is None:
        return empty
    out = {"max_reference_distance": f"{largest:.3f}", "min_reference_height": f"{lowest:.3f}",
           "outside_envelope_seconds": f"{outside:.3f}" if distance_bound is not None else "",
           "floor_contact_seconds": f"{floor:.3f}" if "floor_contact" in fields else "",
           "landed": str(int(landed)) if "floor_contact" in fields else "",
           "saturated_seconds": f"{saturated:.3f}" if "saturated" in fields else ""}
    return out


def run_scene(scene, build, out, timeout, running=None):
    """The scene's row, or None when it was ended by a stop request (it has no verdict)."""
    running = running or _Scenes()
    cmd = command_for(scene, build, out)
    start = time.monotonic()
    try:
        proc = running.start(cmd)
    except OSError as e:
        proc, text, code = False, str(e), "cannot-run"
    if proc is None:
        return None
    if proc:
        try:
            try:
                stdout, stderr = proc.communicate(timeout=timeout)
                code = proc.returncode
            except subprocess.TimeoutExpired:
                stdout, stderr = _end(proc)
                code = "timeout"
        finally:
            running.finished(proc)
        if running.was_signalled(proc):
            return None
        text = (stdout or "") + (stderr or "")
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
    row = {"family": scene["family"], "index": scene["index"], "scene": scene["scene"],
           "example": scene["example"], "passed": int(code == 0),
           "failed_criteria": "; ".join(failed), "details": " || ".join(details),
           "exit_code": code, "wall_seconds": f"{wall:.1f}",
           "simulated_seconds": simulated, "parameters": json.dumps(scene["parameters"]),
           "command": shlex.join(cmd)}
    row.update(safety_of(os.path.join(out, scene["family"], scene["scene"] + ".csv")))
    return row


def parse_shard(text):
    m = re.fullmatch(r"(\d+)/(\d+)", text if text is not None else "1/1")
    if not m or not 1 <= int(m.group(1)) <= int(m.group(2)):
        raise SweepError(f"--shard {text!r}: expected I/N with 1 <= I <= N, e.g. 3/8")
    return int(m.group(1)), int(m.group(2))


def selected_families(data, text):
    if not text:
        return list(data["families"])
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise SweepError(f"--families {text!r}: no family named")
    for n in names:
        if n not in data["families"]:
            raise SweepError(f"--families: no family {n!r} (there are: "
                             f"{', '.join(data['families'])})")
    if len(set(names)) < len(names):
        raise SweepError(f"--families {text!r}: a family is named twice")
    return names


def _shard_scenes(args):
    data = load_families(args.file)
    names = selected_families(data, args.families)
    shard, shards = parse_shard(args.shard)
    todo = [s for k, s in enumerate(scenes(data, names, args.count, args.seed,
                                           parse_settings(args.set)))
            if k % shards == shard - 1]
    return data, names, shard, shards, todo


def _read_shard_rows(f, path):
    """The rows of an open rows file, and the length of its complete records (a run killed
    while it wrote a row leaves a partial last line, which is not a finished scene)."""
    f.seek(0)
    text = f.read()
    end = text.rfind("\n") + 1
    lines = text[:end].splitlines(keepends=True)
    rows = list(csv.DictReader(lines))
    if lines and (csv.DictReader(lines[:1]).fieldnames != ROW_FIELDS):
        raise SweepError(f"{path}: not a sweep's rows (its header is not {','.join(ROW_FIELDS)});"
                         " --force replaces it")
    for r in rows:
        if None in r or None in r.values():
            raise SweepError(f"{path}: a row of {len(ROW_FIELDS)} fields expected, got "
                             f"{r.get('scene')!r}; --force replaces it")
    return rows, len(text[:end].encode("utf-8"))


def _plan_of(todo, build, out):
    return [{"scene": s["scene"], "command": shlex.join(command_for(s, build, out))}
            for s in todo]


def _install_stop_handlers(requests):
    def on_signal(signum, frame):
        requests.append(signum)  # the queue's loop acts on it (no lock taken in a handler)
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            previous[sig] = signal.signal(sig, on_signal)
    return previous


def command_run(args):
    data, names, shard, shards, todo = _shard_scenes(args)
    for s in todo:
        binary = command_for(s, args.build, args.out)[0]
        if not os.access(binary, os.X_OK):
            raise SweepError(f"{binary}: not built (cmake --build --preset release)")
    for name in names:
        os.makedirs(os.path.join(args.out, name), exist_ok=True)
    rows_path = os.path.join(args.out, f"scenes_shard{shard}of{shards}.csv")
    plan_path = os.path.join(args.out, f"scenes_shard{shard}of{shards}.json")
    plan = _plan_of(todo, args.build, args.out)
    with open(rows_path, "a+", newline="", encoding="utf-8") as f:
        if fcntl is not None:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                raise SweepError(f"{rows_path}: another sweep.py is writing it") from None
        rows, complete = ([], 0) if args.force else _read_shard_rows(f, rows_path)
        if rows:
            try:
                with open(plan_path) as p:
                    previous = json.load(p)
            except (OSError, ValueError):
                previous = None
            if previous != plan:
                what = ("its scene list is not this run's (another families file, --families, "
                        "--count, --seed, --shard, --set, --build or --out)" if previous
                        else f"{plan_path} is missing")
                raise SweepError(f"{rows_path} holds {len(rows)} rows of another sweep: {what}; "
                                 "--force discards them and runs this sweep")
            commands = {p["scene"]: p["command"] for p in plan}
            for r in rows:
                if commands.get(r["scene"]) != r["command"]:
                    raise SweepError(f"{rows_path}: row {r['scene']} is not a scene of this "
                                     "sweep as the plan says; --force discards the rows")
        if not rows:
            complete = 0
        f.truncate(complete)
        tmp = plan_path + ".tmp"
        with open(tmp, "w") as p:
            json.dump(plan, p, indent=0)
        os.replace(tmp, plan_path)
        finished = {r["scene"] for r in rows}
        queue = deque(s for s in todo if s["scene"] not in finished)
        if finished:
            print(f"sweep: resuming {rows_path}: {len(finished)} of {len(todo)} scenes have "
                  f"rows, {len(queue)} to run", flush=True)
        f.seek(0, os.SEEK_END)
        writer = csv.DictWriter(f, fieldnames=ROW_FIELDS)
        if complete == 0:
            writer.writeheader()
            f.flush()
        interrupted = _run_queue(args, queue, writer, f, rows, len(todo))
    if interrupted:
        name = signal.Signals(interrupted).name
        print(f"sweep: stopped by {name}: {len(rows)} of {len(todo)} scenes have rows in "
              f"{rows_path}; the same command resumes", file=sys.stderr, flush=True)
        return 128 + interrupted
    print(f"rows: {rows_path}")
    return summarize(args.out, data, args.min_success)


def _run_queue(args, queue, writer, f, rows, total):
    """Runs the queued scenes, `args.jobs` at a time, appending each row as it comes. Returns
    the signal that stopped it, or None when every scene ran."""
    running = _Scenes()
    queue_lock, rows_lock = threading.Lock(), threading.Lock()
    errors, requests = [], []
    start, first = time.monotonic(), len(rows)

    def worker():
        while not running.stop.is_set():
            with queue_lock:
                if not queue:
                    return
                scene = queue.popleft()
            try:
                row = run_scene(scene, args.build, args.out, args.timeout, running)
                if row is None:
                    continue
                with rows_lock:
                    writer.writerow(row)
                    f.flush()
                    rows.append(row)
                    done = len(rows)
                    passed = sum(int(r["passed"]) for r in rows)
                    elapsed = time.monotonic() - start
                    left = elapsed / (done - first) * (total - done)
                    status = "PASS" if row["passed"] else "FAIL " + row["failed_criteria"]
                    print(f"[{done}/{total}] {row['scene']}: {status} ({row['wall_seconds']} s)"
                          f"  -  {passed} passed, {done - passed} failed, "
                          f"{elapsed / 60:.1f} min, ~{left / 60:.1f} min left", flush=True)
            except BaseException as e:  # e.g. the rows' disk is full: stop every scene
                errors.append(e)
                running.stop.set()
                return

    previous = _install_stop_handlers(requests)
    try:
        threads = [threading.Thread(target=worker, daemon=True)
                   for _ in range(min(args.jobs, len(queue)))]
        for t in threads:
            t.start()
        stopping = killing = None
        while any(t.is_alive() for t in threads):
            for t in threads:
                t.join(0.05)
            if (requests or errors) and stopping is None:
                running.signal_all(signal.SIGTERM)
                stopping = time.monotonic()
            if stopping is not None and killing is None and (
                    len(requests) > 1 or time.monotonic() - stopping > TERMINATE_GRACE_SECONDS):
                running.signal_all(signal.SIGKILL)  # a second Ctrl-C, or the grace is over
                killing = time.monotonic()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if errors:
        e = errors[0]
        if isinstance(e, OSError):
            raise SweepError(f"cannot write a scene's files or rows: {e}") from None
        raise e
    return requests[0] if requests else None


def read_rows(out):
    """Every scenes*.csv row of a sweep's folder, checked to be a sweep's rows."""
    try:
        names = sorted(os.listdir(out))
    except OSError as e:
        raise SweepError(f"{out}: {e.strerror}") from None
    rows, where = [], {}
    for name in names:
        if not (name.startswith("scenes") and name.endswith(".csv")):
            continue
        path = os.path.join(out, name)
        try:
            with open(path, newline="", encoding="utf-8") as f:
                reader = csv.DictReader(f)
                missing = [c for c in ROW_FIELDS if c not in (reader.fieldnames or [])]
                if missing:
                    raise SweepError(f"{path}: not a sweep's rows (no column {missing[0]!r})")
                for r in reader:
                    line = f"{path}:{reader.line_num}"
                    if None in r.values():
                        raise SweepError(f"{line}: a row of {len(ROW_FIELDS)} fields expected")
                    if r["passed"] not in ("0", "1"):
                        raise SweepError(f"{line}: passed is {r['passed']!r}, not 0 or 1")
                    try:
                        if not isinstance(json.loads(r["parameters"]), dict):
                            raise ValueError("not an object")
                    except (ValueError, RecursionError) as e:
                        raise SweepError(f"{line}: parameters are not a JSON object ({e})") \
                            from None
                    if r["scene"] in where:
                        raise SweepError(f"{line}: scene {r['scene']} has a row in "
                                         f"{where[r['scene']]} too: two sweeps' rows in one "
                                         "folder")
                    where[r["scene"]] = path
                    rows.append(r)
        except (OSError, ValueError, csv.Error) as e:  # ValueError: not UTF-8
            raise SweepError(f"{path}: {e}") from None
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
    lines += ["", "Safety, over each family's scenes (from the logs; - where a log lacks it):", "",
              "| family | largest reference-to-AM distance [m] | lowest reference [m] | "
              "scenes outside the envelope | scenes touching the floor | landings | "
              "most time at the wrench bound [s] |",
              "|---|---|---|---|---|---|---|"]
    for name, rs in families.items():
        def numbers(key):
            return [float(r[key]) for r in rs if r.get(key, "") not in ("", None)]

        def shown(values, pick, fmt="%.2f"):
            return fmt % pick(values) if values else "-"

        def scenes_with(key):
            values = numbers(key)
            return str(sum(1 for v in values if v > 0)) if values else "-"
        lines.append(f"| {name} | {shown(numbers('max_reference_distance'), max)} | "
                     f"{shown(numbers('min_reference_height'), min)} | "
                     f"{scenes_with('outside_envelope_seconds')} | "
                     f"{scenes_with('floor_contact_seconds')} | {scenes_with('landed')} | "
                     f"{shown(numbers('saturated_seconds'), max)} |")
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
    _, _, _, _, todo = _shard_scenes(args)
    for s in todo:
        print(s["scene"], shlex.join(command_for(s, args.build, args.out)))
    return 0


def _check_arguments(args):
    if args.command != "summarize":
        if args.count < 1 or args.jobs < 1:
            raise SweepError("--count and --jobs must be at least 1")
        if not (math.isfinite(args.timeout) and args.timeout > 0):
            raise SweepError(f"--timeout {args.timeout}: expected a number of seconds above 0")
    if args.min_success is not None and not 0 <= args.min_success <= 1:  # also NaN
        raise SweepError(f"--min-success {args.min_success}: expected a share in [0, 1]")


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
        if name == "run":
            p.add_argument("--force", action="store_true",
                           help="discard the rows of another sweep in --out instead of refusing")
    p = sub.add_parser("summarize")
    p.add_argument("out", help="a sweep's --out folder (every shard's rows are merged)")
    p.add_argument("--min-success", type=float, default=None)
    args = parser.parse_args(argv)
    try:
        _check_arguments(args)
        if args.command == "summarize":
            return summarize(args.out, None, args.min_success)
        if args.command == "list":
            return command_list(args)
        return command_run(args)
    except SweepError as e:
        print(f"sweep: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # --out not writable, a full disk: the message names the file
        print(f"sweep: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # outside the queue, where nothing is left half done
        print("sweep: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
