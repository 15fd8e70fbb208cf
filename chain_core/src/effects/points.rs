//! Point masses and point forces at nodes (clump weights, buoys).
//!
//! The seed's formulation has no nodal loads: the pin force is the same on both sides of a
//! node. A point body of mass m at interior node k with applied force F(t) (and its weight
//! m g, less its buoyancy when under water) makes the two sides differ: the node's balance
//! m r''_k = (H_k^+ - H_k^-, V_k^+ - V_k^-) + F - (0, m g) relates the force link k - 1
//! carries at node k, H_k^-, to the force on link k, H_k^+. The unknown kept is H_k^+ (what
//! the outputs report as node k's pin force); link k - 1's rows (35a-35c) see
//! H_k^- = H_k^+ + F_x - m x''_k (and V likewise), which adds m to the coefficients of
//! node k's accelerations in those rows (the matrix stays the same for every order) and
//! G = F - (0, m g) to their right sides. At a free end the same balance gives the end's
//! pin force ([`crate::effects::free_end`]).

pub use crate::model::PointBody;

/// The scaled point load G_kj of a node at order j (the module's balance, scaled by T^2 / R
/// as every pin force is): its applied force's coefficient j, T^2 F_j / R, less at order 0
/// its submerged weight (`submerged_weight`, already over R) times T^2.
#[inline]
pub fn point_load(
    force: Option<[f64; 2]>,
    submerged_weight: f64,
    j: usize,
    t2: f64,
    inv_r: f64,
) -> [f64; 2] {
    let (gx, mut gy) = match force {
        Some([fx, fy]) => (t2 * fx * inv_r, t2 * fy * inv_r),
        None => (0.0, 0.0),
    };
    if j == 0 {
        gy -= t2 * submerged_weight;
    }
    [gx, gy]
}
