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

/// The known part of link l's added-mass term at order j: sum over r = 1..=j of
/// N_r S_{j-r}, with N = n n^T (`nn[r]` = (xx, xy, yy)) and S = X_l + X_{l+1} the sum of
/// its nodes' scaled accelerations (`near`, `far`: X and Y series). Order 0 of N multiplies
/// the unknowns of order j and is in the matrix.
#[inline]
pub fn known_part(nn: &[[f64; 3]], near: [&[f64]; 2], far: [&[f64]; 2], j: usize) -> [f64; 2] {
    let (mut sx, mut sy) = (0.0, 0.0);
    for r in 1..=j {
        let [nxx, nxy, nyy] = nn[r];
        let ux = near[0][j - r] + far[0][j - r];
        let uy = near[1][j - r] + far[1][j - r];
        sx += nxx * ux + nxy * uy;
        sy += nxy * ux + nyy * uy;
    }
    [sx, sy]
}
