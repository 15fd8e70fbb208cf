#!/bin/sh
# Every shipped scene's outputs from two builds of the `chain` command, compared byte for
# byte: what a change that must not alter a number (a refactoring) is checked with.
#
#   sh bench/same_outputs.sh BEFORE_CHAIN AFTER_CHAIN [WORK_DIR]
#
# BEFORE_CHAIN and AFTER_CHAIN are two `chain` binaries (say, a release build of the
# commit before and of the one after). Each runs every scene in scenes/ (and the scenes
# that `chain import-moordyn` writes for scenes/moordyn/*.dat) with each engine that
# applies (auto, and generic) into WORK_DIR/{before,after}/...; every CSV and SVG file is
# then compared with cmp. summary.json and report.html are not compared: they carry the
# run's wall time. Prints one line per differing or missing file and exits non-zero on
# any; prints the number of files compared otherwise.
set -eu
before=$1
after=$2
work=${3:-target/same_outputs}
rm -rf "$work"
mkdir -p "$work/before" "$work/after" "$work/scenes"

for dat in scenes/moordyn/*.dat; do
    name=$(basename "$dat" .dat)
    "$after" import-moordyn "$dat" --out "$work/scenes/$name" >/dev/null
done

scenes=$(ls scenes/*.toml; find "$work/scenes" -name '*.toml' | sort)
for side in before after; do
    eval bin=\$$side
    for scene in $scenes; do
        name=$(echo "$scene" | sed "s|^$work/||" | tr '/' '_' | sed 's/\.toml$//')
        for engine in auto generic; do
            "$bin" run "$scene" --out "$work/$side/$name.$engine" --engine "$engine" \
                --no-report >/dev/null 2>&1 || echo "$side: $scene ($engine) failed" \
                >"$work/$side/$name.$engine.failed"
        done
    done
done

status=0
compared=0
for f in $(cd "$work/before" && find . -type f \( -name '*.csv' -o -name '*.svg' -o -name '*.failed' \) | sort); do
    if [ ! -f "$work/after/$f" ]; then
        echo "missing after: $f"
        status=1
    elif ! cmp -s "$work/before/$f" "$work/after/$f"; then
        echo "differs: $f"
        status=1
    fi
    compared=$((compared + 1))
done
for f in $(cd "$work/after" && find . -type f \( -name '*.csv' -o -name '*.svg' -o -name '*.failed' \) | sort); do
    [ -f "$work/before/$f" ] || { echo "new after: $f"; status=1; }
done
[ "$compared" -gt 0 ] || { echo "no files compared"; exit 1; }
[ "$status" -eq 0 ] && echo "same outputs: $compared files byte-identical"
exit $status
