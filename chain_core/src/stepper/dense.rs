//! Dense output: a solved subinterval's positions, velocities, pin forces and multipliers
//! at any tau in [0, 1], from its polynomials.

use crate::kernel::{LinkConstants, Series, horner};

/// Evaluation of one subinterval's polynomials (positions to tau^(M+2), pin forces to
/// tau^M) at any tau, with no extra solve.
pub struct Dense<'a> {
    pub(super) series: &'a Series,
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

impl Dense<'_> {
    /// Node positions (m) at tau into `out` (N + 1 entries).
    pub fn positions(&self, tau: f64, out: &mut [[f64; 2]]) {
        if tau == 0.0 {
            // Horner at 0 is the constant coefficient, exactly.
            for (k, o) in out.iter_mut().enumerate() {
                *o = [self.series.node_x(k)[0], self.series.node_y(k)[0]];
            }
            return;
        }
        for (k, o) in out.iter_mut().enumerate() {
            *o = [
                horner(self.series.node_x(k), tau),
                horner(self.series.node_y(k), tau),
            ];
        }
    }

    /// Positions (m), velocities (m/s) and accelerations (m/s^2) at tau.
    pub fn kinematics(
        &self,
        tau: f64,
        pos: &mut [[f64; 2]],
        vel: &mut [[f64; 2]],
        acc: &mut [[f64; 2]],
    ) {
        let t = self.series.step;
        for k in 0..pos.len() {
            let hx = horner2(self.series.node_x(k), tau);
            let hy = horner2(self.series.node_y(k), tau);
            pos[k] = [hx[0], hy[0]];
            vel[k] = [hx[1] / t, hy[1] / t];
            acc[k] = [hx[2] / (t * t), hy[2] / (t * t)];
        }
    }

    /// Pin forces (H_k, V_k) in newtons at tau, in the seed's convention.
    pub fn pin_forces(&self, tau: f64, out: &mut [[f64; 2]]) {
        let scale = self.force_scale();
        if tau == 0.0 {
            for (k, o) in out.iter_mut().enumerate() {
                *o = [
                    scale * self.series.node_h(k)[0],
                    scale * self.series.node_v(k)[0],
                ];
            }
            return;
        }
        for (k, o) in out.iter_mut().enumerate() {
            *o = [
                scale * horner(self.series.node_h(k), tau),
                scale * horner(self.series.node_v(k), tau),
            ];
        }
    }

    /// Bed reactions (N, upward) of every node at tau into `out` (zero off the bed; nothing
    /// without a seabed).
    pub fn reactions(&self, tau: f64, out: &mut [f64]) {
        self.multipliers(&self.series.reaction, tau, out);
    }

    /// Mean tensions T_l (N) of every link at tau into `out` (nothing without one-sided
    /// constraints).
    pub fn tensions(&self, tau: f64, out: &mut [f64]) {
        self.multipliers(&self.series.tension, tau, out);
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
