//! Effects beyond the seed's model (`chain_core::effects`) against analytic results:
//! a chain hanging from a fixed point with a free end (Bernoulli's frequencies), buoyancy
//! (neutral buoyancy, submerged weight) and normal added mass (the frequency shift).

use crate::common;

use common::{Stored, scene, solve, toml_list, v_shape};
use nalgebra::{DMatrix, SymmetricEigen};

/// Zeros of J0 (Abramowitz and Stegun, Table 9.5).
const J0_ZEROS: [f64; 3] = [2.404825557695773, 5.520078110286311, 8.653727912911013];

/// Times where `x` of node `k` (zero-based) crosses zero, by linear interpolation between
/// output rows (near a crossing of a sinusoid the curvature vanishes, so the error is
/// third order in the row interval).
fn crossings(rows: &[Stored], k: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for w in rows.windows(2) {
        let (x0, x1) = (w[0].nodes[k][0], w[1].nodes[k][0]);
        if (x0 > 0.0) != (x1 > 0.0) && x0 != x1 {
            out.push(w[0].t + (w[1].t - w[0].t) * x0 / (x0 - x1));
        }
    }
    out
}

/// Angular frequency from successive zero crossings (half a period apart).
fn frequency(c: &[f64]) -> f64 {
    let half_periods = (c.len() - 1) as f64;
    std::f64::consts::PI * half_periods / (c[c.len() - 1] - c[0])
}

/// The small-oscillation modes of N uniform links (length a, mass R each) hanging from a
/// fixed point with the lower end free, written independently of the solver in the links'
/// angles theta_l: node k is displaced sideways by u_k = sum_{l<k} a theta_l; the kinetic
/// energy is sum_l (R/6)(u'_l^2 + u'_l u'_{l+1} + u'_{l+1}^2) and the potential
/// sum_l (1/2) a T_l theta_l^2, T_l = g R (N - l - 1/2) the static tension at link l's
/// middle. Returns the angular frequencies (ascending) and the mode shapes in theta.
fn hanging_modes(n: usize, length: f64, g: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let a = length / n as f64;
    let r = 1.0; // The frequencies do not depend on the mass.
    let mut mu = DMatrix::<f64>::zeros(n + 1, n + 1);
    for l in 0..n {
        mu[(l, l)] += r / 3.0;
        mu[(l + 1, l + 1)] += r / 3.0;
        mu[(l, l + 1)] += r / 6.0;
        mu[(l + 1, l)] += r / 6.0;
    }
    let mut b = DMatrix::<f64>::zeros(n + 1, n);
    for k in 0..=n {
        for l in 0..k {
            b[(k, l)] = a;
        }
    }
    let m = b.transpose() * mu * &b;
    let k = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            a * g * r * ((n - i) as f64 - 0.5)
        } else {
            0.0
        }
    });
    let chol = m.cholesky().expect("mass matrix is positive definite");
    let linv = chol.l().try_inverse().expect("invertible");
    let c = &linv * k * linv.transpose();
    let eig = SymmetricEigen::new(c);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let lt_inv = linv.transpose();
    let freqs = order.iter().map(|&i| eig.eigenvalues[i].sqrt()).collect();
    let shapes = order
        .iter()
        .map(|&i| {
            (&lt_inv * eig.eigenvectors.column(i))
                .iter()
                .copied()
                .collect()
        })
        .collect();
    (freqs, shapes)
}

/// A hanging chain scene (node 1 fixed at the origin, node N+1 free) starting at rest in
/// the shape with link angles `theta`, plus `extra` TOML.
fn hanging_scene(theta: &[f64], length: f64, duration: f64, interval: f64, extra: &str) -> String {
    let n = theta.len();
    let a = length / n as f64;
    let (mut x, mut y) = (vec![0.0], vec![0.0]);
    for th in theta {
        x.push(x.last().unwrap() + a * th.sin());
        y.push(y.last().unwrap() - a * th.cos());
    }
    format!(
        r#"
[chain]
links = {n}
length = {length}
weight = 50.0
{extra}
[left]
x = "0"
y = "0"
[right]
free = true
[initial]
shape = "explicit"
x = [{}]
y = [{}]
[solver]
tolerance = 1e-11
[output]
duration = {duration}
interval = {interval}
"#,
        toml_list(&x),
        toml_list(&y)
    )
}

