//! Effects beyond the seed's model: each one a part that a scene switches on and that adds
//! its terms to the subinterval's equations (35a-35c, 37) and nothing else.
//!
//! | effect | module | enters | its arithmetic |
//! |---|---|---|---|
//! | segments (links of different length and mass) | [`segments`] | each link's a_l and mass R_l | the per-link table ([`crate::model::LinkTable`]) and [`kernel::ChainProps`] |
//! | point masses and point forces at nodes | [`points`] | the node's inertia; loads G_k(t) | [`points::point_load`] |
//! | a free end | [`free_end`] | the end node's unknowns (X, Y instead of H, V) | [`free_end::pin_force`], the node kinds |
//! | buoyancy (still water) | [`buoyancy`] | each link's vertical load P and its moment (25a, 25d) | [`buoyancy::uplift_factors`], the frozen loads |
//! | normal added mass | [`added_mass`] | each link's inertia | [`added_mass::normal_tensor`], [`added_mass::known_part`] |
//! | Morison drag in a current | [`drag`] | each link's loads Q, P and moment M (25b-25d), order by order | [`drag::DragState`] (the orders), [`drag::DragCheck`] (crossings, the residual's share) |
//! | a flat seabed (one-sided contact, plastic landing) | [`seabed`] | a resting node's Y unknown, exchanged for its bed reaction | [`seabed::rests_at_start`], the contact columns |
//! | slack links (tension only, snaps) | [`slack`] | a slack link's constraint row (37), exchanged for its stretch balance | [`slack::stretch_balance_known`], [`slack::stretch_projection`] |
//!
//! The kernel for effects ([`kernel::EffectKernel`]) assembles each order from these: its
//! per-order steps (`link_right_sides`, `node_unknowns`, `link_forces`) call each effect's
//! function where the effect enters.
//!
//! # One factorisation per subinterval
//! Every effect here is linear in the accelerations or independent of them, so the matrix
//! of each order j stays the same for j = 0..=M (docs/physics.md, "One matrix for every
//! order") and one factorisation still serves all orders:
//! * segments and point masses change constant coefficients of the matrix;
//! * the added mass of link l, -(A_l / a_l) n (n . r''(s)), has the configuration's normal
//!   n(t): its order-0 part n_0 n_0^T multiplies the unknown accelerations of order j
//!   (matrix entries from the subinterval's starting directions, as the c_k, s_k already
//!   are), and the products of n n^T's higher orders with lower-order accelerations move
//!   to the right side (Cauchy products like 34a-34d);
//! * buoyancy and point forces are loads known before the solve;
//! * drag depends on the velocities, but its order j needs positions up to order j + 1
//!   only, which are known when order j is solved: it is explicit, on the right side;
//! * a free end exchanges the end's two pin-force unknowns for its two accelerations (the
//!   end's pin force is then the point load minus the point mass's inertia), which keeps
//!   the staircase of [`crate::block`] unchanged.
//!
//! Effects that would break the property, and are therefore not among these: an added
//! mass or a drag linear in the accelerations through a coefficient that itself depends
//! on the order-j unknowns (none of the laws here). One-sided constraints (the seabed, slack
//! links) change which unknowns and rows the system has only at events, where the stepper
//! ends a subinterval ([`crate::events`]); inside a subinterval the set is fixed.
//!
//! The seed's examples (no effect beyond self-weight and distributed loads) keep running
//! [`crate::kernel::GenericKernel`] and the generated kernels, untouched; a scene with
//! any effect here runs [`EffectKernel`].

pub mod added_mass;
pub mod bed_statics;
pub mod buoyancy;
pub mod drag;
pub mod free_end;
pub mod kernel;
pub mod points;
pub mod seabed;
pub mod segments;
pub mod slack;
pub mod statics;

pub use crate::model::{AddedMass, LinkTable, Physics, Water};
pub use drag::{Current, Drag};
pub use free_end::{NodeKind, Side};
pub use kernel::EffectKernel;
pub use points::PointBody;
pub use seabed::Seabed;
pub use segments::Segment;
pub use slack::Slack;
