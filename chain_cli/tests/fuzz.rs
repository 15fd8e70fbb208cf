//! Input robustness: random and mutated scene files go through parsing, validation, the
//! initial state and a short run of the `chain run` path (files, plots, summary). Whatever
//! the input, no panic: either a one-line error naming a key or a time, or a valid run.
//! Bounded in CI: a fixed seed and 400 cases of at most 0.02 s of simulated time.

use std::path::Path;

use chain_cli::{Engine, RunArgs, run};
use proptest::prelude::*;

const EXAMPLE1: &str = include_str!("../../scenes/example1.toml");
/// Example 1 in space, its right end swaying across its plane.
const IN_SPACE: &str = include_str!("../../scenes/example1_space.toml");

/// Lines that may be added to a scene in space: its own keys, the plane's, and effects
/// it refuses.
const EXTRA_SPACE: &[&str] = &[
    "z = \"0\"",
    "z = \"40\"",
    "z = \"1/t\"",
    "y = \"0\"",
    "[[loads]]",
    "fx = \"sin(t)\"",
    "fy = \"1e6\"",
    "fz = \"-50\"",
    "q = \"1\"",
    "p = \"1\"",
    "[initial]",
    "shape = \"explicit\"",
    "x = [0, 1]",
    "z = [0, 1]",
    "vz = [0, 0]",
    "free = true",
    "coupled = true",
    "[seabed]",
    "height = -5",
    "[water]",
    "tolerance = 1e-6",
    "step = 0.01",
];
/// Scenes with effects: a free end in a current; segments, a body, water, drag.
const WITH_EFFECTS: [&str; 2] = [
    include_str!("../../scenes/hanging_current.toml"),
    include_str!("../../scenes/mooring_segments.toml"),
];

/// Values to put in place of a key's value: wrong types, extremes, bad expressions.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "1e308",
    "-1e308",
    "1e-308",
    "nan",
    "inf",
    "-inf",
    "3.5",
    "1000000",
    "true",
    "\"\"",
    "\"x\"",
    "\"t\"",
    "\"1/0\"",
    "\"1/t\"",
    "\"ln(t)\"",
    "\"sqrt(t - 1)\"",
    "\"t^1000\"",
    "\"exp(800*t)\"",
    "\"sin(1e9*t)\"",
    "\"tan(t + pi/2)\"",
    "\"((((t\"",
    "\"30 + 5*cos(0.5*t\"",
    "\"1e400\"",
    "\"-\"",
    "[]",
    "[1, 2]",
    "[\"a\"]",
    "{}",
    "\"explicit\"",
    "\"catenary\"",
    "1e-15",
    "1e-16",
];

/// Lines that may be added anywhere.
const EXTRA: &[&str] = &[
    "tolerance = 1e-9",
    "max_step = 0.01",
    "projection = false",
    "[[loads]]",
    "q = \"sin(t)\"",
    "p = \"1e6\"",
    "links = [0]",
    "x = [0, 1]",
    "[initial]",
    "shape = \"explicit\"",
    "node = 0",
    "[solver]",
    "weight = 50",
    "mass = 0",
    "gravity = -9.81",
    "= 3",
    "[chain",
    "\u{0}",
    "[water]",
    "[drag]",
    "[added_mass]",
    "[current]",
    "x = \"y\"",
    "x = \"1/y\"",
    "free = true",
    "[[points]]",
    "node = 1",
    "volume = 1e9",
    "[[segments]]",
    "diameter = 0",
    "displacement = 1e9",
    "coefficient = -1",
];

#[derive(Clone, Debug)]
enum Edit {
    /// Replace the value of line i (if it has one) by VALUES[v].
    Value(usize, usize),
    /// Delete line i.
    Delete(usize),
    /// Insert EXTRA[e] before line i.
    Insert(usize, usize),
    /// Replace byte i of the text by b.
    Byte(usize, u8),
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for e in edits {
        let n = lines.len().max(1);
        match *e {
            Edit::Value(i, v) => {
                let line = &mut lines[i % n];
                if let Some(eq) = line.find('=') {
                    let key = line[..eq].to_string();
                    *line = format!("{key}= {}", VALUES[v % VALUES.len()]);
                }
            }
            Edit::Delete(i) => {
                if !lines.is_empty() {
                    lines.remove(i % n);
                }
            }
            Edit::Insert(i, x) => lines.insert(i % n, EXTRA[x % EXTRA.len()].to_string()),
            Edit::Byte(i, b) => {
                let mut bytes = lines.join("\n").into_bytes();
                if !bytes.is_empty() {
                    let k = i % bytes.len();
                    bytes[k] = b;
                }
                lines = String::from_utf8_lossy(&bytes)
                    .lines()
                    .map(str::to_string)
                    .collect();
            }
        }
    }
    lines.join("\n") + "\n"
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (0..64usize, 0..64usize).prop_map(|(i, v)| Edit::Value(i, v)),
        2 => (0..64usize).prop_map(Edit::Delete),
        2 => (0..64usize, 0..48usize).prop_map(|(i, x)| Edit::Insert(i, x)),
        1 => (0..2048usize, any::<u8>()).prop_map(|(i, b)| Edit::Byte(i, b)),
    ]
}

