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
import subprocess
import sys
import tempfile
import unittest

PCBENCH = ROOT = None
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

PLOTS = [
    {"type": "line", "title": "Chamfer vs noise", "x": "dataset.noise_sigma", "y": "chamfer_l1_avg",
     "series": "filter"},
    {"type": "bar", "title": "Filter time", "x": "filter", "y": "time_s.filter", "logy": True},
    {"x": "filter.leaf_m", "y": "points_out", "series": "dataset.noise_sigma", "logx": True},
]
PNGS = ["chamfer_vs_noise", "filter_time", "points_out_vs_filter_leaf_m"]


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
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="pcb_plot_test_")
        cls.out = os.path.join(cls.tmp.name, "out")
        manifest = os.path.join(cls.tmp.name, "manifest.json")
        write_manifest(manifest, PLOTS)
        r = subprocess.run([PCBENCH, "run", manifest, "--out", cls.out, "-q"],
                           capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            raise RuntimeError("pcbench run failed (%d):\n%s%s" % (r.returncode, r.stdout, r.stderr))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def check_png(self, path):
        self.assertTrue(os.path.isfile(path), path)
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE, path)
        self.assertGreater(os.path.getsize(path), 5000, path)

    def test_all_plots_written(self):
        r = run_plot(self.out)
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in PNGS:
            path = os.path.join(self.out, name + ".png")
            self.check_png(path)
            self.assertIn(path, r.stdout.splitlines())
        # raw / random rows have no leaf_m: skipped with a warning, not an error
        self.assertIn("filter.leaf_m", r.stderr)

    def test_line_plot_data_matches_runs_csv(self):
        plot = load_plot_module()
        columns, rows = plot.load_rows(os.path.join(self.out, "runs.csv"))
        numeric, xs, data = plot.series_data(rows, PLOTS[0])
        self.assertTrue(numeric)
        self.assertEqual(xs, [0.001, 0.004])
        self.assertEqual(list(data), ["raw", "voxel 0.005", "voxel 0.01", "voxel 0.02", "random 25%"])
        for r in rows:
            want = float(r["chamfer_l1_avg"])
            self.assertAlmostEqual(data[r["filter"]][float(r["dataset.noise_sigma"])], want, places=12)

    def test_missing_column_fails_but_others_are_written(self):
        d = os.path.join(self.tmp.name, "bad")
        os.makedirs(d)
        shutil.copy(os.path.join(self.out, "runs.csv"), d)
        bad = {"x": "dataset.noise_sigma", "y": "no_such_metric", "file": "bad"}
        with open(os.path.join(d, "manifest.json"), "w", encoding="utf-8") as f:
            json.dump({"plots": [PLOTS[0], bad, PLOTS[1]]}, f)
        r = run_plot(d)
        self.assertEqual(r.returncode, 1)
        self.assertIn("plot 1", r.stderr)
        self.assertIn("no_such_metric", r.stderr)
        self.check_png(os.path.join(d, "chamfer_vs_noise.png"))
        self.check_png(os.path.join(d, "filter_time.png"))
        self.assertFalse(os.path.exists(os.path.join(d, "bad.png")))

    def test_only(self):
        d = os.path.join(self.tmp.name, "only")
        os.makedirs(d)
        for name in ("manifest.json", "runs.csv"):
            shutil.copy(os.path.join(self.out, name), d)
        r = run_plot(d, "--only", "filter_time")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.splitlines(), [os.path.join(d, "filter_time.png")])
        self.assertFalse(os.path.exists(os.path.join(d, "chamfer_vs_noise.png")))

    def test_missing_dir(self):
        missing = os.path.join(self.tmp.name, "does_not_exist")
        r = run_plot(missing)
        self.assertEqual(r.returncode, 1)
        self.assertIn("manifest.json", r.stderr)
        self.assertIn(missing, r.stderr)

    def test_no_plots(self):
        d = os.path.join(self.tmp.name, "noplots")
        os.makedirs(d)
        shutil.copy(os.path.join(self.out, "runs.csv"), d)
        with open(os.path.join(d, "manifest.json"), "w", encoding="utf-8") as f:
            json.dump({"name": "x"}, f)
        r = run_plot(d)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("no plots", r.stdout)


