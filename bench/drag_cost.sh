#!/bin/sh
# What Morison drag adds to a step, in instructions (valgrind's callgrind, repeatable):
# `xtask drag-cost`'s 170 m line at N = 17, 68, 200, with and without drag, fixed and
# tolerance-driven steps, each variant run once and counted only inside its stepping
# (xtask's drag_cost::stepping: the stepper's advance, the kernel's solves, the checks).
#
#   sh bench/drag_cost.sh [XTASK] [DURATION]
#
# XTASK is a release build of xtask (default target/release/xtask, from
# `cargo build --release -p xtask`); DURATION the simulated seconds (default 10). Writes a
# Markdown table to stdout (docs/performance.md, "What drag costs a step").
set -eu
xtask=${1:-target/release/xtask}
duration=${2:-10}
work=${TMPDIR:-/tmp}/drag_cost.$$
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT

# Instructions and subintervals of one variant: "IR STEPS".
count() {
    out="$work/cg.out"
    steps=$(valgrind --tool=callgrind --callgrind-out-file="$out" \
        --toggle-collect='xtask::drag_cost::stepping' \
        "$xtask" drag-cost --only "$1" --duration "$duration" 2>/dev/null |
        sed -n 's/^subintervals //p')
    ir=$(callgrind_annotate "$out" 2>/dev/null | sed -n 's/^ *\([0-9,]*\) .*PROGRAM TOTALS.*/\1/p' | tr -d ,)
    echo "$ir $steps"
}

echo "| N | stepping | subintervals without drag | with drag | instructions per subinterval without | with | with / without |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
for links in 17 68 200; do
    for stepping in fixed adaptive; do
        set -- $(count "$links,$stepping,none")
        ir0=$1 n0=$2
        set -- $(count "$links,$stepping,drag")
        ir1=$1 n1=$2
        awk -v l="$links" -v s="$stepping" -v a="$ir0" -v na="$n0" -v b="$ir1" -v nb="$n1" \
            'BEGIN { pa = a / na; pb = b / nb; printf "| %d | %s | %d | %d | %.0f | %.0f | %.3f |\n", l, s, na, nb, pa, pb, pb / pa }'
    done
done
