//! Snapshots of generated kernels for small specs: a change to the generator shows up as a
//! readable diff (`cargo insta review`). With CI set, insta refuses to write new or changed
//! snapshots, so a stale snapshot fails the run; `no_unreferenced_snapshots` fails on a
//! snapshot file no test produces.

use chain_codegen::{EffectSet, Spec, kernel_file};

const SPECS: &[(&str, usize, usize, EffectSet)] = &[
    (
        "n3_m2_weight",
        3,
        2,
        EffectSet {
            weight: true,
            ..NONE
        },
    ),
    (
        "n2_m2_weight_loads",
        2,
        2,
        EffectSet {
            weight: true,
            loads: true,
            ..NONE
        },
    ),
    // An effect set: only its effects' terms appear (points and drag here, and a free
    // right end; no added mass, no distributed loads).
    (
        "n2_m1_weight_segments_points_free_right_buoyancy_drag",
        2,
        1,
        EffectSet {
            weight: true,
            segments: true,
            points: true,
            free_right: true,
            buoyancy: true,
            drag: true,
            ..NONE
        },
    ),
    // A seabed: the resting nodes' reaction columns, the bed reactions and link tensions
    // of each order, and the impact's solve (`chain_core::jump::JumpKernel`).
    (
        "n2_m1_weight_segments_seabed",
        2,
        1,
        EffectSet {
            weight: true,
            segments: true,
            seabed: true,
            ..NONE
        },
    ),
];

/// Kernels in space (`Kernel<3>`, `chain_core::space::SpaceKernel`'s arithmetic): the
/// seed's weight at N = 3 (the interior nodes' loop appears once, as in a kernel of any
/// size), and weight with distributed loads at N = 2 (no loop: the first and last nodes).
const SPACE_SPECS: &[(&str, usize, usize, EffectSet)] = &[
    (
        "space_n3_m2_weight",
        3,
        2,
        EffectSet {
            weight: true,
            ..NONE
        },
    ),
    (
        "space_n2_m2_weight_loads",
        2,
        2,
        EffectSet {
            weight: true,
            loads: true,
            ..NONE
        },
    ),
];

