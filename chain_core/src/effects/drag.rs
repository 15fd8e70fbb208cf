//! Morison drag in a current: the water's resistance to a link moving through it.
//!
//! Per unit length of link l, with u(s) = r'(s) - (U(y(s)), 0) the velocity relative to the
//! current, n and e the link's unit normal and tangent:
//!
//! ```text
//! f = -c_n |u.n| (u.n) n - c_t |u.e| (u.e) e,   c_n = rho_w d C_n / 2,  c_t = rho_w pi d C_t / 2
//! ```
//!
//! (the tangential coefficient refers to the wetted perimeter pi d, as in MoorDyn). The
//! velocity of a rigid link is linear along it; the current is taken linear along it too,
//! between its values at the two nodes (exact for a uniform or linear profile U(y)). So
//! both components are linear in the fraction sigma of the link, w(sigma) = w_0 + (w_1 -
//! w_0) sigma, with w_0, w_1 their values at the nodes, and the integrals along the link are
//! closed forms in w_0, w_1 (Phi(w) = |w| w^2/3 is an antiderivative of |w| w, and
//! Psi(w) = |w| w^3/12 one of Phi; I_1 follows by parts):
//!
//! ```text
//! I_0 = int_0^1 |w| w dsigma:  s (w_0^2 + w_0 w_1 + w_1^2)/3            (same sign s)
//!                              s_1 (w_1^3 + w_0^3) / (3 (w_1 - w_0))     (opposite signs)
//! I_1 = int_0^1 sigma |w| w:   s (w_0^2/12 + w_0 w_1/6 + w_1^2/4)
//!                              s_1 (3 w_1^4 - 4 w_1^3 w_0 - w_0^4) / (12 (w_1 - w_0)^2)
//! ```
//!
//! The link's drag force is -a (c_n I_0(normal) n + c_t I_0(tangential) e) and its moment
//! about node k (the seed's sense, Eq. 10) c_n a^2 I_1(normal): only the normal part turns
//! the link. These enter the loads Q, P and the moment M of Eq. (25).
//!
//! # Series
//! Each quantity is a power series in tau: w_0, w_1 are Cauchy products of the direction's
//! series (from the positions) with the nodes' relative velocities (coefficient j needs
//! position order j + 1, known when order j is solved) and of U(y(tau)) (Taylor-mode
//! arithmetic on the profile's expression); squares, cubes and the quotient by w_1 - w_0
//! are recurrences over the orders. The drag of order j is then explicit: the matrix and
//! its one factorisation per subinterval are unchanged.
//!
//! # Zero crossings
//! |w| w = s w^2 is analytic while w keeps its sign s; where a node's normal or tangential
//! relative velocity changes sign the law has a kink (continuous first derivative, jumping
//! second), and a series carried across it would continue the wrong branch. So:
//! * each subinterval chooses each endpoint's sign s from its series: the sign of its first
//!   coefficient that is not zero to round-off (below). Where the velocity is well away
//!   from zero that is w_0; at a crossing, or at a start from rest, the first non-zero
//!   order, the branch the motion is about to take;
//! * after the step length is chosen, the polynomials w(tau) of every link's nodes are
//!   searched for the first tau in (0, 1] where s w falls below minus the zero threshold
//!   ([`first_sign_change`]: Bernstein coefficients and subdivision, so that two close
//!   crossings are not missed). The crossing stays inside the subinterval when the
//!   residual at tau = 1, with the sign of that instant, meets the tolerance (the frozen
//!   branch's error is within it; docs/physics.md, "Crossings inside a step"); otherwise
//!   the subinterval ends where that error would meet the tolerance, past the kink. The
//!   next one starts with the other branch;
//! * the residual check evaluates the drag at tau = 1 with the closed forms above and the
//!   signs of that instant, so a branch taken wrongly shows as a residual and shortens the
//!   step.
//!
//! # Starts from rest
//! A line at rest in still water starts with every relative velocity exactly zero: w =
//! w_m tau^m + ..., m >= 1. The same-sign forms are products and need nothing more. The
//! opposite-sign forms divide by w_1 - w_0, whose series then starts at order m too: they
//! are evaluated on the reduced series omega = w / tau^m, whose divisor omega_1 - omega_0
//! is not zero at tau = 0, and are tau^(2m) times those ([`PairSeries`]). Coefficient j
//! then needs omega up to j - 2m, that is w up to j - m, known when order j is solved.
//!
//! "Zero" is relative to the motion's scale, never absolute:
//! * in the kernel, a coefficient of order j counts as zero when it is at most
//!   [`ZERO_SPEED`] times the link's nodes' relative speeds through order j (round-off in
//!   the products that make it), or at most the stepper's threshold `Series::drag_zero`;
//! * the stepper's threshold is [`ZERO_SPEED`] times the chain's largest relative speed
//!   over the subinterval (the sum of the magnitudes of its coefficients,
//!   [`DragCheck::motion_scale`]). After a solve, if an endpoint's starting value lies
//!   between the threshold the kernel used and this one (a line at rest in a current of
//!   1e-12 m/s, or a node beside a fixed anchor), the subinterval is solved again with it:
//!   such a velocity takes the branch of the motion that follows instead of a crossing
//!   a fraction 1e-10 into the step;
//! * the crossing search looks for s w below minus the larger of the two thresholds, so a
//!   relative velocity that is zero for all time (a fixed node in still water) or zero to
//!   round-off is not a crossing to chase.
//!
//! With fixed steps (no step control) the crossings are not located: the error of a
//! subinterval containing one is of the order of (c_n/mu) T^2 |w'|^2 there.

