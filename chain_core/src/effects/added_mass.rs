//! Normal added mass: the water a link accelerates across itself.
//!
//! Per unit length of link l the fluid's inertial force is -m_a n (n . r''(s)), m_a =
//! Ca rho_w A_l, n the link's unit normal, r''(s) the acceleration along the link (linear
//! between its nodes for a rigid link). With A = m_a a_l the link's added mass:
//! * force (35a, 35b): -(A/2) n n^T (r''_k + r''_{k+1});
//! * moment about node k (35c): its normal components add to the link's own inertia, R
//!   becomes R + A there: only the normal part of an acceleration turns the link.
//!
//! n n^T = (1/a^2) [[dy^2, -dx dy], [-dx dy, dx^2]] of the link vector (dx, dy), a product
//! of series: its order 0 multiplies the unknowns of order j (the matrix), its orders
//! r >= 1 the known accelerations of order j - r (right side). [`normal_tensor`] gives
//! order j of the three entries.

pub use crate::effect_terms::normal_tensor;
