//! Segments: consecutive runs of links with their own link length and mass per unit
//! length (chain - wire - chain).
//!
//! Link l of length a_l and mass R_l = mu_l a_l enters Eqs. (35a-35c, 37) through the
//! ratio rho_l = R_l / R of its mass to the reference link mass R (the chain's total mass
//! over N, which scales every pin force, H = T^2 C / R), and through a_l in the moment
//! equation (35c, divided by R a_l) and the constraint (37, divided by 2 a_l / phi_{2j}).
//! The matrix stays the same for every order (see [`crate::effects`]).

pub use crate::model::Segment;
