#!/usr/bin/env bash
# scripts/reproduce's extra step: Table 1 in the paper's layout, one file set per data variant.
set -euo pipefail
here="$(dirname "$0")"
/usr/bin/python3 "$here/table1.py" "$1" "$here"
