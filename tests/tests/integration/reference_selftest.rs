//! Self-tests of the reference integrator. Built optimised by the workspace test profile.
#![allow(clippy::doc_lazy_continuation, clippy::needless_range_loop)]
use chain_tests::reference::*;
use chain_tests::scenes::*;

const H_REF: f64 = 880.755165;
const V1_REF: f64 = -418.087498;
const V11_REF: f64 = 1931.912502;
const X_REF: [f64; 11] = [
    0.0, 4.448089, 9.135111, 13.750506, 18.021763, 21.825156, 25.160546, 28.082886, 30.658472,
    32.947552, 35.0,
];
const Y_REF: [f64; 11] = [
    0.0, -1.518061, -1.867091, -0.979324, 0.981891, 3.743086, 7.054457, 10.735480, 14.666937,
    18.771826, 23.0,
];

fn max_abs_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
        .fold(0.0, f64::max)
}

fn max_length_error(c: &ReferenceChain, nodes: &[[f64; 2]]) -> f64 {
    let a = c.length / c.links as f64;
    nodes
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) - a).abs())
        .fold(0.0, f64::max)
}

/// 1. Statics. Bounds: the published values are rounded to 6 decimals, so our independent static
/// solution must match them to 1e-6 m / 1e-6 relative; a chain started at rest on its equilibrium
/// must stay there (only round-off can move it: < 1e-9 m over 20 s) and its pin forces must be
/// the static ones (1e-6 relative to the published values; H at every pin, V_k = V_1 + k R g).
#[test]
fn statics() {
    let st = static_catenary(N, L, WEIGHT, LEFT, RIGHT);
    assert!((st.h - H_REF).abs() <= 1e-6 * H_REF, "H {}", st.h);
    assert!(
        (st.v[0] - V1_REF).abs() <= 1e-6 * V1_REF.abs(),
        "V1 {}",
        st.v[0]
    );
    assert!(
        (st.v[N] - V11_REF).abs() <= 1e-6 * V11_REF.abs(),
        "V11 {}",
        st.v[N]
    );
    for k in 0..=N {
        assert!(
            (st.nodes[k][0] - X_REF[k]).abs() < 1e-6 && (st.nodes[k][1] - Y_REF[k]).abs() < 1e-6,
            "node {k}: {:?}",
            st.nodes[k]
        );
    }
    let c = fixed_chain();
    assert!(max_length_error(&c, &st.nodes) < 1e-12);
    let rest = vec![[0.0; 2]; N + 1];
    let times: Vec<f64> = (0..=20).map(|i| i as f64).collect();
    let samples = c.integrate(0.0, &st.nodes, &rest, 1e-3, &times);
    let wa = WEIGHT * L / N as f64;
    let pos_err = (0..=N)
        .map(|k| {
            (st.nodes[k][0] - X_REF[k])
                .abs()
                .max((st.nodes[k][1] - Y_REF[k]).abs())
        })
        .fold(0.0, f64::max);
    let moved = samples
        .iter()
        .map(|s| max_abs_diff(&s.nodes, &st.nodes))
        .fold(0.0, f64::max);
    let f_err = samples
        .iter()
        .flat_map(|s| {
            (0..=N).map(move |k| {
                (s.pin_forces[k][0] - H_REF)
                    .abs()
                    .max((s.pin_forces[k][1] - V1_REF - k as f64 * wa).abs())
            })
        })
        .fold(0.0, f64::max);
    println!(
        "static: |dH| {:.2e}, |dV1| {:.2e}, |dV11| {:.2e}, nodes vs published {pos_err:.2e} m; dynamic: moved {moved:.2e} m, max |pin force - published| {f_err:.2e} N",
        (st.h - H_REF).abs(),
        (st.v[0] - V1_REF).abs(),
        (st.v[N] - V11_REF).abs()
    );
    for s in &samples {
        let moved = max_abs_diff(&s.nodes, &st.nodes);
        assert!(moved < 1e-9, "t = {}: moved {moved:e}", s.t);
        for k in 0..=N {
            let [h, v] = s.pin_forces[k];
            assert!(
                (h - H_REF).abs() <= 1e-6 * H_REF,
                "t = {} H_{} = {h}",
                s.t,
                k + 1
            );
            let v_ref = V1_REF + k as f64 * wa;
            assert!(
                (v - v_ref).abs() <= 1e-6 * v_ref.abs().max(H_REF),
                "t = {} V_{} = {v} vs {v_ref}",
                s.t,
                k + 1
            );
        }
        assert!((s.pin_forces[0][1] - V1_REF).abs() <= 1e-6 * V1_REF.abs());
        assert!((s.pin_forces[N][1] - V11_REF).abs() <= 1e-6 * V11_REF);
    }
}

