//! MoorDyn v2 input files read into scenes (`chain_core::moordyn`): the sections,
//! attachments and options under the names MoorDyn's own parser accepts, the scene each
//! chain of lines becomes, and the refusals (the file's line number and the reason) of what
//! a planar chain of inextensible links cannot do.

use chain_core::moordyn::{PointKind, read_moordyn};
use chain_core::scene::parse_scene;

/// A file in the older spellings: LINE DICTIONARY, CONNECTION PROPERTIES, LINE PROPERTIES,
/// SOLVER OPTIONS; Anchor, Vessel, Connect; attachments written P1, C3; WtrDnsty, gravity.
const OLD_NAMES: &str = "\
MoorDyn input file, front matter
----------- LINE DICTIONARY -------------
Name  Diam  MassDen  EA   BA   EI  Cd   Ca   CdAx  CaAx
(-)   (m)   (kg/m)   (N)  (-)  (-) (-)  (-)  (-)   (-)
rope  0.1   50.0     1e8  -1   0   1.2  0.8  0.1   0
--------- CONNECTION PROPERTIES ---------
ID  Type     X     Y    Z     M     V    CdA  Ca
(-) (-)      (m)   (m)  (m)   (kg)  (m3) (-)  (-)
1   Anchor   0     0    -50   0     0    0    0
2   Connect  40    0    -30   200   0    0    0
3   Vessel   80    0    -5    0     0    0    0
--------- LINE PROPERTIES ---------------
ID  Type  A    B    L     N    Out
(-) (-)   (-)  (-)  (m)   (-)  (-)
1   rope  P1   2    50    8    -
2   rope  C3   2    45    6    -
--------- SOLVER OPTIONS ----------------
60       WtrDpth
1020     WtrDnsty
9.8      gravity
2e-10    tolerance
0.5      CFL
rk4      tScheme
---------------------------------------
";

#[test]
fn older_section_names_and_synonyms_read_as_moordyn_reads_them() {
    let system = read_moordyn(OLD_NAMES).expect("the file reads");
    assert_eq!(system.coupled_points, [3]);
    assert_eq!(system.chains.len(), 1);
    let chain = &system.chains[0];
    // Line 2 runs from the vessel to the joint: reversed along the chain from the anchor.
    let order: Vec<(usize, usize, bool)> = chain
        .parts
        .iter()
        .map(|p| (p.id, p.first_node, p.reversed))
        .collect();
    assert_eq!(order, [(1, 0, false), (2, 8, true)]);
    assert_eq!(chain.ends, [1, 3]);
    assert_eq!(chain.end_kinds, [PointKind::Fixed, PointKind::Coupled]);
    let f = &chain.scene;
    assert_eq!(f.segments.len(), 2);
    assert_eq!(f.segments[1].links, 6);
    assert_eq!(f.segments[1].length, 45.0);
    assert_eq!(f.segments[0].mass, Some(50.0));
    assert_eq!(
        f.segments[0].displacement,
        Some(std::f64::consts::PI * 0.1 * 0.1 / 4.0)
    );
    assert_eq!(f.segments[0].drag_tangential, Some(0.1));
    assert_eq!(f.points.len(), 1);
    assert_eq!(f.points[0].node, 9);
    assert_eq!(f.points[0].mass, Some(200.0));
    assert_eq!(f.seabed.as_ref().map(|s| s.height), Some(-60.0));
    assert_eq!(f.water.as_ref().and_then(|w| w.density), Some(1020.0));
    assert_eq!(f.chain.gravity, Some(9.8));
    assert_eq!(f.solver.tolerance, Some(2e-10));
    // The ignored options are listed in one warning.
    let ignored = system
        .warnings
        .iter()
        .find(|w| w.starts_with("ignored:"))
        .expect("a warning listing what is ignored");
    assert!(ignored.contains("cfl, tscheme"), "{ignored}");
    // The scene written parses, with the chain's total links and length.
    let scene = parse_scene(&chain.toml("old.dat")).expect("the imported scene is valid");
    assert_eq!(scene.model.chain.links, 14);
    assert_eq!(scene.model.chain.length, 95.0);
    assert_eq!(scene.model.coupled, Some(chain_core::model::Side::Right));
}

