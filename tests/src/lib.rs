//! Test support for the workspace: an independent reference integrator, written without
//! the power-series method, that the tests compare the solver against.
//!
//! [`reference`] integrates the chain in node coordinates with the uniform-bar mass matrix,
//! one multiplier per link constraint and classical fourth-order Runge-Kutta at a small
//! fixed step, projecting back onto the constraints after each step. It does not depend on
//! `chain_core`. [`reference3d`] does the same for chains in space (ball joints), for the
//! three-dimensional path.

#![allow(clippy::needless_range_loop)]

pub mod general;
pub mod general3d;
pub mod reference;
pub mod reference3d;
pub mod scenes;
pub mod unilateral;