/// The edits of a scene in space before the lines of [`EXTRA_SPACE`] go in.
fn space_edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (0..64usize, 0..64usize).prop_map(|(i, v)| Edit::Value(i, v)),
        2 => (0..64usize).prop_map(Edit::Delete),
        1 => (0..2048usize, any::<u8>()).prop_map(|(i, b)| Edit::Byte(i, b)),
    ]
}

/// Whether the run's nodes.csv and forces.csv in `out` hold a number that is not finite.
fn writes_non_finite(out: &Path) -> bool {
    ["nodes.csv", "forces.csv"].iter().any(|f| {
        let rows = chain_cli::read_output(&out.join(f))
            .unwrap()
            .map(|(_, r)| r);
        rows.unwrap_or_default()
            .iter()
            .flatten()
            .any(|v| v.parse::<f64>().is_ok_and(|x| !x.is_finite()) || v == "NaN")
    })
}

/// Runs one scene text; returns Ok(completed) or the error text.
fn attempt(dir: &Path, case: usize, text: &str) -> Result<bool, String> {
    let scene = dir.join(format!("scene{case}.toml"));
    std::fs::write(&scene, text).unwrap();
    // Keep the run short whatever the scene says (a fixed step of 1e-12 s over the
    // scene's duration is a valid, merely endless, request).
    let parsed = match chain_cli::load_scene(&scene) {
        Ok(s) => s,
        Err(e) => return Err(e.to_string()),
    };
    if let chain_core::stepper::Stepping::Fixed { step } = parsed.solver.stepping
        && 0.02 / step > 2e4
    {
        return Ok(false);
    }
    let args = RunArgs {
        scene,
        out: dir.join(format!("out{case}")),
        duration: Some(0.02),
        progress: false,
        engine: Engine::Auto,
        report: false,
    };
    match run(&args) {
        Ok(outcome) => match outcome.error {
            None => Ok(true),
            Some(e) => Err(e),
        },
        Err(e) => Err(e.to_string()),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 400,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261214),
        ..ProptestConfig::default()
    })]
    #[test]
    fn mutated_scenes_never_panic(edits in proptest::collection::vec(edit(), 1..4)) {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz");
        std::fs::create_dir_all(&dir).unwrap();
        let text = apply(EXAMPLE1, &edits);
        match attempt(&dir, 0, &text) {
            Ok(_) => {}
            Err(e) => {
                prop_assert!(!e.is_empty(), "empty error for\n{text}");
                prop_assert!(!e.contains('\n'), "error of more than one line: {e:?}\nfor\n{text}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 300,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261215),
        ..ProptestConfig::default()
    })]
    /// The same for scenes with effects (free ends, water, drag, currents, bodies,
    /// segments), with effect keys among the lines inserted.
    #[test]
    fn mutated_effect_scenes_never_panic(
        base in 0..2usize,
        edits in proptest::collection::vec(edit(), 1..4),
    ) {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz_effects");
        std::fs::create_dir_all(&dir).unwrap();
        let text = apply(WITH_EFFECTS[base], &edits);
        match attempt(&dir, 0, &text) {
            Ok(_) => {}
            Err(e) => {
                prop_assert!(!e.is_empty(), "empty error for\n{text}");
                prop_assert!(!e.contains('\n'), "error of more than one line: {e:?}\nfor\n{text}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 300,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261222),
        ..ProptestConfig::default()
    })]
    /// The same for scenes in space, with the keys of space and of the plane, and effects
    /// not yet solved in space, among the lines inserted: a one-line error, or a run
    /// whose nodes and forces are all finite (a run that cannot go on stops with an
    /// error, it does not write a NaN).
    #[test]
    fn mutated_scenes_in_space_never_panic(
        edits in proptest::collection::vec(space_edit(), 1..3),
        inserts in proptest::collection::vec((0..64usize, 0..64usize), 0..2),
    ) {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz_space");
        std::fs::create_dir_all(&dir).unwrap();
        let mut lines: Vec<String> = apply(IN_SPACE, &edits).lines().map(str::to_string).collect();
        for (i, x) in inserts {
            let at = i % (lines.len() + 1);
            lines.insert(at, EXTRA_SPACE[x % EXTRA_SPACE.len()].to_string());
        }
        let text = lines.join("\n") + "\n";
        match attempt(&dir, 0, &text) {
            Ok(completed) => {
                prop_assert!(
                    !completed || !writes_non_finite(&dir.join("out0")),
                    "a completed run wrote a number that is not finite for\n{text}"
                );
            }
            Err(e) => {
                prop_assert!(!e.is_empty(), "empty error for\n{text}");
                prop_assert!(!e.contains('\n'), "error of more than one line: {e:?}\nfor\n{text}");
            }
        }
    }
}
