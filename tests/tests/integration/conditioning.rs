//! The per-subinterval matrix's conditioning: the cheap estimate every step reports (the
//! pivot ratio of the block factorisation, `Kernel::pivot_ratio`) against the condition
//! number of the assembled matrix, and the warning a run gives when it grows large.

use crate::common;

use chain_core::block::{BlockLu, node_width};
use chain_core::kernel::{factor, link_block};
use chain_tests::reference::EndKinematics;
use chain_tests::scenes;
use common::*;
use nalgebra::DMatrix;

/// The dense matrix of Eqs. (35a-35c, 37) for link directions `dirs`, from the same link
/// blocks the factorisation reads.
fn dense(dirs: &[[f64; 2]]) -> DMatrix<f64> {
    let n = dirs.len();
    let offset = |k: usize| (0..k).map(|i| node_width(i, n)).sum::<usize>();
    let size = 4 * n;
    let mut m = DMatrix::zeros(size, size);
    for (l, &d) in dirs.iter().enumerate() {
        let block = link_block(l, n, d);
        let (w0, w1) = (node_width(l, n), node_width(l + 1, n));
        for r in 0..4 {
            for c in 0..w0 + w1 {
                let col = if c < w0 {
                    offset(l) + c
                } else {
                    offset(l + 1) + c - w0
                };
                m[(4 * l + r, col)] = block[r][c];
            }
        }
    }
    m
}

fn pivot_ratio(dirs: &[[f64; 2]]) -> f64 {
    let mut lu = BlockLu::new(dirs.len());
    factor(&mut lu, dirs).unwrap();
    lu.pivot_ratio()
}

fn condition(dirs: &[[f64; 2]]) -> f64 {
    let sv = dense(dirs).singular_values();
    sv.max() / sv.min()
}

/// Links of a chain of N links nearly straight along x: link k turned by +-eps
/// alternately (a zigzag), which is singular at eps = 0 (a chain taut or folded straight).
fn zigzag(n: usize, eps: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let a = if k % 2 == 0 { eps } else { -eps };
            [a.cos(), a.sin()]
        })
        .collect()
}

/// The estimate follows the condition number (2-norm, from the singular values of the
/// assembled matrix), as its square root. As a chain straightens (zigzag angle eps from
/// 1e-1 to 1e-6, N = 4, 10, 40) both grow without bound, the pivot ratio like 1/eps and
/// the condition number like 1/eps^2 (log-log slopes measured -1.000 and -2.000; asserted:
/// the condition's slope is twice the ratio's to 0.05); over these and 39 random
/// configurations the condition number is between 0.37 and 6.0 times the pivot ratio
/// squared (measured; asserted within [0.1, 20]). So the square of the pivot ratio
/// estimates the condition number to within a factor 10.
#[test]
fn pivot_ratio_tracks_the_condition_number() {
    let mut seed = 7u64;
    let mut rand = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for &n in &[4usize, 10, 40] {
        let epsilons = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6];
        let pr: Vec<f64> = epsilons
            .iter()
            .map(|&e| pivot_ratio(&zigzag(n, e)))
            .collect();
        let kappa: Vec<f64> = epsilons.iter().map(|&e| condition(&zigzag(n, e))).collect();
        let slope = |v: &[f64]| {
            (v[v.len() - 1] / v[v.len() - 3]).ln()
                / (epsilons[epsilons.len() - 1] / epsilons[epsilons.len() - 3]).ln()
        };
        println!(
            "N = {n}: pivot ratio {pr:?}, condition {kappa:?}, slopes {:.3} and {:.3}",
            slope(&pr),
            slope(&kappa)
        );
        assert!(slope(&kappa) < -1.9, "the zigzag must be ill-conditioned");
        assert!(
            (slope(&kappa) - 2.0 * slope(&pr)).abs() < 0.05,
            "N = {n}: slopes {} and {}",
            slope(&pr),
            slope(&kappa)
        );
        for (p, k) in pr.iter().zip(&kappa) {
            let r = k / (p * p);
            lo = lo.min(r);
            hi = hi.max(r);
        }
        for _ in 0..40 / 3 {
            let dirs: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    let a = 3.0 * rand();
                    [a.cos(), a.sin()]
                })
                .collect();
            let p = pivot_ratio(&dirs);
            let r = condition(&dirs) / (p * p);
            lo = lo.min(r);
            hi = hi.max(r);
        }
    }
    println!("condition / pivot ratio^2 in [{lo:.3e}, {hi:.3e}]");
    assert!(lo > 0.1 && hi < 20.0, "[{lo}, {hi}]");
}

