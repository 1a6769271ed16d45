#!/usr/bin/python3
"""A seeded property test of sweep.py's families file: a few thousand files drawn by Python's
`random` from a grammar of specs, valid and not (nested objects and lists, numbers, strings,
NaN, huge numbers, hostile expressions: attribute access, dunder names, lambdas,
comprehensions, ** towers, string products, calls of anything but sqrt/min/max/abs). For each:
loading and listing it ends in scenes or a SweepError (never another exception), that names
the family and a key or field when the fault is inside a family; it takes well under a second;
no value on a command line is NaN or infinite; and no code runs (a canary file is never made).
A few files also go through `sweep.py list` as a program (exit 0 or 2, no traceback).

usage: sweep_fuzz_test.py REPOSITORY_ROOT   (SWEEP_FUZZ_SEED, SWEEP_FUZZ_CASES override)
"""
import json
import math
import os
import random
import signal
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sweep_support as support  # noqa: E402

ROOT = support.root_from_argv()
sweep = support.load_sweep(ROOT)
SEED = int(os.environ.get("SWEEP_FUZZ_SEED", "20240611"))
CASES = int(os.environ.get("SWEEP_FUZZ_CASES", "3000"))
CASE_SECONDS = 1.0


class Pairs(list):
    """An object as (key, value) pairs: a key may appear twice."""


def encode(v):
    if isinstance(v, Pairs):
        return "{" + ", ".join(json.dumps(k) + ": " + encode(x) for k, x in v) + "}"
    if isinstance(v, dict):
        return encode(Pairs(v.items()))
    if isinstance(v, list):
        return "[" + ", ".join(encode(x) for x in v) + "]"
    return json.dumps(v)  # NaN and Infinity as Python's json writes (and reads) them


