#!/usr/bin/python3
"""Tests that scripts/plot.py's Fig. 9 names its clock and latency model, labels its axes and
lines and shades the hook's contact, from a small made-up door run (Debian's matplotlib).

usage: plot_timing_test.py REPOSITORY_ROOT
"""
import importlib.util
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = sys.argv.pop(1) if len(sys.argv) > 1 else os.path.join(HERE, "..", "..")
spec = importlib.util.spec_from_file_location("plot", os.path.join(ROOT, "scripts", "plot.py"))
plot = importlib.util.module_from_spec(spec)
spec.loader.exec_module(plot)


def made_up_run():
    """Plans every 0.1 s for 2 s, one late; the hook in contact from 0.5 s to 1.2 s."""
    times = [0.01 * i for i in range(201)]
    log = {"time": times, "hook_contact": [1.0 if 0.5 <= t < 1.2 else 0.0 for t in times]}
    plans = {"start_time": [], "ready_time": [], "release_time": [], "optimization_seconds": [],
             "outcome": []}
    for i in range(20):
        start = 0.1 * i
        plans["start_time"].append(start)
        plans["ready_time"].append(start + 0.05)
        plans["release_time"].append(start + 0.1)
        plans["optimization_seconds"].append(0.3 if i == 7 else 0.02)
        plans["outcome"].append("late" if i == 7 else "released")
    return log, plans


def span_of(patch):
    """(start, end) in data x of an axvspan: a Polygon in older matplotlib, a Rectangle since."""
    xy = patch.get_xy()
    if len(xy) == 2 and not hasattr(xy[0], "__len__"):
        xs = [xy[0], xy[0] + patch.get_width()]
    else:
        xs = [v[0] for v in xy]
    return round(min(xs), 9), round(max(xs), 9)


class TimingFigure(unittest.TestCase):
    def draw(self, meta, log=None):
        """Draws Fig. 9 and returns its axes, kept open."""
        made_log, plans = made_up_run()
        figures = []
        close = plot.plt.close
        # Keep the figure plot_timing closes (pyplot's first figure also closes "all").
        plot.plt.close = lambda fig=None: figures.append(fig) if fig is not None and \
            not isinstance(fig, str) else close(fig)
        try:
            with tempfile.TemporaryDirectory() as folder:
                out = os.path.join(folder, "door_timing.png")
                plot.plot_timing(plans, made_log if log is None else log, meta, out, "door")
                self.assertTrue(os.path.getsize(out) > 0)
        finally:
            plot.plt.close = close
        self.assertEqual(len(figures), 1)
        self.addCleanup(close, figures[0])
        return figures[0].axes[0]

    def test_names_the_clock_and_latency_model_of_the_meta_file(self):
        ax = self.draw({"clock": "simulated", "latency_model": "fixed"})
        self.assertIn("clock: simulated, latency model: fixed", ax.get_title())
        ax = self.draw({"clock": "real-time", "latency_model": "measured"})
        self.assertIn("clock: real-time, latency model: measured", ax.get_title())

    def test_says_unknown_when_the_meta_file_does_not_say(self):
        ax = self.draw({"object": "door"})
        self.assertIn("clock: unknown", ax.get_title())

    def test_labels_axes_and_every_line(self):
        ax = self.draw({})
        self.assertIn("[s]", ax.get_xlabel())
        self.assertIn("[s]", ax.get_ylabel())
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        for expected in ("optimization time", "latency", "between releases", "late plan",
                         "release period", "contact"):
            self.assertTrue(any(expected in label for label in labels), (expected, labels))
        for line in ax.get_lines():
            self.assertFalse(line.get_label().startswith("_"), "a line without a label")

    def test_shades_the_hooks_contact(self):
        ax = self.draw({})
        shaded = [p for p in ax.patches if p.get_label() == "hook in contact"]
        self.assertEqual(len(shaded), 1)
        self.assertEqual(span_of(shaded[0]), (0.5, 1.2))

    def test_draws_without_a_contact_column(self):
        ax = self.draw({}, log={"time": [0.0, 1.0]})
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        self.assertFalse(any("contact" in label for label in labels))


if __name__ == "__main__":
    unittest.main()