/// A chain hanging from a fixed point, started in one of its small-oscillation modes,
/// swings at that mode's frequency, and as N grows the frequencies approach Bernoulli's
/// omega_n = (j_{0,n}/2) sqrt(g/L) of the continuous chain.
///
/// Bounds: the measured frequency within 1e-8 of the linear one (amplitude 1e-4 rad: the
/// nonlinear shift is of order 1e-8, the crossing interpolation far below, the tolerance
/// 1e-11; measured 3e-10 to 1e-9). The distance to Bernoulli's must fall with N at every
/// doubling by at least 3x (the discrete chain converges at second order: 3.8-3.9x
/// measured) and be below 0.1 % for modes 1 and 2 at N = 40.
#[test]
fn hanging_chain_swings_at_bernoulli_frequencies_as_n_grows() {
    let (length, g) = (10.0, 9.81);
    let mut last = [f64::INFINITY; 2];
    for n in [5usize, 10, 20, 40] {
        let (freqs, shapes) = hanging_modes(n, length, g);
        for mode in 0..2 {
            let omega_b = J0_ZEROS[mode] / 2.0 * (g / length).sqrt();
            let shape = &shapes[mode];
            let peak = shape.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let theta: Vec<f64> = shape.iter().map(|v| 1e-4 * v / peak).collect();
            let periods = 3.0;
            let duration = periods * 2.0 * std::f64::consts::PI / freqs[mode];
            let s = scene(&hanging_scene(&theta, length, duration, 2e-3, ""));
            let (_, report, rows) = solve(&s, None, None);
            assert!(report.error.is_none(), "{:?}", report.error);
            let c = crossings(&rows, n);
            assert!(
                c.len() >= 5,
                "N = {n}, mode {}: {} crossings",
                mode + 1,
                c.len()
            );
            let omega = frequency(&c);
            let to_linear = (omega - freqs[mode]).abs() / freqs[mode];
            let to_bernoulli = (freqs[mode] - omega_b).abs() / omega_b;
            println!(
                "N = {n:2}, mode {}: measured {omega:.9}, linear {:.9} (rel. {to_linear:.1e}), Bernoulli {omega_b:.9} (rel. {to_bernoulli:.2e})",
                mode + 1,
                freqs[mode]
            );
            assert!(
                to_linear < 1e-8,
                "N = {n}, mode {}: {to_linear:e}",
                mode + 1
            );
            assert!(
                to_bernoulli * 3.0 < last[mode],
                "N = {n}, mode {}: {to_bernoulli:e} after {:e}",
                mode + 1,
                last[mode]
            );
            last[mode] = to_bernoulli;
        }
    }
    assert!(last[0] < 1e-3 && last[1] < 1e-3, "{last:?}");
}

/// A chain whose weight its buoyancy cancels exactly stays where it is put: a V between
/// fixed ends under water, at rest, for 10 s. Bound 1e-10 m: the net load is zero to
/// round-off (weight and uplift agree to 1e-16 relative), so nothing should move.
#[test]
fn neutrally_buoyant_chain_stays_where_it_is_put() {
    let (n, length, chord) = (10, 47.0, 35.0);
    let (x, y) = v_shape(n, length, chord);
    let mass = 50.0 / 9.81;
    let text = format!(
        r#"
[chain]
links = {n}
length = {length}
mass = {mass}
displacement = {}
[water]
level = 100.0
density = 1025.0
[left]
x = "0"
y = "0"
[right]
x = "{chord}"
y = "0"
[initial]
shape = "explicit"
x = [{}]
y = [{}]
[solver]
tolerance = 1e-10
[output]
duration = 10.0
interval = 0.5
"#,
        mass / 1025.0,
        toml_list(&x),
        toml_list(&y)
    );
    let (_, report, rows) = solve(&scene(&text), None, None);
    assert!(report.error.is_none(), "{:?}", report.error);
    let first = &rows[0].nodes;
    let mut moved = 0.0f64;
    for r in &rows {
        moved = moved.max(common::max_position_diff(first, &r.nodes));
    }
    println!("largest displacement over 10 s: {moved:e} m");
    assert!(moved < 1e-10, "moved {moved} m");
}

