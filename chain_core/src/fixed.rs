//! A whole chain solver in fixed-size storage, for fixed-rate controllers: each tick the
//! fairlead's measured position, velocity and acceleration become the end's Taylor
//! coefficients over the tick (constant acceleration within it), the kernel solves the
//! subinterval, and the state continues to the tick's end (as [`crate::stepper`] does,
//! without expressions and without allocation). Builds without `std`.
//!
//! `X` is (N + 1)(M + 3) and `H` is (N + 1)(M + 1); generated kernels export both as
//! `X_LEN` and `H_LEN`, so `FixedChain<KernelN10M5Weight, { KernelN10M5Weight::X_LEN },
//! { KernelN10M5Weight::H_LEN }>` names the type.

use crate::kernel::{Kernel, KernelError, LinkConstants, SeriesMut, continue_coordinate, horner};

/// Position (m), velocity (m/s) and acceleration (m/s^2) of a prescribed end at a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EndSample {
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    pub acc: [f64; 2],
}

/// Solver state of one chain, all of it in this value (no heap).
#[derive(Clone, Debug)]
pub struct FixedChain<K: Kernel, const X: usize, const H: usize> {
    kernel: K,
    constants: LinkConstants,
    step: f64,
    x: [f64; X],
    y: [f64; X],
    h: [f64; H],
    v: [f64; H],
    solved: bool,
}

impl<K: Kernel, const X: usize, const H: usize> FixedChain<K, X, H> {
    /// A chain at rest or moving with `velocities`, nodes at `nodes` (N + 1 of each),
    /// stepping `step` seconds per tick. Fails with `Shape` when X, H do not fit the kernel.
    pub fn new(
        kernel: K,
        constants: LinkConstants,
        step: f64,
        nodes: &[[f64; 2]],
        velocities: &[[f64; 2]],
    ) -> Result<Self, KernelError> {
        let (n, m) = (kernel.links(), kernel.terms());
        if X != (n + 1) * (m + 3)
            || H != (n + 1) * (m + 1)
            || nodes.len() != n + 1
            || velocities.len() != n + 1
        {
            return Err(KernelError::Shape { links: n, terms: m });
        }
        let mut c = Self {
            kernel,
            constants,
            step,
            x: [0.0; X],
            y: [0.0; X],
            h: [0.0; H],
            v: [0.0; H],
            solved: false,
        };
        let pl = m + 3;
        for k in 0..=n {
            c.x[k * pl] = nodes[k][0];
            c.y[k * pl] = nodes[k][1];
            c.x[k * pl + 1] = step * velocities[k][0];
            c.y[k * pl + 1] = step * velocities[k][1];
        }
        Ok(c)
    }

    fn set_end(&mut self, k: usize, e: &EndSample) {
        let pl = self.kernel.terms() + 3;
        let t = self.step;
        for (coords, i) in [(&mut self.x, 0), (&mut self.y, 1)] {
            let c = &mut coords[k * pl..(k + 1) * pl];
            c.fill(0.0);
            c[0] = e.pos[i];
            c[1] = t * e.vel[i];
            c[2] = 0.5 * t * t * e.acc[i];
        }
    }

    /// Advances one tick with the ends' motion at its start.
    pub fn tick(&mut self, left: &EndSample, right: &EndSample) -> Result<(), KernelError> {
        let n = self.kernel.links();
        let pl = self.kernel.terms() + 3;
        if self.solved {
            for k in 1..n {
                continue_coordinate(&mut self.x[k * pl..(k + 1) * pl]);
                continue_coordinate(&mut self.y[k * pl..(k + 1) * pl]);
            }
        }
        self.set_end(0, left);
        self.set_end(n, right);
        let view = SeriesMut {
            step: self.step,
            // The fixed-size kernels have no loads given in absolute time.
            t0: 0.0,
            x: &mut self.x,
            y: &mut self.y,
            h: &mut self.h,
            v: &mut self.v,
            q: &[],
            p: &[],
            gx: &[],
            gy: &[],
            signs: &mut [],
            drag_zero: 0.0,
            contact: &mut [],
            slack: &mut [],
            reaction: &mut [],
            tension: &mut [],
        };
        self.kernel.solve(&self.constants, view)?;
        self.solved = true;
        Ok(())
    }

    /// Pin force (H_k, V_k) of node k (zero-based) at local time tau of the last tick (N),
    /// in the seed's convention: the right support pushes the chain with (H_{N+1}, V_{N+1}),
    /// the left one with (-H_1, -V_1).
    pub fn pin_force(&self, k: usize, tau: f64) -> [f64; 2] {
        let fl = self.kernel.terms() + 1;
        let c = &self.constants;
        let scale = c.mass_per_length * c.link_length / (self.step * self.step);
        let ev = |s: &[f64]| horner(&s[k * fl..(k + 1) * fl], tau);
        [scale * ev(&self.h), scale * ev(&self.v)]
    }

    /// Position of node k (zero-based) at local time tau of the last tick (m).
    pub fn position(&self, k: usize, tau: f64) -> [f64; 2] {
        let pl = self.kernel.terms() + 3;
        let ev = |s: &[f64]| horner(&s[k * pl..(k + 1) * pl], tau);
        [ev(&self.x), ev(&self.y)]
    }
}