use alloc::vec;
use alloc::vec::Vec;

use crate::effect_terms::{NodeVelocities, drag_order};
use crate::kernel::Series;
use crate::model::ChainProps;
pub use crate::model::{Current, Drag};

/// Whether the current is the same at every node (none, or uniform): a rigid link's
/// tangential relative velocities are then equal at its nodes, to round-off, and the solve
/// takes their mean for both ([`drag_order`]).
fn tangential_pairs_equal(props: &ChainProps) -> bool {
    !matches!(props.current, Some(Current::Profile(_)))
}

/// The sum of |c_i| over a series' coefficients (the crossing search's bound).
fn abs_sum(c: &[f64]) -> f64 {
    c.iter().map(|v| v.abs()).sum()
}

/// Orders the drag's pair series hold in the hand-written kernel: every M accepted.
const PAIR: usize = crate::numerics::MAX_TERMS + 1;

/// The series of t over a subinterval, t0 + T tau, for an expression in (y, t): `out`
/// holds its first `out.len()` coefficients.
pub fn time_series(t0: f64, step: f64, out: &mut [f64]) {
    out.fill(0.0);
    if let Some(c) = out.get_mut(0) {
        *c = t0;
    }
    if let Some(c) = out.get_mut(1) {
        *c = step;
    }
}

/// The drag's running series over one subinterval, as the kernel for effects builds them
/// order by order: each node's velocity relative to the current, each link's pair series
/// and I_0 series.
#[derive(Clone, Debug)]
pub struct DragState {
    /// Relative velocities of each node (m/s): `ux[k*(M+1) + i]`.
    ux: Vec<f64>,
    uy: Vec<f64>,
    /// The current's series at each node, the series of t, and the expression's work area.
    cur: Vec<f64>,
    time: Vec<f64>,
    work: Option<crate::expr::TaylorWork>,
    /// Normal and tangential pair series of each link.
    normal: Vec<PairSeries<PAIR>>,
    tangential: Vec<PairSeries<PAIR>>,
    /// I_0 series of each link, normal and tangential: `i0n[l*(M+1) + i]`.
    i0n: Vec<f64>,
    i0t: Vec<f64>,
    /// Whether the current is the same at every node (none, or uniform): a rigid link's
    /// tangential relative velocities are then equal at its nodes ([`drag_order`]).
    rigid: bool,
}

impl DragState {
    pub fn new(props: &ChainProps, terms: usize) -> Self {
        let (n, f) = (props.links, terms + 1);
        Self {
            ux: vec![0.0; (n + 1) * f],
            uy: vec![0.0; (n + 1) * f],
            cur: vec![0.0; (n + 1) * f],
            time: vec![0.0; f],
            work: match &props.current {
                Some(Current::Profile(e)) => Some(e.work(f)),
                _ => None,
            },
            normal: vec![PairSeries::ZERO; n],
            tangential: vec![PairSeries::ZERO; n],
            i0n: vec![0.0; n * f],
            i0t: vec![0.0; n * f],
            rigid: tangential_pairs_equal(props),
        }
    }

    /// The subinterval's start at `t0`, of length `step`: the series of t for a current
    /// that varies in time.
    pub fn start(&mut self, t0: f64, step: f64) {
        time_series(t0, step, &mut self.time);
    }

