#!/usr/bin/python3
"""scripts/sweep.py's own inputs: every malformed spec, file shape or command line is a clean
exit 2 with one `sweep: ...` line naming the family and the field (no traceback), and what
used to be silently wrong (a misspelt field, two kinds in one spec, rounded values, a choice
of letters, NaN, a family name that leaves --out, a family given twice, --min-success nan,
--shard=) is an error or, for the documented cases, does what docs/sweeps.md says.

usage: sweep_inputs_test.py REPOSITORY_ROOT
"""
import json
import os
import shlex
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sweep_support as support  # noqa: E402

ROOT = support.root_from_argv()
sweep = support.load_sweep(ROOT)

BAD_SPECS = ['{"uniform":[1]}', '{"uniform":[1,2,3]}', '{"uniform":5}', '{"int":[NaN,3]}',
             '{"choice":5}', '{"vector":5}', '{"choice":"abc"}', '{"uniform":[1,2],"int":[1,2]}',
             'NaN', 'Infinity', '-Infinity', '1e400', '{"vector":[NaN]}', '[1,NaN]',
             '{"choice":[1,NaN]}', 'null', '{"choice":[]}', '{"vector":[]}', '{}',
             '{"uniform":[2,1]}', '{"int":[1.5,3]}', '{"factor":[2,1]}', '{"direction":[-1,1]}',
             '{"uniform":[1,2],"of":3}', '{"uniform":[1,2],"seed":3}', '{"uniform":[true,2]}',
             '{"uniform":["1",null]}', '{"vector":["p"]}', '{"choice":[{"uniform":[1,2]}]}',
             '{"int":[1,1e30]}', '{"factor":[1,2],"of":NaN}']

BAD_FILES = {
    "[]": None, "5": None, '"x"': None, "{}": None, '{"families":[]}': None,
    '{"families":{}}': None, "not json": None, '{"families":{"f":5}}': "family f",
    '{"families":{"f":{"example":"door","parmas":{}}}}': "family f: unknown field 'parmas'",
    '{"families":{"f":{"example":"door"}}}': "family f: params",
    '{"families":{"f":{"example":"robot","params":{}}}}': "family f: example",
    '{"families":{"../../x":{"example":"door","params":{}}}}': "family ../../x",
    '{"families":{"a/b":{"example":"door","params":{}}}}': "family a/b",
    '{"families":{"f":{"example":"door","params":{}}, "f":{"example":"valve","params":{}}}}':
        "key 'f' appears more than once",
    '{"families":{"f":{"example":"door","params":{"a.b":1,"a.b":2}}}}':
        "family f: params: key 'a.b' appears more than once",
    '{"families":{"f":{"example":"door","params":{"a b":1}}}}': "family f: 'a b'",
    '{"families":{"f":{"example":"door","params":{"a=b":1}}}}': "family f: 'a=b'",
    '{"famlies":{}}': "unknown field 'famlies'",
    '{"set":5,"families":{"f":{"example":"door","params":{}}}}': "set",
    '{"set":{"a":NaN},"families":{"f":{"example":"door","params":{}}}}': "set: a",
    '{"families":{"f":{"example":"door","params":{},"set":{"b":Infinity}}}}': "family f: set: b",
    "[" * 100000: None, '{"families":{"f":{"example":"door","params":{"a":' + "9" * 5000 + "}}}}":
        None,
}


class InputsTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="sweep_inputs_")
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def refused(self, args, *names):
        code, out, err = support.run_sweep(ROOT, args, timeout=30)
        self.assertEqual(code, 2, f"{args}: {out}{err}")
        self.assertNotIn("Traceback", err)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertTrue(err.startswith("sweep: "), err)
        for name in names:
            self.assertIn(name, err)
        return err

    def list_file(self, text):
        return ["list", "--count", "2", "--file", support.write_families(self.dir, text)]

    def test_bad_specs(self):
        for spec in BAD_SPECS:
            with self.subTest(spec=spec):
                text = '{"families":{"fam":{"example":"door","params":{"door.mass":%s}}}}' % spec
                self.refused(self.list_file(text), "family fam", "door.mass")

    def test_bad_files(self):
        for text, names in BAD_FILES.items():
            with self.subTest(text=text[:80]):
                self.refused(self.list_file(text), *([names] if names else []))

    def test_bad_command_lines(self):
        build = support.make_fake_build(self.dir)
        families = support.write_families(self.dir, support.one_param({"uniform": [1, 2]}))
        run = ["run", "--file", families, "--build", build, "--count", "1"]
        self.refused(run + ["--out", "/dev/full"], "/dev/full")
        for args, name in ((["--timeout", "nan"], "--timeout"), (["--timeout", "0"], "--timeout"),
                           (["--timeout", "inf"], "--timeout"),
                           (["--min-success", "nan"], "--min-success"),
                           (["--min-success", "1.5"], "--min-success"), (["--shard="], "--shard"),
                           (["--shard", "0/2"], "--shard"), (["--shard", "3/2"], "--shard"),
                           (["--set", "a=NaN"], "--set a"), (["--set", "=1"], "--set"),
                           (["--set", "a b=1"], "--set"), (["--families", ","], "--families"),
                           (["--families", "fam,fam"], "--families"), (["--count", "0"], "--count"),
                           (["--file", self.dir], self.dir), (["--file", "/no/such"], "/no/such")):
            with self.subTest(args=args):
                self.refused(run + ["--out", os.path.join(self.dir, "out")] + args, name)
                if args[0] not in ("--timeout", "--min-success"):
                    self.refused(["list"] + run[1:] + args, name)

    def test_summarize_refuses_what_is_not_a_sweep(self):
        out = os.path.join(self.dir, "out")
        os.makedirs(out)
        with open(os.path.join(out, "scenes_other.csv"), "w") as f:
            f.write("a,b\n1,2\n")
        self.refused(["summarize", out], "scenes_other.csv", "not a sweep's rows")
        self.refused(["summarize", os.path.join(self.dir, "none")], "none")
        self.refused(["summarize", out, "--min-success", "nan"], "--min-success")

    def scenes_of(self, families, count=2):
        data = sweep.load_families(support.write_families(self.dir, families))
        return sweep.scenes(data, list(data["families"]), count, 1)

    def test_every_value_runs_as_drawn(self):
        # The text on the command line reads back as the value the row records.
        for spec in ({"uniform": [1e-9, 2e-9]}, {"uniform": [-1e12, 1e12]},
                     {"factor": [0.5, 1.5], "of": 1e-7}, {"vector": [{"uniform": [0, 1e-8]}, 1]}):
            for s in self.scenes_of(support.one_param(spec)):
                cmd = sweep.command_for(s, "build", "out")
                text = [a for a in cmd if a.startswith("door.mass=")][0].split("=", 1)[1]
                self.assertEqual(json.loads(text), s["parameters"]["door.mass"], spec)
                self.assertNotEqual(json.loads(text), 0)

    def test_documented_behaviour(self):
        # An int range's ends given by expressions: the whole numbers between them.
        for s in self.scenes_of(support.one_param({"int": ["0.5 * 3", 3]}), count=20):
            self.assertIn(s["parameters"]["door.mass"], (2, 3))
        # Plain values, and a family without parameters (the same scene at other solver seeds).
        scenes = self.scenes_of({"a": {"example": "door", "params": {"x.y": [1, 2], "x.z": "s"}},
                                 "b": {"example": "valve", "params": {}, "_note": "comment"}})
        self.assertEqual(scenes[0]["parameters"], {"x.y": [1, 2], "x.z": "s"})
        self.assertEqual(scenes[2]["parameters"], {})
        self.assertNotEqual(scenes[2]["settings"]["solver.seed"],
                            scenes[3]["settings"]["solver.seed"])

    def test_list_prints_each_scene_once(self):
        families = support.write_families(self.dir, support.one_param({"uniform": [1, 2]}))
        code, out, err = support.run_sweep(ROOT, ["list", "--file", families, "--count", "3",
                                                  "--build", "b", "--out", "o"])
        self.assertEqual(code, 0, err)
        lines = out.splitlines()
        self.assertEqual([line.split()[0] for line in lines], ["fam_000", "fam_001", "fam_002"])
        self.assertEqual(shlex.split(lines[0].split(" ", 1)[1])[:4],
                         ["b/examples/door/amppi_door", "--quiet", "--output", "o/fam/fam_000.csv"])


if __name__ == "__main__":
    unittest.main()
