//! The solver against the independent reference integrator (node coordinates, consistent
//! mass matrix, multipliers, RK4 at a small fixed step; `chain_tests::reference`).
//!
//! Bounds: positions to 1e-8 m and end forces to 1e-6 of the run's largest end force with
//! tight settings; with the seed's own settings on its examples, 1e-8 m and 1e-7. The
//! reference at h = 5e-4 s agrees with itself at h/2 to 2e-12 m and 4e-13 relative in the
//! end forces on example 1 (its self-tests), far below these bounds.
//!
//! With `solver.tolerance = 1e-10` (T chosen per subinterval, M from the tolerance) every
//! scene here agrees with the reference to 1e-8 relative in end forces and 1e-8 m: the
//! accuracy the tolerance-driven stepping promises for it.

use crate::common;

use chain_tests::reference::{EndKinematics, ReferenceChain};
use chain_tests::scenes;
use common::*;

const REFERENCE_STEP: f64 = 5e-4;

/// Runs the solver and the reference from the solver's initial state; returns the largest
/// position difference (m) and the largest end-force difference relative to the run's
/// largest end force.
fn compare(
    text: &str,
    reference: &ReferenceChain,
    terms: Option<usize>,
    step: Option<f64>,
) -> (f64, f64) {
    let s = scene(text);
    let (init, report, rows) = solve(&s, terms, step);
    assert!(report.completed, "{:?}", report.error);
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(
        0.0,
        &init.state.nodes,
        &init.state.velocities,
        REFERENCE_STEP,
        &times,
    );
    let scale = end_force_scale(&rows);
    let mut pos: f64 = 0.0;
    let mut force: f64 = 0.0;
    for (r, smp) in rows.iter().zip(&samples) {
        assert_eq!(r.t, smp.t);
        pos = pos.max(max_position_diff(&r.nodes, &smp.nodes));
        force = force.max(max_end_force_diff(&r.forces, &smp.pin_forces) / scale);
    }
    eprintln!("positions {pos:e} m, end forces {force:e} of {scale} N");
    (pos, force)
}

#[test]
fn example1_seed_settings() {
    let (pos, force) = compare(
        &example1(5, 0.0125, 10.0, 0.1),
        &scenes::moving_chain(),
        None,
        None,
    );
    assert!(
        pos < 1e-8 && force < 1e-7,
        "positions {pos} m, end forces {force}"
    );
}

#[test]
fn example1_tight_settings() {
    let (pos, force) = compare(
        &example1(5, 0.0125, 10.0, 0.1),
        &scenes::moving_chain(),
        Some(8),
        Some(0.005),
    );
    assert!(
        pos < 1e-8 && force < 1e-6,
        "positions {pos} m, end forces {force}"
    );
}

fn example2_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/example2.toml"
    ))
    .unwrap()
}

fn example2_reference() -> ReferenceChain {
    scenes::chain(
        scenes::fixed([0.0, 0.0]),
        Box::new(|t: f64| EndKinematics {
            pos: [30.0 + 5.0 * (0.25 * t).cos(), 20.0 + 3.0 * (2.25 * t).cos()],
            vel: [-1.25 * (0.25 * t).sin(), -6.75 * (2.25 * t).sin()],
            acc: [-0.3125 * (0.25 * t).cos(), -15.1875 * (2.25 * t).cos()],
        }),
    )
}

/// Example 2 as shipped (M = 5, T = 0.005 s, 2 s), compression included.
#[test]
fn example2_seed_settings() {
    let (pos, force) = compare(&example2_text(), &example2_reference(), None, None);
    assert!(
        pos < 1e-8 && force < 1e-7,
        "positions {pos} m, end forces {force}"
    );
}

#[test]
fn example2_tight_settings() {
    let (pos, force) = compare(
        &example2_text(),
        &example2_reference(),
        Some(8),
        Some(0.005),
    );
    assert!(
        pos < 1e-8 && force < 1e-6,
        "positions {pos} m, end forces {force}"
    );
}