    /// Order j of every node's velocity relative to the current, u = r' - (U, 0), from the
    /// positions' order j + 1 (known when order j is solved) of `x`, `y` (coefficients
    /// `x[k*(M+3) + i]`); `inv_t` = 1 / T.
    pub fn relative_velocities(
        &mut self,
        current: Option<&Current>,
        x: &[f64],
        y: &[f64],
        j: usize,
        inv_t: f64,
    ) -> Result<(), crate::kernel::KernelError> {
        let fl = self.time.len();
        let pl = fl + 2;
        let nodes = self.ux.len() / fl;
        for k in 0..nodes {
            let u = match current {
                None => 0.0,
                Some(Current::Uniform(u)) if j == 0 => *u,
                Some(Current::Uniform(_)) => 0.0,
                Some(Current::Profile(e)) => {
                    let work = self.work.as_mut().expect("work for a profile");
                    let out = &mut self.cur[k * fl..k * fl + j + 1];
                    let time = &self.time[..j + 1];
                    e.taylor(&[&y[k * pl..k * pl + j + 1], time], out, work)
                        .map_err(|_| crate::kernel::KernelError::Current { node: k + 1 })?;
                    out[j]
                }
            };
            self.ux[k * fl + j] = (j + 1) as f64 * x[k * pl + j + 1] * inv_t - u;
            self.uy[k * fl + j] = (j + 1) as f64 * y[k * pl + j + 1] * inv_t;
        }
        Ok(())
    }

    /// Order j of link l's drag force and moment ([`crate::effect_terms::drag_order`]),
    /// from its nodes' relative velocities; an error names the link and order when the
    /// series is not finite there.
    #[inline(always)]
    pub fn link_order(
        &mut self,
        l: usize,
        j: usize,
        zero: f64,
        directions: (&[f64], &[f64], f64),
        coefficients: (f64, f64, f64),
    ) -> Result<[f64; 3], crate::kernel::KernelError> {
        let fl = self.time.len();
        let (k0, k1) = (l, l + 1);
        let (ux, uy) = (&self.ux, &self.uy);
        let u = NodeVelocities {
            near: [&ux[k0 * fl..(k0 + 1) * fl], &uy[k0 * fl..(k0 + 1) * fl]],
            far: [&ux[k1 * fl..(k1 + 1) * fl], &uy[k1 * fl..(k1 + 1) * fl]],
        };
        let [fx, fy, mo] = drag_order(
            &mut self.normal[l],
            &mut self.tangential[l],
            &mut self.i0n[l * fl..(l + 1) * fl],
            &mut self.i0t[l * fl..(l + 1) * fl],
            u,
            zero,
            j,
            directions,
            coefficients,
            self.rigid,
        );
        if !(fx + fy + mo).is_finite() {
            return Err(crate::kernel::KernelError::Drag {
                link: l + 1,
                order: j,
            });
        }
        Ok([fx, fy, mo])
    }

    /// The branch signs the solve used, 4 per link ([`crate::kernel::Series::signs`]).
    pub fn record_signs(&self, signs: &mut [f64]) {
        for l in 0..self.normal.len() {
            let (pn, pt) = (&self.normal[l], &self.tangential[l]);
            for (e, v) in [pn.s0, pn.s1, pt.s0, pt.s1].into_iter().enumerate() {
                signs[4 * l + e] = v;
            }
        }
    }
}

pub use crate::effect_terms::{PairSeries, ZERO_SPEED, exact_integrals, integrals_at};

pub use crate::events::first_sign_change;

#[cfg(test)]
mod tests {
    use super::*;

    /// A pair of equal endpoint series (the tangential pair of a rigid link in still
    /// water) takes one product for its I_0: the same, to round-off (1e-15 of its
    /// magnitude), as a pair whose endpoints differ by one unit in the last place, which
    /// takes the closed form's three products; on both branches and from rest.
    #[test]
    fn equal_endpoints_give_the_closed_forms_integral() {
        for series in [
            [0.4f64, -0.3, 0.2, 0.05, -0.01, 0.003],
            [-0.7, 0.1, 0.02, -0.03, 0.004, 0.0],
            [0.0, 0.0, 0.5, -0.2, 0.1, 0.01],
        ] {
            let (mut equal, mut apart) = (PairSeries::<8>::ZERO, PairSeries::<8>::ZERO);
            for (j, &v) in series.iter().enumerate() {
                let speed = v.abs();
                equal.push(j, v, v, speed, 0.0);
                apart.push(j, v, v + v * f64::EPSILON, speed, 0.0);
                let [a, _] = equal.integrals(j, false);
                let [b, _] = apart.integrals(j, false);
                let size = series.iter().map(|c| c * c).sum::<f64>();
                assert!(
                    (a - b).abs() <= 1e-15 * size,
                    "{series:?} order {j}: {a} {b}"
                );
            }
        }
    }

