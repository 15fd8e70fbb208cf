//! Slack links: a chain only pulls.
//!
//! # The model
//! Each link is a two-node element with the consistent mass of the seed's Eq. (7)-(9)
//! (kinetic energy R_l/6 (|v_l|^2 + v_l.v_{l+1} + |v_{l+1}|^2)). Its mean tension T_l, the
//! multiplier of its length constraint, follows from the difference of its two nodes'
//! equations projected on the link, d . (far - near):
//!
//! ```text
//! 2 a_l T_l = d . (H'_{l+1} + H_l) - (R_l / 6) d . d'' + d . (f_far - f_near)
//! ```
//!
//! with H'_{l+1} the far node's force as link l sees it ([`super::kernel`]) and f the
//! shares of the link's vertical load at its two nodes (equal for a dry or fully submerged
//! link). For a hanging link T_l is the mean of the tensions along it.
//!
//! With the effect on, a taut link whose tension T_l(tau) reaches zero goes slack: its
//! length constraint (37) is released (its length is then at most a_l) and its row in the
//! subinterval system becomes the stretch balance above with T_l = 0. The row touches the
//! same nodes as (37), so the staircase of [`crate::block`] is kept.
//!
//! When a slack link's length reaches a_l again it snaps taut with an impact: the velocities
//! jump to those of least kinetic energy of the jump subject to every active constraint,
//! with d . (v+_{l+1} - v+_l) = -e d . (v-_{l+1} - v-_l) for the snapping link (e the
//! coefficient of restitution, 0 for a plastic snap; with e > 0 the link is slack again
//! right after, and a snap stretching slower than 1e-3 m/s is plastic, or a link pulled
//! steadily would bounce at its length without end). The impulse is the snapping link's
//! tension impulse. Impacts are one-sided too: a taut link whose tension impulse (or a
//! resting node whose bed impulse) would come out negative is released, and the impulse
//! problem solved again without it; slack links at their length and nodes at the bed that
//! the jump would close are taken in. An impact slower than
//! [`crate::kernel::GENTLE_IMPACT`] releases nothing (the forces do, just after): two taut
//! links on either side of a slack one would otherwise release each other without end.
//!
//! At each subinterval's start a taut link whose tension would be negative goes slack before
//! the subinterval is solved again. Slack links are not combined with drag (the tangential
//! drag's shares at the two nodes are not in the stretch balance).

pub use crate::model::Slack;

pub use crate::effect_terms::{stretch_balance_known, stretch_projection};
