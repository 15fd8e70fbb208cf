//! Buoyancy in still water: each link below the surface carries its submerged weight.
//!
//! A fully submerged link l gets the uplift B_l = rho_w g A_l a_l (A_l its displaced
//! volume per unit length), uniform along it: its vertical load P (Eq. 25a) becomes
//! P_l - B_l and the weight moment (P/2)(x_{k+1} - x_k) of (35c) becomes
//! ((P_l - B_l)/2)(x_{k+1} - x_k), exactly, for the whole subinterval.
//!
//! A link crossing the surface (stated approximation): the submerged part
//! sigma in [sigma_0, sigma_1] of the link (sigma the fraction of its length from node k)
//! is taken at the start of each subinterval and held over it; the uplift B_l
//! (sigma_1 - sigma_0) acts on that part, with moment B_l (sigma_1^2 - sigma_0^2)/2
//! (x_{k+1} - x_k). The error is first order in T while a link crosses (the fraction
//! changes within the subinterval); the step control does not see it. Point bodies are
//! likewise submerged or not by their node's height at the start of the subinterval.

/// The submerged part [sigma_0, sigma_1] of a link from height `y0` (node k) to `y1`
/// (node k+1) under a surface at `level`: (0, 1) fully submerged, (0, 0) dry.
#[inline]
pub fn submerged_span(y0: f64, y1: f64, level: f64) -> (f64, f64) {
    let (below0, below1) = (y0 <= level, y1 <= level);
    match (below0, below1) {
        (true, true) => (0.0, 1.0),
        (false, false) => (0.0, 0.0),
        // Crossing: the surface is at sigma = (level - y0)/(y1 - y0), strictly inside.
        (true, false) => (0.0, (level - y0) / (y1 - y0)),
        (false, true) => ((level - y0) / (y1 - y0), 1.0),
    }
}

/// The uplift force factor (sigma_1 - sigma_0) and moment factor (sigma_1^2 - sigma_0^2)/2
/// of a link's submerged part.
#[inline]
pub fn uplift_factors(y0: f64, y1: f64, level: f64) -> (f64, f64) {
    let (s0, s1) = submerged_span(y0, y1, level);
    (s1 - s0, 0.5 * (s1 * s1 - s0 * s0))
}
