//! Hard cases: near-taut statics, violent ends, zero gravity, and scale. Each states its
//! bound against the independent integrator (`chain_tests::reference`), the independent
//! static solution, or an exact similarity of the equations.

use crate::common;

use chain_core::model::Chain;
use chain_core::statics::catenary;
use chain_tests::reference::{EndKinematics, ReferenceChain, static_catenary};
use chain_tests::scenes;
use common::*;

/// Runs the solver and the reference (RK4 at `h`) from the solver's initial state; returns
/// the largest position difference (m) and end-force difference relative to the run's
/// largest end force, and the run's step statistics.
fn against_reference(
    text: &str,
    reference: &ReferenceChain,
    h: f64,
) -> (f64, f64, chain_core::stepper::StepStats) {
    let s = scene(text);
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.completed, "{:?}", report.error);
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(0.0, &init.state.nodes, &init.state.velocities, h, &times);
    let scale = end_force_scale(&rows);
    let (mut pos, mut force): (f64, f64) = (0.0, 0.0);
    for (r, smp) in rows.iter().zip(&samples) {
        assert!(r.forces.iter().flatten().all(|v| v.is_finite()));
        pos = pos.max(max_position_diff(&r.nodes, &smp.nodes));
        force = force.max(max_end_force_diff(&r.forces, &smp.pin_forces) / scale);
    }
    (pos, force, report.steps)
}

/// Near full length (chord 0.99, 0.999 and 0.9999 of L, N = 10 and 40): the static pin
/// forces (H and both V) match the independent static solution to 1e-8 relative, although
/// they grow like 1/sqrt(1 - chord/L).
#[test]
fn near_taut_statics_match_the_independent_solution() {
    for links in [10usize, 40] {
        for ratio in [0.99, 0.999, 0.9999] {
            let length = 47.0;
            let angle: f64 = 0.3;
            let chord = ratio * length;
            let right = [chord * angle.cos(), chord * angle.sin()];
            let chain = Chain {
                links,
                length,
                mass_per_length: 50.0 / 9.81,
                gravity: 9.81,
            };
            let ours = catenary(&chain, [0.0, 0.0], right).unwrap();
            let theirs = static_catenary(links, length, 50.0, [0.0, 0.0], right);
            let h = theirs.h;
            let rel = |a: f64, b: f64| ((a - b) / b).abs();
            let (v1, vn) = (theirs.v[0], theirs.v[links]);
            eprintln!("N = {links}, chord {ratio} L: H = {h} N");
            assert!(
                rel(ours.pin_forces[0][0], h) < 1e-8,
                "H {}",
                ours.pin_forces[0][0]
            );
            assert!(
                rel(ours.pin_forces[0][1], v1).min((ours.pin_forces[0][1] - v1).abs() / h) < 1e-8
            );
            assert!(rel(ours.pin_forces[links][1], vn) < 1e-8);
        }
    }
}

/// A fairlead that starts moving suddenly (at 2 m/s at t = 0) and then sweeps 10 m in about
/// a second with accelerations up to 10 g: the tolerance-driven steps shrink on their own
/// (the smallest under a third of the largest), nothing is NaN, and the run agrees with
/// the reference (RK4 at 2.5e-4 s) to 1e-8 m and 1e-8 of the largest end force over 3 s.
#[test]
fn violent_fairlead_motion() {
    let text = r#"
[chain]
links = 10
length = 47.0
weight = 50.0
[left]
x = "0"
y = "0"
[right]
x = "30 + 5*tanh(5*(t - 1))"
y = "20 + 2*t"
[solver]
tolerance = 1e-10
[output]
duration = 3.0
interval = 0.02
"#;
    let mut reference = scenes::moving_chain();
    reference.right = Box::new(|t: f64| {
        let u = 5.0 * (t - 1.0);
        let (th, sech2) = (u.tanh(), 1.0 / u.cosh().powi(2));
        EndKinematics {
            pos: [30.0 + 5.0 * th, 20.0 + 2.0 * t],
            vel: [25.0 * sech2, 2.0],
            acc: [-250.0 * sech2 * th, 0.0],
        }
    });
    let (pos, force, steps) = against_reference(text, &reference, 2.5e-4);
    eprintln!("violent: positions {pos:e} m, end forces {force:e}, steps {steps:?}");
    assert!(steps.min_step < steps.max_step / 3.0, "{steps:?}");
    assert!(
        pos < 1e-8 && force < 1e-8,
        "positions {pos}, end forces {force}"
    );
}

