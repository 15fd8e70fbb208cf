//! The generated crate is `#![no_std]`, and what it links for normal builds carries no
//! `std` feature: chain_core without its `std` feature (kernel trait, block elimination,
//! fixed-size driver) and thiserror without `std`. Checked on cargo's resolved dependency
//! graph for this package alone, as an embedded user would build it.

use std::process::Command;

#[test]
fn builds_without_std() {
    let lib = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/src/lib.rs")).unwrap();
    assert!(
        lib.contains("#![no_std]"),
        "generated/src/lib.rs must be #![no_std]"
    );
    let out = Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "-p",
            "generated",
            "-e",
            "normal,features",
            "--prefix",
            "none",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tree = String::from_utf8(out.stdout).unwrap();
    assert!(tree.contains("chain_core v"), "{tree}");
    for forbidden in [
        "chain_core feature \"std\"",
        "chain_core feature \"default\"",
        "thiserror feature \"std\"",
        "serde",
        "toml",
    ] {
        assert!(
            !tree.contains(forbidden),
            "the no_std build pulls in {forbidden}:\n{tree}"
        );
    }
}