/// The chain pulled taut (right end x = 35 + 10 t, y = 23 from example 1's start; the ends
/// are 47 m apart at t*): the pivot ratio stays that of a slack chain for most of the
/// run, the run warns (summary and report) once it passes the threshold (measured at
/// t* - 7.8e-4 s; asserted within the last 1e-3 s), and stops at t* with the taut-chain
/// error. Up to t* - 1e-3 s, where no warning is active, the end forces agree with the
/// independent integrator (RK4, h = 2e-5 s) to 1e-6 of their size (measured 4e-8) although
/// they have grown from 1.1e4 N to 1.9e8 N: accuracy holds while the estimate is below the
/// threshold. An ordinary run (example 1, 10 s) stays far below it (measured 15).
#[test]
fn taut_chain_warns_before_it_stops() {
    let t_star = ((47.0f64 * 47.0 - 23.0 * 23.0).sqrt() - 35.0) / 10.0;
    // Rows at six equal intervals up to t* - 1e-3 s, then the run goes on towards t*.
    let interval = (t_star - 1e-3) / 6.0;
    let text = with_tolerance(&example1(5, 0.0125, 1.0, interval), 1e-10, "terms = 5")
        .replace("\"30 + 5*cos(0.5*t)\"", "\"35 + 10*t\"")
        .replace("\"20 + 3*cos(1.25*t)\"", "23");
    let s = scene(&text);
    let (init, report, rows) = solve(&s, None, None);
    assert!(!report.completed);
    let err = report.error.clone().unwrap();
    assert!(err.contains("pulled taut"), "{err}");
    let failed_at = report.failed_at.unwrap();
    assert!((failed_at - t_star).abs() < 1e-6, "{failed_at} vs {t_star}");
    let c = report.conditioning;
    let warned = c.first_above.expect("a conditioning warning");
    println!(
        "threshold {:e}, first above at t = {warned} (t* - {:e}), largest {:e}",
        c.threshold,
        t_star - warned,
        c.max_pivot_ratio
    );
    assert!(warned < failed_at && warned > t_star - 1e-3);
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.starts_with("conditioning:"))
    );
    // Accuracy before the warning.
    assert_eq!(rows.len(), 7);
    let reference = scenes::chain(
        scenes::fixed(scenes::LEFT),
        Box::new(|t| EndKinematics {
            pos: [35.0 + 10.0 * t, 23.0],
            vel: [10.0, 0.0],
            acc: [0.0, 0.0],
        }),
    );
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(0.0, &init.state.nodes, &init.state.velocities, 2e-5, &times);
    let first = rows[0].forces[10][0].hypot(rows[0].forces[10][1]);
    for (r, smp) in rows.iter().zip(&samples) {
        let size = r.forces[10][0].hypot(r.forces[10][1]);
        let diff = max_end_force_diff(&r.forces, &smp.pin_forces);
        println!(
            "t = {:.6}: |F| = {size:.6e} N, difference {:.3e}",
            r.t,
            diff / size
        );
        assert!(diff < 1e-6 * size, "t = {}: {diff} of {size}", r.t);
    }
    let last = rows[6].forces[10][0].hypot(rows[6].forces[10][1]);
    assert!(last > 1e3 * first, "the forces grow: {first} -> {last}");
    // An ordinary run.
    let (_, ordinary, _) = solve(&scene(&example1(5, 0.0125, 10.0, 0.1)), None, None);
    assert!(ordinary.conditioning.first_above.is_none());
    assert!(ordinary.conditioning.max_pivot_ratio < 100.0);
}
