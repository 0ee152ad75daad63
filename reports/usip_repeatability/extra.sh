#!/usr/bin/env bash
# scripts/reproduce's extra step: the figure, one panel per dataset, one curve per detector.
set -euo pipefail
/usr/bin/python3 "$(dirname "$0")/plot_panels.py" "$1/runs.csv" \
    "$1/repeatability_vs_keypoints.png" --x detector.keypoints \
    --y repeatability --series detector --logx --xlabel "number of keypoints K" \
    --ylabel "relative repeatability (eps 0.5 m)"
