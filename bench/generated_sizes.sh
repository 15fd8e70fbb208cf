#!/bin/sh
# Generated against generic kernels at N = 10, 50, 200 and M = 5, 8, 12 on example 1's
# motion (scenes/example1.toml with chain.links, solver.terms overridden and tolerance
# 1e-9): wall times side by side in one process (`xtask engines`, the two engines advanced
# in alternation one simulated second at a time, their series checked bitwise equal), then
# instructions of each engine's whole advance (the two instances of
# xtask::engines::advance_to, told apart by their callees) and of each kernel's solve
# under valgrind's callgrind, on a shorter run.
#
#   cargo build --release -p xtask && sh bench/generated_sizes.sh [wall|callgrind|both]
#
# Writes a Markdown table per part to stdout (docs/performance.md, "Generated kernels at
# every size").
set -eu
what=${1:-both}
xtask=target/release/xtask
scene=scenes/example1.toml
sizes="10 5 300 10
10 8 300 10
10 12 300 10
50 5 60 4
50 8 60 4
50 12 60 4
200 5 20 1
200 8 20 1
200 12 20 1"

if [ "$what" != callgrind ]; then
    echo "| N | M | simulated (s) | subintervals | generic (us per subinterval) | generated (us) | generated / generic | kernel alone: generic (us) | generated (us) | generated / generic |"
    echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    echo "$sizes" | while read -r n m wall cg; do
        out=$($xtask engines $scene --links "$n" --terms "$m" --tolerance 1e-9 --duration "$wall")
        steps=$(echo "$out" | sed -n 's/.* \([0-9]*\) subintervals each.*/\1/p')
        g=$(echo "$out" | sed -n 's/^generic: .*(\([0-9.]*\) us per subinterval).*/\1/p')
        f=$(echo "$out" | sed -n 's/^generated: .*(\([0-9.]*\) us per subinterval).*/\1/p')
        kg=$(echo "$out" | sed -n 's/^kernel only.*hand-written \([0-9.]*\) us.*/\1/p')
        kf=$(echo "$out" | sed -n 's/^kernel only.*generated \([0-9.]*\) us.*/\1/p')
        echo "| $n | $m | $wall | $steps | $g | $f | $(printf "%.3f" "$(echo "$f / $g" | bc -l)") | $kg | $kf | $(printf "%.3f" "$(echo "$kf / $kg" | bc -l)") |"
    done
fi

if [ "$what" != wall ]; then
    echo
    echo "| N | M | simulated (s) | advance: generic | generated | ratio | kernel solve: generic | generated | ratio |"
    echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    echo "$sizes" | while read -r n m wall cg; do
        file=$(mktemp)
        valgrind --tool=callgrind --demangle=no --callgrind-out-file="$file" \
            $xtask engines $scene --links "$n" --terms "$m" --tolerance 1e-9 --duration "$cg" --kernel-rounds 0 \
            >/dev/null 2>&1
        ann=$(callgrind_annotate --inclusive=yes "$file" 2>/dev/null)
        advances=$(echo "$ann" | grep '_ZN5xtask7engines10advance_to' | awk '{gsub(",","",$1); print $1}')
        a1=$(echo "$advances" | sed -n 1p)
        a2=$(echo "$advances" | sed -n 2p)
        generic_solve=$(echo "$ann" | grep 'GenericKernel$u20$as$u20$chain_core..kernel..Kernel$GT$5solve' | awk '{gsub(",","",$1); print $1}')
        generated_solve=$(echo "$ann" | grep "generated..n${n}_m${m}_weight..Kernel.*5solve" | awk '{gsub(",","",$1); print $1}')
        rm -f "$file"
        # The generic engine's advance is the instance that contains the generic kernel's
        # solve; the generated one's must then cost less than that solve alone.
        if [ "$a1" -ge "$generic_solve" ] && [ "$a2" -lt "$generic_solve" ]; then
            ga=$a1; fa=$a2
        elif [ "$a2" -ge "$generic_solve" ] && [ "$a1" -lt "$generic_solve" ]; then
            ga=$a2; fa=$a1
        else
            echo "N = $n, M = $m: cannot tell the two advances apart ($a1, $a2)" >&2
            exit 1
        fi
        m_of() { echo "scale=2; $1 / 1000000" | bc -l; }
        echo "| $n | $m | $cg | $(m_of "$ga") M | $(m_of "$fa") M | $(printf "%.3f" "$(echo "$fa / $ga" | bc -l)") | $(m_of "$generic_solve") M | $(m_of "$generated_solve") M | $(printf "%.3f" "$(echo "$generated_solve / $generic_solve" | bc -l)") |"
    done
fi