/// No gravity: a chain released from a V between its ends, the right end moving, mass
/// given per length: agrees with the reference to 1e-8 m and 1e-8 relative over 4 s.
#[test]
fn zero_gravity_from_an_explicit_shape() {
    let (n, length, chord) = (6usize, 10.0, 7.0);
    let (xs, ys) = v_shape(n, length, chord);
    let text = format!(
        r#"
[chain]
links = {n}
length = {length}
mass = 2.0
gravity = 0.0
[left]
x = "0"
y = "0"
[right]
x = "7 + 0.5*sin(2*t)"
y = "sin(t)"
[initial]
shape = "explicit"
x = [{}]
y = [{}]
[solver]
tolerance = 1e-10
[output]
duration = 4.0
interval = 0.05
"#,
        toml_list(&xs),
        toml_list(&ys)
    );
    let reference = ReferenceChain {
        links: n,
        length,
        mass_per_length: 2.0,
        gravity: 0.0,
        q: Box::new(|_| 0.0),
        p: Box::new(|_| 0.0),
        left: scenes::fixed([0.0, 0.0]),
        right: Box::new(|t: f64| EndKinematics {
            pos: [7.0 + 0.5 * (2.0 * t).sin(), t.sin()],
            vel: [(2.0 * t).cos(), t.cos()],
            acc: [-2.0 * (2.0 * t).sin(), -t.sin()],
        }),
    };
    let (pos, force, _) = against_reference(&text, &reference, 5e-4);
    eprintln!("zero gravity: positions {pos:e} m, end forces {force:e}");
    assert!(
        pos < 1e-8 && force < 1e-8,
        "positions {pos}, end forces {force}"
    );
}

/// Millimetres to kilometres, 1e-3 to 1e4 N/m: the equations are similar under
/// lengths x lambda, times x sqrt(lambda) (gravity fixed) and forces x (weight ratio x
/// lambda), and the tolerance is relative, so a scaled example 1 must give the base run's
/// numbers scaled, to 1e-9 (relative to the link length and to the largest end force;
/// only rounding differs, amplified by the motion's sensitivity over 4 s).
#[test]
fn scaled_scenes_give_scaled_results() {
    let base_text = |lambda: f64, weight: f64| {
        let time = lambda.sqrt();
        format!(
            r#"
[chain]
links = 10
length = {l:?}
weight = {weight:?}
[left]
x = "0"
y = "0"
[right]
x = "{lambda:?}*(30 + 5*cos(0.5*t/{time:?}))"
y = "{lambda:?}*(20 + 3*cos(1.25*t/{time:?}))"
[solver]
tolerance = 1e-11
[output]
duration = {d:?}
interval = {i:?}
"#,
            l = 47.0 * lambda,
            d = 4.0 * time,
            i = 0.1 * time
        )
    };
    let (_, _, base) = solve(&scene(&base_text(1.0, 50.0)), None, None);
    let base_scale = end_force_scale(&base);
    for (lambda, weight) in [(1e-3, 1e-3), (1e-3, 1e4), (1e3, 1e-3), (1e3, 1e4)] {
        let (_, report, rows) = solve(&scene(&base_text(lambda, weight)), None, None);
        assert!(report.completed, "{:?}", report.error);
        assert_eq!(rows.len(), base.len());
        let force_unit = weight / 50.0 * lambda;
        let (mut pos, mut force): (f64, f64) = (0.0, 0.0);
        for (r, b) in rows.iter().zip(&base) {
            for (p, q) in r.nodes.iter().zip(&b.nodes) {
                pos = pos
                    .max((p[0] / lambda - q[0]).abs())
                    .max((p[1] / lambda - q[1]).abs());
            }
            for (p, q) in r.forces.iter().zip(&b.forces) {
                force = force
                    .max((p[0] / force_unit - q[0]).abs())
                    .max((p[1] / force_unit - q[1]).abs());
            }
        }
        let (pos, force) = (pos / 4.7, force / base_scale);
        eprintln!("lambda {lambda}, weight {weight}: positions {pos:e} a, forces {force:e}");
        assert!(
            pos < 1e-9 && force < 1e-9,
            "lambda {lambda}, weight {weight}"
        );
    }
}

