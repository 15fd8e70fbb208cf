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
//! * each subinterval fixes the signs at its start (the sign of w_0 at tau = 0; when that
//!   is zero to round-off, the sign the motion takes it to: from the end of the previous
//!   subinterval, or from the next order of the series at a start from rest);
//! * after the step length is chosen, the polynomials w(tau) of every link's nodes are
//!   searched for their first sign change in (0, 1] ([`first_sign_change`]: Bernstein
//!   coefficients and subdivision, so that two close crossings are not missed), and the
//!   subinterval is cut there: the next one starts at the kink with the other branch;
//! * the residual check evaluates the drag at tau = 1 with the closed forms above and the
//!   signs of that instant, so a branch taken wrongly (a start from rest where two nodes
//!   leave in opposite directions) shows as a residual and shortens the step.
//!
//! With fixed steps (no step control) the crossings are not located: the error of a
//! subinterval containing one is of the order of (c_n/mu) T^2 |w'|^2 there.

/// Drag coefficients of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drag {
    /// Normal coefficient C_n (on the diameter).
    pub normal: f64,
    /// Tangential coefficient C_t (on the perimeter pi d).
    pub tangential: f64,
}

/// The current's profile U(y) (m/s towards +X).
#[derive(Clone, Debug)]
pub enum Current {
    Uniform(f64),
    /// An expression in `y`.
    Profile(crate::expr::Expr),
}

pub use crate::effect_terms::{PairSeries, ZERO_SPEED, branch, exact_integrals, integrals_at};

pub use crate::events::first_sign_change;

