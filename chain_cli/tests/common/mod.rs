//! What the `chain` binary's end-to-end tests share: the binary, the repository, and a
//! fresh directory per test.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `chain` binary cargo built for these tests.
pub fn chain() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chain"))
}

/// The repository's root (the scenes are in `scenes/`).
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A fresh, empty directory under the target directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