/// Ends vertically aligned (no catenary between them: the scene starts from an explicit
/// shape, a V hanging to the side of the vertical through the ends), the lower end moving:
/// agrees with the reference (RK4 at 2.5e-4 s) to 1e-8 m and 1e-8 relative over 4 s
/// (measured 3.5e-10 m; at 5e-4 s the reference's own error, 5e-9 m, dominates).
#[test]
fn vertically_aligned_ends_from_an_explicit_shape() {
    let (n, length) = (8usize, 16.0);
    let a = length / n as f64;
    // Left end at (0, 0), right end at (0, -6): half the links go out to the side and down,
    // half come back, each half spanning 3 m down: a sin(theta) * 4 = 3.
    let down = 3.0 / 4.0 / a;
    let side = (1.0 - down * down).sqrt();
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for k in 0..=n {
        let out = k.min(n - k) as f64;
        xs.push(out * a * side);
        ys.push(-(k as f64) * a * down);
    }
    let text = format!(
        r#"
[chain]
links = {n}
length = {length}
weight = 40.0
[left]
x = "0"
y = "0"
[right]
x = "0.3*sin(1.5*t)"
y = "-6 + 0.2*sin(t)"
[initial]
shape = "explicit"
x = [{}]
y = [{}]
[solver]
tolerance = 1e-10
[output]
duration = 4.0
interval = 0.05
"#,
        toml_list(&xs),
        toml_list(&ys)
    );
    let reference = ReferenceChain {
        links: n,
        length,
        mass_per_length: 40.0 / 9.81,
        gravity: 9.81,
        q: Box::new(|_| 0.0),
        p: Box::new(|_| 0.0),
        left: scenes::fixed([0.0, 0.0]),
        right: Box::new(|t: f64| EndKinematics {
            pos: [0.3 * (1.5 * t).sin(), -6.0 + 0.2 * t.sin()],
            vel: [0.45 * (1.5 * t).cos(), 0.2 * t.cos()],
            acc: [-0.675 * (1.5 * t).sin(), -0.2 * t.sin()],
        }),
    };
    let (pos, force, _) = against_reference(&text, &reference, 2.5e-4);
    eprintln!("vertical ends: positions {pos:e} m, end forces {force:e}");
    assert!(
        pos < 1e-8 && force < 1e-8,
        "positions {pos}, end forces {force}"
    );
}

/// A nearly straight horizontal chain (chord 0.999 L, static tension about 60 times the
/// chain's weight) whose right end moves by a centimetre: agrees with the reference to
/// 1e-8 m and 1e-7 of the largest end force over 2 s (the reference, RK4 at 1e-4 s, is
/// the looser of the two here: the transverse waves of the taut chain are fast).
#[test]
fn nearly_straight_horizontal_chain() {
    let chord = 0.999 * 47.0;
    let text = format!(
        r#"
[chain]
links = 10
length = 47.0
weight = 50.0
[left]
x = "0"
y = "0"
[right]
x = "{chord:?} - 0.01*(1 - cos(2*t))"
y = "0"
[solver]
tolerance = 1e-10
[output]
duration = 2.0
interval = 0.02
"#
    );
    let mut reference = scenes::moving_chain();
    reference.right = Box::new(move |t: f64| EndKinematics {
        pos: [chord - 0.01 * (1.0 - (2.0 * t).cos()), 0.0],
        vel: [-0.02 * (2.0 * t).sin(), 0.0],
        acc: [-0.04 * (2.0 * t).cos(), 0.0],
    });
    let (pos, force, steps) = against_reference(&text, &reference, 1e-4);
    eprintln!("nearly straight: positions {pos:e} m, end forces {force:e}, {steps:?}");
    assert!(
        pos < 1e-8 && force < 1e-7,
        "positions {pos}, end forces {force}"
    );
}
