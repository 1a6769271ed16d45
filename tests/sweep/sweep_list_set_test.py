#!/usr/bin/python3
"""sweep.py's --set, through `list` on the shipped families: a setting reaches every scene's
command line (exit 0); a key the family draws is refused with a message that names it, exit 2,
and no scene is listed.

usage: sweep_list_set_test.py REPOSITORY_ROOT
"""
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sweep_support as support  # noqa: E402

ROOT = support.root_from_argv()


class ListSetTest(unittest.TestCase):
    def test_a_setting_reaches_every_scene(self):
        code, out, err = support.run_sweep(ROOT, ["list", "--count", "2", "--families",
                                                  "door_all,valve_all", "--set",
                                                  "task.resistance_margin=0.5"])
        self.assertEqual(code, 0, err)
        lines = out.splitlines()
        self.assertEqual([line.split()[0] for line in lines],
                         ["door_all_000", "door_all_001", "valve_all_000", "valve_all_001"])
        for line in lines:
            self.assertIn(" --set task.resistance_margin=0.5 ", line + " ")

    def test_a_drawn_key_is_refused(self):
        code, out, err = support.run_sweep(ROOT, ["list", "--count", "1", "--families",
                                                  "door_all", "--set", "door.mass=2"])
        self.assertEqual(code, 2, out + err)
        self.assertEqual(out, "")
        self.assertIn("--set door.mass: family door_all draws it", err)
        self.assertNotIn("Traceback", err)


if __name__ == "__main__":
    unittest.main()