/// Both ends moving, N = 7, other length, weight and gravity, ends starting with non-zero
/// velocity (so the initial velocities are the minimum-kinetic-energy ones).
const BOTH_MOVING: &str = r#"
[chain]
links = 7
length = 30.0
weight = 80.0
gravity = 9.7
[left]
x = "0.8*sin(0.9*t)"
y = "-0.5*sin(1.3*t)"
[right]
x = "20 + 2*sin(0.6*t)"
y = "8 + 1.5*cos(1.7*t) - 1.5"
[solver]
terms = 8
step = 0.005
[output]
duration = 6.0
interval = 0.05
"#;

fn both_moving_reference() -> ReferenceChain {
    ReferenceChain {
        links: 7,
        length: 30.0,
        mass_per_length: 80.0 / 9.7,
        gravity: 9.7,
        q: Box::new(|_| 0.0),
        p: Box::new(|_| 0.0),
        left: Box::new(|t: f64| EndKinematics {
            pos: [0.8 * (0.9 * t).sin(), -0.5 * (1.3 * t).sin()],
            vel: [0.72 * (0.9 * t).cos(), -0.65 * (1.3 * t).cos()],
            acc: [-0.648 * (0.9 * t).sin(), 0.845 * (1.3 * t).sin()],
        }),
        right: Box::new(|t: f64| EndKinematics {
            pos: [20.0 + 2.0 * (0.6 * t).sin(), 6.5 + 1.5 * (1.7 * t).cos()],
            vel: [1.2 * (0.6 * t).cos(), -2.55 * (1.7 * t).sin()],
            acc: [-0.72 * (0.6 * t).sin(), -4.335 * (1.7 * t).cos()],
        }),
    }
}

#[test]
fn both_ends_moving_other_chain() {
    let (pos, force) = compare(BOTH_MOVING, &both_moving_reference(), None, None);
    assert!(
        pos < 1e-8 && force < 1e-6,
        "positions {pos} m, end forces {force}"
    );
}

/// The default initial velocities are the reference's minimum-kinetic-energy velocities
/// (computed there by a dense constrained least-squares solve) to 1e-12 m/s.
#[test]
fn initial_velocities_have_minimum_kinetic_energy() {
    let s = scene(BOTH_MOVING);
    let init = chain_core::initial::initial_state(&s.model, &s.initial).unwrap();
    let theirs = both_moving_reference().min_kinetic_energy_velocities(0.0, &init.state.nodes);
    assert!(
        init.state
            .velocities
            .iter()
            .any(|v| v[0].abs() + v[1].abs() > 0.1)
    );
    let d = max_position_diff(&init.state.velocities, &theirs);
    assert!(d < 1e-12, "velocities differ by {d} m/s");
}

/// Interior pin forces too, not only the ends: every H_k, V_k on example 1 with tight
/// settings to 1e-6 of the largest end force (the reference marches them link by link).
#[test]
fn interior_pin_forces_match() {
    let s = scene(&example1(8, 0.005, 4.0, 0.1));
    let (init, _, rows) = solve(&s, None, None);
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = scenes::moving_chain().integrate(
        0.0,
        &init.state.nodes,
        &init.state.velocities,
        REFERENCE_STEP,
        &times,
    );
    let scale = end_force_scale(&rows);
    for (r, smp) in rows.iter().zip(&samples) {
        for k in 0..=10 {
            for c in 0..2 {
                let d = (r.forces[k][c] - smp.pin_forces[k][c]).abs();
                assert!(
                    d < 1e-6 * scale,
                    "t = {}: pin {} component {c}: {d} N",
                    r.t,
                    k + 1
                );
            }
        }
    }
}

