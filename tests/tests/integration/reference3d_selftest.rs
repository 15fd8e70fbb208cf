//! Self-tests of the three-dimensional reference integrator (`chain_tests::reference3d`),
//! against the planar reference and against the mechanics any chain in space obeys.

use chain_tests::reference::{EndKinematics, static_catenary};
use chain_tests::reference3d::{Chain3, End3, Sample3, V3};
use chain_tests::scenes::*;

/// Example 1's chain in space with both ends' motions given as 3D kinematics.
fn chain3(left: Box<dyn Fn(f64) -> End3>, right: Box<dyn Fn(f64) -> End3>) -> Chain3 {
    Chain3 {
        links: N,
        length: L,
        mass_per_length: WEIGHT / G,
        gravity: G,
        load: Box::new(|_| [0.0; 3]),
        left,
        right,
    }
}

/// A planar end's kinematics in the plane y = 0 of space, turned by `angle` about the
/// vertical.
fn lifted(e: EndKinematics, angle: f64) -> End3 {
    let turn = |p: [f64; 2]| turned([p[0], 0.0, p[1]], angle);
    End3 {
        pos: turn(e.pos),
        vel: turn(e.vel),
        acc: turn(e.acc),
    }
}

fn turned(p: V3, angle: f64) -> V3 {
    let (s, c) = angle.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
}

fn fixed3(p: [f64; 2], angle: f64) -> Box<dyn Fn(f64) -> End3> {
    let end = lifted(
        EndKinematics {
            pos: p,
            vel: [0.0; 2],
            acc: [0.0; 2],
        },
        angle,
    );
    Box::new(move |_| end)
}

/// Example 1 (left end fixed, right end moving) in space, turned by `angle`, from its
/// static catenary at rest: samples every 0.5 s to 4 s at a step of 1e-3 s.
fn example1(angle: f64) -> (Chain3, Vec<Sample3>) {
    let c = chain3(
        fixed3(LEFT, angle),
        Box::new(move |t| lifted(moving_right(t), angle)),
    );
    let start = static_catenary(N, L, WEIGHT, LEFT, [35.0, 23.0]);
    let nodes: Vec<V3> = start
        .nodes
        .iter()
        .map(|p| turned([p[0], 0.0, p[1]], angle))
        .collect();
    let v = c.min_kinetic_energy_velocities(0.0, &nodes);
    let times: Vec<f64> = (1..=8).map(|i| 0.5 * i as f64).collect();
    let samples = c.integrate(0.0, &nodes, &v, 1e-3, &times);
    (c, samples)
}

fn largest(a: &[V3], b: &[V3]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |d| (p[d] - q[d]).abs()))
        .fold(0.0, f64::max)
}

/// Planar motion in space is the planar reference's motion: example 1 in the plane y = 0,
/// against `chain_tests::reference` (the other formulation: the planar one projects
/// positions in the mass metric, this one in the Euclidean one; both RK4 at 1e-3 s).
/// Bounds 1e-11 m and 1e-11 of the largest end force over 4 s: the two differ by their
/// projections' effect, of the order of the drift they remove, and by round-off over 4 000
/// steps (measured 5.0e-14 m and 7.5e-15). Planar data stays exactly in the plane.
#[test]
fn planar_motion_is_the_planar_references() {
    let (_, space) = example1(0.0);
    let plane = moving_chain();
    let start = static_catenary(N, L, WEIGHT, LEFT, [35.0, 23.0]);
    let v = plane.min_kinetic_energy_velocities(0.0, &start.nodes);
    let times: Vec<f64> = (1..=8).map(|i| 0.5 * i as f64).collect();
    let flat = plane.integrate(0.0, &start.nodes, &v, 1e-3, &times);
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    let scale = flat
        .iter()
        .map(|s| s.pin_forces[N][0].hypot(s.pin_forces[N][1]))
        .fold(0.0, f64::max);
    for (s3, s2) in space.iter().zip(&flat) {
        let lifted: Vec<V3> = s2.nodes.iter().map(|p| [p[0], 0.0, p[1]]).collect();
        worst.0 = worst.0.max(largest(&s3.nodes, &lifted));
        let out_of_plane = s3.nodes.iter().map(|p| p[1].abs()).fold(0.0, f64::max);
        worst.1 = worst.1.max(out_of_plane);
        for (f3, f2) in [
            (s3.left_force, s2.pin_forces[0]),
            (s3.right_force, s2.pin_forces[N]),
        ] {
            let d = (f3[0] - f2[0])
                .abs()
                .max(f3[1].abs())
                .max((f3[2] - f2[1]).abs());
            worst.2 = worst.2.max(d / scale);
        }
    }
    eprintln!(
        "nodes {:.1e} m, out of the plane {:.1e} m, end forces {:.1e} of the largest",
        worst.0, worst.1, worst.2
    );
    assert!(worst.0 < 1e-11, "nodes {} m apart", worst.0);
    assert!(
        worst.1 == 0.0,
        "planar data left the plane by {} m",
        worst.1
    );
    assert!(worst.2 < 1e-11, "end forces {} apart", worst.2);
}