    /// The closed forms against a fine midpoint rule, for both branches (bound 1e-9: the
    /// rule's error with 10^5 panels and a kink).
    #[test]
    fn closed_forms_match_quadrature() {
        for &(w0, w1) in &[
            (0.3, 1.2),
            (-0.7, -0.2),
            (-0.5, 0.9),
            (1.1, -0.4),
            (0.0, 0.8),
        ] {
            let m = 100_000;
            let (mut i0, mut i1) = (0.0, 0.0);
            for k in 0..m {
                let s = (k as f64 + 0.5) / m as f64;
                let w: f64 = w0 + (w1 - w0) * s;
                i0 += w.abs() * w / m as f64;
                i1 += s * w.abs() * w / m as f64;
            }
            let [e0, e1] = exact_integrals(w0, w1);
            assert!(
                (e0 - i0).abs() < 1e-9 && (e1 - i1).abs() < 1e-9,
                "{w0} {w1}"
            );
        }
    }

    /// The crossing search's bound is sound: on 4000 random links (difference and relative
    /// velocity series of degree 7 from a fixed linear congruential sequence, their higher
    /// orders scaled down by 0.05 to 0.3 an order as a subinterval's series are, half of
    /// them moving well clear of zero), every endpoint that `DragCheck::one_signed` skips
    /// has no sign change of s w + zero on [0, 1] by the full search (12 459 of the 32 000
    /// endpoint-sign pairs are skipped). Bounds: no skipped endpoint with a crossing; at
    /// least a quarter skipped, or the test would pass with a bound that skips nothing.
    #[test]
    fn crossing_bound_skips_only_endpoints_without_a_crossing() {
        let terms = 6;
        let len = terms + 2;
        let mut check = DragCheck::new(None, 1, terms);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut skipped, mut total) = (0, 0);
        for _ in 0..4000 {
            let decay = 0.05 + 0.25 * next().abs();
            // Half the links move well clear of zero (a leading velocity of 3 m/s).
            let lead = if next() > 0.0 { 3.0 } else { 0.0 };
            for i in 0..len {
                let w = decay.powi(i as i32);
                let first = if i == 0 { 1.0 } else { 0.0 };
                check.da[i] = next() * w + first;
                check.db[i] = next() * w;
                for k in 0..2 {
                    check.vx[k * len + i] = next() * w + lead * first;
                    check.vy[k * len + i] = next() * w + lead * first;
                }
            }
            let mut sums = [[abs_sum(&check.da[..len]), abs_sum(&check.db[..len])]; 3];
            for (side, k) in [(1, 0), (2, 1)] {
                sums[side] = [
                    abs_sum(&check.vx[k * len..(k + 1) * len]),
                    abs_sum(&check.vy[k * len..(k + 1) * len]),
                ];
            }
            let (inv_a, zero) = (0.9, 1e-10);
            for which in ENDPOINTS {
                for s in [1.0, -1.0] {
                    total += 1;
                    if !check.one_signed(inv_a, 0, which, &sums, s, zero) {
                        continue;
                    }
                    skipped += 1;
                    check.endpoint(inv_a, 0, which);
                    let w: Vec<f64> = check
                        .w
                        .iter()
                        .enumerate()
                        .map(|(j, v)| s * v + if j == 0 { zero } else { 0.0 })
                        .collect();
                    assert_eq!(crate::events::first_sign_change(&w, 0.0), None, "{w:?}");
                }
            }
        }
        println!("{skipped} of {total} endpoints skipped by the bound");
        assert!(4 * skipped > total, "{skipped} of {total} skipped");
    }

    /// The running series of [`PairSeries`] are those of the closed forms along a path:
    /// for polynomial endpoint velocities, the series of I_0, I_1 summed at tau = 0.3 agree
    /// with the closed forms at the velocities of that instant, on both branches (bound
    /// 1e-12: 30 orders of series whose ratio to the nearest singularity is below 0.5).
    #[test]
    fn running_series_match_the_closed_forms() {
        let k = 30;
        for &(a0, a1, b0, b1) in &[
            (0.5, 0.3, 0.8, -0.2),
            (-0.6, 0.1, 0.9, 0.4),
            (1.0, -0.5, -0.7, 0.2),
        ] {
            let mut p = PairSeries::<31>::ZERO;
            let mut sums = [0.0; 2];
            let tau: f64 = 0.3;
            for j in 0..=k {
                let v0 = [a0, a1].get(j).copied().unwrap_or(0.0);
                let v1 = [b0, b1].get(j).copied().unwrap_or(0.0);
                p.push(j, v0, v1, v0.abs().max(v1.abs()), 0.0);
                let [i0, i1] = p.integrals(j, true);
                sums[0] += i0 * tau.powi(j as i32);
                sums[1] += i1 * tau.powi(j as i32);
            }
            let exact = exact_integrals(a0 + a1 * tau, b0 + b1 * tau);
            assert!(
                (sums[0] - exact[0]).abs() < 1e-12 && (sums[1] - exact[1]).abs() < 1e-12,
                "{sums:?} {exact:?}"
            );
        }
    }
}

