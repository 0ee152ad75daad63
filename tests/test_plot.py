#!/usr/bin/python3
"""Tests of scripts/plot.py. Usage: test_plot.py PCBENCH_BINARY REPO_ROOT (as ctest runs it)."""
import contextlib
import csv
import importlib.util
import io
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import unittest

PCBENCH = ROOT = None
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

PLOTS = [
    {"type": "line", "title": "Chamfer vs noise", "x": "dataset.noise_sigma", "y": "chamfer_l1_avg",
     "series": "filter", "error": "std"},
    {"type": "bar", "title": "Filter time", "x": "filter", "y": "time_s.filter", "logy": True},
    {"x": "filter.leaf_m", "y": "points_out", "series": "dataset.noise_sigma", "logx": True},
    {"x": "dataset.noise_sigma", "y": "counts.points.filter", "split": "filter",
     "series": ["dataset", "filter"], "file": "panels", "where": {"filter.method": {"!=": "identity"}}},
]
PNGS = ["chamfer_vs_noise", "filter_time", "points_out_vs_filter_leaf_m", "panels"]


def load_plot_module():
    path = os.path.join(ROOT, "scripts", "plot.py")
    spec = importlib.util.spec_from_file_location("pcbench_plot", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_plot(*args):
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "plot.py")] + list(args)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def write_manifest(path, plots):
    with open(os.path.join(ROOT, "experiments", "quickstart.json"), encoding="utf-8") as f:
        m = json.load(f)
    m["name"] = "plot_test"
    m["dataset"]["params"].update({"points": 2000, "gt_points": 2000})
    m["dataset"]["grid"] = {"noise_sigma": [0.001, 0.004]}
    m["plots"] = plots
    with open(path, "w", encoding="utf-8") as f:
        json.dump(m, f, indent=2)