/// Distributed loads on every link (horizontal q and vertical p, both varying in time) on
/// example 1's motion: checks their resultants (35a, 35b) and moments (35c, Eq. 10b with p
/// positive downwards) against the reference, which applies them as nodal generalised
/// forces from virtual work.
#[test]
fn distributed_loads_match() {
    let text =
        example1(8, 0.005, 6.0, 0.05) + "[[loads]]\nq = \"20*sin(0.7*t)\"\np = \"15 + 5*cos(t)\"\n";
    let mut reference = scenes::moving_chain();
    reference.q = Box::new(|t: f64| 20.0 * (0.7 * t).sin());
    reference.p = Box::new(|t: f64| 15.0 + 5.0 * t.cos());
    let (pos, force) = compare(&text, &reference, None, None);
    assert!(
        pos < 1e-8 && force < 1e-6,
        "positions {pos} m, end forces {force}"
    );
}

/// Loads on some links only, given as two groups that add on the links they share.
#[test]
fn per_link_loads_add_up() {
    let base = example1(6, 0.01, 3.0, 0.1);
    let split = base.clone()
        + "[[loads]]\nlinks = [1, 2, 3, 4, 5]\nq = \"8*t\"\n[[loads]]\nlinks = [6, 7, 8, 9, 10]\nq = \"8*t\"\n";
    let whole = base + "[[loads]]\nq = \"8*t\"\n";
    let (_, _, a) = solve(&scene(&split), None, None);
    let (_, _, b) = solve(&scene(&whole), None, None);
    for (ra, rb) in a.iter().zip(&b) {
        assert!(max_position_diff(&ra.nodes, &rb.nodes) < 1e-12);
        assert!(max_end_force_diff(&ra.forces, &rb.forces) < 1e-9);
    }
    // And a load on one link moves the chain differently from the same load everywhere.
    let one = example1(6, 0.01, 3.0, 0.1) + "[[loads]]\nlinks = [3]\nq = \"8*t\"\n";
    let (_, _, c) = solve(&scene(&one), None, None);
    assert!(max_position_diff(&c.last().unwrap().nodes, &b.last().unwrap().nodes) > 1e-3);
}

/// The tolerance-driven stepping at 1e-10 on every scene of this file: end forces to 1e-8
/// of the largest end force and positions to 1e-8 m against the reference.
#[test]
fn tolerance_1e_10_meets_1e_8() {
    let loads =
        example1(8, 0.005, 6.0, 0.05) + "[[loads]]\nq = \"20*sin(0.7*t)\"\np = \"15 + 5*cos(t)\"\n";
    let mut loaded = scenes::moving_chain();
    loaded.q = Box::new(|t: f64| 20.0 * (0.7 * t).sin());
    loaded.p = Box::new(|t: f64| 15.0 + 5.0 * t.cos());
    let cases: [(&str, String, ReferenceChain); 4] = [
        (
            "example 1",
            example1(5, 0.0125, 10.0, 0.1),
            scenes::moving_chain(),
        ),
        ("example 2", example2_text(), example2_reference()),
        (
            "both ends moving",
            BOTH_MOVING.to_string(),
            both_moving_reference(),
        ),
        ("distributed loads", loads, loaded),
    ];
    for (name, text, reference) in cases {
        let text = with_tolerance(&text, 1e-10, "");
        let (pos, force) = compare(&text, &reference, None, None);
        eprintln!("{name}: positions {pos:e} m, end forces {force:e}");
        assert!(
            pos < 1e-8 && force < 1e-8,
            "{name}: positions {pos} m, end forces {force}"
        );
    }
}

/// The shipped scenes against the reference: `scenes/example1.toml` (tolerance 1e-10, M =
/// 5) and `scenes/example1_fast.toml` (tolerance 1e-8, M = 11, the speed target's setting)
/// keep the end forces within 1e-8 of the largest end force and positions within 1e-8 m
/// (the fast one measured 3.8e-9 against a tolerance-1e-13 run).
#[test]
fn shipped_example1_scenes_meet_1e_8() {
    for name in ["example1", "example1_fast"] {
        let path = format!("{}/../scenes/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let (pos, force) = compare(&text, &scenes::moving_chain(), None, None);
        eprintln!("{name}: positions {pos:e} m, end forces {force:e}");
        assert!(
            pos < 1e-8 && force < 1e-8,
            "{name}: positions {pos} m, end forces {force}"
        );
    }
}
