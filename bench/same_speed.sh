#!/bin/sh
# Two builds side by side, for a change that must not cost speed (a refactoring): the
# instructions of whole `chain run`s and of `xtask engines` runs (the generic and the
# generated kernel on one scene) under valgrind's callgrind (repeatable); the wall times per
# subinterval of `xtask engines`, the two builds run in alternation, the median of 5 of
# each; and the wall times of `xtask effects` (each effect's cost per subinterval), the
# median of 3 of each, in alternation.
#
#   sh bench/same_speed.sh BEFORE_DIR AFTER_DIR [callgrind|wall|both]
#
# BEFORE_DIR and AFTER_DIR hold each build's `chain` and `xtask` (target/release of two
# checkouts, each built with `cargo build --release -p chain_cli -p xtask`). Writes
# Markdown tables to stdout (docs/performance.md, "The same speed after a refactoring").
# `xtask effects` times itself (its repetitions follow the clock), so it is compared by
# wall time only.
set -eu
before=$1
after=$2
what=${3:-both}
work=${TMPDIR:-/tmp}/same_speed.$$
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT

# One row of instructions: the command (after the build's directory and the program's
# name) run under callgrind by each build, the totals side by side.
callgrind_row() {
    label=$1
    program=$2
    shift 2
    for side in before after; do
        eval dir=\$$side
        valgrind --tool=callgrind --callgrind-out-file="$work/$side.out" \
            "$dir/$program" "$@" >/dev/null 2>&1
        grep -E '^(summary|totals):' "$work/$side.out" | head -n 1 | awk '{print $2}' \
            >"$work/$side.count"
    done
    b=$(cat "$work/before.count")
    a=$(cat "$work/after.count")
    echo "| $label | $b | $a | $(echo "$a $b" | awk '{printf "%.4f", $1 / $2}') |"
}

if [ "$what" != wall ]; then
    echo "| scene | instructions before | after | after / before |"
    echo "| --- | --- | --- | --- |"
    for scene in example1 example2_slack mooring_seabed hanging_current hanging_line; do
        callgrind_row "$scene" chain run "scenes/$scene.toml" --out "$work/run" --no-report
    done
    echo
    echo "| xtask engines (generic and generated, one process) | instructions before | after | after / before |"
    echo "| --- | --- | --- | --- |"
    for scene in example1 mooring_seabed; do
        callgrind_row "$scene" xtask engines "scenes/$scene.toml" --kernel-rounds 0
    done
    echo
fi

if [ "$what" != callgrind ]; then
    echo "| scene | engine | before (us per subinterval) | after | after / before |"
    echo "| --- | --- | --- | --- | --- |"
    for scene in example1 mooring_seabed hanging_line; do
        : >"$work/before.times"
        : >"$work/after.times"
        for _ in 1 2 3 4 5; do
            for side in before after; do
                eval dir=\$$side
                "$dir/xtask" engines "scenes/$scene.toml" 2>/dev/null |
                    awk '/^generic:/ {g = $4} /^generated:/ {h = $4} END {print substr(g, 2), h}' \
                    | tr -d '(' >>"$work/$side.times"
            done
        done
        for col in 1 2; do
            engine=$([ $col = 1 ] && echo generic || echo generated)
            b=$(awk -v c=$col '{print $c}' "$work/before.times" | sort -g | sed -n 3p)
            a=$(awk -v c=$col '{print $c}' "$work/after.times" | sort -g | sed -n 3p)
            echo "| $scene | $engine | $b | $a | $(echo "$a $b" | awk '{printf "%.3f", $1 / $2}') |"
        done
    done
fi

if [ "$what" != callgrind ]; then
    echo
    echo "| xtask effects: path, effects | before (us per subinterval) | after | after / before |"
    echo "| --- | --- | --- | --- |"
    for round in 1 2 3; do
        for side in before after; do
            eval dir=\$$side
            "$dir/xtask" effects 2>/dev/null | awk -F'|' 'NR > 2 && NF > 4 {
                gsub(/^ +| +$/, "", $2); gsub(/^ +| +$/, "", $3); gsub(/ /, "", $4)
                print $2 ", " $3 "\t" $4 }' >"$work/$side.effects.$round"
        done
    done
    for side in before after; do
        # Per row, the median of the three rounds.
        paste "$work/$side.effects.1" "$work/$side.effects.2" "$work/$side.effects.3" |
            awk -F'\t' '{ a[1] = $2; a[2] = $4; a[3] = $6
                for (i = 1; i <= 3; i++) for (j = i + 1; j <= 3; j++)
                    if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }
                print $1 "\t" a[2] }' >"$work/$side.effects"
    done
    paste "$work/before.effects" "$work/after.effects" |
        awk -F'\t' '{printf "| %s | %s | %s | %.3f |\n", $1, $2, $4, $4 / $2}'
fi