class PlotEndToEnd(unittest.TestCase):
    """pcbench run + report on a small manifest; the plot data checked against runs.csv (an
    independent aggregation here), then what plot.py draws checked against the plot data."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="pcb_plot_test_")
        cls.out = os.path.join(cls.tmp.name, "out")
        manifest = os.path.join(cls.tmp.name, "manifest.json")
        write_manifest(manifest, PLOTS)
        for cmd in ([PCBENCH, "run", manifest, "--out", cls.out, "-q"], [PCBENCH, "report", cls.out]):
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            if r.returncode != 0:
                raise RuntimeError("%s failed (%d):\n%s%s" % (cmd[1], r.returncode, r.stdout, r.stderr))
        cls.plot = load_plot_module()
        with open(os.path.join(cls.out, "plots", "index.json"), encoding="utf-8") as f:
            cls.index = {e["file"]: e for e in json.load(f)["plots"]}
        with open(os.path.join(cls.out, "runs.csv"), newline="", encoding="utf-8") as f:
            cls.rows = list(csv.DictReader(f))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def data(self, name):
        with open(os.path.join(self.out, "plots", name + ".csv"), newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))

    def check_png(self, path):
        self.assertTrue(os.path.isfile(path), path)
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE, path)
        self.assertGreater(os.path.getsize(path), 5000, path)

    def test_index_resolves_defaults(self):
        self.assertEqual(sorted(self.index), sorted(PNGS))
        e = self.index["points_out_vs_filter_leaf_m"]
        self.assertEqual((e["title"], e["type"], e["xlabel"], e["ylabel"], e["error"]),
                         ("points_out vs filter.leaf_m", "line", "filter.leaf_m", "points_out", "none"))
        self.assertTrue(e["numeric_x"])
        self.assertFalse(self.index["filter_time"]["numeric_x"])
        self.assertEqual(self.index["panels"]["series_title"], "dataset + filter")

    def test_data_is_the_mean_and_std_of_runs_csv(self):
        ok = [r for r in self.rows if r["status"] == "ok"]
        got = self.data("chamfer_vs_noise")
        self.assertGreater(len(got), 2)
        for p in got:
            ys = [float(r["chamfer_l1_avg"]) for r in ok
                  if r["filter"] == p["series"] and float(r["dataset.noise_sigma"]) == float(p["x"])]
            self.assertEqual(int(p["n"]), len(ys))
            self.assertAlmostEqual(float(p["y"]), statistics.fmean(ys), places=12)
            if len(ys) > 1:
                self.assertAlmostEqual(float(p["spread"]), statistics.stdev(ys), places=12)
            else:
                self.assertEqual(p["spread"], "")
        # x sorted numerically within each series
        for s in {p["series"] for p in got}:
            xs = [float(p["x"]) for p in got if p["series"] == s]
            self.assertEqual(xs, sorted(xs))

    def test_split_series_list_where_and_counts(self):
        ok = [r for r in self.rows if r["status"] == "ok" and r["filter.method"] != "identity"]
        got = self.data("panels")
        self.assertEqual(sorted({p["panel"] for p in got}), sorted({r["filter"] for r in ok}))
        for p in got:
            self.assertEqual(p["series"].split(" + ")[1], p["panel"])
            ys = [float(r["counts.points.filter"]) for r in ok if r["filter"] == p["panel"]
                  and float(r["dataset.noise_sigma"]) == float(p["x"])]
            self.assertAlmostEqual(float(p["y"]), statistics.fmean(ys), places=9)

    def test_all_plots_written(self):
        r = run_plot(self.out)
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in PNGS:
            self.check_png(os.path.join(self.out, name + ".png"))

    def test_drawn_lines_are_the_data(self):
        import matplotlib.pyplot as plt
        entry = self.index["chamfer_vs_noise"]
        points = self.plot.read_points(self.out, entry)
        fig, ax = plt.subplots()
        self.plot.draw_panel(ax, entry, points, "")
        want = {}
        for p in self.data("chamfer_vs_noise"):
            want.setdefault(p["series"], []).append((float(p["x"]), float(p["y"])))
        self.assertEqual(len(ax.containers), len(want))  # one errorbar container per series
        drawn = {c.get_label(): c.lines[0].get_xydata().tolist() for c in ax.containers}
        for s, pts in want.items():
            self.assertEqual([tuple(x) for x in drawn[s]], pts)
        plt.close(fig)

    def test_categorical_x_keeps_the_data_order(self):
        import matplotlib.pyplot as plt
        entry = self.index["filter_time"]
        points = self.plot.read_points(self.out, entry)
        fig, ax = plt.subplots()
        self.plot.draw_panel(ax, entry, points, "")
        labels = [t.get_text() for t in ax.get_xticklabels()]
        order = []
        for p in self.data("filter_time"):
            if p["x"] not in order:
                order.append(p["x"])
        self.assertEqual(labels, order)
        plt.close(fig)

    def test_only(self):
        r = run_plot(self.out, "--only", "filter_time.png", "--format", "svg")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.isfile(os.path.join(self.out, "filter_time.svg")))
        self.assertFalse(os.path.isfile(os.path.join(self.out, "panels.svg")))
        r = run_plot(self.out, "--only", "nope")
        self.assertEqual(r.returncode, 1)
        self.assertIn("no plot with file name 'nope'", r.stderr)

    def test_missing_data_file_fails_but_others_are_drawn(self):
        d = os.path.join(self.tmp.name, "broken")
        shutil.copytree(self.out, d)
        os.remove(os.path.join(d, "plots", "filter_time.csv"))
        r = run_plot(d)
        self.assertEqual(r.returncode, 1)
        self.assertIn("filter_time", r.stderr)
        self.check_png(os.path.join(d, "panels.png"))


class PlotErrors(unittest.TestCase):
    def test_missing_index_says_to_run_report(self):
        with tempfile.TemporaryDirectory() as d:
            r = run_plot(d)
            self.assertEqual(r.returncode, 1)
            self.assertIn("pcbench report", r.stderr)

    def test_corrupt_index(self):
        with tempfile.TemporaryDirectory() as d:
            os.makedirs(os.path.join(d, "plots"))
            with open(os.path.join(d, "plots", "index.json"), "w") as f:
                f.write("{not json")
            r = run_plot(d)
            self.assertEqual(r.returncode, 1)
            self.assertIn("index.json", r.stderr)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit("usage: test_plot.py PCBENCH_BINARY REPO_ROOT")
    PCBENCH, ROOT = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    unittest.main(argv=sys.argv[:1] + sys.argv[3:], verbosity=2)