/// No effect at all.
const NONE: EffectSet = EffectSet {
    weight: false,
    loads: false,
    segments: false,
    points: false,
    free_left: false,
    free_right: false,
    buoyancy: false,
    added_mass: false,
    drag: false,
    seabed: false,
};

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
fn kernels_in_space() {
    for &(name, links, terms, effects) in SPACE_SPECS {
        let spec = Spec::in_space(links, terms, effects).unwrap();
        assert_eq!(spec.module_name(), name);
        let command = format!(
            "cargo xtask gen --links {links} --terms {terms} --effects {} --dims 3",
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
        .chain(SPACE_SPECS)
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
    let e = EffectSet {
        weight: true,
        ..EffectSet::default()
    };
    assert_eq!(
        Spec::new(1, 5, e).unwrap_err().to_string(),
        "links must be in 2..=200, got 1"
    );
    assert_eq!(
        Spec::new(10, 0, e).unwrap_err().to_string(),
        "terms must be in 1..=32, got 0"
    );
    let mut effects = EffectSet::default();
    assert!(!effects.set("wind"));
    assert!(effects.set("drag"));
    // Drag needs water; two free ends are refused.
    assert!(Spec::new(4, 3, effects).is_err());
    let mut two = EffectSet::default();
    two.set("free_left");
    two.set("free_right");
    assert!(Spec::new(4, 3, two).is_err());
    // A seabed with a free end is the effects kernel's.
    let mut bed = EffectSet::default();
    bed.set("seabed");
    bed.set("free_left");
    assert!(Spec::new(4, 3, bed).is_err());
    // In space: two or three coordinates per node, and the seed's effects only.
    assert_eq!(
        Spec::with_dims(4, 3, e, 4).unwrap_err().to_string(),
        "dims must be 2 (the plane) or 3 (space), got 4"
    );
    let mut drag = e;
    drag.set("buoyancy");
    drag.set("drag");
    assert!(Spec::in_space(4, 3, drag).is_err());
    assert!(Spec::in_space(4, 3, e).is_ok());
    assert_eq!(
        Spec::in_space(1, 3, e).unwrap_err().to_string(),
        "links must be in 2..=200, got 1"
    );
}

/// A kernel for an effect set contains the code of those effects and of no other: each
/// effect's characteristic call or term appears in the source exactly when it is on.
#[test]
fn effect_kernels_contain_only_their_effects() {
    let markers: [(&str, &str); 6] = [
        ("loads", "moment += q["),
        ("points", "node_load"),
        ("buoyancy", "self.uplift[l]"),
        ("added_mass", "normal_tensor"),
        ("drag", "drag_order"),
        ("seabed", "contact_columns"),
    ];
    for (on, _) in markers {
        let mut effects = EffectSet::default();
        effects.set("weight");
        effects.set(on);
        if on == "drag" {
            effects.set("buoyancy");
        }
        if on == "loads" {
            // Loads alone are a seed kernel; with a free end, an effects kernel.
            effects.set("free_right");
        }
        let spec = Spec::new(3, 2, effects).unwrap();
        let source = kernel_file(&spec, "test");
        for (name, marker) in markers {
            let expected = name == on || (on == "drag" && name == "buoyancy");
            assert_eq!(
                source.contains(marker),
                expected,
                "kernel {}: {marker:?} present = {}",
                spec.module_name(),
                source.contains(marker)
            );
        }
    }
}

/// The source grows with M, not with N: with the seed's weight and with every effect, a
/// kernel file has the same number of lines at N = 10, 50 and 200 for M = 5, 8, 12 and 32
/// (only the sizes' literals differ; a seabed kernel's too), and stays under 5 000 lines for M up to 12 (the
/// sizes measured in docs/performance.md). Bound: 5 000 lines, the bound the kernels are
/// held to so that one compiles in seconds.
#[test]
fn source_does_not_grow_with_the_chain() {
    let weight = EffectSet {
        weight: true,
        ..NONE
    };
    let every = EffectSet {
        weight: true,
        loads: true,
        segments: true,
        points: true,
        free_right: true,
        buoyancy: true,
        added_mass: true,
        drag: true,
        ..NONE
    };
    // And every effect a seabed kernel can have (no free end with a seabed).
    let bed = EffectSet {
        free_right: false,
        seabed: true,
        ..every
    };
    for effects in [weight, every, bed] {
        for terms in [5, 8, 12, 32] {
            let lines: Vec<usize> = [10, 50, 200]
                .iter()
                .map(|&links| {
                    let spec = Spec::new(links, terms, effects).unwrap();
                    kernel_file(&spec, "test").lines().count()
                })
                .collect();
            assert!(
                lines.iter().all(|&l| l == lines[0]),
                "M = {terms}, {}: lines at N = 10, 50, 200: {lines:?}",
                effects.names().join(",")
            );
            if terms <= 12 {
                assert!(lines[0] < 5000, "M = {terms}: {} lines", lines[0]);
            }
        }
    }
}

/// The source of a kernel in space grows with M, not with N: with the weight, and with the
/// weight and distributed loads, the file has the same number of lines, and the same text
/// but for the sizes' literals (compared with every number replaced by one digit), at
/// N = 10, 50 and 200 for M = 5, 12 and 32; and it stays under 6 000 lines for M up to 12.
/// Bound: 6 000 lines, the plane's 5 000 with room for the third coordinate (4 806 lines at
/// M = 12 with the weight, 5 161 with loads; the shipped N = 50, M = 12 kernel compiles in
/// 2.4 s, docs/performance.md, "Generated kernels in space").
#[test]
fn source_in_space_does_not_grow_with_the_chain() {
    let weight = EffectSet {
        weight: true,
        ..NONE
    };
    let loads = EffectSet {
        loads: true,
        ..weight
    };
    for effects in [weight, loads] {
        for terms in [5, 12, 32] {
            let files: Vec<String> = [10, 50, 200]
                .iter()
                .map(|&links| kernel_file(&Spec::in_space(links, terms, effects).unwrap(), "test"))
                .collect();
            let lines: Vec<usize> = files.iter().map(|f| f.lines().count()).collect();
            let shapes: Vec<String> = files.iter().map(|f| without_numbers(f)).collect();
            assert!(
                lines.iter().all(|&l| l == lines[0]),
                "M = {terms}, {}: lines at N = 10, 50, 200: {lines:?}",
                effects.names().join(",")
            );
            assert!(
                shapes.iter().all(|s| *s == shapes[0]),
                "M = {terms}: the sources differ by more than their sizes' literals"
            );
            if terms <= 12 {
                assert!(lines[0] < 6000, "M = {terms}: {} lines", lines[0]);
            }
        }
    }
}

/// `text` with every run of digits replaced by one `0`.
fn without_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_number = false;
    for c in text.chars() {
        if c.is_ascii_digit() {
            if !in_number {
                out.push('0');
            }
            in_number = true;
        } else {
            out.push(c);
            in_number = false;
        }
    }
    out
}
