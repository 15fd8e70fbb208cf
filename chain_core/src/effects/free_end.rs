//! A free end: node 1 or node N+1 moves under the chain's forces instead of being
//! prescribed (a chain hanging from a moving point, a line trailing in a current).
//!
//! The free node's coordinates become unknowns. Its pin force is not: the node's own
//! balance gives it, from the point load G(t) and the point mass m at the node (zero
//! without a point body there). At the right end, link N carries at node N+1
//! H_{N+1} = G_x - m x''_{N+1}, V_{N+1} = G_y - m g - m y''_{N+1}; at the left end
//! H_1 = m x''_1 - G_x, V_1 = m y''_1 - G_y + m g (the seed's sign convention: link 1
//! carries -(H_1, V_1) at node 1). Substituted into link 1's or link N's rows, this
//! exchanges the end's unknowns (H, V) for (X, Y): the end node keeps two unknowns, so
//! the staircase of [`crate::block`] is the same, and (37) of the end link gains the
//! free node's acceleration as an unknown instead of a known term.

pub use crate::effect_terms::{NodeKind, Side};

/// A free end's pin force of order j from its own balance: H = G - mu X at a free right
/// end, its negative at a free left end (the seed's sign convention), with G the end's point
/// load (and bed reaction) and mu its point mass, both over R.
#[inline]
pub fn pin_force(load: [f64; 2], mass: f64, acceleration: [f64; 2], left: bool) -> [f64; 2] {
    let sign = if left { -1.0 } else { 1.0 };
    [
        sign * (load[0] - mass * acceleration[0]),
        sign * (load[1] - mass * acceleration[1]),
    ]
}