class Grammar:
    def __init__(self, rng, canary):
        self.r = rng
        self.canary = canary
        self.clean = False  # a file of valid forms only, so that both outcomes are common
        self.hostile = [
            f"min.__self__.__import__('os').system('touch {canary}')",
            f"__import__('os').system('touch {canary}')", f"open('{canary}', 'w')",
            "().__class__.__bases__[0].__subclasses__()", "p.__class__", "sqrt.__name__",
            "__builtins__", "__import__", "(lambda: 1)()", "lambda x: x",
            "[x for x in (1, 2)][0]", "{x: 1 for x in (1,)}", "9**9**9**9", "10**10**10",
            "2**2**2**2**2", "'a' * 10**10", "'a' * 9", "[1] * 10**9", "len('abc')",
            "sum((1, 2))", "exec('1')", "eval('1')", "getattr(1, 'real')", "globals()",
            "print(1)", "max.__call__(1, 2)", "1 if p else 2", "p.get('x')", "p['x'].real",
            "1e308 * 10", "-1e16", "sqrt(-1)", "1 / 0", "0 ** -1", "(-1) ** 0.5",
            "True + 1", "None", "'x'", "1 +", ")", "\x00", "1 < 2", "~1", "1 << 64"]

    def number(self):
        r = self.r
        if self.clean:
            return r.choice([0, 1, 2, 0.5, 1e-9, 3.7, r.uniform(-10, 10), r.randint(-5, 5)])
        return r.choice([0, 1, -1, 2, 0.5, -0.25, 1e-9, 3.7, 10**6, 1e15, 1e16, 1e300, -1e300,
                         10**30, float("nan"), float("inf"), -float("inf"), True, False,
                         r.uniform(-10, 10), r.randint(-5, 5)])

    def expression(self, keys, depth=0):
        r = self.r
        if depth > 3 or r.random() < 0.3:
            atoms = [repr(r.choice([1, 2, 0.5, 3.25, 1e-6, 100])), "pi"]
            atoms += [f"p[{k!r}]" for k in keys] + ["p['no.such']"]
            if r.random() < 0.1 and not self.clean:
                atoms.append(r.choice(self.hostile))
            return r.choice(atoms[:-1] if self.clean else atoms)
        sub = lambda: self.expression(keys, depth + 1)  # noqa: E731
        form = r.randrange(5 if self.clean else 8)
        if form == 0:
            return f"{sub()} {r.choice(['+', '-', '*', '/', '//', '%', '**'])} {sub()}"
        if form == 1:
            return f"-({sub()})"
        if form == 2:
            return f"{r.choice(['sqrt', 'abs'])}({sub()})"
        if form == 3:
            return f"{r.choice(['min', 'max'])}({', '.join(sub() for _ in range(r.randint(1, 3)))})"
        if form == 4:
            return f"({sub()})"
        if form == 5:
            return r.choice(self.hostile)
        if form == 6:
            return f"{r.choice(['open', 'len', 'int', 'float', 'round', 'pow'])}({sub()})"
        return f"{sub()} ** {r.choice(['2', '0.5', '64', '65', '1000', '9**9'])}"

    def bound(self, keys):
        r = self.r
        k = r.random()
        if k < 0.45:
            return self.number()
        if k < 0.9 or self.clean:
            return self.expression(keys)
        return r.choice([None, [], {}, "abc", [1, 2], {"uniform": [1, 2]}])

    def pair(self, keys):
        r = self.r
        if r.random() < 0.8 or self.clean:
            a, b = sorted([r.uniform(-5, 5), r.uniform(-5, 5)])
            return [r.choice([a, self.bound(keys)]), r.choice([b, self.bound(keys)])]
        return r.choice([[], [1], [1, 2, 3], 5, "ab", None, {"a": 1}, [self.bound(keys)]])

    def value(self, depth=0):
        r = self.r
        k = r.randrange(3 if self.clean else 6)
        if k == 0 or depth > 2:
            return self.number()
        if k == 1:
            return r.choice(["left", "right", "", "p['x']", "NaN", "a b"])
        if k == 2:
            return [self.value(depth + 1) for _ in range(r.randint(0, 3))]
        if k == 3:
            return {"x": self.value(depth + 1)}
        if k == 4:
            return None
        return r.randint(-3, 3)

    def spec(self, keys, depth=0):
        r = self.r
        k = r.randrange(8 if self.clean else 12)
        if k < 3:
            return {"uniform": self.pair(keys)}
        if k == 3:
            return {"int": self.pair(keys)}
        if k == 4:
            if self.clean:
                return {"choice": [self.value() for _ in range(r.randint(1, 3))]}
            return {"choice": r.choice([[self.value() for _ in range(r.randint(0, 3))], "abc",
                                        5, [], None])}
        if k == 5:
            s = {"factor": self.pair(keys)}
            if r.random() < 0.7:
                s["of"] = self.bound(keys)
            return s
        if k == 6 and depth < 2:
            if self.clean:
                return {"vector": [self.spec(keys, depth + 1) for _ in range(3)]}
            return {"vector": r.choice([[self.spec(keys, depth + 1) for _ in range(3)],
                                        [self.number(), self.number(), 0.5], 5, [], ["p"]])}
        if k == 7:
            return {"direction": self.pair(keys)}
        if k == 8:  # two kinds, or a stray field
            s = {"uniform": [1, 2]}
            s[r.choice(["int", "choice", "of", "seed", "unifrom"])] = [1, 2]
            return s
        if k == 9:
            return {}
        return self.value()

    def key(self):
        valid = ["door.mass", "door.width", "a.b", "valve.centre", "x", "ok_key.z9"]
        return self.r.choice(valid if self.clean else valid + ["a b", "", "a=b", "../k"])

    def family(self):
        """A family, and whether it is a structure every error of which names a key/field."""
        r = self.r
        params, keys = Pairs(), []
        for _ in range(r.randint(0, 4)):
            key = self.key()
            if self.clean and key in keys:
                continue
            params.append((key, self.spec(keys)))
            keys.append(key)
        fam = Pairs([("example", r.choice(["door", "door", "valve", "valve_disturbance",
                                           "robot", None, 5]))])
        if self.clean:
            fam[0] = ("example", r.choice(["door", "valve", "valve_disturbance"]))
        k = r.random()
        if k < 0.9 or self.clean:
            fam.append(("params", params))
        elif k < 0.95:
            fam.append(("parmas", params))
        else:
            fam.append(("params", r.choice([5, [], "x", None])))
        if r.random() < 0.2 and not self.clean:
            fam.append(("set", r.choice([Pairs([(self.key(), self.value())]), 5, []])))
        if r.random() < 0.05:
            fam.append(("_comment", "anything"))
        return fam

    def file(self):
        """(JSON text, the families' names when the top level is well formed, else None)."""
        r = self.r
        self.clean = r.random() < 0.4
        if r.random() < 0.05 and not self.clean:
            return encode(r.choice([[], 5, "x", None, {}, {"families": []},
                                    {"families": {}}, {"families": {"f": 5}}])), None
        names = [r.choice(["door_a", "valve_b", "f", "x-1", "../../x", "a/b", "", "f"])
                 for _ in range(r.randint(1, 3))]
        if self.clean:
            names = r.sample(["door_a", "valve_b", "f", "x-1"], r.randint(1, 3))
        families = Pairs((n, self.family()) for n in names)
        top = Pairs([("families", families)])
        if r.random() < 0.1 and not self.clean:
            top.append(("set", Pairs([(self.key(), self.value())])))
        if r.random() < 0.03 and not self.clean:
            top.append(("famlies", {}))
        well_formed = all(k in ("families", "set") for k, _ in top)
        return encode(top), names if well_formed else None


