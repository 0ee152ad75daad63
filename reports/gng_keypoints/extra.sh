#!/usr/bin/env bash
# scripts/reproduce's extra step: Table 1 in the paper's layout (one block per keypoint radius).
set -euo pipefail
/usr/bin/python3 "$(dirname "$0")/make_table1.py" "$1/runs.csv" "$1/tables"