/// The drag's checks between the kernel's solves: the motion's scale and the threshold of
/// zero ("Starts from rest"), the first sign change of the nodes' relative velocities in a
/// subinterval, and the drag at tau = 1 for the residual check. Buffers are allocated once.
#[derive(Clone, Debug)]
pub struct DragCheck {
    /// Relative velocity series of each node (m/s), degree M + 1: `vx[k*(M+2) + i]`.
    vx: Vec<f64>,
    vy: Vec<f64>,
    /// Current series at one node, the series of t, and the expression's work area.
    cur: Vec<f64>,
    time: Vec<f64>,
    work: Option<crate::expr::TaylorWork>,
    /// One endpoint's w(tau), degree M + 1.
    w: Vec<f64>,
    /// The root search for polynomials of w's degree, M + 1.
    sign_changes: crate::events::SignChanges,
    /// The link's difference series d(tau) = r_{l+1} - r_l, degree M + 1, taken once per
    /// link for its four endpoints.
    da: Vec<f64>,
    db: Vec<f64>,
    /// [`Self::motion_scale`] of the last [`Self::velocities`].
    scale: f64,
    /// Each node's sums of |u_x| and of |u_y| over the coefficients, from the last
    /// [`Self::velocities`], for [`Self::one_signed`]'s bounds.
    abs_sums: Vec<[f64; 2]>,
    terms: usize,
}

/// Which relative velocity of a link: (normal or tangential, near node or far node).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Endpoint {
    pub normal: bool,
    pub far: bool,
}

/// The four endpoints in the order of [`crate::kernel::Series::signs`].
pub const ENDPOINTS: [Endpoint; 4] = [
    Endpoint {
        normal: true,
        far: false,
    },
    Endpoint {
        normal: true,
        far: true,
    },
    Endpoint {
        normal: false,
        far: false,
    },
    Endpoint {
        normal: false,
        far: true,
    },
];

/// From `tau`, where the polynomial `c` has fallen just below zero (by the crossing band),
/// back to its root: at most three Newton steps, each kept only while it stays in
/// (0, tau] and brings the value closer to zero.
fn back_to_the_root(c: &[f64], tau: f64) -> f64 {
    let value_slope = |t: f64| {
        let (mut v, mut d) = (0.0, 0.0);
        for &ci in c.iter().rev() {
            d = d * t + v;
            v = v * t + ci;
        }
        (v, d)
    };
    let mut t = tau;
    let (mut v, mut d) = value_slope(t);
    for _ in 0..3 {
        if d == 0.0 || v == 0.0 {
            break;
        }
        let next = t - v / d;
        if !(next > 0.0 && next <= tau) {
            break;
        }
        let (vn, dn) = value_slope(next);
        if vn.abs() >= v.abs() {
            break;
        }
        (t, v, d) = (next, vn, dn);
    }
    t
}

/// Link l's drag coefficient (per unit length) for the component of `which`.
fn coefficient(props: &ChainProps, l: usize, which: Endpoint) -> f64 {
    if which.normal {
        props.drag_n[l]
    } else {
        props.drag_t[l]
    }
}

