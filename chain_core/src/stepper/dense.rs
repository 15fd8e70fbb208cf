//! Dense output: a solved subinterval's positions, velocities, pin forces and multipliers
//! at any tau in [0, 1], from its polynomials.

use crate::kernel::{LinkConstants, Series, horner, per_coordinate};

/// Evaluation of one subinterval's polynomials (positions to tau^(M+2), pin forces to
/// tau^M) at any tau, with no extra solve, for nodes with D coordinates.
pub struct Dense<'a, const D: usize = 2> {
    pub(super) series: &'a Series<D>,
    pub(super) constants: &'a LinkConstants,
}

/// Value and first two derivatives in tau of a polynomial, by Horner's rule.
#[inline]
fn horner2(c: &[f64], tau: f64) -> [f64; 3] {
    let mut p = 0.0;
    let mut d1 = 0.0;
    let mut d2 = 0.0;
    for &cj in c.iter().rev() {
        d2 = d2 * tau + 2.0 * d1;
        d1 = d1 * tau + p;
        p = p * tau + cj;
    }
    [p, d1, d2]
}

impl<const D: usize> Dense<'_, D> {
    /// Node positions (m) at tau into `out` (N + 1 entries).
    pub fn positions(&self, tau: f64, out: &mut [[f64; D]]) {
        let s = self.series;
        if tau == 0.0 {
            // Horner at 0 is the constant coefficient, exactly.
            for (k, o) in out.iter_mut().enumerate() {
                *o = per_coordinate(|i| s.node_position(i, k)[0]);
            }
            return;
        }
        for (k, o) in out.iter_mut().enumerate() {
            *o = per_coordinate(|i| horner(s.node_position(i, k), tau));
        }
    }

    /// Positions (m), velocities (m/s) and accelerations (m/s^2) at tau.
    pub fn kinematics(
        &self,
        tau: f64,
        pos: &mut [[f64; D]],
        vel: &mut [[f64; D]],
        acc: &mut [[f64; D]],
    ) {
        let t = self.series.step;
        for k in 0..pos.len() {
            let h: [[f64; 3]; D] =
                per_coordinate(|i| horner2(self.series.node_position(i, k), tau));
            pos[k] = per_coordinate(|i| h[i][0]);
            vel[k] = per_coordinate(|i| h[i][1] / t);
            acc[k] = per_coordinate(|i| h[i][2] / (t * t));
        }
    }

    /// Pin forces (N) at tau, in the seed's convention ((H_k, V_k) in the plane).
    pub fn pin_forces(&self, tau: f64, out: &mut [[f64; D]]) {
        let scale = self.force_scale();
        let s = self.series;
        if tau == 0.0 {
            for (k, o) in out.iter_mut().enumerate() {
                *o = per_coordinate(|i| scale * s.node_force(i, k)[0]);
            }
            return;
        }
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.scaled_pin_force(scale, tau, k);
        }
    }

    /// Node k's pin force (N) at tau ([`Dense::pin_forces`] for one node: a coupled end's
    /// force without the others').
    pub fn pin_force(&self, tau: f64, k: usize) -> [f64; D] {
        self.scaled_pin_force(self.force_scale(), tau, k)
    }

    /// Node k's pin force at tau, its series summed and times `scale` ([`Self::force_scale`]).
    fn scaled_pin_force(&self, scale: f64, tau: f64, k: usize) -> [f64; D] {
        per_coordinate(|i| scale * horner(self.series.node_force(i, k), tau))
    }

    /// Bed reactions (N, upward) of every node at tau into `out` (zero off the bed; nothing
    /// without a seabed).
    pub fn reactions(&self, tau: f64, out: &mut [f64]) {
        self.multipliers(&self.series.one_sided.reaction, tau, out);
    }

    /// Mean tensions T_l (N) of every link at tau into `out` (nothing without one-sided
    /// constraints).
    pub fn tensions(&self, tau: f64, out: &mut [f64]) {
        self.multipliers(&self.series.one_sided.tension, tau, out);
    }

    fn multipliers(&self, series: &[f64], tau: f64, out: &mut [f64]) {
        let scale = self.force_scale();
        let fl = self.series.force_len();
        for (o, c) in out.iter_mut().zip(series.chunks_exact(fl)) {
            *o = scale * if tau == 0.0 { c[0] } else { horner(c, tau) };
        }
    }

    /// R / T^2: converts the kernel's scaled forces to newtons.
    pub fn force_scale(&self) -> f64 {
        let c = self.constants;
        c.mass_per_length * c.link_length / (self.series.step * self.series.step)
    }
}
