#!/usr/bin/python3
"""Draws the plots of a pcbench result folder from the data `pcbench report DIR` wrote.

`pcbench report` resolves every plot of the manifest (defaults, titles, labels, filters,
aggregation, the numeric or categorical x axis, panel and series order) and writes
DIR/plots/index.json (one entry per plot) and DIR/plots/<file>.csv (columns panel, series, x, y,
spread, n: one point per row, in drawing order). This script only draws them: one image
DIR/<file>.png per plot, one panel per value of "panels" (side by side, shared y axis), one
curve (or bar per x group) per series, error bars of `spread` when "error" is "std", log axes
as the entry says. Exit status 1 when a plot could not be drawn (others are still drawn)."""
import argparse
import csv
import json
import math
import os
import re
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


class PlotError(Exception):
    pass


def warn(msg):
    print("plot.py: " + msg, file=sys.stderr)


def read_index(outdir):
    path = os.path.join(outdir, "plots", "index.json")
    if not os.path.isfile(path):
        raise PlotError("%s: no such file; run `pcbench report %s` first (it writes the plot data)"
                        % (path, outdir))
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)["plots"]
    except (ValueError, KeyError, TypeError) as e:
        raise PlotError("%s: not a pcbench plot index (%s)" % (path, e))


def read_points(outdir, entry):
    path = os.path.join(outdir, "plots", entry["data"])
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise PlotError("%s: %s" % (path, e))
    points = []
    for i, r in enumerate(rows):
        try:
            x = float(r["x"]) if entry["numeric_x"] else r["x"]
            spread = float(r["spread"]) if r["spread"] != "" else math.nan
            points.append((r["panel"], r["series"], x, float(r["y"]), spread))
        except (KeyError, ValueError) as e:
            raise PlotError("%s: line %d: %s" % (path, i + 2, e))
    if not points:
        raise PlotError("%s: no points (no ok run has the value; see `pcbench report`'s messages)"
                        % path)
    return points


def draw_panel(ax, entry, points, panel):
    mine = [p for p in points if p[0] == panel]
    xs = []  # categorical x: first-seen order of the file (pcbench's order)
    for p in mine:
        if p[2] not in xs:
            xs.append(p[2])
    series = [s for s in entry["series"] if any(p[1] == s for p in mine)]
    with_err = entry["error"] == "std"
    if entry["type"] == "bar":
        width = 0.8 / max(len(series), 1)
        for j, s in enumerate(series):
            pts = [p for p in mine if p[1] == s]
            pos = [xs.index(p[2]) - 0.4 + width * (j + 0.5) for p in pts]
            err = [0 if math.isnan(p[4]) else p[4] for p in pts] if with_err else None
            ax.bar(pos, [p[3] for p in pts], width, yerr=err, label=s or None, capsize=2)
        labels = [("%g" % x) if entry["numeric_x"] else x for x in xs]
        ax.set_xticks(range(len(xs)), labels)
        if sum(len(t) for t in labels) > 60:
            plt.setp(ax.get_xticklabels(), rotation=30, ha="right")
    else:
        for s in series:
            pts = [p for p in mine if p[1] == s]
            pos = [p[2] if entry["numeric_x"] else xs.index(p[2]) for p in pts]
            if with_err:
                ax.errorbar(pos, [p[3] for p in pts],
                            yerr=[0 if math.isnan(p[4]) else p[4] for p in pts],
                            marker="o", capsize=2, label=s or None)
            else:
                ax.plot(pos, [p[3] for p in pts], marker="o", label=s or None)
        if not entry["numeric_x"]:
            ax.set_xticks(range(len(xs)), xs)
        if entry["logx"]:
            ax.set_xscale("log")
            ax.set_xticks(xs, ["%g" % x for x in xs])
            ax.minorticks_off()
    if entry["logy"]:
        ax.set_yscale("log")
    if panel:
        ax.set_title("%s: %s" % (entry["panel_title"], panel) if entry["panel_title"] else panel)
    ax.set_xlabel(entry["xlabel"])
    ax.grid(True, alpha=0.3)
    if any(series):
        ax.legend(title=entry["series_title"] or None, fontsize="small")


def make_plot(outdir, entry, fmt):
    points = read_points(outdir, entry)
    panels = entry["panels"]
    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.8), squeeze=False,
                             sharey=True)
    try:
        for ax, panel in zip(axes[0], panels):
            draw_panel(ax, entry, points, panel)
        axes[0][0].set_ylabel(entry["ylabel"])
        fig.suptitle(entry["title"])
        fig.tight_layout()
        path = os.path.join(outdir, "%s.%s" % (entry["file"], fmt))
        fig.savefig(path, dpi=110, format=fmt)
    finally:
        plt.close(fig)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", metavar="DIR", help="results folder after `pcbench report DIR`")
    ap.add_argument("--only", metavar="FILE", help="draw only the plot whose file name is FILE")
    ap.add_argument("--format", default="png", choices=["png", "pdf", "svg"],
                    help="image format (default png)")
    args = ap.parse_args(argv)
    try:
        plots = read_index(args.dir)
    except PlotError as e:
        warn(str(e))
        return 1
    if not plots:
        print("plot.py: the manifest of %s declares no plots" % args.dir)
        return 0
    only = args.only and re.sub(r"\.(png|pdf|svg)$", "", args.only)
    status, done = 0, 0
    for entry in plots:
        if only and entry["file"] != only:
            continue
        done += 1
        try:
            print(make_plot(args.dir, entry, args.format))
        except PlotError as e:
            warn("plot %s: %s" % (entry["file"], e))
            status = 1
    if only and not done:
        warn("no plot with file name '%s'" % only)
        status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