impl DragCheck {
    /// Link l's share of the residual at tau = 1 ([`crate::effects::kernel::residual`]):
    /// the closed-form drag at that instant's relative velocities, as the increments of the
    /// residual's (35a), (35b) and moment (35c) rows, T^2 F / R and T^2 c_n a^2 I_1 / (R a).
    /// `nodes` holds each node's tau-velocity x' and height y and tau-velocity y' at tau = 1
    /// (near, far), `direction` the link's (cos, sin), `t_end` the time at tau = 1.
    pub fn link_at_end(
        &mut self,
        current: Option<&Current>,
        t_end: f64,
        nodes: [[f64; 3]; 2],
        [c, sn]: [f64; 2],
        (cn, ct, a, inv_a): (f64, f64, f64, f64),
        (t2, inv_r, inv_t): (f64, f64, f64),
    ) -> [f64; 3] {
        let dot = |u: [f64; 2], w: [f64; 2]| u[0] * w[0] + u[1] * w[1];
        let [near, far] = nodes;
        let u0 = [
            near[0] * inv_t - self.current_at(current, near[1], t_end),
            near[2] * inv_t,
        ];
        let u1 = [
            far[0] * inv_t - self.current_at(current, far[1], t_end),
            far[2] * inv_t,
        ];
        let nrm = [-sn, c];
        let tan = [c, sn];
        let [i0n, i1n] = exact_integrals(dot(nrm, u0), dot(nrm, u1));
        let [i0t, _] = exact_integrals(dot(tan, u0), dot(tan, u1));
        let f_drag = [
            -a * (cn * i0n * nrm[0] + ct * i0t * tan[0]),
            -a * (cn * i0n * nrm[1] + ct * i0t * tan[1]),
        ];
        [
            t2 * f_drag[0] * inv_r,
            t2 * f_drag[1] * inv_r,
            t2 * cn * a * a * i1n * inv_r * inv_a,
        ]
    }

    pub fn new(current: Option<&Current>, links: usize, terms: usize) -> Self {
        let len = terms + 2;
        Self {
            vx: vec![0.0; (links + 1) * len],
            vy: vec![0.0; (links + 1) * len],
            cur: vec![0.0; len],
            time: vec![0.0; len],
            work: match current {
                Some(Current::Profile(e)) => Some(e.work(len)),
                _ => None,
            },
            w: vec![0.0; len],
            da: vec![0.0; len],
            db: vec![0.0; len],
            sign_changes: crate::events::SignChanges::new(len - 1),
            scale: 0.0,
            abs_sums: vec![[0.0; 2]; links + 1],
            terms,
        }
    }

    /// The current at height `y` (m) and time `t` (s), in m/s.
    pub fn current_at(&mut self, current: Option<&Current>, y: f64, t: f64) -> f64 {
        match current {
            None => 0.0,
            Some(Current::Uniform(u)) => *u,
            Some(Current::Profile(e)) => {
                let work = self.work.as_mut().expect("work for a profile");
                let (input, time) = ([y], [t]);
                let mut out = [0.0];
                e.taylor(&[&input, &time], &mut out, work)
                    .map_or(f64::NAN, |_| out[0])
            }
        }
    }

    /// Relative velocity series of every node from `series` (degree M + 1), for
    /// [`Self::motion_scale`] and [`Self::first_crossing`] (again after every solve).
    pub fn velocities(&mut self, current: Option<&Current>, series: &Series) {
        let len = self.terms + 2;
        let pl = series.position_len();
        let inv_t = 1.0 / series.step;
        time_series(series.t0, series.step, &mut self.time);
        // The current's series: the same at every node unless it is a profile.
        self.cur.fill(0.0);
        if let Some(Current::Uniform(u)) = current {
            self.cur[0] = *u;
        }
        let vx = self.vx.chunks_exact_mut(len);
        let vy = self.vy.chunks_exact_mut(len);
        let nodes = series.pos[0]
            .chunks_exact(pl)
            .zip(series.pos[1].chunks_exact(pl));
        for ((x, y), (vx, vy)) in nodes.zip(vx.zip(vy)) {
            if let Some(Current::Profile(e)) = current {
                let work = self.work.as_mut().expect("work for a profile");
                if e.taylor(&[y, &self.time], &mut self.cur, work).is_err() {
                    self.cur.fill(f64::NAN);
                }
            }
            let rows = vx.iter_mut().zip(vy.iter_mut()).zip(&self.cur);
            for (i, ((vx, vy), c)) in rows.enumerate() {
                let order = (i + 1) as f64;
                *vx = order * x[i + 1] * inv_t - c;
                *vy = order * y[i + 1] * inv_t;
            }
        }
        // The motion's scale, once per set of velocities.
        let mut scale = 0.0f64;
        let nodes = self.vx.chunks_exact(len).zip(self.vy.chunks_exact(len));
        for ((vx, vy), sums) in nodes.zip(&mut self.abs_sums) {
            let s: f64 = vx.iter().zip(vy).map(|(x, y)| x.abs() + y.abs()).sum();
            scale = scale.max(s);
            *sums = [abs_sum(vx), abs_sum(vy)];
        }
        self.scale = scale;
    }