/// Deterministic pseudo-random numbers in [-1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// 2. Energy with fixed ends. Start on the static shape with a random velocity field projected onto
/// the velocity constraints (kinetic-energy metric). The exact motion conserves energy; RK4 with
/// h = 1e-3 plus projection must keep |E(t) - E(0)| below 1e-9 of the excess energy E(0) - E_static
/// over 20 s (the order-4 truncation error is ~1e-12 relative here), and the lengths exact to 1e-12 m.
#[test]
fn energy_conservation_fixed_ends() {
    let c = fixed_chain();
    let st = static_catenary(N, L, WEIGHT, LEFT, RIGHT);
    let mut seed = 12345u64;
    let guess: Vec<[f64; 2]> = (0..=N)
        .map(|_| [3.0 * lcg(&mut seed), 3.0 * lcg(&mut seed)])
        .collect();
    let v0 = c.project_velocities(0.0, &st.nodes, &guess);
    // consistency of the projected velocities
    for k in 0..N {
        let d = [
            st.nodes[k + 1][0] - st.nodes[k][0],
            st.nodes[k + 1][1] - st.nodes[k][1],
        ];
        let dv = [v0[k + 1][0] - v0[k][0], v0[k + 1][1] - v0[k][1]];
        assert!((d[0] * dv[0] + d[1] * dv[1]).abs() < 1e-12);
    }
    assert!(v0[0] == [0.0; 2] && v0[N] == [0.0; 2]);
    let e_static = c.energy(&st.nodes, &vec![[0.0; 2]; N + 1]);
    let e0 = c.energy(&st.nodes, &v0);
    let excess = e0 - e_static;
    assert!(excess > 1.0, "excess {excess}");
    let times: Vec<f64> = (0..=80).map(|i| 0.25 * i as f64).collect();
    let samples = c.integrate(0.0, &st.nodes, &v0, 1e-3, &times);
    let mut worst: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for s in &samples {
        worst = worst.max((c.energy(&s.nodes, &s.velocities) - e0).abs() / excess);
        moved = moved.max(max_abs_diff(&s.nodes, &st.nodes));
        assert!(max_length_error(&c, &s.nodes) < 1e-12);
    }
    println!(
        "excess energy {excess:.6} J, max node excursion {moved:.4} m, relative drift {worst:.3e}"
    );
    assert!(moved > 0.1, "the motion should be substantial");
    assert!(worst < 1e-9, "relative energy drift {worst:e}");
}

