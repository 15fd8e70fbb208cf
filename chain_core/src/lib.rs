//! Dynamics of plane chains of N inextensible links with both ends in prescribed motion,
//! by temporal power series with analytic continuation (Filipich and Rosales, "Dynamic
//! analysis of plane mooring chains of inextensible links").
//!
//! Data flows one way: [`scene`] (file) -> [`model`] -> [`initial`] state -> [`stepper`]
//! (which drives a [`kernel::Kernel`]) -> dense output -> [`run`] observers (writers).

//!
//! Without the default `std` feature only [`numerics`], [`kernel`], [`residual`], [`space`], [`block`], [`events`], [`effect_terms`], [`jump`], [`active_set`] and [`fixed`] are built, `no_std`
//! (with `alloc` for the generic kernel's buffers): what generated kernels implement and
//! share.

// Numerical loops over links and orders read best with explicit indices.
#![allow(clippy::needless_range_loop)]
#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

pub mod active_set;
#[cfg(feature = "std")]
pub mod batch;
pub mod block;
#[cfg(feature = "std")]
pub mod coupling;
pub mod effect_terms;
#[cfg(feature = "std")]
pub mod effects;
#[cfg(feature = "std")]
pub mod equations;
pub mod events;
#[cfg(feature = "std")]
pub mod expr;
pub mod fixed;
#[cfg(feature = "std")]
pub mod initial;
pub mod jump;
pub mod kernel;
#[cfg(feature = "std")]
pub mod model;
#[cfg(feature = "std")]
pub mod moordyn;
pub mod numerics;
pub mod residual;
#[cfg(feature = "std")]
pub mod run;
#[cfg(feature = "std")]
pub mod scene;
#[cfg(feature = "std")]
pub mod settings;
#[cfg(feature = "std")]
pub mod snap_load;
pub mod space;
#[cfg(feature = "std")]
pub mod statics;
#[cfg(feature = "std")]
pub mod stepper;
#[cfg(feature = "std")]
pub mod system;
#[cfg(feature = "std")]
pub mod unilateral;