#[cfg(test)]
mod tests {
    use super::*;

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
            p.s0 = f64::signum(a0);
            p.s1 = f64::signum(b0);
            let mut sums = [0.0; 2];
            let tau: f64 = 0.3;
            for j in 0..=k {
                p.w0[j] = [a0, a1].get(j).copied().unwrap_or(0.0);
                p.w1[j] = [b0, b1].get(j).copied().unwrap_or(0.0);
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

/// The drag's checks between the kernel's solves: the first sign change of the nodes'
/// relative velocities in a subinterval, the branch hints for the next one, and the drag at
/// tau = 1 for the residual check. Buffers are allocated once.
#[derive(Clone, Debug)]
pub struct DragCheck {
    /// Relative velocity series of each node (m/s), degree M + 1: `vx[k*(M+2) + i]`.
    vx: Vec<f64>,
    vy: Vec<f64>,
    /// Current series at one node, and the expression's work area.
    cur: Vec<f64>,
    work: Option<crate::expr::TaylorWork>,
    /// One endpoint's w(tau), degree M + 1.
    w: Vec<f64>,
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

impl DragCheck {
    pub fn new(current: Option<&Current>, links: usize, terms: usize) -> Self {
        let len = terms + 2;
        Self {
            vx: vec![0.0; (links + 1) * len],
            vy: vec![0.0; (links + 1) * len],
            cur: vec![0.0; len],
            work: match current {
                Some(Current::Profile(e)) => Some(e.work(len)),
                _ => None,
            },
            w: vec![0.0; len],
            terms,
        }
    }

    /// The current at height `y` (m/s).
    pub fn current_at(&mut self, current: Option<&Current>, y: f64) -> f64 {
        match current {
            None => 0.0,
            Some(Current::Uniform(u)) => *u,
            Some(Current::Profile(e)) => {
                let work = self.work.as_mut().expect("work for a profile");
                let input = [y];
                let mut out = [0.0];
                e.taylor(&[&input], &mut out, work)
                    .map_or(f64::NAN, |_| out[0])
            }
        }
    }

    /// Relative velocity series of every node from `series` (degree M + 1).
    fn velocities(&mut self, current: Option<&Current>, series: &crate::kernel::Series) {
        let len = self.terms + 2;
        let pl = series.position_len();
        let inv_t = 1.0 / series.step;
        for k in 0..=series.links {
            let x = &series.x[k * pl..(k + 1) * pl];
            let y = &series.y[k * pl..(k + 1) * pl];
            match current {
                None => self.cur.fill(0.0),
                Some(Current::Uniform(u)) => {
                    self.cur.fill(0.0);
                    self.cur[0] = *u;
                }
                Some(Current::Profile(e)) => {
                    let work = self.work.as_mut().expect("work for a profile");
                    if e.taylor(&[y], &mut self.cur, work).is_err() {
                        self.cur.fill(f64::NAN);
                    }
                }
            }
            for i in 0..len {
                self.vx[k * len + i] = (i + 1) as f64 * x[i + 1] * inv_t - self.cur[i];
                self.vy[k * len + i] = (i + 1) as f64 * y[i + 1] * inv_t;
            }
        }
    }

    /// Fills `self.w` with link l's relative velocity `which` as a polynomial in tau.
    fn endpoint(&mut self, series: &crate::kernel::Series, inv_a: f64, l: usize, which: Endpoint) {
        let len = self.terms + 2;
        let pl = series.position_len();
        let k = if which.far { l + 1 } else { l };
        for j in 0..len {
            let mut acc = 0.0;
            for i in 0..=j {
                let da = series.x[(l + 1) * pl + i] - series.x[l * pl + i];
                let db = series.y[(l + 1) * pl + i] - series.y[l * pl + i];
                let (ux, uy) = (self.vx[k * len + j - i], self.vy[k * len + j - i]);
                acc += if which.normal {
                    -db * ux + da * uy
                } else {
                    da * ux + db * uy
                };
            }
            self.w[j] = acc * inv_a;
        }
    }

    /// Below this a relative velocity of link l counts as zero: [`ZERO_SPEED`] times its
    /// nodes' relative speeds at the start of the subinterval.
    fn zero(&self, l: usize) -> f64 {
        let len = self.terms + 2;
        let speed2 = |k: usize| {
            let (x, y) = (self.vx[k * len], self.vy[k * len]);
            x * x + y * y
        };
        ZERO_SPEED * speed2(l).max(speed2(l + 1)).sqrt()
    }

    /// The first tau in (0, 1] of the subinterval in `series` where a submerged link's
    /// relative velocity leaves the branch the kernel took (`series.signs`): where
    /// s w(tau) falls below -zero ([`first_sign_change`] of s w + zero). A velocity that
    /// starts at zero to round-off on the branch it is heading to is not stopped for.
    pub fn first_crossing(
        &mut self,
        props: &super::kernel::ChainProps,
        series: &crate::kernel::Series,
    ) -> Option<f64> {
        self.velocities(props.current.as_ref(), series);
        let mut first: Option<f64> = None;
        for l in 0..series.links {
            let zero = self.zero(l);
            for (e, which) in ENDPOINTS.into_iter().enumerate() {
                let c = if which.normal {
                    props.drag_n[l]
                } else {
                    props.drag_t[l]
                };
                if c == 0.0 {
                    continue;
                }
                self.endpoint(series, props.inv_a[l], l, which);
                let s = match series.signs[4 * l + e] {
                    0.0 => 1.0,
                    s => s,
                };
                for v in self.w.iter_mut() {
                    *v *= s;
                }
                self.w[0] += zero;
                if let Some(tau) = first_sign_change(&self.w, 0.0) {
                    first = Some(first.map_or(tau, |f: f64| f.min(tau)));
                }
            }
        }
        first
    }

    /// Writes into `series.signs` the branch each relative velocity leaves the subinterval
    /// with: the sign of w(1), or where that is zero to round-off (at a crossing) the sign
    /// of w'(1), the branch it is heading to. The next subinterval uses it when its start
    /// value is zero to round-off. From the polynomials' values and derivatives at tau = 1
    /// (O(N M), no products of series).
    pub fn hints(&mut self, props: &super::kernel::ChainProps, series: &mut crate::kernel::Series) {
        let pl = series.position_len();
        let inv_t = 1.0 / series.step;
        let current = props.current.as_ref();
        // Value, tau-derivative and second tau-derivative at tau = 1 of node k's coordinates,
        // and its velocity relative to the current with that velocity's tau-derivative.
        let end = |k: usize, work: &mut Option<crate::expr::TaylorWork>| {
            let x = crate::stepper::at_one(&series.x[k * pl..(k + 1) * pl]);
            let y = crate::stepper::at_one(&series.y[k * pl..(k + 1) * pl]);
            let (u, du) = match current {
                None => (0.0, 0.0),
                Some(Current::Uniform(u)) => (*u, 0.0),
                Some(Current::Profile(e)) => {
                    let w = work.as_mut().expect("work for a profile");
                    let mut out = [0.0; 2];
                    match e.taylor(&[&[y[0], y[1]]], &mut out, w) {
                        Ok(()) => (out[0], out[1]),
                        Err(_) => (f64::NAN, f64::NAN),
                    }
                }
            };
            (
                [x[0], y[0]],
                [x[1], y[1]],
                [x[1] * inv_t - u, y[1] * inv_t],
                [x[2] * inv_t - du, y[2] * inv_t],
            )
        };
        let mut left = end(0, &mut self.work);
        for l in 0..series.links {
            let right = end(l + 1, &mut self.work);
            let inv_a = props.inv_a[l];
            let d = [
                (right.0[0] - left.0[0]) * inv_a,
                (right.0[1] - left.0[1]) * inv_a,
            ];
            let dd = [
                (right.1[0] - left.1[0]) * inv_a,
                (right.1[1] - left.1[1]) * inv_a,
            ];
            let speed = |u: [f64; 2]| u[0].hypot(u[1]);
            let zero = ZERO_SPEED * speed(left.2).max(speed(right.2));
            for (e, which) in ENDPOINTS.into_iter().enumerate() {
                let node = if which.far { &right } else { &left };
                let (u, du) = (node.2, node.3);
                // w = n . u with n = (-dy, dx)/a (normal) or e = (dx, dy)/a (tangential).
                let (dir, ddir) = if which.normal {
                    ([-d[1], d[0]], [-dd[1], dd[0]])
                } else {
                    (d, dd)
                };
                let v = dir[0] * u[0] + dir[1] * u[1];
                let dv = ddir[0] * u[0] + ddir[1] * u[1] + dir[0] * du[0] + dir[1] * du[1];
                let hint = if v.abs() > zero || dv == 0.0 { v } else { dv };
                if hint != 0.0 {
                    series.signs[4 * l + e] = hint.signum();
                }
            }
            left = right;
        }
    }
}