class PlotAggregation(unittest.TestCase):
    """series_data / aggregate on a hand-made runs.csv with known values."""

    ROWS = [  # run_id, status, x, s, y
        ("a", "ok", "0.5", "A", "1"), ("b", "ok", "0.5", "A", "3"),
        ("c", "ok", "0.1", "A", "10"), ("d", "failed", "0.1", "A", "1000"),
        ("e", "ok", "0.1", "A", ""), ("f", "ok", "0.5", "B", "7"),
        ("g", "missing", "0.5", "B", "99"), ("h", "ok", "", "B", "5"),
    ]

    @classmethod
    def setUpClass(cls):
        cls.plot = load_plot_module()
        cls.tmp = tempfile.TemporaryDirectory(prefix="pcb_plot_agg_")
        path = os.path.join(cls.tmp.name, "runs.csv")
        with open(path, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["run_id", "status", "index", "x", "s", "y", "error"])
            for i, (rid, st, x, s, y) in enumerate(cls.ROWS):
                w.writerow([rid, st, i, x, s, y, "" if st == "ok" else "boom"])
        cls.columns, cls.rows = cls.plot.load_rows(path)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def data(self, how, **extra):
        spec = dict({"x": "x", "y": "y", "series": "s", "aggregate": how}, **extra)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            result = self.plot.series_data(self.rows, spec)
        self.assertIn("1 ok row(s) without a value for x 'x' skipped", err.getvalue())
        return result

    def test_aggregates(self):
        want = {"mean": 2.0, "median": 2.0, "min": 1.0, "max": 3.0, "std": math.sqrt(2), "count": 2.0}
        for how, value in want.items():
            numeric, xs, data = self.data(how)
            self.assertTrue(numeric)
            self.assertEqual(xs, [0.1, 0.5])  # sorted numerically, not first-seen
            self.assertAlmostEqual(data["A"][0.5], value, msg=how)
            single = data["A"][0.1]  # one ok run (y 10); the failed and empty-y rows are dropped
            if how == "std":
                self.assertTrue(math.isnan(single))  # sample std of one value is undefined
            else:
                self.assertEqual(single, 1.0 if how == "count" else 10.0, how)
            self.assertEqual(set(data), {"A", "B"})
        self.assertEqual(self.data("mean")[2]["B"], {0.5: 7.0})  # failed/missing/no-x rows dropped

    def test_aggregate_function(self):
        agg = self.plot.aggregate
        self.assertEqual(agg([1, 3]), 2.0)
        self.assertEqual(agg([1, 3, 10], "median"), 3.0)
        self.assertAlmostEqual(agg([1, 3], "std"), math.sqrt(2))
        self.assertEqual(agg([4, 4, 4], "count"), 3.0)

    def test_categorical_x_keeps_first_seen_order(self):
        rows = [{"status": "ok", "x": v, "y": "1"} for v in ("zeta", "alpha", "zeta", "mid")]
        numeric, xs, data = self.plot.series_data(rows, {"x": "x", "y": "y", "aggregate": "count"})
        self.assertFalse(numeric)
        self.assertEqual(xs, ["zeta", "alpha", "mid"])
        self.assertEqual(data, {"": {"zeta": 2.0, "alpha": 1.0, "mid": 1.0}})

    def test_no_ok_rows_is_an_error(self):
        with self.assertRaises(self.plot.PlotError):
            self.plot.series_data([{"status": "failed", "x": "1", "y": "2"}], {"x": "x", "y": "y"})

    def test_slug_and_defaults(self):
        self.assertEqual(self.plot.slug("Chamfer L1 (avg) vs σ!"), "chamfer_l1_avg_vs")
        self.assertEqual(self.plot.slug("???"), "table")
        s = self.plot.normalize({"x": "filter", "y": "time_s"})
        self.assertEqual((s["type"], s["title"], s["file"], s["aggregate"]),
                         ("line", "time_s vs filter", "time_s_vs_filter", "mean"))


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit("usage: test_plot.py PCBENCH_BINARY REPO_ROOT")
    PCBENCH, ROOT = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    unittest.main(argv=sys.argv[:1] + sys.argv[3:], verbosity=2)
