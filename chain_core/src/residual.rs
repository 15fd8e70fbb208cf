//! The residual check of a solved subinterval: one loop over the nodes for every chain.
//!
//! A subinterval's series are accepted when what they leave unsatisfied at tau = 1 is
//! within the tolerance ([`Residual`]). Every chain's check has the same skeleton: each
//! node's polynomials evaluated once ([`NodeAtEnd`]), each taut link's length (14) and
//! its rate (16) against the values they inherit from the subinterval's start, and the
//! chain's force scale (T^2 g raised to every pin force and every acceleration). Only
//! the link's balance, the moment equation (35c) and for effects the force equations
//! (35a, 35b), depends on what the chain has. That part is a [`LinkBalance`]: the seed's
//! (`equations::SeedBalance`) and the effects' (`effects::kernel`) are its two
//! implementations, and [`residual_over`] is the one loop that drives them.

use crate::kernel::{Series, Shape};
use crate::numerics::{Residual, at_one, raise_to_magnitude};

/// Node k of a solved subinterval at tau = 1: each coordinate's value and its first and
/// second tau-derivatives ([`at_one`]), its position's orders 0 and 1, and its pin force
/// (the sum of its coefficients).
#[derive(Clone, Copy, Debug)]
pub struct NodeAtEnd {
    /// `at_one[i]`: coordinate i's value, tau-velocity and second tau-derivative (X, Y).
    pub at_one: [[f64; 3]; 2],
    /// The position's order 0 (the subinterval's start), per coordinate.
    pub order0: [f64; 2],
    /// The position's order 1, per coordinate.
    pub order1: [f64; 2],
    /// The scaled pin force at tau = 1, per coordinate (H, V).
    pub force: [f64; 2],
}

impl NodeAtEnd {
    /// Node k of `series` ([`NodeAtEnd`]), with `pl` position and `fl` force coefficients
    /// per node. Always inlined: called once per node in the residual's loop.
    #[inline(always)]
    pub fn of(series: &Series, pl: usize, fl: usize, k: usize) -> Self {
        let xs = &series.pos[0][k * pl..(k + 1) * pl];
        let ys = &series.pos[1][k * pl..(k + 1) * pl];
        let sum = |c: &[f64]| c[k * fl..(k + 1) * fl].iter().sum::<f64>();
        Self {
            at_one: [at_one(xs), at_one(ys)],
            order0: [xs[0], ys[0]],
            order1: [xs[1], ys[1]],
            force: [sum(&series.force[0]), sum(&series.force[1])],
        }
    }

    /// The link's vector at tau = 1 from this node to `right`.
    #[inline(always)]
    pub fn link_to(&self, right: &NodeAtEnd) -> [f64; 2] {
        [
            right.at_one[0][0] - self.at_one[0][0],
            right.at_one[1][0] - self.at_one[1][0],
        ]
    }

    /// The second tau-derivatives (X, Y) at tau = 1.
    #[inline(always)]
    pub fn acceleration(&self) -> [f64; 2] {
        [self.at_one[0][2], self.at_one[1][2]]
    }
}

/// What a chain's equations add to the residual check: the balances of each link at
/// tau = 1, and the constants the skeleton reads.
pub trait LinkBalance {
    /// The force scale's floor, T^2 g.
    fn scale_floor(&self) -> f64;
    /// 1 / a_l^2, the length residuals' denominator for link l.
    fn inv_length_squared(&self, l: usize) -> f64;
    /// Link l's force balances (35a, 35b) and moment equation (35c) at tau = 1, each
    /// scaled as the kernel's rows are (zeros for what the chain does not check).
    fn balance(&mut self, l: usize, left: &NodeAtEnd, right: &NodeAtEnd) -> [f64; 3];
    /// Whether the force balances are checked ([`Residual::force`]): for loads that are
    /// not polynomials in tau.
    fn checks_force(&self) -> bool;
}

/// The residuals of a solved subinterval of shape `shape` at tau = 1 ([`Residual`]): each
/// taut link's length (14) and rate (16) against the values they inherit from the start,
/// over a_l^2, and `balance`'s equations against the chain's force scale. A slack link
/// has no length constraint (`effects::slack`). One pass over the nodes.
#[inline]
pub fn residual_over<S: Shape, B: LinkBalance>(
    shape: S,
    series: &Series,
    balance: &mut B,
) -> Residual {
    let (pl, fl) = (shape.position_len(), shape.force_len());
    let node = |k: usize| NodeAtEnd::of(series, pl, fl, k);
    let mut scale = balance.scale_floor();
    let mut moment_max = 0.0f64;
    let mut force_max = 0.0f64;
    let mut r = Residual::default();
    let mut left = node(0);
    raise_node(&mut scale, &left);
    for l in 0..shape.links() {
        let right = node(l + 1);
        if !series.one_sided.slack.get(l).copied().unwrap_or(false) {
            constraint_residuals(&mut r, balance.inv_length_squared(l), &left, &right);
        }
        raise_node(&mut scale, &right);
        let [fa, fb, moment] = balance.balance(l, &left, &right);
        raise_to_magnitude(&mut force_max, fa);
        raise_to_magnitude(&mut force_max, fb);
        raise_to_magnitude(&mut moment_max, moment);
        left = right;
    }
    if scale > 0.0 {
        r.moment = moment_max / scale;
        if balance.checks_force() {
            r.force = force_max / scale;
        }
    }
    r
}

/// Raises the force scale to a node's pin force and accelerations at tau = 1.
#[inline(always)]
fn raise_node(scale: &mut f64, node: &NodeAtEnd) {
    for v in node.force.into_iter().chain(node.acceleration()) {
        raise_to_magnitude(scale, v);
    }
}

/// A link's length constraint (14) and its rate (16) at tau = 1 against the values they
/// inherit from the subinterval's start (orders 0 and 1), times `inv_a2` = 1 / a^2,
/// raised into `r`.
#[inline(always)]
fn constraint_residuals(r: &mut Residual, inv_a2: f64, left: &NodeAtEnd, right: &NodeAtEnd) {
    let diff =
        |f: fn(&NodeAtEnd, usize) -> f64| [f(right, 0) - f(left, 0), f(right, 1) - f(left, 1)];
    let d = left.link_to(right);
    let dv = diff(|n, i| n.at_one[i][1]);
    let d0 = diff(|n, i| n.order0[i]);
    let d1 = diff(|n, i| n.order1[i]);
    let dot = |u: [f64; 2], w: [f64; 2]| u[0] * w[0] + u[1] * w[1];
    let inherited = dot(d0, d0) + 2.0 * dot(d0, d1);
    raise_to_magnitude(&mut r.length, (dot(d, d) - inherited) * 0.5 * inv_a2);
    raise_to_magnitude(&mut r.rate, (dot(d, dv) - dot(d0, d1)) * inv_a2);
}
