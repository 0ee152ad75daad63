#!/usr/bin/env bash
# What a sweep costs per run and per task: benchmarks/scale/scale_1000.json (1000 runs of a few
# milliseconds) run locally (1 process, --jobs 1 and 2) and through `pcbench submit` as arrays of
# 1, 2 and 4 tasks on the one-node Slurm of scripts/slurm-local (root only), each into a fresh
# folder, submit to verdict (`--wait`, the collect step included; each $REPEAT times, default 3).
# Prints one line per setting and a Markdown table.
# usage: benchmarks/scale/slurm_scale.sh [PCBENCH] (default build/pcbench)
set -euo pipefail
cd "$(dirname "$0")/../.."
pcbench=$(realpath "${1:-build/pcbench}")
manifest=$(realpath benchmarks/scale/scale_1000.json)
export PATH="$PATH:/usr/sbin:/sbin"
work=$(mktemp -d /var/tmp/pcb-scale-XXXXXX)
started_here=0
if ! scripts/slurm-local status 2>/dev/null | grep -q "slurmd: running"; then
    scripts/slurm-local start >/dev/null
    started_here=1
fi
cleanup() {
    rm -rf "$work"
    if [ "$started_here" = 1 ]; then scripts/slurm-local stop >/dev/null || true; fi
}
trap cleanup EXIT
runs=$("$pcbench" plan --json "$manifest" | wc -l)
now() { date +%s.%N; }
rows=()
measure() { # label command...
    local label=$1
    shift
    local t0 t1
    t0=$(now)
    "$@" >"$work/last.log" 2>&1 || {
        cat "$work/last.log"
        exit 1
    }
    t1=$(now)
    local line
    line=$(awk -v a="$t0" -v b="$t1" -v n="$runs" -v l="$label" \
        'BEGIN { s = b - a; printf "%-34s %8.2f s  %8.1f runs/s  %6.2f ms/run@@| %s | %.2f | %.0f | %.2f |", l, s, n / s, 1000 * s / n, l, s, n / s, 1000 * s / n }')
    echo "${line%%@@*}"
    rows+=("${line#*@@}")
}
echo "# $runs runs of $(basename "$manifest"), $(nproc) CPUs, $(date -u +%FT%TZ)"
measure "local run --jobs 1" "$pcbench" run "$manifest" --out "$work/local1" --jobs 1 --quiet
measure "local run --jobs 2" "$pcbench" run "$manifest" --out "$work/local2" --jobs 2 --quiet
measure "collect of $runs records" "$pcbench" collect "$work/local1"
# Slurm launches on a ~3 s cadence here (docs/slurm.md), so each setting runs $REPEAT times.
for n in 1 2 4; do
    for k in $(seq "${REPEAT:-3}"); do
        measure "submit --tasks $n --wait (#$k)" "$pcbench" submit "$manifest" \
            --out "$work/slurm$n-$k" --tasks "$n" --wait
    done
done
echo
echo "| setting | wall s | runs/s | ms per run |"
echo "|---|---|---|---|"
printf '%s\n' "${rows[@]}"