/// Fully under water, a chain moves exactly as the same chain in air with gravity reduced
/// to its submerged weight over its mass (same mass, same inertia): example 1's motion,
/// statics and 10 s of dynamics, against the seed's kernel on the dry scene.
/// Bound: 1e-8 of the largest end force and 1e-8 m (the two runs choose their steps for
/// the same tolerance 1e-10 with different force scales).
#[test]
fn submerged_chain_moves_as_the_dry_chain_with_its_submerged_weight() {
    let (g, rho, displacement) = (9.81, 1025.0, 0.001);
    let mass = 50.0 / g;
    let submerged = 50.0 - rho * g * displacement;
    let g_dry = submerged / mass;
    let base = |chain: &str, extra: &str| {
        format!(
            r#"
[chain]
links = 10
length = 47.0
{chain}
{extra}
[left]
x = "0"
y = "0"
[right]
x = "30 + 5*cos(0.5*t)"
y = "20 + 3*cos(1.25*t)"
[solver]
tolerance = 1e-10
[output]
duration = 10.0
interval = 0.05
"#
        )
    };
    let wet = base(
        &format!("mass = {mass}\ngravity = {g}\ndisplacement = {displacement}"),
        "[water]\nlevel = 500.0\ndensity = 1025.0",
    );
    let dry = base(&format!("mass = {mass}\ngravity = {g_dry}"), "");
    let (iw, rw, wet_rows) = solve(&scene(&wet), None, None);
    let (id, rd, dry_rows) = solve(&scene(&dry), None, None);
    assert!(rw.error.is_none() && rd.error.is_none());
    let statics = common::max_position_diff(&iw.state.nodes, &id.state.nodes);
    let scale = common::end_force_scale(&dry_rows);
    let (mut dp, mut df) = (0.0f64, 0.0f64);
    for (a, b) in wet_rows.iter().zip(&dry_rows) {
        dp = dp.max(common::max_position_diff(&a.nodes, &b.nodes));
        df = df.max(common::max_end_force_diff(&a.forces, &b.forces));
    }
    println!(
        "static shape {statics:e} m; over 10 s: positions {dp:e} m, end forces {:e} of {scale} N",
        df / scale
    );
    assert!(statics < 1e-9, "{statics}");
    assert!(dp < 1e-8, "{dp}");
    assert!(df < 1e-8 * scale, "{df}");
}

/// Normal added mass m_a per unit length on a hanging chain under water: the small
/// oscillations are sideways, normal to the links to first order, so every linear mode's
/// inertia grows by (mu + m_a)/mu while its stiffness scales with the submerged weight:
/// every frequency shifts by sqrt((w'/w) mu/(mu + m_a)), at any N. The wet run is then the
/// dry run slowed down by that factor, whatever mix of modes the start excites.
/// Bound: crossing-time ratios within 1e-6 of the factor (amplitude 1e-3 rad: tangential
/// inertia and other nonlinear terms enter at about 1e-6 relative; measured 5e-8).
#[test]
fn normal_added_mass_slows_small_oscillations_by_the_expected_factor() {
    let (g, rho, displacement, ca): (f64, f64, f64, f64) = (9.81, 1025.0, 0.002, 1.0);
    let n = 10;
    let theta: Vec<f64> = (0..n).map(|l| 1e-3 * (1.0 + 0.1 * l as f64)).collect();
    let mu = 50.0 / g;
    let ma = ca * rho * displacement;
    let submerged = 50.0 - rho * g * displacement;
    let factor = (submerged / 50.0 * mu / (mu + ma)).sqrt();
    let dry = scene(&hanging_scene(&theta, 10.0, 16.0, 1e-3, ""));
    let wet = scene(&hanging_scene(
        &theta,
        10.0,
        16.0 / factor,
        1e-3,
        &format!(
            "displacement = {displacement}\n[water]\nlevel = 100.0\ndensity = {rho}\n[added_mass]\ncoefficient = {ca}"
        ),
    ));
    let (_, r1, dry_rows) = solve(&dry, None, None);
    let (_, r2, wet_rows) = solve(&wet, None, None);
    assert!(r1.error.is_none() && r2.error.is_none());
    let (cd, cw) = (crossings(&dry_rows, n), crossings(&wet_rows, n));
    assert!(
        cd.len() >= 4 && cw.len() >= cd.len(),
        "{} {}",
        cd.len(),
        cw.len()
    );
    let mut worst = 0.0f64;
    for (td, tw) in cd.iter().zip(&cw) {
        worst = worst.max((td / tw / factor - 1.0).abs());
    }
    println!(
        "factor {factor:.9}: crossing-time ratios within {worst:.1e} of it over {} crossings",
        cd.len()
    );
    assert!(worst < 1e-6, "{worst}");
}
