#!/bin/sh
# How long one generated kernel takes to compile in release: a scratch crate under
# target/kernel_build holding one kernel, either a checked-in file of generated/src or
# the same kernel expanded by chain_solver!, built with cargo's release profile after its
# dependencies (chain_core, chain_macros) are built once; the time of each build is that of
# rustc on the one crate (and cargo's check that nothing else changed).
#
#   sh bench/kernel_build_time.sh            # every kernel of generated/kernels.txt
#
# Prints a Markdown table: kernel, source lines, seconds for the file, for the macro.
set -eu
root=$(pwd)
dir=$root/target/kernel_build
mkdir -p "$dir/src"
cat >"$dir/Cargo.toml" <<EOF
[package]
name = "kernel_build"
version = "0.0.0"
edition = "2024"
publish = false

[dependencies]
chain_core = { path = "$root/chain_core", default-features = false }
chain_macros = { path = "$root/chain_macros" }

[workspace]
EOF
echo 'pub fn nothing() {}' >"$dir/src/lib.rs"
(cd "$dir" && cargo build --release --quiet)

seconds() {
    start=$(date +%s.%N)
    (cd "$dir" && cargo build --release --quiet)
    end=$(date +%s.%N)
    printf "%.1f" "$(echo "$end - $start" | bc -l)"
}

echo "| kernel | lines | rustc, checked-in file (s) | rustc, chain_solver! (s) |"
echo "| --- | --- | --- | --- |"
grep -v '^#' generated/kernels.txt | while read -r n m effects dims; do
    # A fourth field `dims=3` marks a kernel in space (module space_n..., macro dims = 3).
    prefix="" macro_dims=""
    if [ "${dims:-}" = "dims=3" ]; then
        prefix="space_" macro_dims=", dims = 3"
    fi
    name="${prefix}n${n}_m${m}_$(echo "$effects" | tr ',' '_')"
    file=$root/generated/src/$name.rs
    printf '#![no_std]\n#[path = "%s"]\npub mod kernel;\n' "$file" >"$dir/src/lib.rs"
    t_file=$(seconds)
    printf '#![no_std]\nchain_macros::chain_solver!(links = %s, terms = %s, effects = [%s]%s);\n' \
        "$n" "$m" "$effects" "$macro_dims" >"$dir/src/lib.rs"
    t_macro=$(seconds)
    echo "| $name | $(wc -l <"$file") | $t_file | $t_macro |"
done
