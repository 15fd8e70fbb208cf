//! What the C hosts' tests share: finding the library they were built with and building a
//! host from `tests/c/` against it and `include/chain.h` with the system's C compiler.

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
