//! Large N: example 1's chain and fairlead motion cut into N = 10, 20, 40, ..., 640 and
//! 1000 links (a = L/N, down to 0.047 m), with tolerance-driven steps: the link lengths are
//! kept and the end forces converge, as N grows, towards the continuous cable's.

use crate::common;

use common::*;

/// Example 1 with N links for `duration` s at tolerance 1e-8 (M = 11 from the tolerance),
/// output every 0.25 s.
fn run_links(links: usize, duration: f64) -> (chain_core::run::Report, Vec<Stored>) {
    let text = with_tolerance(&example1(5, 0.0125, duration, 0.25), 1e-8, "")
        .replace("links = 10", &format!("links = {links}"))
        .replace("terms = 5\n", "");
    let s = scene(&text);
    assert_eq!(s.model.chain.links, links);
    let (_, report, rows) = solve(&s, None, None);
    (report, rows)
}

/// For each N, the run completes with every link length within 1e-9 a (drift control), and
/// the right end's force at the output times converges with N: the differences between
/// successive N (each N twice the last) shrink by about 2 each time, an observed order of
/// convergence of 1 (measured 1.15, 1.08, 1.04, 1.02, 1.01 from the differences of
/// N = 10, 20, 40, ... 640, printed; asserted in [0.8, 1.3] from the second on); N = 1000's
/// distance to the limit extrapolated from N = 320 and 640 with that order (Richardson) is
/// the predicted one to 25 % (measured 16.5 %). The first order is
/// that of lumping the chain's weight and inertia into rigid links of length a: the
/// link's moment equation is exact, but the chain's shape is a polygon, O(a) from the
/// continuous curve in its end slope.
#[test]
fn end_forces_converge_with_n() {
    let duration = 1.0;
    let ladder = [10usize, 20, 40, 80, 160, 320, 640];
    let mut forces = Vec::new();
    for &n in &ladder {
        let (report, rows) = run_links(n, duration);
        assert!(report.completed, "N = {n}: {:?}", report.error);
        let a = 47.0 / n as f64;
        assert!(
            report.max_link_length_error < 1e-9 * a,
            "N = {n}: link length error {} m",
            report.max_link_length_error
        );
        // Right end (H, V) at every output time.
        let f: Vec<[f64; 2]> = rows.iter().map(|r| r.forces[n]).collect();
        println!(
            "N = {n:4}: {} subintervals, H, V at t = {duration} s: {:?}",
            report.subintervals,
            f.last().unwrap()
        );
        forces.push(f);
    }
    let diff = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
            .fold(0.0f64, f64::max)
    };
    let d: Vec<f64> = forces.windows(2).map(|w| diff(&w[0], &w[1])).collect();
    let orders: Vec<f64> = d.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("differences between successive N (N): {d:?}");
    println!("observed orders: {orders:?}");
    // From the pair (20, 40) / (40, 80) on.
    for (i, p) in orders.iter().enumerate().skip(1) {
        assert!(
            (0.8..1.3).contains(p),
            "order {p} from N = {} on",
            ladder[i + 1]
        );
    }
    // Richardson from N = 320, 640 with the last observed order, checked at N = 1000.
    let p = *orders.last().unwrap();
    let (f320, f640) = (&forces[5], &forces[6]);
    let (report, rows) = run_links(1000, duration);
    assert!(report.completed, "N = 1000: {:?}", report.error);
    assert!(report.max_link_length_error < 1e-9 * 0.047);
    let f1000: Vec<[f64; 2]> = rows.iter().map(|r| r.forces[1000]).collect();
    let mut worst = 0.0f64;
    for ((a, b), c) in f320.iter().zip(f640).zip(&f1000) {
        for i in 0..2 {
            let limit = b[i] + (b[i] - a[i]) / (2f64.powf(p) - 1.0);
            // Predicted distance of N = 1000 from the limit: (640/1000)^p of N = 640's.
            let predicted = (b[i] - limit) * (640.0f64 / 1000.0).powf(p);
            let actual = c[i] - limit;
            if predicted.abs() > 1e-3 {
                worst = worst.max(((actual - predicted) / predicted).abs());
            }
        }
    }
    println!(
        "N = 1000: {} subintervals; its distance to the extrapolated limit differs from the predicted by {:.1} % at most",
        report.subintervals,
        100.0 * worst
    );
    assert!(worst < 0.25, "{worst}");
}
