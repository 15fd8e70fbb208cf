//! What the C ABI's tests share: example 1's chain with its right end coupled, finding the
//! library they were built with, building a host from `tests/c/` against it and
//! `include/chain.h` with the system's C compiler, and reading what a host prints.
#![allow(dead_code)] // each test binary uses its part

use std::path::{Path, PathBuf};
use std::process::Command;

/// The folder holding the library this test was built with (target/<profile>/deps).
pub fn library_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's path");
    let deps = exe.parent().expect("deps").to_path_buf();
    for dir in [deps.clone(), deps.parent().expect("profile").to_path_buf()] {
        if dir.join("libchain_capi.so").exists() {
            return dir;
        }
    }
    panic!("libchain_capi.so not found beside {}", exe.display());
}

/// A command running the host at `host` on the library this test was built with: cargo's
/// LD_LIBRARY_PATH puts target/<profile> first, where another build's library may be, and
/// LD_LIBRARY_PATH goes before the host's run path.
pub fn host_command(host: &Path) -> Command {
    let mut cmd = Command::new(host);
    cmd.env("LD_LIBRARY_PATH", library_dir());
    cmd
}

/// Builds `tests/c/<name>.c` into `out/<name>` (warnings are errors) and returns its path.
pub fn build_host(name: &str, out: &Path) -> PathBuf {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let lib = library_dir();
    let host = out.join(name);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Command::new(&cc)
        .arg("-std=c99")
        .arg("-Wall")
        .arg("-Werror")
        .arg(crate_dir.join(format!("tests/c/{name}.c")))
        .arg("-I")
        .arg(crate_dir.join("../include"))
        .arg("-L")
        .arg(&lib)
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-lchain_capi")
        .arg("-lm")
        .arg("-o")
        .arg(&host)
        .output()
        .unwrap_or_else(|e| panic!("{cc}: {e}"));
    assert!(
        built.status.success(),
        "{name}.c does not build:\n{}",
        String::from_utf8_lossy(&built.stderr)
    );
    host
}

/// Example 1's chain (47 m, 50 N/m, g = 9.81 m/s^2; left end at the origin) in `links`
/// links with its right end coupled at (30, 20) m, tolerance-driven steps of `tolerance`
/// with `terms` orders (None: the tolerance's default).
pub fn coupled_example1(links: usize, terms: Option<usize>, tolerance: f64) -> String {
    let terms = terms.map_or(String::new(), |m| format!("terms = {m}\n"));
    format!(
        "[chain]\nlinks = {links}\nlength = 47.0\nweight = 50.0\ngravity = 9.81\n\
         [left]\nx = \"0\"\ny = \"0\"\n\
         [right]\nx = \"30\"\ny = \"20\"\ncoupled = true\n\
         [solver]\n{terms}tolerance = {tolerance:e}\n\
         [output]\nduration = 1.0\ninterval = 0.1\n"
    )
}

/// The rows a host printed after `tag`: t and three numbers each.
pub fn rows(stdout: &str, tag: &str) -> Vec<[f64; 4]> {
    stdout
        .lines()
        .filter_map(|l| l.strip_prefix(tag))
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|w| w.parse().expect("a number"))
                .collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}
