//! Snapshots of generated kernels for small specs: a change to the generator shows up as a
//! readable diff (`cargo insta review`). With CI set, insta refuses to write new or changed
//! snapshots, so a stale snapshot fails the run; `no_unreferenced_snapshots` fails on a
//! snapshot file no test produces.

use chain_codegen::{Effects, Spec, kernel_file};

const SPECS: &[(&str, usize, usize, Effects)] = &[
    (
        "n3_m2_weight",
        3,
        2,
        Effects {
            weight: true,
            loads: false,
        },
    ),
    (
        "n2_m2_weight_loads",
        2,
        2,
        Effects {
            weight: true,
            loads: true,
        },
    ),
];

#[test]
fn kernels() {
    for &(name, links, terms, effects) in SPECS {
        let spec = Spec::new(links, terms, effects).unwrap();
        assert_eq!(spec.module_name(), name);
        let command = format!(
            "cargo xtask gen --links {links} --terms {terms} --effects {}",
            effects.names().join(",")
        );
        insta::assert_snapshot!(name, kernel_file(&spec, &command));
    }
}

#[test]
fn no_unreferenced_snapshots() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    let mut found: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".snap"))
        .collect();
    found.sort();
    let mut expected: Vec<String> = SPECS
        .iter()
        .map(|s| format!("snapshots__{}.snap", s.0))
        .collect();
    expected.sort();
    assert_eq!(
        found,
        expected,
        "snapshot files in {} differ from the specs snapshotted",
        dir.display()
    );
}

/// The generator refuses specs outside its range with messages naming the bound.
#[test]
fn invalid_specs_are_refused() {
    let e = Effects {
        weight: true,
        loads: false,
    };
    assert_eq!(
        Spec::new(1, 5, e).unwrap_err().to_string(),
        "links must be in 2..=200, got 1"
    );
    assert_eq!(
        Spec::new(10, 0, e).unwrap_err().to_string(),
        "terms must be in 1..=32, got 0"
    );
    let mut effects = Effects::default();
    assert!(!effects.set("drag"));
}
