//! Spanning subintervals: one subinterval across several host steps.
//!
//! When the host's steps are much shorter than the series' reach, the line solves one
//! subinterval on a path extrapolated from the host's last samples, answers each host step
//! from its dense output, and checks each new sample against that path. A sample off the
//! path ends the subinterval at the last sample that was on it ([`crate::stepper::Stepper::
//! truncate_at`]), and the line goes on from there with the real samples, as a step without
//! spanning would. docs/coupling.md ("Spanning subintervals") gives the bounds and why the
//! error stays within the tolerance.

use crate::numerics::TimePolynomial;

use super::Sample;

/// Samples kept for the extrapolation's fit (the newest last).
pub(super) const HISTORY: usize = 32;

/// Host steps a subinterval must be able to span (its trial length over the host's step)
/// before the line tries one: below it, each step is its own subinterval as without.
pub(super) const MIN_SPAN: f64 = 2.0;

/// Longest wait, in host steps, between tries after failures.
const MAX_WAIT: u32 = 64;

/// The host's last velocities and accelerations with their times (what the fit reads: not
/// the positions): a ring of fixed arrays, so that pushing allocates and shifts nothing.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct History {
    times: [f64; HISTORY],
    velocities: [[f64; 2]; HISTORY],
    accelerations: [Option<[f64; 2]>; HISTORY],
    /// Where the oldest is, and how many are kept.
    start: usize,
    len: usize,
}

impl History {
    pub(super) fn new() -> Self {
        Self {
            times: [0.0; HISTORY],
            velocities: [[0.0; 2]; HISTORY],
            accelerations: [None; HISTORY],
            start: 0,
            len: 0,
        }
    }

    /// Adds the host's sample at `t` (dropping the oldest when full).
    pub(super) fn push(&mut self, t: f64, sample: Sample) {
        let slot = (self.start + self.len) % HISTORY;
        if self.len == HISTORY {
            self.start = (self.start + 1) % HISTORY;
        } else {
            self.len += 1;
        }
        self.times[slot] = t;
        self.velocities[slot] = sample.xd;
        self.accelerations[slot] = sample.xdd;
    }

    /// Sample i's (0 the oldest) place in the ring.
    fn slot(&self, i: usize) -> usize {
        (self.start + i) % HISTORY
    }

    fn time(&self, i: usize) -> f64 {
        self.times[self.slot(i)]
    }

    fn velocity(&self, i: usize) -> [f64; 2] {
        self.velocities[self.slot(i)]
    }

    fn acceleration(&self, i: usize) -> Option<[f64; 2]> {
        self.accelerations[self.slot(i)]
    }

    /// The newest sample's time and velocity.
    pub(super) fn newest(&self) -> Option<(f64, [f64; 2])> {
        (self.len > 0).then(|| (self.time(self.len - 1), self.velocity(self.len - 1)))
    }
}

/// A condition of the fit: the velocity (kind 0) or acceleration (kind 1) at s = t - t_line.
type Condition = (usize, f64, [f64; 2]);

/// Conditions of the fit, and so the velocity's degree plus one.
const CONDITIONS: usize = 7;

