#!/usr/bin/python3
"""One panel per value of a split column (the dataset), one curve per combination of series
columns, from a pcbench runs.csv: the per-dataset figures of papers/002 (Fig. 2, Fig. 4), which
scripts/plot.py cannot draw (its plots have no split and one series column).

  plot_panels.py RUNS_CSV OUT_PNG --x COL --y COL --series COL[,COL...] [--split dataset]
                 [--logx] [--ylabel TEXT] [--xlabel TEXT] [--scale F]
Mean over the ok runs of each (split, series, x)."""
import argparse
import collections
import csv

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("runs_csv")
ap.add_argument("out_png")
ap.add_argument("--x", required=True)
ap.add_argument("--y", required=True)
ap.add_argument("--series", required=True)
ap.add_argument("--split", default="dataset")
ap.add_argument("--logx", action="store_true")
ap.add_argument("--xlabel")
ap.add_argument("--ylabel")
ap.add_argument("--scale", type=float, default=1.0)
a = ap.parse_args()
series_cols = a.series.split(",")
data = collections.OrderedDict()
for r in csv.DictReader(open(a.runs_csv, newline="")):
    if r["status"] != "ok" or r.get(a.y, "") == "":
        continue
    s = " + ".join(r[c] for c in series_cols)
    data.setdefault(r[a.split], collections.OrderedDict()).setdefault(s, collections.defaultdict(list))[
        float(r[a.x])].append(float(r[a.y]) * a.scale)
fig, axes = plt.subplots(1, len(data), figsize=(6 * len(data), 4.5), squeeze=False, sharey=True)
for ax, (split, per_series) in zip(axes[0], data.items()):
    for s, per_x in per_series.items():
        xs = sorted(per_x)
        ax.plot(xs, [sum(per_x[x]) / len(per_x[x]) for x in xs], marker="o", label=s)
    if a.logx:
        ax.set_xscale("log")
        ax.set_xticks(xs, [str(int(x)) if x == int(x) else str(x) for x in xs])
        ax.minorticks_off()
    ax.set_title(split)
    ax.set_xlabel(a.xlabel or a.x)
    ax.grid(True, alpha=0.3)
axes[0][0].set_ylabel(a.ylabel or a.y)
axes[0][-1].legend(fontsize=8)
fig.tight_layout()
fig.savefig(a.out_png, dpi=110)
print("wrote", a.out_png)
