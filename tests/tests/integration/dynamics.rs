//! Analytic properties of the dynamic solution: rest, energy conservation with fixed ends,
//! and the energy balance with moving ends.

use crate::common;

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::statics::catenary;
use chain_core::stepper::Stepper;
use chain_tests::scenes;
use common::*;

const FIXED_ENDS: &str = r#"
[chain]
links = 10
length = 47.0
weight = 50.0
[left]
x = 0
y = 0
[right]
x = 35
y = 23
[solver]
terms = 5
step = 0.0125
[output]
duration = 100.0
interval = 0.5
"#;

/// Released at rest in its catenary with fixed ends, the chain stays: over 100 s (8000
/// subintervals) nodes move less than 1e-9 m and pin forces stay at the static values to
/// 1e-8 relative. Only round-off can move it: the static state is an exact fixed point of
/// the recurrences.
#[test]
fn catenary_stays_at_rest() {
    let s = scene(FIXED_ENDS);
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.completed, "{:?}", report.error);
    assert_eq!(rows.len(), 201);
    let cat = init.catenary.unwrap();
    let scale = cat
        .pin_forces
        .iter()
        .map(|f| f[0].abs().max(f[1].abs()))
        .fold(0.0, f64::max);
    for r in &rows {
        let moved = max_position_diff(&r.nodes, &cat.nodes);
        assert!(moved < 1e-9, "t = {}: moved {moved} m", r.t);
        for k in 0..=10 {
            for c in 0..2 {
                let d = (r.forces[k][c] - cat.pin_forces[k][c]).abs();
                assert!(
                    d < 1e-8 * scale,
                    "t = {}: pin force {} differs by {d} N",
                    r.t,
                    k + 1
                );
            }
        }
    }
}

/// Deterministic pseudo-random numbers in [-1, 1).
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// Kinetic + potential energy of the chain (uniform-bar kinetic energy per link,
/// R/6 (|v_k|^2 + v_k.v_{k+1} + |v_{k+1}|^2), weight at each link's midpoint).
fn energy(r: f64, g: f64, pos: &[[f64; 2]], vel: &[[f64; 2]]) -> f64 {
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    (0..pos.len() - 1)
        .map(|k| {
            r / 6.0 * (dot(vel[k], vel[k]) + dot(vel[k], vel[k + 1]) + dot(vel[k + 1], vel[k + 1]))
                + r * g * 0.5 * (pos[k][1] + pos[k + 1][1])
        })
        .sum()
}

