#!/usr/bin/python3
"""The bounds' expressions of a families file are data: parsed by scripts/sweep.py's own
evaluator (arithmetic, p['key'], pi, sqrt, abs, min, max), never run by Python. An expression
outside that language, or one whose values grow beyond the evaluator's bounds, is a SweepError
naming the family, the key and the text; none runs code (a canary file is never made) or takes
long (`9**9**9**9`, `'a'*10**10`).

usage: sweep_expressions_test.py REPOSITORY_ROOT
"""
import json
import math
import os
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sweep_support as support  # noqa: E402

ROOT = support.root_from_argv()
sweep = support.load_sweep(ROOT)


def hostile(canary):
    """Expressions that reach Python objects, run code, or grow without bound."""
    touch = f"'touch {canary}'"
    return [
        f"min.__self__.__import__('os').system({touch})+6",
        f"__import__('os').system({touch})",
        f"open('{canary}', 'w')",
        f"sqrt.__self__.open('{canary}', 'w').close() or 1",
        "().__class__.__bases__[0].__subclasses__()",
        "p.__class__", "p['door.width'].__class__", "max.__call__(1, 2)",
        "getattr(1, 'real')", "(lambda: 1)()", "[c for c in (1, 2)][0]",
        "{c for c in (1,)}", "sum(c for c in (1,))", "1 if 1 else 2", "1 < 2", "not 1",
        "1 and 2", "~1", "1 << 100", "(x := 1)", "f'{1}'", "b'1'", "...", "1j", "True",
        "None", "p", "p[0]", "p['door.width']['x']", "sqrt(x=1)", "min(*[1, 2])",
        "abs(1, 2)", "max(1)", "pi()", "'a' * 10**10", "9**9**9**9", "10**400", "2**-2000",
        "1e308 * 1e308", "2**64", "(-8)**(1/3)", "sqrt(-1)", "1/0", "1 % 0", "1e16",
        "-" * 400 + "1e16", "1" + "+1" * 300, "(" * 300 + "1" + ")" * 300, "", " ", "1 +",
        "import os", "__builtins__", "__debug__", "exec('1')", "eval('1')",
        "[1, 2]", "(1, 2)", "{'a': 1}", "'abc'", "p['door.height']", "p['no.such_key']",
        "1\n+1", "1;2",
    ]


def family_with_bound(bound):
    return {"doors": {"example": "door", "params": {
        "door.width": {"uniform": [0.3, 0.9]},
        "door.handle_height": {"uniform": [0.1, bound]}}}}


class ExpressionTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="sweep_expr_")
        self.canary = os.path.join(self.tmp.name, "pwned")

    def tearDown(self):
        self.tmp.cleanup()

    def list_scenes(self, families):
        path = support.write_families(self.tmp.name, families)
        data = sweep.load_families(path)
        return sweep.scenes(data, list(data["families"]), 2, 1)

    def test_hostile_expressions_are_refused_naming_family_key_and_text(self):
        for text in hostile(self.canary):
            with self.subTest(text=text):
                start = time.monotonic()
                with self.assertRaises(sweep.SweepError) as caught:
                    self.list_scenes(family_with_bound(text))
                self.assertLess(time.monotonic() - start, 1.0)
                message = str(caught.exception)
                self.assertIn("family doors", message)
                self.assertIn("door.handle_height", message)
                self.assertIn(repr(text)[:40] if len(text) < 100 else "expression", message)
                self.assertFalse(os.path.exists(self.canary))

    def test_code_is_not_run_by_list(self):
        for text in hostile(self.canary)[:4] + ["9**9**9**9", "'a'*10**10"]:
            with self.subTest(text=text):
                path = support.write_families(self.tmp.name, family_with_bound(text))
                code, out, err = support.run_sweep(ROOT, ["list", "--count", "1", "--file", path],
                                                   timeout=20)
                self.assertEqual(code, 2, out + err)
                self.assertTrue(err.startswith("sweep: ") and "Traceback" not in err, err)
                self.assertIn("family doors: door.handle_height", err)
                self.assertFalse(os.path.exists(self.canary), "the expression ran a command")

    def test_the_language(self):
        drawn = {"a": 2.0, "b": 3}
        cases = {"1": 1.0, "-pi": -math.pi, "0.5 * p['a'] + 0.05": 1.05, "p['b'] - p['a']": 1.0,
                 "sqrt(16)": 4.0, "abs(-2)": 2.0, "min(3, p['a'], 5)": 2.0, "max(1, 2)": 2.0,
                 "2**10": 1024.0, "2**0.5": math.sqrt(2), "7 % 3": 1.0, "7 // 2": 3.0,
                 "(1 + 2) * 3 / 4": 2.25, "+1": 1.0, "1e-9": 1e-9, "p[\"a\"]": 2.0}
        for text, value in cases.items():
            with self.subTest(text=text):
                result = sweep.evaluate(text, drawn, "family f: k")
                self.assertIsInstance(result, float)
                self.assertAlmostEqual(result, value, places=12)

    def test_a_key_must_be_drawn_before(self):
        families = {"doors": {"example": "door", "params": {
            "door.handle_height": {"uniform": [0.1, "p['door.width']"]},
            "door.width": {"uniform": [0.3, 0.9]}}}}
        with self.assertRaisesRegex(sweep.SweepError,
                                    r"family doors: door.handle_height: .*door.width.* drawn "
                                    "before"):
            self.list_scenes(families)
        families = {"doors": {"example": "door", "params": {
            "door.side": {"choice": ["left", "right"]},
            "door.width": {"uniform": [0.3, "p['door.side']"]}}}}
        with self.assertRaisesRegex(sweep.SweepError, r"family doors: door.width: .*not a number"):
            self.list_scenes(families)

    def test_the_shipped_families_load(self):
        code, out, err = support.run_sweep(ROOT, ["list", "--count", "3"])
        self.assertEqual(code, 0, err)
        with open(os.path.join(ROOT, "sweeps", "families.json"), encoding="utf-8") as f:
            families = json.load(f)["families"]
        self.assertEqual(len(out.splitlines()), 3 * len(families))


if __name__ == "__main__":
    unittest.main()
