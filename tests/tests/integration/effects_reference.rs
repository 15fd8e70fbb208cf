//! Chains with effects against the independent solutions of `chain_tests::general`
//! (node coordinates, KKT systems, Newton statics, RK4): segments, point masses and
//! forces, a free end, buoyancy and normal added mass.

use crate::common;

use chain_tests::general::{End, GeneralChain};
use chain_tests::reference::EndKinematics;
use common::{end_force_scale, max_position_diff, scene, solve};

const G: f64 = 9.81;
const RHO: f64 = 1025.0;

/// Chain - wire - chain between fixed ends, a 40 kg clump weight at node 9 and a 150 N
/// upward point force (a small buoy) at node 5.
const SEGMENTED: &str = r#"
[chain]
gravity = 9.81
[[segments]]
links = 4
length = 12.0
weight = 60.0
[[segments]]
links = 6
length = 24.0
weight = 10.0
[[segments]]
links = 3
length = 9.0
weight = 60.0
[[points]]
node = 9
mass = 40.0
[[points]]
node = 5
fy = "150"
[left]
x = "0"
y = "0"
[right]
x = "30"
y = "10"
[solver]
tolerance = 1e-10
[output]
duration = 1.0
interval = 0.1
"#;

/// Per-link lengths and masses of the segments (a, weight per length) x links.
fn links_of(segments: &[(usize, f64, f64)]) -> (Vec<f64>, Vec<f64>) {
    let mut lengths = Vec::new();
    let mut masses = Vec::new();
    for &(n, length, weight) in segments {
        let a = length / n as f64;
        for _ in 0..n {
            lengths.push(a);
            masses.push(weight / G * a);
        }
    }
    (lengths, masses)
}

/// The static shape of a chain with segments, a clump weight and a point force, from the
/// solver's statics (`chain_core::effects::statics`: link directions along the mid-link
/// force, Newton on the closure), against the reference's Newton solve of the full
/// equilibrium in node coordinates from a parabola. Bounds: 1e-9 m and 1e-9 of the
/// largest pin force (both solve to round-off; measured about 1e-13).
#[test]
fn segments_and_point_bodies_static_shape_matches_an_independent_static_solution() {
    let s = scene(SEGMENTED);
    let init = chain_core::initial::initial_state(&s.model, &s.initial).unwrap();
    let ours = init.catenary.expect("static start");
    let (lengths, masses) = links_of(&[(4, 12.0, 60.0), (6, 24.0, 10.0), (3, 9.0, 60.0)]);
    let n = lengths.len();
    let mut reference = GeneralChain::new(
        lengths,
        masses,
        G,
        End::fixed([0.0, 0.0]),
        End::fixed([30.0, 10.0]),
    );
    reference.node_masses[8] = 40.0;
    reference.node_force = Box::new(|_, k| if k == 4 { [0.0, 150.0] } else { [0.0; 2] });
    let guess: Vec<[f64; 2]> = (0..=n)
        .map(|k| {
            let u = k as f64 / n as f64;
            [30.0 * u, 10.0 * u - 8.0 * u * (1.0 - u)]
        })
        .collect();
    let theirs = reference.static_shape(0.0, &guess);
    let dp = max_position_diff(&ours.nodes, &theirs.nodes);
    let scale = theirs
        .pin_forces
        .iter()
        .fold(0.0f64, |m, f| m.max(f[0].abs()).max(f[1].abs()));
    let df = ours
        .pin_forces
        .iter()
        .zip(&theirs.pin_forces)
        .fold(0.0f64, |m, (a, b)| {
            m.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs())
        });
    let support = theirs.left_support.unwrap();
    println!(
        "positions {dp:e} m, pin forces {:e} of {scale} N; left support ({}, {}) N",
        df / scale,
        support[0],
        support[1]
    );
    assert!(dp < 1e-9, "{dp}");
    assert!(df < 1e-9 * scale, "{df}");
}

