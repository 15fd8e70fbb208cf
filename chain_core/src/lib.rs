//! Dynamics of plane chains of N inextensible links with both ends in prescribed motion,
//! by temporal power series with analytic continuation (Filipich and Rosales, "Dynamic
//! analysis of plane mooring chains of inextensible links").
//!
//! Data flows one way: [`scene`] (file) -> [`model`] -> [`initial`] state -> [`stepper`]
//! (which drives a [`kernel::Kernel`]) -> dense output -> [`run`] observers (writers).

// Numerical loops over links and orders read best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod block;
pub mod expr;
pub mod initial;
pub mod kernel;
pub mod model;
pub mod run;
pub mod scene;
pub mod statics;
pub mod stepper;
