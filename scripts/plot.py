#!/usr/bin/python3
"""Draw the "plots" of a pcbench result folder (DIR/manifest.json + DIR/runs.csv) as images."""
import argparse
import csv
import json
import math
import os
import re
import statistics
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SPEC_HELP = """\
Each entry of the manifest's "plots" list is an object with the keys:
  type       "line" (default) or "bar" (grouped bars: one group per x value, one bar per series)
  title      plot title (default "<y> vs <x>")
  x          axis name, a runs.csv column such as "dataset.noise_sigma" or "filter" (required)
  y          metric value name, a runs.csv column such as "chamfer_l1_avg" or "time_s.filter" (required)
  series     axis name: one curve / bar per distinct value (optional)
  logx/logy  true for a logarithmic axis; non-positive values are skipped with a warning
  aggregate  how runs sharing (series, x) are combined: mean (default), median, min, max,
             std (sample standard deviation, n-1) or count
  file       image name without extension (default: the title in lowercase, each run of other
             characters than letters and digits made one "_", "_" stripped at both ends)
Only rows with status "ok" and a non-empty y value are used; rows without an x value are skipped.
If every x value is a number, x is sorted numerically (and is a numeric axis in line plots);
otherwise x values are categories in first-seen order. Exit status 1 if any plot failed."""

AGGREGATES = {"mean": statistics.fmean, "median": statistics.median, "min": min, "max": max,
              "std": lambda v: statistics.stdev(v) if len(v) > 1 else math.nan,  # sample std (n-1)
              "count": len}


class PlotError(Exception):
    pass


def warn(msg):
    print("plot.py: " + msg, file=sys.stderr)


def slug(title):
    s = re.sub(r"[^A-Za-z0-9]+", "_", title).strip("_").lower()
    return s or "table"


def as_number(text):
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def aggregate(values, how="mean"):
    """Combines the y values of one (series, x) group; std of a single value is nan."""
    return float(AGGREGATES[how](list(values)))


def normalize(spec):
    """Spec with the defaults filled in (the manifest copy holds only what the user wrote)."""
    if not isinstance(spec, dict) or not spec.get("x") or not spec.get("y"):
        raise PlotError("a plot spec needs \"x\" and \"y\"")
    s = dict({"type": "line", "title": "%s vs %s" % (spec["y"], spec["x"]), "aggregate": "mean"}, **spec)
    s.setdefault("file", slug(s["title"]))
    if s["type"] not in ("line", "bar") or s["aggregate"] not in AGGREGATES:
        raise PlotError("bad type '%s' or aggregate '%s'" % (s["type"], s["aggregate"]))
    return s


def load_rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def series_data(rows, spec):
    """Returns (numeric_x, x_values, {series: {x: aggregated y}}), x_values in axis order.

    x keys are floats when every x is a number, else the x strings; series keys are strings
    (first-seen order; "" when the row has no value for the series axis)."""
    spec = normalize(spec)
    x, y, ser = spec["x"], spec["y"], spec.get("series")
    used = [r for r in rows if r.get("status") == "ok" and (r.get(y) or "") != ""]
    missing_x = [r for r in used if (r.get(x) or "") == ""]
    if missing_x:
        warn("%s: %d ok row(s) without a value for x '%s' skipped" % (spec["file"], len(missing_x), x))
    used = [r for r in used if (r.get(x) or "") != ""]
    if not used:
        raise PlotError("no ok rows with values for '%s' and '%s'" % (x, y))
    numeric = all(as_number(r[x]) is not None for r in used)
    groups = {}
    for r in used:
        yv = as_number(r[y])
        if yv is None:
            warn("%s: run %s: non-numeric %s '%s' skipped" % (spec["file"], r.get("run_id"), y, r[y]))
            continue
        xk = as_number(r[x]) if numeric else r[x]
        groups.setdefault(r.get(ser, "") if ser else "", {}).setdefault(xk, []).append(yv)
    xs = []
    for per_x in groups.values():
        xs += [k for k in per_x if k not in xs]
    if numeric:
        xs.sort()
    data = {s: {k: aggregate(v, spec["aggregate"]) for k, v in per_x.items()} for s, per_x in groups.items()}
    return numeric, xs, data


def x_label_text(numeric, xk):
    text = repr(xk) if numeric else xk
    return text[:-2] if numeric and text.endswith(".0") else text


