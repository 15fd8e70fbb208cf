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

pub use crate::effect_terms::{submerged_span, uplift_factors};