    /// Fills `self.da`, `self.db` with link l's difference series d = r_{l+1} - r_l.
    fn link_difference(&mut self, series: &Series, l: usize) {
        let len = self.terms + 2;
        let pl = series.position_len();
        let (x0, x1) = (
            &series.pos[0][l * pl..l * pl + len],
            &series.pos[0][(l + 1) * pl..(l + 1) * pl + len],
        );
        let (y0, y1) = (
            &series.pos[1][l * pl..l * pl + len],
            &series.pos[1][(l + 1) * pl..(l + 1) * pl + len],
        );
        for i in 0..len {
            self.da[i] = x1[i] - x0[i];
            self.db[i] = y1[i] - y0[i];
        }
    }

    /// Fills `self.w` with link l's relative velocity `which` as a polynomial in tau: the
    /// Cauchy product of the link's direction d (from [`Self::link_difference`]) with the
    /// node's relative velocity, over a_l (the normal n = (-d_y, d_x) / a_l, the tangent
    /// d / a_l).
    fn endpoint(&mut self, inv_a: f64, l: usize, which: Endpoint) {
        let len = self.terms + 2;
        let k = if which.far { l + 1 } else { l };
        let (ux, uy) = (
            &self.vx[k * len..(k + 1) * len],
            &self.vy[k * len..(k + 1) * len],
        );
        let (da, db) = (&self.da[..len], &self.db[..len]);
        // u reversed (u_{j-i} beside d_i): the same terms in the same order, without a
        // bounds check per term.
        for (j, w) in self.w[..len].iter_mut().enumerate() {
            let mut acc = 0.0;
            let pairs = da[..=j].iter().zip(&db[..=j]);
            let velocities = ux[..=j].iter().rev().zip(uy[..=j].iter().rev());
            if which.normal {
                for ((&dai, &dbi), (&x, &y)) in pairs.zip(velocities) {
                    acc += -dbi * x + dai * y;
                }
            } else {
                for ((&dai, &dbi), (&x, &y)) in pairs.zip(velocities) {
                    acc += dai * x + dbi * y;
                }
            }
            *w = acc * inv_a;
        }
    }

    /// Whether link l's relative velocity `which`, w(tau) = sum_j w_j tau^j (the Cauchy
    /// product of [`Self::endpoint`]), keeps s w + zero > 0 on all of [0, 1] by a bound
    /// alone, before its product is formed: w_0 is the product's first term, and
    /// sum_{j>=1} |w_j| <= (sum |d| sum |u| - |d_0| |u_0|) / a over the two products of
    /// the normal's or the tangent's components (`sums`: |dA|, |dB|, then the near and
    /// the far node's |u_x|, |u_y|). Such an endpoint has no crossing: [`first_crossing`]
    /// would clear it after the product (`crate::events`), to the same answer. The bound
    /// is taken with a margin of 1e-12 of itself, for its rounding.
    ///
    /// [`first_crossing`]: Self::first_crossing
    fn one_signed(
        &self,
        inv_a: f64,
        l: usize,
        which: Endpoint,
        sums: &[[f64; 2]; 3],
        s: f64,
        zero: f64,
    ) -> bool {
        let len = self.terms + 2;
        let k = if which.far { l + 1 } else { l };
        let (ux, uy) = (self.vx[k * len], self.vy[k * len]);
        let (da, db) = (self.da[0], self.db[0]);
        let [sa, sb] = sums[0];
        let [sx, sy] = sums[if which.far { 2 } else { 1 }];
        // The normal pairs dB with u_x and dA with u_y; the tangent dA with u_x, dB with u_y.
        let (w0, rest) = if which.normal {
            (
                (-db * ux + da * uy) * inv_a,
                (sb * sx - db.abs() * ux.abs()) + (sa * sy - da.abs() * uy.abs()),
            )
        } else {
            (
                (da * ux + db * uy) * inv_a,
                (sa * sx - da.abs() * ux.abs()) + (sb * sy - db.abs() * uy.abs()),
            )
        };
        s * w0 + zero > rest * inv_a * (1.0 + 1e-12)
    }

    /// The chain's motion scale over the subinterval (m/s), computed by the last
    /// [`Self::velocities`]: the largest over the nodes of the sum of the magnitudes of
    /// their relative velocity coefficients (|u_x| + |u_y|), a bound of their relative
    /// speeds on tau in [0, 1].
    pub fn motion_scale(&self) -> f64 {
        self.scale
    }

