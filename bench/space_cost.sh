#!/bin/sh
# What a subinterval in space costs against the plane's, in instructions (valgrind's
# callgrind, repeatable): `xtask space`'s example 1 at N = 10, 50, 200 and M = 5, 12, a
# fixed T = 0.005 s, in the plane and turned into space, each case run once and counted
# only inside its stepping (xtask's space::stepping: the stepper's advance, the kernel's
# solves, the checks and the projection).
#
#   sh bench/space_cost.sh [XTASK]
#
# XTASK is a release build of xtask (default target/release/xtask, from
# `cargo build --release -p xtask`). Writes a Markdown table to stdout
# (docs/performance.md, "Lines in space").
set -eu
xtask=${1:-target/release/xtask}
work=${TMPDIR:-/tmp}/space_cost.$$
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT

# Instructions of one case.
count() {
    out="$work/cg.out"
    valgrind --tool=callgrind --callgrind-out-file="$out" \
        --toggle-collect='xtask::space::stepping' \
        "$xtask" space --only "$1" >/dev/null 2>&1
    callgrind_annotate "$out" 2>/dev/null | sed -n 's/^ *\([0-9,]*\) .*PROGRAM TOTALS.*/\1/p' | tr -d ,
}

echo "| N | M | plane (instructions per subinterval) | space | space / plane |"
echo "| --- | --- | --- | --- | --- |"
for links in 10 50 200; do
    for terms in 5 12; do
        steps=$((4000 / links))
        [ "$steps" -lt 40 ] && steps=40
        a=$(count "2,$links,$terms,$steps")
        b=$(count "3,$links,$terms,$steps")
        awk -v l="$links" -v m="$terms" -v a="$a" -v b="$b" -v n="$steps" \
            'BEGIN { printf "| %d | %d | %.0f | %.0f | %.3f |\n", l, m, a / n, b / n, b / a }'
    done
done
