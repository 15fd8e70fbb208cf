//! The mechanics a chain in space obeys, checked on runs of the kernel in space: energy
//! kept with both ends fixed from an out-of-plane start, the small out-of-plane swings'
//! frequency against the linearised problem about the catenary, and a scene driven out of
//! its plane held to its tolerance over 60 s.

use chain_core::initial::{State, initial_state_in_space};
use chain_core::space::SpaceKernel;
use chain_core::stepper::Stepper;
use chain_tests::reference3d::{Chain3, End3, V3};
use chain_tests::scenes::{G, L, N, WEIGHT};
use nalgebra::{DMatrix, SymmetricEigen};

use super::space_runs::{Rows, run_in_space, scene};

/// Example 1's chain in space with both ends fixed, at (0, 0, 0) and (35, 0, 23).
fn fixed_scene(solver: &str) -> String {
    format!(
        "[chain]\nlinks = {N}\nlength = {L}\nweight = {WEIGHT}\ngravity = {G}\n\
         [left]\nx = 0\ny = 0\nz = 0\n[right]\nx = 35\ny = 0\nz = 23\n\
         [solver]\n{solver}\n[output]\nduration = 20\ninterval = 0.1\n"
    )
}

fn fixed_end(p: V3) -> Box<dyn Fn(f64) -> End3> {
    Box::new(move |_| End3 {
        pos: p,
        vel: [0.0; 3],
        acc: [0.0; 3],
    })
}

/// The 3D reference's view of the same chain (its energy and its projections).
fn reference() -> Chain3 {
    Chain3 {
        links: N,
        length: L,
        mass_per_length: WEIGHT / G,
        gravity: G,
        load: Box::new(|_| [0.0; 3]),
        left: fixed_end([0.0; 3]),
        right: fixed_end([35.0, 0.0, 23.0]),
    }
}

/// A stepper from the catenary with the velocities `velocities`.
fn stepper_from(text: &str, velocities: Vec<V3>) -> Stepper<SpaceKernel, 3> {
    let s = scene(text);
    let init = initial_state_in_space(&s.model, &s.initial).unwrap();
    let state = State {
        t: 0.0,
        nodes: init.state.nodes,
        velocities,
    };
    let kernel = SpaceKernel::new(N, s.solver.terms);
    Stepper::with_settings(&s.model, kernel, &state, &s.solver)
}

/// With both ends fixed, the chain started from its catenary with a velocity out of its
/// plane (a sine across the span, projected onto Eq. 16 by the reference) keeps its
/// energy over 20 s: within 1e-8 of the kinetic energy at the start at tolerance 1e-11
/// (measured: printed), and it swings out of the plane by more than 1 m.
#[test]
fn energy_is_kept_out_of_the_plane() {
    let text = fixed_scene("tolerance = 1e-11");
    let s = scene(&text);
    let nodes = initial_state_in_space(&s.model, &s.initial)
        .unwrap()
        .state
        .nodes;
    let c = reference();
    let guess: Vec<V3> = (0..=N)
        .map(|k| {
            let s = (std::f64::consts::PI * k as f64 / N as f64).sin();
            [0.1 * s, 1.5 * s, -0.2 * s]
        })
        .collect();
    let v = c.consistent_velocities(0.0, &nodes, &guess);
    let e0 = c.energy(&nodes, &v);
    let kinetic = e0 - c.energy(&nodes, &vec![[0.0; 3]; N + 1]);
    let mut stepper = stepper_from(&text, v);
    let (mut pos, mut vel, mut acc) = (
        vec![[0.0; 3]; N + 1],
        vec![[0.0; 3]; N + 1],
        vec![[0.0; 3]; N + 1],
    );
    let (mut drift, mut reach) = (0.0f64, 0.0f64);
    while stepper.next_start() < 20.0 {
        stepper.advance().unwrap();
        stepper
            .dense()
            .kinematics(1.0, &mut pos, &mut vel, &mut acc);
        drift = drift.max((c.energy(&pos, &vel) - e0).abs());
        reach = pos.iter().fold(reach, |m, p| m.max(p[1].abs()));
    }
    eprintln!(
        "energy drift {:.1e} of the kinetic energy {kinetic:.3e} J over {} subintervals; {reach:.2} m out of the plane",
        drift / kinetic,
        stepper.stats().accepted
    );
    assert!(reach > 1.0, "{reach} m out of the plane");
    assert!(drift < 1e-8 * kinetic, "energy drift {drift} J");
}

/// The first out-of-plane frequency of the catenary's small swings: K w = omega^2 M w over
/// the interior nodes' out-of-plane displacements w, with M the links' consistent mass
/// (R/6 [2 1; 1 2] per link) and K the geometric stiffness of the links' tensions
/// (T_l / a per link, T_l = |F_l + F_{l+1}| / 2 from the static pin forces): the
/// constraint forces' second-order work, the weight being linear in the positions.
/// Returns omega_1 and its mode shape over all N + 1 nodes.
fn linearised_out_of_plane_mode(pin_forces: &[[f64; 3]]) -> (f64, Vec<f64>) {
    let (n, a) = (N, L / N as f64);
    let r = WEIGHT / G * a;
    let m = n - 1;
    let (mut mass, mut stiff) = (DMatrix::<f64>::zeros(m, m), DMatrix::<f64>::zeros(m, m));
    for l in 0..n {
        let f: Vec<f64> = (0..3)
            .map(|i| pin_forces[l][i] + pin_forces[l + 1][i])
            .collect();
        let tension = 0.5 * (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let k = tension / a;
        // Interior unknowns: node j (1..N-1) is index j - 1.
        let ends = [l, l + 1];
        for (p, &i) in ends.iter().enumerate() {
            for (q, &j) in ends.iter().enumerate() {
                if i == 0 || i == n || j == 0 || j == n {
                    continue;
                }
                let mm = if p == q { 2.0 } else { 1.0 } * r / 6.0;
                let kk = if p == q { k } else { -k };
                mass[(i - 1, j - 1)] += mm;
                stiff[(i - 1, j - 1)] += kk;
            }
        }
    }
    let chol = mass
        .cholesky()
        .expect("the mass matrix is positive definite");
    let l_inv = chol.l().try_inverse().unwrap();
    let reduced = &l_inv * stiff * l_inv.transpose();
    let eig = SymmetricEigen::new(reduced);
    let (i, w2) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |b, (i, &v)| if v < b.1 { (i, v) } else { b },
        );
    let z = l_inv.transpose() * eig.eigenvectors.column(i);
    let mut shape = vec![0.0; n + 1];
    for j in 1..n {
        shape[j] = z[j - 1];
    }
    (w2.sqrt(), shape)
}

