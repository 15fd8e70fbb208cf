//! Snap loads in newtons ([`chain_core::snap_load`]): the elastic peak estimate
//! T_before + dv sqrt(EA mu) against elastic computations written here, which the solver
//! (inextensible links) does not make, and the estimate's wiring into a run.
//!
//! * A taut elastic bar struck at one end: the lumped-mass bar integrated by central
//!   differences at Courant number 1 is the exact d'Alembert solution of the wave equation
//!   at its nodes, so the tension behind the front is the estimate to round-off.
//! * A snap: a lumped-mass line at rest with a slack gap at its end, whose end then pulls
//!   away; with the internal damping lumped-mass codes give their segments, the peak of its
//!   mean tension over a fixed length approaches the estimate as the number of masses grows.

use chain_core::snap_load::{elastic_peak, impedance};

/// A lumped-mass elastic line along x: masses `mass` at nodes 0..=n, springs of stiffness
/// `k` that only pull (tension-only, as a line), with Kelvin-Voigt damping `damping`
/// (N s/m) while taut; node 0 is joined by spring 0 to an end whose motion is `end(t)`.
/// `x` holds each node's displacement from its place on the unstretched line (and the
/// end's from its own), so a spring's stretch is a difference of small numbers, free of
/// the round-off of positions along a long line.
struct LumpedLine {
    x: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tension: Vec<f64>,
    mass: Vec<f64>,
    k: f64,
    damping: f64,
}

impl LumpedLine {
    /// Spring tensions (spring 0 joins the end to node 0, spring j nodes j - 1 and j) and
    /// the nodes' accelerations at `t`, for the end at `end` moving at `end_v`.
    fn forces(&mut self, end: f64, end_v: f64) {
        let n = self.x.len();
        for j in 0..n {
            let (x0, v0) = if j == 0 {
                (end, end_v)
            } else {
                (self.x[j - 1], self.v[j - 1])
            };
            let stretch = self.x[j] - x0;
            self.tension[j] = if stretch > 0.0 {
                (self.k * stretch + self.damping * (self.v[j] - v0)).max(0.0)
            } else {
                0.0
            };
        }
        for j in 0..n {
            let ahead = if j + 1 < n { self.tension[j + 1] } else { 0.0 };
            self.a[j] = (ahead - self.tension[j]) / self.mass[j];
        }
    }

    /// One velocity-Verlet step of `dt` to `t + dt`, the end following `end` (position
    /// and velocity at a time).
    fn step(&mut self, t: f64, dt: f64, end: &impl Fn(f64) -> (f64, f64)) {
        for j in 0..self.x.len() {
            self.v[j] += 0.5 * dt * self.a[j];
            self.x[j] += dt * self.v[j];
        }
        let (e, ev) = end(t + dt);
        self.forces(e, ev);
        for j in 0..self.x.len() {
            self.v[j] += 0.5 * dt * self.a[j];
        }
    }
}

/// A steel wire rope's numbers: 10 m of 10 kg/m with EA = 1e9 N (c = 1e4 m/s).
const LENGTH: f64 = 10.0;
const MU: f64 = 10.0;
const EA: f64 = 1e9;

