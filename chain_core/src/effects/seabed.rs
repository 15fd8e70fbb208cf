//! A flat seabed: one-sided contact of the nodes with the bottom y = b.
//!
//! # The model
//! A node that moves (an interior node or a free end) is either above the bed or resting
//! on it. A resting node k keeps y_k = b: its vertical acceleration unknown Y_k of the
//! subinterval system is known (zero at every order), and the bed's reaction R_k >= 0
//! (upward, N) takes its place among the unknowns. The reaction acts on the node like a
//! point force ([`super::points`]): in link k-1's rows (35b, 35c) with the coefficients of
//! the far node's V_k, and in a free left end's link 0 row (35b). The bed is frictionless:
//! x_k stays an unknown and slides. The matrix keeps the staircase of [`crate::block`] and
//! one factorisation per subinterval serves every order.
//!
//! # Events ([`crate::events`], cut by the stepper)
//! * Landing: a node above the bed whose height y_k(tau) - b reaches zero. The impact is
//!   perfectly plastic in the normal direction: the node's vertical velocity becomes zero
//!   and the chain's velocities jump to those of least kinetic energy of the jump,
//!   (v+ - v-)^T M (v+ - v-) minimal, subject to every constraint then active (taut
//!   links' rates (16), resting nodes, prescribed ends). That is the impulse problem
//!   M (v+ - v-) = J^T Lambda, J v+ = b, solved with the same matrix as the accelerations
//!   ([`crate::kernel::Kernel::impact`], the rounds of [`crate::jump`], which generated
//!   kernels with a seabed run on their own matrix); its energy loss is 1/2 (v+ - v-)^T M (v+ - v-)
//!   with the ends at rest. The impulses are one-sided: a resting node whose bed impulse
//!   or a taut link whose tension impulse would be negative is released and the problem
//!   solved again without it (an active-set solution of the impact's complementarity).
//! * Lift-off: a resting node whose reaction R_k(tau) reaches zero leaves the bed, with no
//!   jump (its velocity is already zero normal to the bed).
//!
//! At each subinterval's start a resting node whose reaction would be negative is released
//! before the subinterval is solved again, so a node is never held down.
//!
//! Friction along the bottom is not modelled in the dynamics (the static solve
//! [`crate::statics::seabed_statics`] has no friction either).

pub use crate::model::{Seabed, rests_at_start};