/// Small out-of-plane swings of the catenary with both ends fixed: started with a
/// velocity across the plane in the first mode's shape (1 mm/s at its largest), the
/// swing's period measured from the run (zero crossings of the largest node's y, found
/// by bisection in the dense output) equals the linearised problem's 2 pi / omega_1
/// within 1e-6 of itself (measured: printed; the swing's own nonlinearity is of order its
/// amplitude squared over the span).
#[test]
fn small_out_of_plane_swings_have_the_linearised_frequency() {
    let text = fixed_scene("tolerance = 1e-12");
    let s = scene(&text);
    let init = initial_state_in_space(&s.model, &s.initial).unwrap();
    let cat = init.catenary.expect("a catenary start");
    let (omega, shape) = linearised_out_of_plane_mode(&cat.pin_forces);
    let peak = shape.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let node = shape.iter().position(|v| v.abs() == peak).unwrap();
    let v: Vec<V3> = shape.iter().map(|w| [0.0, 1e-3 * w / peak, 0.0]).collect();
    let mut stepper = stepper_from(&text, v);
    let mut pos = vec![[0.0; 3]; N + 1];
    let mut crossings = Vec::new();
    let mut last_y = 0.0;
    while crossings.len() < 9 {
        stepper.advance().unwrap();
        let (t0, t1) = stepper.span();
        let dense = stepper.dense();
        dense.positions(1.0, &mut pos);
        let y = pos[node][1];
        if t0 > 0.0 && y * last_y < 0.0 {
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                dense.positions(mid, &mut pos);
                if pos[node][1] * last_y > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            crossings.push(t0 + 0.5 * (lo + hi) * (t1 - t0));
        }
        last_y = y;
    }
    // Eight half periods from the first crossing to the ninth.
    let period = (crossings[8] - crossings[0]) / 4.0;
    let expected = 2.0 * std::f64::consts::PI / omega;
    let error = (period - expected).abs() / expected;
    eprintln!(
        "out-of-plane omega_1 = {omega:.6} rad/s: period {period:.9} s, linearised {expected:.9} s ({error:.1e})"
    );
    assert!(error < 1e-6, "period {period} s against {expected} s");
}

/// Example 1 with its right end swaying across its plane (scenes/example1_space.toml's
/// motion) over 60 s, at tolerances 1e-6, 1e-8 and 1e-10, against the run at 1e-13. The
/// tolerance is a local one (per subinterval) and the errors of some 1400 subintervals
/// add up, so the bound is 500 tol: nodes within 500 tol a and pin forces within 500 tol
/// of the largest (measured 89, 13, 2.1 tol a and 302, 37, 3.0 tol), and each factor 100
/// of tolerance gains at least a factor 10 (measured 800 and 1200). For scale, the planar
/// example 1 over the same 60 s, through its violent motion near 45 s, ends 1e4 tol off.
#[test]
fn a_scene_driven_out_of_its_plane_keeps_its_tolerance_over_60_s() {
    let shipped = include_str!("../../../scenes/example1_space.toml");
    let at = |tol: f64| {
        let text = shipped
            .replace("tolerance = 1e-10", &format!("tolerance = {tol:e}"))
            .replace("terms = 12", "")
            .replace("duration = 20.0", "duration = 60.0")
            .replace("interval = 0.1", "interval = 0.5");
        run_in_space(&text).1
    };
    let truth: Rows<3> = at(1e-13);
    let a = L / N as f64;
    let scale = truth
        .0
        .iter()
        .flat_map(|r| r.2.iter().flatten())
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let mut last = f64::INFINITY;
    for tol in [1e-6, 1e-8, 1e-10] {
        let run = at(tol);
        let (mut nodes, mut forces) = (0.0f64, 0.0f64);
        for (p, q) in run.0.iter().zip(&truth.0) {
            assert_eq!(p.0, q.0);
            for (u, w) in p.1.iter().zip(&q.1) {
                nodes = (0..3).fold(nodes, |m, i| m.max((u[i] - w[i]).abs() / a));
            }
            for (u, w) in p.2.iter().zip(&q.2) {
                forces = (0..3).fold(forces, |m, i| m.max((u[i] - w[i]).abs() / scale));
            }
        }
        let worst = nodes.max(forces);
        eprintln!(
            "tolerance {tol:e}: nodes {:.2} tol a, forces {:.2} tol",
            nodes / tol,
            forces / tol
        );
        assert!(
            nodes < 500.0 * tol && forces < 500.0 * tol,
            "tolerance {tol}: {nodes}, {forces}"
        );
        assert!(worst < last / 10.0, "tolerance {tol}: {worst} after {last}");
        last = worst;
    }
}