class Timeout(Exception):
    pass


def on_alarm(signum, frame):
    raise Timeout()


class FuzzTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="sweep_fuzz_")
        self.canary = os.path.join(self.tmp.name, "canary")
        self.grammar = Grammar(random.Random(SEED), self.canary)

    def tearDown(self):
        self.tmp.cleanup()

    def check_case(self, n, text, names):
        path = os.path.join(self.tmp.name, "families.json")
        with open(path, "w") as f:
            f.write(text)
        where = f"case {n} (SWEEP_FUZZ_SEED={SEED}): {text[:300]}"
        try:
            data = sweep.load_families(path)
            for s in sweep.scenes(data, list(data["families"]), 2, 1):
                for word in sweep.command_for(s, "b", "o"):
                    if "=" in word:
                        value = word.split("=", 1)[1]
                        try:
                            json.loads(value, parse_constant=lambda c: self.fail(
                                f"{where}: {c} on a command line"))
                        except json.JSONDecodeError:
                            pass  # a string value
            return "ok"
        except sweep.SweepError as e:
            message = str(e)
            self.assertNotIn("Traceback", message)
            if names is not None and "family " in message:
                named = [n for n in names if f"family {n}" in message]
                self.assertTrue(named, f"{where}: {message}")
            if names is not None and "family " not in message:
                # Outside a family: the file's own fields, JSON, or a duplicated family.
                self.assertTrue(any(w in message for w in ("set", "not JSON", "families",
                                                           "famlies")), f"{where}: {message}")
            return "error"
        except Timeout:
            raise
        except Exception as e:
            self.fail(f"{where}: {type(e).__name__}: {e}")

    def test_property(self):
        previous = signal.signal(signal.SIGALRM, on_alarm)
        outcomes = {"ok": 0, "error": 0}
        start = time.monotonic()
        try:
            for n in range(CASES):
                text, names = self.grammar.file()
                signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
                try:
                    outcomes[self.check_case(n, text, names)] += 1
                except Timeout:
                    self.fail(f"case {n} (SWEEP_FUZZ_SEED={SEED}) took over {CASE_SECONDS} s: "
                              f"{text[:300]}")
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                self.assertFalse(os.path.exists(self.canary), f"case {n} ran code: {text}")
        finally:
            signal.signal(signal.SIGALRM, previous)
        seconds = time.monotonic() - start
        print(f"\n{CASES} cases in {seconds:.1f} s: {outcomes['ok']} listed, "
              f"{outcomes['error']} refused", file=sys.stderr)
        # The grammar must reach both sides, or the property says little.
        self.assertGreater(outcomes["ok"], CASES // 20)
        self.assertGreater(outcomes["error"], CASES // 4)

    def test_evaluator_alone(self):
        r = random.Random(SEED + 1)
        drawn = {"door.mass": 2.5, "door.width": 0.5}
        for n in range(CASES):
            text = self.grammar.expression(list(drawn))
            signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
            try:
                value = sweep.evaluate(text, drawn, "family f: k")
                self.assertTrue(isinstance(value, float) and math.isfinite(value), text)
                self.assertLessEqual(abs(value), 1e15, text)
            except sweep.SweepError as e:
                self.assertIn("family f: k", str(e))
            except Timeout:
                self.fail(f"{text!r} took over {CASE_SECONDS} s")
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            r.random()
        self.assertFalse(os.path.exists(self.canary))

    def test_as_a_program(self):
        for n in range(4):
            text, _ = self.grammar.file()
            path = support.write_families(self.tmp.name, text, name=f"f{n}.json")
            code, out, err = support.run_sweep(ROOT, ["list", "--count", "2", "--file", path],
                                               timeout=20)
            self.assertIn(code, (0, 2), err)
            self.assertNotIn("Traceback", err)
            if code == 2:
                self.assertTrue(err.startswith("sweep: "), err)
        self.assertFalse(os.path.exists(self.canary))


if __name__ == "__main__":
    unittest.main()
