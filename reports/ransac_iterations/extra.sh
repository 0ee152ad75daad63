#!/usr/bin/env bash
# scripts/reproduce's extra step: the figure, one panel per dataset.
set -euo pipefail
/usr/bin/python3 "$(dirname "$0")/../usip_repeatability/plot_panels.py" "$1/runs.csv" \
    "$1/fail_vs_iterations.png" --x registration.max_iterations --y fail_pct \
    --series detector,descriptor --logx --xlabel "maximum RANSAC iterations" \
    --ylabel "registration failure rate (%)"