/// The path a spanning subinterval is solved on, continued past the line's time `t`: a
/// polynomial of degree 7 in time through the coupled end's own position and velocity
/// there, `end` (so that the end's motion is continuous), whose velocity is the host's
/// sextic plus the end's offset from the host's velocity at `t`, held constant. The host's
/// sextic meets its velocities and accelerations: with accelerations, the velocity and
/// acceleration of the newest sample (at `t`), of an older one (the base) and of one
/// halfway back to it, and the acceleration of one a quarter of the way; without, the
/// velocities of seven samples spread from the base to the newest. The base is the oldest
/// sample kept within half the span's `trial` length, at least six samples back.
///
/// Why velocities and accelerations, not positions: a host's positions carry the round-off
/// of their magnitude (1e-14 m at a fairlead 100 m from the origin), which an interpolant
/// through them turns into accelerations wrong by that over the square of the base (1e-8
/// m/s^2 at 10 ms), beyond what the bounds allow at tight tolerances; velocities and
/// accelerations are of order one. Why degree 7: at tolerance 1e-9 the acceleration must
/// stay within 1e-8 m/s^2 of the host's; on a heave of 2 m at 0.6 rad/s a quartic velocity
/// holds that for 40 ms ahead, the sextic for more than the 80 ms the series reach.
///
/// After a span that ended, the end's velocity and acceleration differ from the host's by
/// up to the bounds. Fitting through the end's own would turn its velocity offset into an
/// acceleration (the offset over the fit's base), at the bound from the start; so the
/// offset is carried as a constant instead (no acceleration of its own, a position that
/// drifts by it times the time, both checked), and the acceleration starts at the host's
/// (it may jump: an inextensible chain's force jumps with it, by no more than the bound
/// allows). None with fewer than seven samples.
pub(super) fn extrapolated(
    history: &History,
    t: f64,
    end: &Sample,
    trial: f64,
) -> Option<[TimePolynomial; 2]> {
    let len = history.len;
    if len < CONDITIONS {
        return None;
    }
    let newest = len - 1;
    let base = (0..newest)
        .find(|&i| t - history.time(i) <= 0.5 * trial)
        .unwrap_or(0)
        .min(newest - (CONDITIONS - 1));
    let b = t - history.time(base);
    if !(b > 0.0) {
        return None;
    }
    let s = |i: usize| history.time(i) - t;
    let v = |i: usize| history.velocity(i);
    let k = newest - base;
    let mut conditions = [(0, 0.0, v(newest)); CONDITIONS];
    let accelerations = [newest, base, base + k / 2, base + (3 * k + 2) / 4]
        .map(|i| history.acceleration(i).map(|a| (i, a)));
    if let [Some(n), Some(o), Some(h), Some(q)] = accelerations {
        let velocity = |i: usize| (0, s(i), v(i));
        let acceleration = |(i, a): (usize, [f64; 2])| (1, s(i), a);
        conditions[1..].copy_from_slice(&[
            acceleration(n),
            velocity(o.0),
            acceleration(o),
            velocity(h.0),
            acceleration(h),
            acceleration(q),
        ]);
    } else {
        for (j, c) in conditions[1..].iter_mut().enumerate() {
            let i = base + (j * k) / (CONDITIONS - 1);
            *c = (0, s(i), v(i));
        }
    }
    // The end's offset from the host's velocity at t, carried as a constant: the path
    // starts at the end's velocity without an acceleration of its own.
    let velocity = |c: usize| {
        polynomial_through(&conditions, c, b).map(|mut d| {
            d[0] += end.xd[c] - v(newest)[c];
            d
        })
    };
    let [dx, dy] = [velocity(0)?, velocity(1)?];
    let path = |c: usize, d: [f64; CONDITIONS]| {
        let mut p = TimePolynomial {
            origin: t,
            c: [0.0; 8],
        };
        p.c[0] = end.x[c];
        for (k, dk) in d.iter().enumerate() {
            p.c[k + 1] = dk / (k + 1) as f64;
        }
        p
    };
    Some([path(0, dx), path(1, dy)])
}

/// The coefficients d_k (k = 0..7, in s) of the velocity v(s) = sum d_k s^k meeting the
/// `conditions` on coordinate `c`: v(s) = value (kind 0) or v'(s) = value (kind 1). Solved
/// in u = s / `b`, where the rows are of order one, by Gaussian elimination with partial
/// pivoting: written by hand for one 7 x 7 system (the crate carries no linear-algebra
/// dependency for its own small solves). None when the conditions do not fix it.
fn polynomial_through(
    conditions: &[Condition; CONDITIONS],
    c: usize,
    b: f64,
) -> Option<[f64; CONDITIONS]> {
    const N: usize = CONDITIONS;
    let mut m = [[0.0f64; N + 1]; N];
    for (row, &(kind, s, value)) in m.iter_mut().zip(conditions) {
        let u = s / b;
        for (k, entry) in row[..N].iter_mut().enumerate() {
            *entry = match kind {
                0 => u.powi(k as i32),
                _ if k == 0 => 0.0,
                _ => k as f64 * u.powi(k as i32 - 1),
            };
        }
        row[N] = if kind == 0 { value[c] } else { value[c] * b };
    }
    for col in 0..N {
        let pivot = (col..N).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[pivot][col].abs() < 1e-12 {
            return None;
        }
        m.swap(col, pivot);
        for i in col + 1..N {
            let f = m[i][col] / m[col][col];
            for k in col..=N {
                m[i][k] -= f * m[col][k];
            }
        }
    }
    let mut e = [0.0; N];
    for i in (0..N).rev() {
        let tail: f64 = (i + 1..N).map(|k| m[i][k] * e[k]).sum();
        e[i] = (m[i][N] - tail) / m[i][i];
    }
    // e_k = d_k b^k.
    let mut scale = 1.0;
    for ek in &mut e {
        *ek /= scale;
        scale *= b;
    }
    e.iter().all(|v| v.is_finite()).then_some(e)
}