fn check_power_balance(c: &ReferenceChain, h: f64, t_end: f64) {
    let st = static_catenary(N, L, WEIGHT, LEFT, RIGHT);
    let v0 = c.min_kinetic_energy_velocities(0.0, &st.nodes);
    let delta = 1e-4;
    let mut times = Vec::new();
    let mut k = 1;
    while 0.25 * k as f64 <= t_end {
        let t = 0.25 * k as f64;
        times.extend([t - delta, t, t + delta]);
        k += 1;
    }
    let samples = c.integrate(0.0, &st.nodes, &v0, h, &times);
    let mids: Vec<&Sample> = samples.iter().skip(1).step_by(3).collect();
    let pmax = mids
        .iter()
        .map(|s| c.support_power(s).abs())
        .fold(0.0, f64::max);
    let fmax = mids
        .iter()
        .flat_map(|s| [s.pin_forces[0], s.pin_forces[N]])
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max);
    let (mut e_an, mut e_cd, mut e_march): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for w in samples.chunks(3) {
        let (a, m, b) = (&w[0], &w[1], &w[2]);
        let p = c.support_power(m);
        let rate = c.energy_rate(m);
        let cd =
            (c.energy(&b.nodes, &b.velocities) - c.energy(&a.nodes, &a.velocities)) / (b.t - a.t);
        e_an = e_an.max((rate - p).abs() / pmax);
        e_cd = e_cd.max((cd - p).abs() / pmax);
        for i in 0..2 {
            e_march = e_march.max((m.pin_forces[N][i] - m.right_end_force_marched[i]).abs() / fmax);
        }
        assert!(max_length_error(c, &m.nodes) < 1e-12);
    }
    println!(
        "max |P| {pmax:.3} W, max |F_end| {fmax:.3} N; analytic {e_an:.3e}, central difference {e_cd:.3e}, marched vs direct {e_march:.3e}"
    );
    assert!(pmax > 10.0);
    assert!(e_an < 1e-6, "analytic dE/dt vs support power {e_an:e}");
    assert!(
        e_cd < 1e-6,
        "central-difference dE/dt vs support power {e_cd:e}"
    );
    assert!(
        e_march < 1e-9,
        "marched vs direct right-end force {e_march:e}"
    );
}

/// 3. Moving right end, left fixed, static start (the right end's velocity is zero at t = 0).
/// dE/dt must equal the support power. Bounds, relative to the largest |power| over the run:
/// analytic dE/dt (v.Ma + gravity power) 1e-6 (it is an identity up to the velocity-constraint
/// residual, ~1e-13); central difference of sample energies at t +- 1e-4 s, 1e-6 (difference error
/// ~ delta^2 E'''/6 ~ 1e-8, round-off ~ 1e-16 E / delta ~ 1e-8). The right-end force from marching
/// must equal the direct one to 1e-9 of the largest end force (identity up to round-off).
#[test]
fn moving_end_power_balance() {
    check_power_balance(&moving_chain(), 1e-3, 10.0);
}

/// 3b. Same checks with both ends moving and time-dependent distributed loads q(t), p(t).
#[test]
fn moving_ends_with_loads_power_balance() {
    let mut c = chain(
        Box::new(|t: f64| EndKinematics {
            pos: [0.5 * (0.7 * t).sin(), -0.4 * (0.9 * t).sin()],
            vel: [0.35 * (0.7 * t).cos(), -0.36 * (0.9 * t).cos()],
            acc: [-0.245 * (0.7 * t).sin(), 0.324 * (0.9 * t).sin()],
        }),
        Box::new(moving_right),
    );
    c.q = Box::new(|t: f64| 10.0 * (0.8 * t).sin());
    c.p = Box::new(|t: f64| 5.0 + 4.0 * (1.1 * t).cos());
    check_power_balance(&c, 1e-3, 10.0);
}

/// 4. Order: positions at t = 2 s of the moving-ends scene with h and h/2 against a run with h/8.
/// For a 4th-order method err(h)/err(h/2) -> 16; we require 13..19 (h = 0.02 is in the asymptotic
/// range: omega_max h ~ 0.2).
#[test]
fn convergence_order() {
    let c = moving_chain();
    let st = static_catenary(N, L, WEIGHT, LEFT, RIGHT);
    let v0 = c.min_kinetic_energy_velocities(0.0, &st.nodes);
    let h = 0.02;
    let run = |h: f64| c.integrate(0.0, &st.nodes, &v0, h, &[2.0]).pop().unwrap();
    let r = run(h / 8.0);
    let e1 = max_abs_diff(&run(h).nodes, &r.nodes);
    let e2 = max_abs_diff(&run(h / 2.0).nodes, &r.nodes);
    let ratio = e1 / e2;
    println!(
        "err(h={h}) = {e1:.3e}, err(h/2) = {e2:.3e}, ratio {ratio:.2}, observed order {:.2}",
        ratio.log2()
    );
    assert!(e1 > 1e-9, "error should be well above round-off");
    assert!((13.0..19.0).contains(&ratio), "ratio {ratio}");
}