/// A taut bar (tension T0, both ends held) whose right end is set moving outwards at dv:
/// until the front comes back from the held end, every spring the front has passed
/// carries T0 + dv sqrt(EA mu), the estimate, to round-off (bound 1e-11 relative: the
/// displacements are held, not positions along a 10 m bar, so a stretch is a difference
/// of numbers of its own size; 2.5e-13 seen).
#[test]
fn struck_taut_bar_matches_the_wave_solution() {
    let (n, t0, dv) = (200usize, 5e4, 0.7);
    let h = LENGTH / n as f64;
    let (k, m) = (EA / h, MU * h);
    let c = (EA / MU).sqrt();
    let dt = h / c; // Courant number 1: the lattice's leapfrog is the exact wave solution.
    let stretch = t0 / k;
    // Node j displaced by (j + 1) stretch from the struck end; the last node is held (an
    // infinite mass); every spring carries T0.
    let mut mass = vec![m; n];
    mass[n - 1] = f64::INFINITY;
    let mut line = LumpedLine {
        x: (0..n).map(|j| (j + 1) as f64 * stretch).collect(),
        v: vec![0.0; n],
        a: vec![0.0; n],
        tension: vec![0.0; n],
        mass,
        k,
        damping: 0.0,
    };
    line.forces(0.0, 0.0);
    // From t = 0 the end moves away from the bar at dv.
    let struck = |t: f64| (-dv * t, -dv);
    let expected = elastic_peak(t0, dv, impedance(EA, MU));
    let steps = n - 2; // before the front reaches the held node
    let mut worst: f64 = 0.0;
    for s in 0..steps {
        line.step(s as f64 * dt, dt, &struck);
        // Springs 0..=s have seen the front.
        for j in 0..=s.min(n - 1) {
            let err = (line.tension[j] - expected).abs() / expected;
            worst = worst.max(err);
            assert!(
                err < 1e-11,
                "step {s}, spring {j}: tension {} N, wave solution {expected} N (relative error {err:e})",
                line.tension[j]
            );
        }
        // Ahead of the front, the bar is untouched.
        for j in s + 1..n - 1 {
            assert!(
                (line.tension[j] - t0).abs() < 1e-11 * t0,
                "step {s}, spring {j} ahead of the front: {} N, not T0 = {t0} N",
                line.tension[j]
            );
        }
    }
    eprintln!("struck bar: largest relative error behind the front {worst:e}");
}

/// A line at rest, untensioned, its end joined through a slack gap and pulled away at u:
/// when the gap closes the line snaps taut. With the internal damping of its segments
/// (Kelvin-Voigt at the segment's sqrt(k m), the critical damping lumped-mass codes
/// suggest, in order of magnitude), the peak of the mean tension over the first metre
/// approaches u sqrt(EA mu) as the masses get more: the error shrinks at each doubling
/// (6.7e-3, 8.2e-4, 1.8e-5, 2.5e-8 at 50, 100, 200, 400 masses) and is below 1e-6 at 400. (Without damping a lattice rings at its front, its
/// point peak 18 to 24 % high at any number of masses: the estimate is the continuum's.)
#[test]
fn lumped_mass_snap_approaches_the_estimate() {
    let u = 0.3;
    let span = 1.0;
    let c = (EA / MU).sqrt();
    let expected = elastic_peak(0.0, u, impedance(EA, MU));
    let mut errors = Vec::new();
    for n in [50usize, 100, 200, 400] {
        let h = LENGTH / n as f64;
        let (k, m) = (EA / h, MU * h);
        let gap = 0.5 * LENGTH / 1600.0;
        let mut mass = vec![m; n + 1];
        mass[0] = 0.5 * m;
        mass[n] = 0.5 * m;
        let mut line = LumpedLine {
            x: vec![0.0; n + 1],
            v: vec![0.0; n + 1],
            a: vec![0.0; n + 1],
            tension: vec![0.0; n + 1],
            mass,
            k,
            damping: (k * m).sqrt(),
        };
        // The end starts `gap` closer than the spring's length: slack until t = gap / u.
        let end = |t: f64| (gap - u * t, -u);
        let (e, ev) = end(0.0);
        line.forces(e, ev);
        let dt = 0.25 * h / c;
        let in_span = (span / h).round() as usize;
        let until = gap / u + 2.0 * span / c;
        let mut peak: f64 = 0.0;
        let mut t = 0.0;
        while t < until {
            line.step(t, dt, &end);
            t += dt;
            let mean = line.tension[..in_span].iter().sum::<f64>() / in_span as f64;
            peak = peak.max(mean);
        }
        errors.push((n, (peak - expected).abs() / expected));
    }
    eprintln!("lumped-mass snap, (masses, relative error of the peak mean tension): {errors:?}");
    for w in errors.windows(2) {
        assert!(
            w[1].1 < w[0].1 || w[1].1 < 1e-6,
            "the lumped-mass peak does not approach the estimate: {errors:?}"
        );
    }
    let (_, last) = errors[errors.len() - 1];
    assert!(
        last < 1e-6,
        "at 400 masses the peak is {last:e} from the estimate {expected} N: {errors:?}"
    );
}
