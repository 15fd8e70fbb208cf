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

/// Which end of the chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Node 1.
    Left,
    /// Node N + 1.
    Right,
}

/// How a node's unknowns in the subinterval system are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    /// A prescribed end: (H, V).
    Prescribed,
    /// An interior node: (H, V, X, Y).
    Interior,
    /// A free end: (X, Y).
    Free,
}

impl NodeKind {
    /// The kind of node k (zero-based) of a chain of `links` links.
    #[inline]
    pub fn of(k: usize, links: usize, free: Option<Side>) -> Self {
        match (k == 0, k == links, free) {
            (true, _, Some(Side::Left)) | (_, true, Some(Side::Right)) => NodeKind::Free,
            (true, _, _) | (_, true, _) => NodeKind::Prescribed,
            _ => NodeKind::Interior,
        }
    }
    /// Column of H within the node's unknowns, if it has one.
    #[inline]
    pub fn h_col(self) -> Option<usize> {
        match self {
            NodeKind::Free => None,
            _ => Some(0),
        }
    }
    /// Column of X within the node's unknowns, if it has one.
    #[inline]
    pub fn x_col(self) -> Option<usize> {
        match self {
            NodeKind::Prescribed => None,
            NodeKind::Interior => Some(2),
            NodeKind::Free => Some(0),
        }
    }
    /// Whether the node's motion is solved for (interior or free).
    #[inline]
    pub fn moves(self) -> bool {
        self != NodeKind::Prescribed
    }
}