/// Turned about the vertical by 0.7 rad, example 1 gives the turned answer: nodes within
/// 1e-11 m and end forces within 1e-11 of the largest (round-off only: the equations are
/// invariant, the arithmetic is not; measured 8.1e-14 m and 1.4e-14).
#[test]
fn a_turned_scene_gives_the_turned_answer() {
    let angle = 0.7;
    let (_, straight) = example1(0.0);
    let (_, turned_run) = example1(angle);
    let scale = straight
        .iter()
        .map(|s| s.right_force.iter().map(|f| f * f).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let (mut nodes, mut forces) = (0.0f64, 0.0f64);
    for (a, b) in straight.iter().zip(&turned_run) {
        let back: Vec<V3> = b.nodes.iter().map(|p| turned(*p, -angle)).collect();
        nodes = nodes.max(largest(&a.nodes, &back));
        for (fa, fb) in [(a.left_force, b.left_force), (a.right_force, b.right_force)] {
            forces = forces.max(largest(&[fa], &[turned(fb, -angle)]) / scale);
        }
    }
    eprintln!("turned: nodes {nodes:.1e} m, end forces {forces:.1e} of the largest");
    assert!(nodes < 1e-11 && forces < 1e-11, "{nodes} m, {forces}");
}

/// With both ends fixed, a chain started out of its plane (its catenary with an
/// out-of-plane velocity, projected onto the constraints) keeps its energy: within 1e-10 of
/// the kinetic energy at the start over 10 s (RK4 at 1e-3 s and the projections; measured
/// 1.1e-12), and it leaves the plane by more than 0.1 m (1.45 m), so the motion is in
/// space.
#[test]
fn energy_is_kept_out_of_the_plane() {
    let c = chain3(fixed3(LEFT, 0.0), fixed3([35.0, 23.0], 0.0));
    let start = static_catenary(N, L, WEIGHT, LEFT, [35.0, 23.0]);
    let nodes: Vec<V3> = start.nodes.iter().map(|p| [p[0], 0.0, p[1]]).collect();
    let guess: Vec<V3> = (0..=N)
        .map(|k| {
            let s = (std::f64::consts::PI * k as f64 / N as f64).sin();
            [0.1 * s, 1.5 * s, -0.2 * s]
        })
        .collect();
    let v = c.consistent_velocities(0.0, &nodes, &guess);
    let e0 = c.energy(&nodes, &v);
    let kinetic = e0 - c.energy(&nodes, &vec![[0.0; 3]; N + 1]);
    let times: Vec<f64> = (1..=20).map(|i| 0.5 * i as f64).collect();
    let run = c.integrate(0.0, &nodes, &v, 1e-3, &times);
    let drift = run
        .iter()
        .map(|s| (c.energy(&s.nodes, &s.velocities) - e0).abs())
        .fold(0.0, f64::max);
    let reach = run
        .iter()
        .flat_map(|s| s.nodes.iter().map(|p| p[1].abs()))
        .fold(0.0, f64::max);
    eprintln!(
        "energy drift {:.1e} of the kinetic energy {kinetic:.3e} J; out of the plane {reach:.2} m",
        drift / kinetic
    );
    assert!(
        reach > 0.1,
        "the chain stayed within {reach} m of its plane"
    );
    assert!(drift <= 1e-10 * kinetic, "energy drifted by {drift} J");
}