    /// After a solve with `series.drag_zero` as the threshold: the threshold to solve the
    /// subinterval again with, if an endpoint's starting value is above the one the kernel
    /// used (the larger of `series.drag_zero` and [`ZERO_SPEED`] times the link's nodes'
    /// starting speeds) but at most [`ZERO_SPEED`] times the chain's motion over the
    /// subinterval ([`Self::motion_scale`]). See the module's "Starts from rest". Also
    /// leaves the velocities for [`Self::motion_scale`].
    pub fn resolve_threshold(&mut self, props: &ChainProps, series: &Series) -> Option<f64> {
        self.velocities(props.current.as_ref(), series);
        let threshold = ZERO_SPEED * self.motion_scale();
        if threshold <= series.drag.zero {
            return None;
        }
        let len = self.terms + 2;
        let pl = series.position_len();
        let size = |k: usize| self.vx[k * len].abs() + self.vy[k * len].abs();
        for l in 0..series.links {
            let used = series.drag.zero.max(ZERO_SPEED * size(l).max(size(l + 1)));
            let d = [
                series.pos[0][(l + 1) * pl] - series.pos[0][l * pl],
                series.pos[1][(l + 1) * pl] - series.pos[1][l * pl],
            ];
            for which in ENDPOINTS {
                if coefficient(props, l, which) == 0.0 {
                    continue;
                }
                let k = if which.far { l + 1 } else { l };
                let (ux, uy) = (self.vx[k * len], self.vy[k * len]);
                let w = if which.normal {
                    -d[1] * ux + d[0] * uy
                } else {
                    d[0] * ux + d[1] * uy
                } * props.inv_a[l];
                if w.abs() > used && w.abs() <= threshold {
                    return Some(threshold);
                }
            }
        }
        None
    }

    /// The first tau in (0, 1] of the subinterval in `series` where a submerged link's
    /// relative velocity leaves the branch the kernel took (`series.signs`): where s w(tau)
    /// falls below -zero ([`first_sign_change`] of s w + zero), zero the larger of the
    /// kernel's threshold `series.drag_zero` and [`ZERO_SPEED`] times the chain's motion
    /// over the subinterval. An endpoint the kernel left undecided (zero through order M)
    /// takes the sign of its first coefficient above zero, if any. From the velocities of
    /// the last [`Self::velocities`] or [`Self::resolve_threshold`] on these series.
    pub fn first_crossing(&mut self, props: &ChainProps, series: &Series) -> Option<f64> {
        let zero = series.drag.zero.max(ZERO_SPEED * self.motion_scale());
        let len = self.terms + 2;
        // A rigid link's tangential relative velocities are one (to round-off, and the
        // solve took their mean, `crate::effect_terms::drag_order`) unless the current
        // varies along it: the far node's is not searched again.
        let rigid = tangential_pairs_equal(props);
        let mut first: Option<f64> = None;
        for l in 0..series.links {
            let mut difference = false;
            // Sums of the magnitudes of the link's difference coefficients and of its
            // nodes' relative velocity coefficients, for the bound below.
            let mut sums = [[0.0f64; 2]; 3];
            for (e, which) in ENDPOINTS.into_iter().enumerate() {
                if coefficient(props, l, which) == 0.0 || (rigid && !which.normal && which.far) {
                    continue;
                }
                if !difference {
                    self.link_difference(series, l);
                    difference = true;
                    sums[0] = [abs_sum(&self.da[..len]), abs_sum(&self.db[..len])];
                    sums[1] = self.abs_sums[l];
                    sums[2] = self.abs_sums[l + 1];
                }
                let s = series.drag.signs[4 * l + e];
                if s != 0.0 && self.one_signed(props.inv_a[l], l, which, &sums, s, zero) {
                    continue;
                }
                self.endpoint(props.inv_a[l], l, which);
                let s = match series.drag.signs[4 * l + e] {
                    0.0 => match self.w.iter().find(|v| v.abs() > zero) {
                        Some(v) => v.signum(),
                        None => continue,
                    },
                    s => s,
                };
                for v in self.w.iter_mut() {
                    *v *= s;
                }
                self.w[0] += zero;
                if let Some(tau) = self.sign_changes.first(&self.w, 0.0) {
                    // Cut where s w itself is zero, not at the band's edge: the next
                    // subinterval then starts with w zero to round-off.
                    self.w[0] -= zero;
                    let tau = back_to_the_root(&self.w, tau);
                    first = Some(first.map_or(tau, |f: f64| f.min(tau)));
                }
            }
        }
        first
    }
}
