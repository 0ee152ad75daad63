#!/usr/bin/python3
"""papers/000 Table 1 layout from a gng_keypoints runs.csv: RMS deviation (m) of the estimated
transform, rows Raw / GNG x3, columns detector/descriptor, one block per keypoint radius (the
radius is the " r=..." suffix of the detector label: harris3d radius_m, sift3d min_scale_m).
Each cell: the aggregate (mean and median) over the view pairs of its ok runs, beside the
paper's value; and per block the number of GNG cells below their raw cell.

  make_table1.py RUNS_CSV OUT_DIR   -> OUT_DIR/table1.{md,csv,tex}"""
import collections
import csv
import os
import statistics
import sys

runs_csv, out_dir = sys.argv[1], sys.argv[2]
# papers/000 Table 1 (docs/papers.md); the
# SIFT3D columns are the same in both blocks in the paper.
PAPER = {
    "0.05": {
        "Raw point cloud": [0.1568, 0.0359, 0.3074, 0.0490, 0.3604, 0.0764, 0.3074, 0.0655],
        "GNG 20000n 1000p": [0.1842, 0.0310, 0.1158, 0.0687, 2.2816, 0.0416, 0.1095, 0.0653],
        "GNG 10000n 500p": [0.1553, 0.0677, 0.1526, 0.0466, 0.1783, 0.0349, 0.1526, 0.0790],
        "GNG 5000n 250p": [0.0435, 0.0957, 0.1549, 0.0566, 0.1808, 0.0730, 0.3438, 0.0925]},
    "0.1": {
        "Raw point cloud": [0.1568, 0.0359, 0.0329, 0.0362, 0.1482, 0.0532, 0.1059, 0.0991],
        "GNG 20000n 1000p": [0.1842, 0.0310, 0.1170, 0.0415, 0.0702, 0.0666, 0.2234, 0.0518],
        "GNG 10000n 500p": [0.1553, 0.0677, 0.0769, 0.0626, 0.1027, 0.0257, 0.0323, 0.0196],
        "GNG 5000n 250p": [0.0435, 0.0957, 0.1549, 0.0566, 0.1110, 0.0446, 0.0600, 0.0327]},
}
DETS = ["SIFT3D", "Harris3D", "Tomasi3D", "Noble3D"]
DESCS = ["FPFH", "SHOTRGB"]
COLS = [(d, e) for d in DETS for e in DESCS]

vals = collections.defaultdict(list)
rows_seen = []
for r in csv.DictReader(open(runs_csv, newline="")):
    if r["status"] != "ok" or r.get("rms_deviation_m", "") == "":
        continue
    det, rad = r["detector"].split(" r=")
    if r["preprocess"] not in rows_seen:
        rows_seen.append(r["preprocess"])
    vals[(rad, r["preprocess"], det, r["descriptor"])].append(float(r["rms_deviation_m"]))
rows = [p for p in PAPER["0.1"] if p in rows_seen] + [p for p in rows_seen if p not in PAPER["0.1"]]


def agg(rad, row, col, how):
    xs = vals.get((rad, row, col[0], col[1]), [])
    if not xs:
        return float("nan"), 0
    return (statistics.fmean(xs) if how == "mean" else statistics.median(xs)), len(xs)


os.makedirs(out_dir, exist_ok=True)
md = ["### papers/000 Table 1 layout: RMS deviation (m), ours (paper)\n"]
tex = []
out_csv = [["radius_m", "preprocess", "detector", "descriptor", "pairs", "mean", "median", "paper"]]
for rad in ["0.05", "0.1"]:
    for how in ["mean", "median"]:
        md.append("\n#### Keypoint detector radius %s m, descriptor radius 0.2 m: %s over pairs\n" % (rad, how))
        md.append("| | " + " | ".join("%s/%s" % c for c in COLS) + " |")
        md.append("|---|" + "---:|" * len(COLS))
        lower = 0
        lower_paper = 0
        for row in rows:
            cells = []
            for j, c in enumerate(COLS):
                v, n = agg(rad, row, c, how)
                p = PAPER[rad].get(row, [None] * 8)[j]
                cells.append("%.4f (%.4f)" % (v, p) if p is not None else "%.4f" % v)
                if row != "Raw point cloud":
                    raw, _ = agg(rad, "Raw point cloud", c, how)
                    lower += v < raw
                    lower_paper += p < PAPER[rad]["Raw point cloud"][j]
            md.append("| %s | %s |" % (row, " | ".join(cells)))
        ncells = (len(rows) - 1) * len(COLS)
        md.append("\n_GNG cell below its raw cell: ours %d of %d, paper %d of %d_\n" % (
            lower, ncells, lower_paper, ncells))
        if how == "mean":
            tex.append("\\begin{tabular}{l" + "r" * len(COLS) + "}\n\\hline")
            tex.append("\\multicolumn{%d}{c}{Keypoint radius %s m, descriptor radius 0.2 m (mean over pairs)} \\\\"
                       % (len(COLS) + 1, rad))
            tex.append(" & " + " & ".join("%s/%s" % c for c in COLS) + " \\\\\n\\hline")
            for row in rows:
                tex.append(row + " & " + " & ".join("%.4f" % agg(rad, row, c, "mean")[0] for c in COLS) + " \\\\")
            tex.append("\\hline\n\\end{tabular}\n")
    for row in rows:
        for j, c in enumerate(COLS):
            m, n = agg(rad, row, c, "mean")
            md_, _ = agg(rad, row, c, "median")
            p = PAPER[rad].get(row, [None] * 8)[j]
            out_csv.append([rad, row, c[0], c[1], n, "%.6g" % m, "%.6g" % md_, "" if p is None else p])
open(os.path.join(out_dir, "table1.md"), "w").write("\n".join(md) + "\n")
open(os.path.join(out_dir, "table1.tex"), "w").write("\n".join(tex))
csv.writer(open(os.path.join(out_dir, "table1.csv"), "w", newline="")).writerows(out_csv)
print("wrote", os.path.join(out_dir, "table1.{md,csv,tex}"))