/// How far the return to the host's samples after a span may accelerate the end, in units
/// of the acceleration bound (tol g): [`on_path`] keeps a sample's position and velocity
/// offsets from the path within what a cubic Hermite step of the host's length takes back
/// at RETURN tol g. A taut rigid line answers its end's acceleration with its whole mass,
/// so an offset of tol a (8 cm at tolerance 1e-3 on 81 m links) taken back in one 25 ms
/// step gave 7.5 times the line's tension
/// (`coupling::a_span_returns_to_the_hosts_samples_without_a_jolt`). 8: at 1 the seabed
/// line at 1e-5 and 5 ms took 101 subintervals where 8 takes 88 (no bound: 71), with
/// errors of 2.7e-5, 1.7e-5 and 1.3e-5.
const RETURN: f64 = 8.0;

/// The least offsets the return's bound allows for a host that gives accelerations, in
/// units in the last place of the sample's position and velocity: what the path's
/// evaluation (degree 7, at the host's magnitudes) and the host's own numbers round to.
/// At tolerance 1e-9 the return's bound is below them at 5 ms; the seabed line (its
/// fairlead 447 m from the origin) then takes 294, 251, 186 and 165 subintervals in 10 s at
/// 4, 16, 64 and 256 units, with fairlead errors of 9.6e-10, 1.2e-9, 8.0e-10 and 1.3e-9
/// (the free run takes 123). Without accelerations the return is a cubic step whose end
/// acceleration (and so the force it answers) takes 6 d / dt^2: 4 units there (at 64 the
/// jerked seabed line of `coupling::subintervals_span_host_steps_and_follow_a_jerk` was
/// 1.8e-7 off, against 3.8e-8 at 4 and 3.1e-8 on the host's cubic steps).
const ROUNDING: f64 = 64.0;

/// [`ROUNDING`] for a host that gives no accelerations (its cubic return's end
/// acceleration carries the offsets into the force the step answers).
const ROUNDING_CUBIC: f64 = 4.0;

/// How far a host's sample may be from the spanning path, in the measures the residual
/// check accepts for a subinterval's truncation (docs/coupling.md, "Spanning
/// subintervals"): position within tol a (the length check on the last link), velocity
/// within tol a / h (its rate check over the span's length h), acceleration within tol g
/// (the moment check's floor, for an end the chain hangs from), and the velocity's change
/// over the host's step within tol g dt (the mean acceleration over it, for a host that
/// gives no accelerations). [`on_path`] tightens the first two for the return to the
/// host's samples ([`RETURN`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Bounds {
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
}

impl Bounds {
    /// The bounds for `tolerance`, links of length `link`, gravity `gravity` (its place
    /// taken by link / h^2 without weight) and a span of length `span`.
    pub(super) fn new(tolerance: f64, link: f64, gravity: f64, span: f64) -> Self {
        let g = if gravity > 0.0 {
            gravity
        } else {
            link / (span * span)
        };
        Self {
            position: tolerance * link,
            velocity: tolerance * link / span,
            acceleration: tolerance * g,
        }
    }
}

/// Whether the host's `sample` at `t` is on `path` within `bounds`, the host's previous
/// sample at `t_prev` having velocity `xd_prev` (each coordinate's differences together,
/// as lengths).
pub(super) fn on_path(
    path: &[TimePolynomial; 2],
    bounds: &Bounds,
    (t_prev, xd_prev): (f64, [f64; 2]),
    t: f64,
    sample: &Sample,
) -> bool {
    let [px, py] = [path[0].at(t), path[1].at(t)];
    let [qx, qy] = [path[0].at(t_prev), path[1].at(t_prev)];
    // Squared lengths against squared bounds (no square roots per host step).
    let squared = |a: f64, b: f64| a * a + b * b;
    let within = |a: f64, b: f64, bound: f64| squared(a, b) <= bound * bound;
    let change = |c: usize, p: &[f64; 3], q: &[f64; 3]| (p[1] - q[1]) - (sample.xd[c] - xd_prev[c]);
    let acceleration = sample
        .xdd
        .is_none_or(|a| within(px[2] - a[0], py[2] - a[1], bounds.acceleration));
    // If the span ended at this sample, the next step would go from the path's state here
    // to the host's next sample: a Hermite step of length dt that takes a position offset d
    // and a velocity offset w back by accelerations up to 6 d / dt^2 + 4 w / dt. Half of
    // RETURN tol g each: d <= RETURN tol g dt^2 / 12, w <= RETURN tol g dt / 8, no less than
    // the units in the last place of the sample's own numbers that ROUNDING and
    // ROUNDING_CUBIC allow (a host with accelerations returns on a quintic that ends on its
    // acceleration; without, on a cubic whose end acceleration takes 6 d / dt^2).
    let dt = t - t_prev;
    let units = if sample.xdd.is_some() {
        ROUNDING
    } else {
        ROUNDING_CUBIC
    };
    let floor = |v: [f64; 2]| units * f64::EPSILON * squared(v[0], v[1]).sqrt();
    let position = bounds
        .position
        .min((RETURN * bounds.acceleration * dt * dt / 12.0).max(floor(sample.x)));
    let velocity = bounds
        .velocity
        .min((RETURN * bounds.acceleration * dt / 8.0).max(floor(sample.xd)));
    within(px[0] - sample.x[0], py[0] - sample.x[1], position)
        && within(px[1] - sample.xd[0], py[1] - sample.xd[1], velocity)
        && within(
            change(0, &px, &qx),
            change(1, &py, &qy),
            bounds.acceleration * dt,
        )
        && acceleration
}