def keep_point(spec, numeric, xk, yv, log_x):
    """False (with a warning) for a point that cannot be drawn: nan, or non-positive on a log axis."""
    where = "%s: %s=%s" % (spec["file"], spec["x"], x_label_text(numeric, xk))
    if math.isnan(yv):
        warn("%s: %s undefined (one run), skipped" % (where, spec["aggregate"]))
        return False
    if (spec.get("logy") and yv <= 0) or (log_x and xk <= 0):
        warn("%s, %s=%g: point skipped, not positive on the log axis" % (where, spec["y"], yv))
        return False
    return True


def draw_line(ax, spec, numeric, xs, data):
    log_x = bool(spec.get("logx")) and numeric
    pos = {k: (k if numeric else i) for i, k in enumerate(xs)}
    for name, per_x in data.items():
        pts = [(pos[k], per_x[k]) for k in xs if k in per_x and keep_point(spec, numeric, k, per_x[k], log_x)]
        label = (name or "(none)") if spec.get("series") else None
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=label)
    if not numeric:
        ax.set_xticks(range(len(xs)), xs)
    if log_x:
        ax.set_xscale("log")


def draw_bar(ax, spec, numeric, xs, data):
    width = 0.8 / max(len(data), 1)
    for j, (name, per_x) in enumerate(data.items()):
        idx = [i for i, k in enumerate(xs) if k in per_x and keep_point(spec, numeric, k, per_x[k], False)]
        heights = [per_x[xs[i]] for i in idx]
        label = (name or "(none)") if spec.get("series") else None
        ax.bar([i - 0.4 + width * (j + 0.5) for i in idx], heights, width, label=label)
    labels = [x_label_text(numeric, k) for k in xs]
    ax.set_xticks(range(len(xs)), labels)
    if sum(len(t) for t in labels) > 60:
        plt.setp(ax.get_xticklabels(), rotation=30, ha="right")


def make_plot(outdir, columns, rows, spec, fmt):
    spec = normalize(spec)
    for key in ("x", "y", "series"):
        if spec.get(key) is not None and spec[key] not in columns:
            raise PlotError("%s column '%s' is not in runs.csv" % (key, spec[key]))
    numeric, xs, data = series_data(rows, spec)
    if spec.get("logx") and not (numeric and spec["type"] == "line"):
        warn("%s: logx needs numeric x values in a line plot; ignored" % spec["file"])
    fig, ax = plt.subplots()
    try:
        (draw_bar if spec["type"] == "bar" else draw_line)(ax, spec, numeric, xs, data)
        if spec.get("logy"):
            ax.set_yscale("log")
        ax.set_xlabel(spec["x"])
        agg = spec["aggregate"]
        ax.set_ylabel(spec["y"] if agg == "mean" else "%s (%s)" % (spec["y"], agg))
        ax.set_title(spec["title"])
        if spec.get("series"):
            ax.legend(title=spec["series"], fontsize="small")
        fig.tight_layout()
        path = os.path.join(outdir, "%s.%s" % (spec["file"], fmt))
        fig.savefig(path, dpi=150, format=fmt)
    finally:
        plt.close(fig)
    return path


def read_inputs(outdir):
    man_path, csv_path = os.path.join(outdir, "manifest.json"), os.path.join(outdir, "runs.csv")
    for p in (man_path, csv_path):
        if not os.path.isfile(p):
            raise PlotError("%s: no such file (is %s a pcbench result folder?)" % (p, outdir))
    try:
        with open(man_path, encoding="utf-8") as f:
            manifest = json.load(f)
    except ValueError as e:
        raise PlotError("%s: not valid JSON: %s" % (man_path, e))
    columns, rows = load_rows(csv_path)
    return manifest.get("plots") or [], columns, rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, epilog=SPEC_HELP,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", metavar="DIR", help="output folder of 'pcbench run MANIFEST --out DIR'")
    ap.add_argument("--only", metavar="FILE", help="draw only the plot whose file name is FILE")
    ap.add_argument("--format", default="png", choices=["png", "pdf", "svg"], help="image format (default png)")
    args = ap.parse_args(argv)
    try:
        plots, columns, rows = read_inputs(args.dir)
    except (PlotError, OSError) as e:
        warn(str(e))
        return 1
    if not plots:
        print("plot.py: %s has no plots" % os.path.join(args.dir, "manifest.json"))
        return 0
    only = args.only and re.sub(r"\.(png|pdf|svg)$", "", args.only)
    status, done = 0, 0
    for i, spec in enumerate(plots):
        name = "?"
        try:
            name = normalize(spec)["file"]
            if only and name != only:
                continue
            done += 1
            print(make_plot(args.dir, columns, rows, spec, args.format))
        except PlotError as e:
            warn("plot %d (%s): %s" % (i, name, e))
            status = 1
    if only and not done:
        warn("no plot with file name '%s'" % only)
        status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
