//! Tolerance-driven stepping: the rescaling it relies on, its residual check, and how the
//! error of whole runs follows the tolerance.

use crate::common;

use chain_core::initial::initial_state;
use chain_core::kernel::{GenericKernel, Series};
use chain_core::scene::terms_for_tolerance;
use chain_core::stepper::{Stepper, jorba_zou_step, rescale, residual, shorten_until_accepted};
use common::*;

/// Largest difference between two series' coefficients relative to the largest
/// coefficient of each kind (positions, forces).
fn series_diff(a: &Series, b: &Series) -> f64 {
    let rel = |u: &[f64], w: &[f64]| {
        let scale = u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        u.iter()
            .zip(w)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs() / scale))
    };
    rel(&a.pos[0], &b.pos[0])
        .max(rel(&a.pos[1], &b.pos[1]))
        .max(rel(&a.force[0], &b.force[0]))
        .max(rel(&a.force[1], &b.force[1]))
}

/// One subinterval of example 1 solved with T (the first one, from the catenary).
fn first_subinterval(terms: usize, step: f64) -> (Series, chain_core::kernel::LinkConstants) {
    let s = scene(&example1(terms, step, 1.0, 0.1));
    let init = initial_state(&s.model, &s.initial).unwrap();
    let mut stepper = Stepper::new(&s.model, GenericKernel::new(10, terms), &init.state, step);
    stepper.advance().unwrap();
    (stepper.series().clone(), *stepper.constants())
}

/// Rescaling a series solved with T to 2T (and to T/3) gives what solving with that step
/// gives, to 1e-13 of each kind's largest coefficient (only rounding differs): the step
/// control may choose T after the solve.
#[test]
fn rescaling_equals_solving_at_the_new_step() {
    for m in [3, 5, 9] {
        let (mut scaled, _) = first_subinterval(m, 0.01);
        for step in [0.02, 0.01 / 3.0] {
            rescale(&mut scaled, step);
            let (direct, _) = first_subinterval(m, step);
            let d = series_diff(&scaled, &direct);
            assert!(d < 1e-13, "M = {m}, T = {step}: {d}");
        }
    }
}

/// The residual at tau = 1 is a truncation measure: doubling T multiplies it by about
/// 2^(M+1) (between 2^M and 2^(M+3) here: the leading neglected orders of the moment
/// equation, M+1 and up), and it is far below the tolerance at the Jorba-Zou step.
#[test]
fn residual_measures_truncation() {
    for m in [4, 6, 8] {
        let (mut s, c) = first_subinterval(m, 0.02);
        let r1 = residual(&s, &c).max();
        rescale(&mut s, 0.04);
        let r2 = residual(&s, &c).max();
        let ratio = r2 / r1;
        eprintln!("M = {m}: residual {r1:e} -> {r2:e}, ratio {ratio}");
        assert!(
            ratio > 2f64.powi(m as i32) && ratio < 2f64.powi(m as i32 + 3),
            "M = {m}: ratio {ratio}"
        );
        let tol = 1e-10;
        let step = jorba_zou_step(&s, &c, tol);
        rescale(&mut s, step);
        let r = residual(&s, &c).max();
        assert!(
            r < tol,
            "M = {m}: residual {r} at the Jorba-Zou step {step}"
        );
    }
}

/// A step 8 times the Jorba-Zou one fails the residual check and is shortened until it
/// passes, without a second solve; the shortened series equals a fresh solve at that step.
#[test]
fn too_long_step_is_rejected_and_shortened() {
    let m = 5;
    let tol = 1e-10;
    let (mut s, c) = first_subinterval(m, 0.01);
    let jz = jorba_zou_step(&s, &c, tol);
    let checked = shorten_until_accepted(&mut s, &c, tol, 8.0 * jz, 1e-12);
    eprintln!("{checked:?}, Jorba-Zou step {jz}");
    assert!(checked.accepted);
    assert!(checked.rejections >= 1);
    assert!(checked.residual.max() <= tol);
    assert!(checked.step < 8.0 * jz);
    let (direct, _) = first_subinterval(m, checked.step);
    let d = series_diff(&s, &direct);
    assert!(d < 1e-13, "{d}");
    // An impossible tolerance gives up instead of looping.
    let gave_up = shorten_until_accepted(&mut s, &c, 1e-30, jz, 1e-6);
    assert!(!gave_up.accepted);
}

/// Whole runs of example 1 (4 s) against a fixed-step run with M = 14, T = 0.004 s (itself
/// within 1e-12 of the independent integrator, `cross_check`): the tolerance is a local
/// one (per subinterval), so the run's errors are bounded by a small multiple of it, here
/// 10 (measured: 0.2-1.1 for end forces relative to the largest, 0.05-0.4 a for positions),
/// and fall by at least 10 for each factor 100 of tolerance.
#[test]
fn error_follows_tolerance() {
    let base = example1(14, 0.004, 4.0, 0.05);
    let (_, _, reference) = solve(&scene(&base), None, None);
    let scale = end_force_scale(&reference);
    let mut last = f64::INFINITY;
    for tol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let (_, report, rows) = solve(&scene(&with_tolerance(&base, tol, "")), None, None);
        assert!(report.completed, "{:?}", report.error);
        let mut pos: f64 = 0.0;
        let mut force: f64 = 0.0;
        for (r, q) in rows.iter().zip(&reference) {
            assert_eq!(r.t, q.t);
            pos = pos.max(max_position_diff(&r.nodes, &q.nodes));
            force = force.max(max_end_force_diff(&r.forces, &q.forces) / scale);
        }
        let st = report.steps;
        eprintln!(
            "tol {tol:e}: M = {}, {} steps ({} rejected), T in [{}, {}]: end forces {force:e}, positions {pos:e} m",
            terms_for_tolerance(tol),
            st.accepted,
            st.rejected,
            st.min_step,
            st.max_step
        );
        assert!(force < 10.0 * tol && pos < 10.0 * tol * 4.7, "tol {tol}");
        assert!(
            force < last / 10.0,
            "tol {tol}: {force} not below {last} / 10"
        );
        last = force;
    }
}

/// `max_step` caps T, and the capped run agrees with the uncapped one to the tolerance.
#[test]
fn max_step_caps_the_step() {
    let base = example1(5, 0.0125, 3.0, 0.1);
    let free = scene(&with_tolerance(&base, 1e-9, ""));
    let capped = scene(&with_tolerance(&base, 1e-9, "max_step = 0.02"));
    let (_, a, ra) = solve(&free, None, None);
    let (_, b, rb) = solve(&capped, None, None);
    assert!(a.steps.max_step > 0.05, "{:?}", a.steps);
    assert!(b.steps.max_step <= 0.02, "{:?}", b.steps);
    assert!(b.steps.accepted as f64 >= 3.0 / 0.02);
    let scale = end_force_scale(&ra);
    for (p, q) in ra.iter().zip(&rb) {
        assert!(max_end_force_diff(&p.forces, &q.forces) < 1e-9 * scale);
    }
}

/// Without `terms`, M = ceil(-ln(tol)/2 + 1) (Jorba and Zou's choice); with it, M is kept.
#[test]
fn tolerance_picks_the_order() {
    assert_eq!(terms_for_tolerance(1e-10), 13);
    assert_eq!(terms_for_tolerance(1e-3), 5);
    let base = example1(5, 0.0125, 1.0, 0.1);
    assert_eq!(scene(&with_tolerance(&base, 1e-10, "")).solver.terms, 13);
    assert_eq!(
        scene(&with_tolerance(&base, 1e-10, "terms = 7"))
            .solver
            .terms,
        7
    );
}
