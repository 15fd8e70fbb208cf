//! Convergence in the step T at fixed order M, against the reference integrator.
//!
//! Each subinterval has exact coefficients up to tau^(M+2) in the positions, so up to
//! tau^(M+1) in the velocities and tau^M in the pin forces: the local error is O(T^(M+3))
//! in positions and O(T^(M+2)) in velocities. Over the 1/T subintervals of a fixed time the
//! velocity errors accumulate to O(T^(M+1)), which the positions inherit (a Taylor method
//! of degree M + 2 in a second-order system has global order M + 1); the pin forces inside
//! a subinterval carry their own truncation, also O(T^(M+1)). Halving T must therefore
//! divide both errors by about 2^(M+1), until they reach the reference's accuracy.

use crate::common;

use chain_tests::scenes;
use common::*;

/// Errors (positions in m, end forces relative to the largest) for each step in `steps`.
fn errors(terms: usize, steps: &[f64]) -> Vec<(f64, f64)> {
    let reference = scenes::moving_chain();
    let mut out = Vec::new();
    let mut samples = None;
    for &step in steps {
        let s = scene(&example1(terms, step, 2.0, 0.1));
        let (init, report, rows) = solve(&s, None, None);
        assert!(report.completed);
        let smp = samples.get_or_insert_with(|| {
            let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
            reference.integrate(
                0.0,
                &init.state.nodes,
                &init.state.velocities,
                2.5e-4,
                &times,
            )
        });
        let scale = end_force_scale(&rows);
        let (mut pos, mut force): (f64, f64) = (0.0, 0.0);
        for (r, sm) in rows.iter().zip(smp.iter()) {
            pos = pos.max(max_position_diff(&r.nodes, &sm.nodes));
            force = force.max(max_end_force_diff(&r.forces, &sm.pin_forces) / scale);
        }
        eprintln!("M = {terms}, T = {step}: positions {pos:e} m, end forces {force:e}");
        out.push((pos, force));
    }
    out
}

/// Observed orders between successive halvings, kept only while both errors stand above
/// ten times the reference's own error (it is good to about 1e-12 m and 1e-13 relative at
/// h = 2.5e-4 s), so 1e-11 m and 1e-11 relative.
fn observed_orders(errs: &[(f64, f64)]) -> (Vec<f64>, Vec<f64>) {
    let (mut p, mut f) = (Vec::new(), Vec::new());
    for w in errs.windows(2) {
        if w[1].0 > 1e-11 {
            p.push((w[0].0 / w[1].0).log2());
        }
        if w[1].1 > 1e-11 {
            f.push((w[0].1 / w[1].1).log2());
        }
    }
    (p, f)
}

/// Checks the observed orders against the predicted M + 1, allowing 0.5 below
/// (pre-asymptotic regime), and that at least `min_pairs` halvings were measured above the
/// floor.
fn check(terms: usize, steps: &[f64], min_pairs: usize) {
    let errs = errors(terms, steps);
    let (p, f) = observed_orders(&errs);
    eprintln!("M = {terms}: observed position orders {p:?}, force orders {f:?}");
    assert!(
        p.len() >= min_pairs && f.len() >= min_pairs,
        "too few halvings above the floor: {errs:?}"
    );
    for o in &p {
        assert!(
            *o > (terms + 1) as f64 - 0.5,
            "M = {terms}: position order {o} (expected {})",
            terms + 1
        );
    }
    for o in &f {
        assert!(
            *o > (terms + 1) as f64 - 0.5,
            "M = {terms}: force order {o} (expected {})",
            terms + 1
        );
    }
    // Below the floor the error must stay there, not grow.
    let last = errs.last().unwrap();
    assert!(last.0 < errs[0].0 && last.1 < errs[0].1);
}

#[test]
fn order_2() {
    check(2, &[0.04, 0.02, 0.01, 0.005], 3);
}

#[test]
fn order_5() {
    check(5, &[0.1, 0.05, 0.025, 0.0125], 2);
}

#[test]
fn order_8() {
    check(8, &[0.1, 0.05, 0.025, 0.0125], 1);
}