/// A valid one-line file whose `marker` line is replaced by `with`.
fn edited(marker: &str, with: &str) -> String {
    let base = "\
---------------------- LINE TYPES ----------------------
TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx
(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)
chain 0.1 80.0 1e9 -1 0 1.2 1.0 0.2 0.0
---------------------- POINTS ---------------------------
ID Attachment X Y Z Mass Volume CdA Ca
(#) (word/ID) (m) (m) (m) (kg) (m^3) (m^2) (-)
1 Fixed -300 0 -100 0 0 0 0
2 Coupled 0 0 -10 0 0 0 0
---------------------- LINES ----------------------------
ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs
(#) (name) (ID) (ID) (m) (-) (-)
1 chain 1 2 330 20 -
---------------------- OPTIONS --------------------------
100 WtrDpth
---------------------------------------------------------
";
    assert!(base.contains(marker), "{marker}");
    base.replacen(marker, with, 1)
}

#[test]
fn what_a_planar_inextensible_chain_cannot_do_is_refused_with_its_line() {
    // The base file reads.
    let ok = read_moordyn(&edited("100 WtrDpth", "100 WtrDpth")).expect("the base file");
    assert_eq!(ok.chains.len(), 1);
    let cases: &[(&str, &str, usize, &str)] = &[
        ("0 1.2 1.0", "5e3 1.2 1.0", 4, "EI = 5e3"),
        ("0.2 0.0\n", "0.2 0.0 0.8\n", 4, "Cl > 0"),
        (
            "2 Coupled 0 0 -10",
            "2 Body1 0 0 -10",
            9,
            "bodies are not simulated",
        ),
        (
            "2 Coupled 0 0 -10",
            "2 Floating 0 0 -10",
            9,
            "unrecognised attachment 'Floating'",
        ),
        (
            "1 chain 1 2 330",
            "1 chain 1 R1A 330",
            13,
            "rods are not simulated",
        ),
        (
            "1 chain 1 2 330",
            "1 cable 1 2 330",
            13,
            "unrecognised line type 'cable'",
        ),
        (
            "1 chain 1 2 330",
            "1 chain 1 7 330",
            13,
            "not a point of the file",
        ),
        (
            "1 chain 1 2 330 20",
            "1 chain 1 2 -5 20",
            13,
            "UnstrLen must be positive",
        ),
        ("330 20 -", "330 twenty -", 13, "NumSegs"),
        ("2 Coupled 0 0 -10", "3 Coupled 0 0 -10", 9, "sequential"),
        (
            "1 Fixed -300 0 -100 0 0 0 0",
            "1 Fixed -300 0 -100 0 0",
            8,
            "9 fields",
        ),
        (
            "chain 0.1 80.0",
            "chain 0.1 heavy",
            4,
            "Mass/m must be a number, got 'heavy'",
        ),
        ("100 WtrDpth", "1 Currents", 15, "water kinematics"),
        ("100 WtrDpth", "0.3 FrictionCoefficient", 15, "friction"),
        ("100 WtrDpth", "bathy.txt SeafloorFile", 15, "bathymetry"),
    ];
    for (marker, with, line, reason) in cases {
        let text = edited(marker, with);
        match read_moordyn(&text) {
            Ok(_) => panic!("accepted with '{with}'"),
            Err(e) => {
                assert_eq!(e.line, Some(*line), "'{with}': {e}");
                assert!(e.message.contains(reason), "'{with}': {e}");
                assert!(e.to_string().starts_with(&format!("line {line}: ")));
            }
        }
    }
}

#[test]
fn a_branching_point_and_a_doubly_coupled_chain_are_refused() {
    // Three lines meet at a free point (a bridle): a planar chain cannot branch.
    let bridle = edited(
        "1 chain 1 2 330 20 -",
        "1 chain 1 3 150 10 -\n2 chain 3 2 150 10 -\n3 chain 3 4 50 5 -",
    )
    .replacen(
        "2 Coupled 0 0 -10 0 0 0 0",
        "2 Coupled 0 0 -10 0 0 0 0\n3 Free -150 0 -60 0 0 0 0\n4 Fixed -150 0 -100 0 0 0 0",
        1,
    );
    let e = read_moordyn(&bridle).expect_err("a branching point");
    assert_eq!(e.line, Some(10), "{e}");
    assert!(e.message.contains("joins 3 lines"), "{e}");
    // Both ends coupled.
    let both = edited("1 Fixed -300 0 -100", "1 Coupled -300 0 -100");
    let e = read_moordyn(&both).expect_err("two coupled ends");
    assert!(e.message.contains("coupled at both ends"), "{e}");
    // Not a MoorDyn file at all.
    let e = read_moordyn("[chain]\nlinks = 3\n").expect_err("a TOML scene");
    assert!(e.message.contains("LINE TYPES"), "{e}");
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    /// Words a mutated file is made of: numbers of every kind, attachments, section names.
    const WORDS: &[&str] = &[
        "0",
        "1",
        "2",
        "3",
        "-1",
        "1e9",
        "nan",
        "inf",
        "-0",
        "1e400",
        "0.5",
        "Fixed",
        "Vessel",
        "Free",
        "Body1",
        "R1A",
        "P2",
        "C9",
        "chain",
        "wire",
        "---",
        "LINES",
        "POINTS",
        "LINE TYPES",
        "OPTIONS",
        "WtrDpth",
        "tolerance",
        "#",
        "|",
        "é",
        "",
    ];

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// Random edits of a valid file (lines dropped, duplicated, words replaced) are read
        /// or refused with a message, never a panic; what is read gives scenes that parse
        /// or are refused with a message.
        #[test]
        fn mutated_files_are_read_or_refused(
            edits in proptest::collection::vec((0usize..40, 0usize..12, 0usize..WORDS.len(), 0u8..4), 1..8)
        ) {
            let base = OLD_NAMES;
            let mut lines: Vec<String> = base.lines().map(String::from).collect();
            for (row, col, word, kind) in edits {
                let row = row % lines.len();
                match kind {
                    0 => { lines.remove(row); if lines.is_empty() { lines.push(String::new()); } }
                    1 => { let l = lines[row].clone(); lines.insert(row, l); }
                    _ => {
                        let mut words: Vec<String> = lines[row].split_whitespace().map(String::from).collect();
                        if words.is_empty() { words.push(String::new()); }
                        let c = col % words.len();
                        words[c] = WORDS[word].to_string();
                        lines[row] = words.join(" ");
                    }
                }
            }
            let text = lines.join("\n");
            match read_moordyn(&text) {
                Ok(system) => {
                    for chain in &system.chains {
                        match parse_scene(&chain.toml("fuzz")) {
                            Ok(_) => {}
                            Err(e) => prop_assert!(!e.to_string().is_empty()),
                        }
                    }
                }
                Err(e) => prop_assert!(!e.message.is_empty()),
            }
        }
    }
}
