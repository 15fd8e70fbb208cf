#!/bin/sh
# What a coupled line's host steps cost with subintervals spanning host steps, with each
# host step a subinterval of the orders that fit it, and with all M, in instructions
# (valgrind's callgrind, repeatable): `xtask coupled-cost`'s three lines (seabed, drag,
# hanging) at host steps of 5, 25 and 100 ms, each variant run once and
# counted only inside its host steps (xtask's coupled_cost::host_steps: the line's init
# and steps, the stepper, the kernel's solves, the checks), and the same lines' free runs
# (their fairleads prescribed, xtask's coupled_cost::free_run) for the ratio of a coupled
# run's cost to theirs.
#
#   sh bench/coupled_cost.sh [XTASK] [DURATION] [TOLERANCE]
#
# XTASK is a release build of xtask (default target/release/xtask, from
# `cargo build --release -p xtask`); DURATION the simulated seconds (default 10); TOLERANCE
# every line's tolerance instead of its scene's (1e-9 for the three). Writes a
# Markdown table to stdout (docs/performance.md, "Orders that fit a host step" and
# "Subintervals that span host steps").
set -eu
xtask=${1:-target/release/xtask}
duration=${2:-10}
tolerance=${3:-}
work=${TMPDIR:-/tmp}/coupled_cost.$$
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT

# Instructions, subintervals and fitted subintervals of one variant: "IR STEPS FITTED".
count() {
    out="$work/cg.out"
    line=$(valgrind --tool=callgrind --callgrind-out-file="$out" \
        --toggle-collect='xtask::coupled_cost::host_steps' \
        --toggle-collect='xtask::coupled_cost::free_run' \
        "$xtask" coupled-cost --only "$1" --duration "$duration" ${tolerance:+--tolerance "$tolerance"} 2>/dev/null |
        sed -n 's/^subintervals \([0-9]*\) fitted \([0-9]*\) .*/\1 \2/p')
    ir=$(callgrind_annotate "$out" 2>/dev/null | sed -n 's/^ *\([0-9,]*\) .*PROGRAM TOTALS.*/\1/p' | tr -d ,)
    echo "$ir $line"
}

echo "| line | host step (s) | subintervals, spanning | each host step | instructions per host step, spanning | each host step, fitted | all M | spanning / fitted | run, spanning / free run | fitted / free run | all M / free run |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for case in seabed drag hanging; do
    set -- $(count "$case,free,-")
    irf=$1 nf=$2
    echo "| $case | free run | $nf | | | | | | | | |"
    for dt in 0.005 0.025 0.1; do
        set -- $(count "$case,$dt,span")
        ir2=$1 n2=$2
        set -- $(count "$case,$dt,fit")
        ir1=$1 n1=$2
        set -- $(count "$case,$dt,all")
        ir0=$1
        awk -v c="$case" -v dt="$dt" -v d="$duration" -v s="$ir2" -v a="$ir1" -v b="$ir0" -v ns="$n2" -v n="$n1" -v r="$irf" \
            'BEGIN { h = d / dt; printf "| %s | %s | %d | %d | %.0f | %.0f | %.0f | %.3f | %.2f | %.2f | %.2f |\n", c, dt, ns, n, s / h, a / h, b / h, s / a, s / r, a / r, b / r }'
    done
done
