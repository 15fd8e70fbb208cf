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

use crate::kernel::{Series, Shape, per_coordinate};
use crate::numerics::{Residual, at_one, raise_to_magnitude};

/// Node k of a solved subinterval at tau = 1, for nodes with D coordinates: each
/// coordinate's value and its first and second tau-derivatives ([`at_one`]), its
/// position's orders 0 and 1, and its pin force (the sum of its coefficients).
#[derive(Clone, Copy, Debug)]
pub struct NodeAtEnd<const D: usize = 2> {
    /// `at_one[i]`: coordinate i's value, tau-velocity and second tau-derivative (X, Y).
    pub at_one: [[f64; 3]; D],
    /// The position's order 0 (the subinterval's start), per coordinate.
    pub order0: [f64; D],
    /// The position's order 1, per coordinate.
    pub order1: [f64; D],
    /// The scaled pin force at tau = 1, per coordinate (H, V in the plane).
    pub force: [f64; D],
}

impl<const D: usize> NodeAtEnd<D> {
    /// Node k of `series` ([`NodeAtEnd`]), with `pl` position and `fl` force coefficients
    /// per node. Always inlined: called once per node in the residual's loop.
    #[inline(always)]
    pub fn of(series: &Series<D>, pl: usize, fl: usize, k: usize) -> Self {
        let sum = |c: &[f64]| c[k * fl..(k + 1) * fl].iter().sum::<f64>();
        // Each coordinate's coefficients sliced once; each quantity over the coordinates
        // in one expression (the plane's form, which the compiler interleaves: a loop
        // filling the node coordinate by coordinate measured 16 % more instructions in
        // the residual check).
        let c: [&[f64]; D] = per_coordinate(|i| &series.pos[i][k * pl..(k + 1) * pl]);
        Self {
            at_one: per_coordinate(|i| at_one(c[i])),
            order0: per_coordinate(|i| c[i][0]),
            order1: per_coordinate(|i| c[i][1]),
            force: per_coordinate(|i| sum(&series.force[i])),
        }
    }

    /// The link's vector at tau = 1 from this node to `right`.
    #[inline(always)]
    pub fn link_to(&self, right: &NodeAtEnd<D>) -> [f64; D] {
        per_coordinate(|i| right.at_one[i][0] - self.at_one[i][0])
    }

    /// The second tau-derivatives (X, Y in the plane) at tau = 1.
    #[inline(always)]
    pub fn acceleration(&self) -> [f64; D] {
        per_coordinate(|i| self.at_one[i][2])
    }
}

/// What a chain's equations add to the residual check: the balances of each link at
/// tau = 1, and the constants the skeleton reads.
pub trait LinkBalance<const D: usize = 2> {
    /// The force scale's floor, T^2 g.
    fn scale_floor(&self) -> f64;
    /// 1 / a_l^2, the length residuals' denominator for link l.
    fn inv_length_squared(&self, l: usize) -> f64;
    /// Link l's force balances (35a, 35b) and moment equation (35c) at tau = 1, each
    /// scaled as the kernel's rows are (zeros for what the chain does not check); in space,
    /// the largest components of the force balance and of the moment, in the first and
    /// last slots.
    fn balance(&mut self, l: usize, left: &NodeAtEnd<D>, right: &NodeAtEnd<D>) -> [f64; 3];
    /// Whether the force balances are checked ([`Residual::force`]): for loads that are
    /// not polynomials in tau.
    fn checks_force(&self) -> bool;
}

/// The residuals of a solved subinterval of shape `shape` at tau = 1 ([`Residual`]): each
/// taut link's length (14) and rate (16) against the values they inherit from the start,
/// over a_l^2, and `balance`'s equations against the chain's force scale. A slack link
/// has no length constraint (`effects::slack`). One pass over the nodes.
#[inline]
pub fn residual_over<S: Shape, B: LinkBalance<D>, const D: usize>(
    shape: S,
    series: &Series<D>,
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
fn raise_node<const D: usize>(scale: &mut f64, node: &NodeAtEnd<D>) {
    for v in node.force.into_iter().chain(node.acceleration()) {
        raise_to_magnitude(scale, v);
    }
}

/// A link's length constraint (14) and its rate (16) at tau = 1 against the values they
/// inherit from the subinterval's start (orders 0 and 1), times `inv_a2` = 1 / a^2,
/// raised into `r`.
#[inline(always)]
fn constraint_residuals<const D: usize>(
    r: &mut Residual,
    inv_a2: f64,
    left: &NodeAtEnd<D>,
    right: &NodeAtEnd<D>,
) {
    // The four dot products, each summed in coordinate order (the plane's arithmetic to
    // the last bit: 0 + u0 w0 is u0 w0 exactly), in one pass over the coordinates.
    let (mut dd, mut ddv, mut d0d0, mut d0d1) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..D {
        let (a, b) = (&left.at_one[i], &right.at_one[i]);
        let (d, dv) = (b[0] - a[0], b[1] - a[1]);
        let d0 = right.order0[i] - left.order0[i];
        let d1 = right.order1[i] - left.order1[i];
        dd += d * d;
        ddv += d * dv;
        d0d0 += d0 * d0;
        d0d1 += d0 * d1;
    }
    let inherited = d0d0 + 2.0 * d0d1;
    raise_to_magnitude(&mut r.length, (dd - inherited) * 0.5 * inv_a2);
    raise_to_magnitude(&mut r.rate, (ddv - d0d1) * inv_a2);
}