/// Fixed ends, a perturbed start (the catenary with velocities of a few m/s made
/// consistent with Eq. 16 by the reference code's projection), 100 s, M = 12, T = 0.01 s:
/// the total energy drifts by less than 1e-9 of the total energy (measured from the
/// static chain's lowest node, so the datum does not matter), and by less than 1e-8 of the
/// energy above the static state. The second bound is close to the round-off floor:
/// without projection the link lengths random-walk by ~3e-11 m over 100 s, which changes
/// the potential energy by ~1e-7 J; smaller T or larger M do not lower it.
#[test]
fn energy_is_conserved_with_fixed_ends() {
    let reference = scenes::fixed_chain();
    let chain = chain_core::model::Chain {
        links: 10,
        length: 47.0,
        mass_per_length: 50.0 / 9.81,
        gravity: 9.81,
    };
    let cat = catenary(&chain, [0.0, 0.0], [35.0, 23.0]).unwrap();
    let mut seed = 3;
    let guess: Vec<[f64; 2]> = (0..11)
        .map(|_| [3.0 * lcg(&mut seed), 3.0 * lcg(&mut seed)])
        .collect();
    let vel = reference.project_velocities(0.0, &cat.nodes, &guess);
    let list = |f: &dyn Fn(usize) -> f64| {
        (0..11)
            .map(|k| format!("{:?}", f(k)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let text = format!(
        "{FIXED_ENDS}\n[initial]\nshape = \"explicit\"\nx = [{}]\ny = [{}]\nvx = [{}]\nvy = [{}]\n",
        list(&|k| cat.nodes[k][0]),
        list(&|k| cat.nodes[k][1]),
        list(&|k| vel[k][0]),
        list(&|k| vel[k][1])
    );
    let s = scene(&text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let r = chain.link_mass();
    let e_static = energy(r, 9.81, &cat.nodes, &[[0.0; 2]; 11]);
    let e0 = energy(r, 9.81, &init.state.nodes, &init.state.velocities);
    let excess = e0 - e_static;
    assert!(
        excess > 10.0,
        "the perturbation must carry energy ({excess} J)"
    );
    let mut stepper = Stepper::new(&s.model, GenericKernel::new(10, 12), &init.state, 0.01);
    let (mut p, mut v, mut acc) = (vec![[0.0; 2]; 11], vec![[0.0; 2]; 11], vec![[0.0; 2]; 11]);
    let mut worst: f64 = 0.0;
    for step in 0..10000 {
        stepper.advance().unwrap();
        if step % 10 == 9 {
            stepper.dense().kinematics(1.0, &mut p, &mut v, &mut acc);
            worst = worst.max((energy(r, 9.81, &p, &v) - e0).abs());
        }
    }
    let lowest = cat.nodes.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let total = e0 - 10.0 * r * 9.81 * lowest;
    assert!(worst < 1e-9 * total, "energy drift {worst} J of {total} J");
    assert!(
        worst < 1e-8 * excess,
        "energy drift {worst} J of {excess} J above the static state"
    );
}

/// Right end x = 30 + 5 cos(0.5 t), y = 20 + 3 cos(1.25 t): the rate of the chain's
/// energy, from the dense output's velocities and accelerations, equals the power of the
/// support forces (H_{N+1}, V_{N+1}).v_{N+1} - (H_1, V_1).v_1 to 1e-7 of the largest power,
/// at 8 points inside each of 800 subintervals. Both sides come from one subinterval's
/// polynomials, so this checks the forces against the motion they produce.
#[test]
fn energy_rate_equals_support_power() {
    let s = scene(&example1(5, 0.0125, 10.0, 0.1));
    let init = initial_state(&s.model, &s.initial).unwrap();
    let r = s.model.chain.link_mass();
    let g = 9.81;
    let mut stepper = Stepper::new(&s.model, GenericKernel::new(10, 5), &init.state, 0.0125);
    let (mut p, mut v, mut acc, mut f) = (
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
    );
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let mut pairs = Vec::new();
    for _ in 0..800 {
        stepper.advance().unwrap();
        for i in 0..8 {
            let tau = (i as f64 + 0.5) / 8.0;
            let dense = stepper.dense();
            dense.kinematics(tau, &mut p, &mut v, &mut acc);
            dense.pin_forces(tau, &mut f);
            let mut rate = 0.0;
            for k in 0..10 {
                // d/dt of R/6 (|v_k|^2 + v_k.v_{k+1} + |v_{k+1}|^2) + R g (y_k + y_{k+1})/2
                rate += r / 6.0
                    * (2.0 * dot(v[k], acc[k])
                        + dot(acc[k], v[k + 1])
                        + dot(v[k], acc[k + 1])
                        + 2.0 * dot(v[k + 1], acc[k + 1]));
                rate += r * g * 0.5 * (v[k][1] + v[k + 1][1]);
            }
            let power = dot(f[10], v[10]) - dot(f[0], v[0]);
            pairs.push((rate, power));
        }
    }
    let scale = pairs.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    assert!(scale > 100.0, "the supports must do work ({scale} W)");
    for (rate, power) in pairs {
        assert!(
            (rate - power).abs() < 1e-7 * scale,
            "dE/dt = {rate} W, support power = {power} W"
        );
    }
}