/// The scene of the dynamic comparison: a heavy chain and a light one under water
/// (uplift and added mass), its lower end free with an 80 kg body of 0.01 m^3, hung from
/// a point moving on an ellipse-like path.
fn free_end_scene(duration: f64) -> String {
    format!(
        r#"
[chain]
gravity = 9.81
[[segments]]
links = 5
length = 10.0
weight = 300.0
displacement = 0.004
[[segments]]
links = 5
length = 15.0
weight = 40.0
displacement = 0.003
[[points]]
node = 11
mass = 80.0
volume = 0.01
[water]
level = 50.0
density = 1025.0
[added_mass]
coefficient = 1.0
[left]
x = "1.5*sin(0.9*t)"
y = "0.5*sin(1.3*t)"
[right]
free = true
[solver]
tolerance = 1e-11
[output]
duration = {duration}
interval = 0.1
"#
    )
}

/// The same chain for the reference integrator.
fn free_end_reference() -> GeneralChain {
    let (lengths, masses) = links_of(&[(5, 10.0, 300.0), (5, 15.0, 40.0)]);
    let displacement = [0.004; 5].into_iter().chain([0.003; 5]).collect::<Vec<_>>();
    let left = End::Prescribed(Box::new(|t: f64| EndKinematics {
        pos: [1.5 * (0.9 * t).sin(), 0.5 * (1.3 * t).sin()],
        vel: [1.35 * (0.9 * t).cos(), 0.65 * (1.3 * t).cos()],
        acc: [-1.215 * (0.9 * t).sin(), -0.845 * (1.3 * t).sin()],
    }));
    let mut c = GeneralChain::new(lengths.clone(), masses, G, left, End::Free);
    for l in 0..10 {
        c.uplift[l] = RHO * G * displacement[l] * lengths[l];
        c.added_masses[l] = RHO * displacement[l] * lengths[l];
    }
    c.node_masses[10] = 80.0;
    c.node_force = Box::new(|_, k| {
        if k == 10 {
            [0.0, RHO * G * 0.01]
        } else {
            [0.0; 2]
        }
    });
    c
}

/// A free end with a point body, two segments, uplift and added mass, its upper end moving:
/// statics, the start's minimum-kinetic-energy velocities and 8 s of motion against the
/// reference (RK4 at h = 5e-4 s, whose error is below 1e-10 here).
/// Bounds: statics 1e-9 m; start velocities 1e-9 m/s; positions 1e-9 m and the moving
/// end's support force 1e-9 of its largest over the run (the solver at tolerance 1e-11;
/// measured 3e-11 m and 7e-11).
#[test]
fn free_end_with_bodies_segments_and_added_mass_matches_the_reference_integrator() {
    let duration = 8.0;
    let s = scene(&free_end_scene(duration));
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.error.is_none(), "{:?}", report.error);
    let reference = free_end_reference();
    // Statics (the reference needs a prescribed end: the one at t = 0).
    let guess: Vec<[f64; 2]> = (0..=10)
        .map(|k| [0.2 * k as f64, -2.5 * k as f64])
        .collect();
    let statics = reference.static_shape(0.0, &guess);
    let d_static = max_position_diff(&init.state.nodes, &statics.nodes);
    let v_ref = reference.min_kinetic_energy_velocities(0.0, &init.state.nodes);
    let d_vel = max_position_diff(&init.state.velocities, &v_ref);
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(0.0, &init.state.nodes, &v_ref, 5e-4, &times);
    let scale = end_force_scale(&rows);
    let (dp, df) = common::against_general(&rows, &samples, 0);
    println!(
        "statics {d_static:e} m, start velocities {d_vel:e} m/s; over {duration} s: positions {dp:e} m, left support {:e} of {scale} N",
        df / scale
    );
    assert!(d_static < 1e-9, "{d_static}");
    assert!(d_vel < 1e-9, "{d_vel}");
    assert!(dp < 1e-9, "{dp}");
    assert!(df < 1e-9 * scale, "{df}");
}