/// The coupled end's position, velocity and acceleration on `path` at `t`, per
/// coordinate.
pub(super) fn kinematics(path: &[TimePolynomial; 2], t: f64) -> [[f64; 3]; 2] {
    [path[0].at(t), path[1].at(t)]
}

/// When the line next tries a spanning subinterval, after one failed (its first sample
/// off the path, an event inside it, a subinterval shorter than the host's step): the
/// host steps to wait and the wait after the next failure, doubling up to [`MAX_WAIT`].
/// A span that held for two samples or more starts the waits again from one.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct Retry {
    pub wait: u32,
    pub next: u32,
}

impl Retry {
    pub(super) fn new() -> Self {
        Self { wait: 0, next: 1 }
    }

    pub(super) fn failed(&mut self) {
        self.wait = self.next;
        self.next = (2 * self.next).min(MAX_WAIT);
    }

    pub(super) fn held(&mut self) {
        self.next = 1;
    }

    /// One host step without a try; whether the line may try at the next.
    pub(super) fn tick(&mut self) {
        self.wait = self.wait.saturating_sub(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A host moving harmonically (amplitude 2 m about x = 120 m, period 10 s) sampled
    /// every 20 ms, with accelerations and without: the path extrapolated from its history
    /// converges to it as the fit's reach shrinks, at the rate of a sextic velocity (errors
    /// of orders 8, 7 and 6 in position, velocity and acceleration: halving the trial
    /// length, so the base, and the time ahead divides them by 256, 128 and 64; measured
    /// 232 to 235, 117 to 118 and 59 to 60, asserted at half, 128, 64 and 32, for the
    /// higher terms and round-off), and the next sample is on the path at tolerance 1e-7
    /// while the same sample with its acceleration off by 1e-5 m/s^2, or its velocity by
    /// 1e-7 m/s, is not.
    #[test]
    fn a_smooth_host_stays_on_its_extrapolated_path() {
        let w = 2.0 * std::f64::consts::PI / 10.0;
        let at = |t: f64, acc: bool| Sample {
            x: [120.0 + 2.0 * (w * t).sin(), 0.0],
            xd: [2.0 * w * (w * t).cos(), 0.0],
            xdd: acc.then(|| [-2.0 * w * w * (w * t).sin(), 0.0]),
        };
        let dt = 0.02;
        for acc in [true, false] {
            let mut history = History::new();
            for i in 0..=40 {
                history.push(i as f64 * dt, at(i as f64 * dt, acc));
            }
            let t = 40.0 * dt;
            let error = |trial: f64| {
                let path = extrapolated(&history, t, &at(t, acc), trial).expect("samples");
                let ahead = t + 0.5 * trial;
                let [p, v, a] = path[0].at(ahead);
                let e = at(ahead, true);
                [p - e.x[0], v - e.xd[0], a - e.xdd.unwrap()[0]].map(f64::abs)
            };
            let (long, short) = (error(1.28), error(0.64));
            for (i, ratio) in [128.0, 64.0, 32.0].into_iter().enumerate() {
                assert!(
                    short[i] * ratio <= long[i],
                    "{acc} {i}: {long:?} then {short:?}"
                );
            }
            let path = extrapolated(&history, t, &at(t, acc), 0.3).expect("samples");
            let bounds = Bounds::new(1e-7, 1.0, 9.81, 0.3);
            let (last, next) = ((t, at(t, acc).xd), at(t + dt, acc));
            assert!(on_path(&path, &bounds, last, t + dt, &next), "{acc}");
            let mut jerked = at(t + dt, true);
            jerked.xdd.as_mut().unwrap()[0] += 1e-5;
            assert!(!on_path(&path, &bounds, last, t + dt, &jerked), "{acc}");
            let mut pushed = next;
            pushed.xd[0] += 1e-7;
            assert!(!on_path(&path, &bounds, last, t + dt, &pushed), "{acc}");
        }
    }
}
