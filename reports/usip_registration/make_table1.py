#!/usr/bin/python3
"""papers/002 Table 1 layout from a usip_registration runs.csv (docs/metrics.md "Transform errors"):
per method and dataset RTE mean ± sample std and RRE (geodesic) mean ± std over the successful
pairs, Fail % over all pairs, Inlier % and # Iter (mean) over the successful pairs. The pcbench
tables (tables/) hold the same means, inlier ratio and trials over all pairs.

  make_table1.py RUNS_CSV OUT_DIR   -> OUT_DIR/table1.{md,csv,tex}"""
import collections
import csv
import os
import statistics
import sys

runs_csv, out_dir = sys.argv[1], sys.argv[2]
cells = collections.OrderedDict()
datasets = []
for r in csv.DictReader(open(runs_csv, newline="")):
    if r["status"] != "ok":
        continue
    if r["dataset"] not in datasets:
        datasets.append(r["dataset"])
    cells.setdefault((r["detector"], r["descriptor"]), collections.OrderedDict()).setdefault(
        r["dataset"], []).append(r)


def ms(xs, d):
    if not xs:
        return "—", "", ""
    m = statistics.fmean(xs)
    s = statistics.stdev(xs) if len(xs) > 1 else float("nan")
    return "%.*f ± %.*f" % (d, m, d, s), "%.6g" % m, "%.6g" % s


rows, csv_rows = [], []
for (det, desc), per in cells.items():
    line = ["%s + %s" % (det, desc)]
    for ds in datasets:
        rs = per.get(ds, [])
        ok = [r for r in rs if float(r["success"]) == 1.0]
        rte = ms([float(r["rte_m"]) for r in ok], 2)
        rre = ms([float(r["rre_deg"]) for r in ok], 2)
        fail = statistics.fmean(float(r["fail_pct"]) for r in rs) if rs else float("nan")
        inl = 100 * statistics.fmean(float(r["inlier_ratio"]) for r in ok) if ok else float("nan")
        it = statistics.fmean(float(r["ransac_iterations"]) for r in ok) if ok else float("nan")
        line += [rte[0], rre[0], "%.2f" % fail, "%.1f" % inl, "%.0f" % it]
        csv_rows.append([det, desc, ds, len(rs), len(ok), rte[1], rte[2], rre[1], rre[2],
                         "%.6g" % fail, "%.6g" % inl, "%.6g" % it])
    rows.append(line)
sub = ["RTE (m)", "RRE (°)", "Fail %", "Inlier %", "# Iter"]
os.makedirs(out_dir, exist_ok=True)
with open(os.path.join(out_dir, "table1.md"), "w") as f:
    f.write("### Geometric registration, papers/002 Table 1 layout\n\n")
    f.write("| Method | " + " | ".join("%s %s" % (ds, s) for ds in datasets for s in sub) + " |\n")
    f.write("|---|" + "---:|" * (len(sub) * len(datasets)) + "\n")
    for line in rows:
        f.write("| " + " | ".join(line) + " |\n")
    f.write("\n_RTE/RRE (geodesic): mean ± sample std over successful pairs (RTE < 2 m and RRE < 5°); "
            "Fail % over all pairs; Inlier % and # Iter: mean over successful pairs_\n")
with open(os.path.join(out_dir, "table1.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["detector", "descriptor", "dataset", "pairs", "successes", "rte_m_mean", "rte_m_std",
                "rre_deg_mean", "rre_deg_std", "fail_pct", "inlier_pct_ok", "ransac_iterations_ok"])
    w.writerows(csv_rows)
with open(os.path.join(out_dir, "table1.tex"), "w") as f:
    f.write("\\begin{tabular}{l" + "rrrrr" * len(datasets) + "}\n\\hline\n")
    f.write(" & " + " & ".join("\\multicolumn{5}{c}{%s}" % ds for ds in datasets) + " \\\\\n")
    f.write("Method & " + " & ".join(["RTE (m) & RRE ($^\\circ$) & Fail \\% & Inlier \\% & \\# Iter"]
                                     * len(datasets)) + " \\\\\n\\hline\n")
    for line in rows:
        f.write(" & ".join(c.replace("±", "$\\pm$").replace("—", "---").replace("%", "\\%")
                           for c in line) + " \\\\\n")
    f.write("\\hline\n\\end{tabular}\n")
print("wrote", os.path.join(out_dir, "table1.{md,csv,tex}"))
