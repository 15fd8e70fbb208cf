//! The choice of each subinterval's length T (Jorba and Zou's rule on the solved series,
//! then rescaling) and its a-posteriori check by the residuals at tau = 1, shortening until
//! they meet the tolerance.

use super::{StepError, Stepper};
use crate::equations::Cut;
use crate::equations::seed_residual as residual_in;
use crate::kernel::{Dynamic, Kernel, LinkConstants, Series, Shape};
use crate::numerics::{Residual, raise_to_magnitude, scale_orders, step_powers};

/// Largest growth of T from one subinterval to the next (after the first).
const MAX_GROWTH: f64 = 10.0;
/// Most consecutive shortenings of one subinterval before giving up.
const MAX_REJECTIONS: u32 = 40;

impl<K: Kernel<D>, const D: usize> Stepper<K, D> {
    /// Chooses T for the subinterval just solved with the trial `self.step`, rescales the
    /// series to it and checks the residuals, shortening until they meet `tolerance`.
    pub(super) fn control(
        &mut self,
        t0: f64,
        first: bool,
        tolerance: f64,
        max_step: f64,
    ) -> Result<(), StepError> {
        let shape = self.kernel.shape();
        let trial = self.step;
        let mut step = jorba_zou_step_in(shape, &self.series, &self.constants, tolerance);
        if !first {
            step = step.min(MAX_GROWTH * trial);
        }
        if !step.is_finite() {
            // Nothing changes (all high orders vanish): grow as far as allowed.
            step = MAX_GROWTH * trial;
        }
        step = step.min(max_step);
        // Below this T, t0 + T hardly differs from t0 in floating point: steps that shrink
        // towards a singularity (Zeno-like, each a fraction of the time left) stop here.
        let min_step = 1e-13 * t0.abs().max(1.0);
        if step < min_step {
            return Err(StepError::StepVanishes {
                t: t0,
                step,
                tolerance,
            });
        }
        if let Some(stop) = self.stop
            && t0 + step > stop
            && stop > t0
        {
            // End exactly at the stop (a coupling step's end); the next subinterval starts
            // from the uncut length again, as after an event's cut.
            self.resume = Some(step);
            step = stop - t0;
        }
        if self.equations.length_dependent() {
            rescale_in(shape, &mut self.series, step);
            self.resolve_drag(t0)?;
            // End the subinterval where a relative velocity changes sign (effects::drag,
            // "Zero crossings"); the series are at `step` already.
            if let Some(tau) = self.equations.cut(&self.series, Cut::BeforeCheck) {
                step *= tau;
                self.stats.drag_crossings += 1;
            }
        }
        let (equations, constants) = (&mut self.equations, &self.constants);
        let checked = shorten_until_accepted_with(
            shape,
            &mut self.series,
            |s| equations.residual(shape, s, constants),
            tolerance,
            step,
            min_step,
        );
        self.stats.rejected += u64::from(checked.rejections);
        let mut step = checked.step;
        if !checked.accepted {
            return Err(StepError::StepTooSmall {
                t: t0,
                step,
                tolerance,
                residual: checked.residual.max(),
            });
        }
        // End the subinterval at the first contact or slack event (unilateral); the next
        // one starts from the uncut length again, so an event costs no run of short steps.
        // An event at the very start (its function at zero to round-off, heading across) is
        // taken 1e-9 of the step on, not at a step of zero length.
        if let Some(tau) = self.equations.cut(&self.series, Cut::AfterCheck) {
            self.resume = Some(step);
            self.stats.event_cuts += 1;
            step *= tau.max(1e-9);
            rescale_in(shape, &mut self.series, step);
        }
        self.step = step;
        Ok(())
    }
}

/// Jorba and Zou's step (2005, Eqs. 3.8-3.9, with heyoka's safety factor
/// exp(-0.7/(p-1))): for the last two orders of each kind of series, the T at which that
/// order's term would equal the tolerance, the smallest of them.
///
/// Positions (the state) use their last two orders M+1 and M+2 against tolerance * a;
/// pin forces (the algebraic unknowns) their last order M against tolerance * the force
/// scale, the largest |H|, |V|, |X|, |Y| at tau = 0 and T^2 g (mixed absolute-relative:
/// a chain's force scale, not each node's). Force order M-1 is left out: at small M its
/// root 1/(M-1) makes the rule far stricter than the error it guards (at M = 5 on
/// example 1, 8 times too short a step by the residual check), and the residual check
/// catches what the last order misses.
/// Coefficient j of a series solved with trial T is f_j T^j, so its term equals eps at
/// T (eps / |c_j|)^(1/j).
pub fn jorba_zou_step(series: &Series, c: &LinkConstants, tolerance: f64) -> f64 {
    jorba_zou_step_in(dynamic(series), series, c, tolerance)
}

/// The run-time shape of a series.
pub(super) fn dynamic<const D: usize>(series: &Series<D>) -> Dynamic {
    Dynamic {
        links: series.links,
        terms: series.terms,
    }
}

/// [`jorba_zou_step`] for a series of shape `shape`.
#[inline]
pub fn jorba_zou_step_in<S: Shape, const D: usize>(
    shape: S,
    series: &Series<D>,
    c: &LinkConstants,
    tolerance: f64,
) -> f64 {
    let m = shape.terms();
    let t = series.step;
    let nodes = shape.nodes();
    let (pl, fl) = (shape.position_len(), shape.force_len());
    // One pass over the nodes for every largest magnitude.
    let (mut force_scale, mut c1, mut c2, mut cm) = (t * t * c.gravity, 0.0, 0.0, 0.0);
    for k in 0..nodes {
        for (x, h) in series.pos.iter().zip(&series.force) {
            let x = &x[k * pl..(k + 1) * pl];
            let h = &h[k * fl..(k + 1) * fl];
            raise_to_magnitude(&mut force_scale, h[0]);
            // X_{k0} = phi_0 A_{k2} = 2 A_{k2}.
            raise_to_magnitude(&mut force_scale, 2.0 * x[2]);
            raise_to_magnitude(&mut c1, x[m + 1]);
            raise_to_magnitude(&mut c2, x[m + 2]);
            raise_to_magnitude(&mut cm, h[m]);
        }
    }
    // In logarithms: one ln per candidate and one exp, not a pow per candidate.
    let mut ln_rho = f64::INFINITY;
    let mut consider = |coefficient: f64, scale: f64, j: usize| {
        if coefficient > 0.0 && j > 0 {
            ln_rho = ln_rho.min((tolerance * scale / coefficient).ln() / j as f64);
        }
    };
    consider(c1, c.link_length, m + 1);
    consider(c2, c.link_length, m + 2);
    consider(cm, force_scale, m);
    let order = (m + 2) as f64;
    t * (ln_rho - 0.7 / (order - 1.0)).exp()
}

/// Outcome of [`shorten_until_accepted`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checked {
    /// Whether the residuals met the tolerance (false: gave up).
    pub accepted: bool,
    /// The last T tried (s); the series is rescaled to it.
    pub step: f64,
    /// Trial lengths that failed.
    pub rejections: u32,
    /// Residuals at the last T.
    pub residual: Residual,
}

/// Rescales a solved subinterval to `step` and checks its [`residual`]; while it exceeds
/// `tolerance`, shortens T by 0.9 (tol / r)^(1/(M+1)) (the residual is dominated by the
/// first neglected order, ~T^(M+1)), kept in [0.2, 0.9], and checks again. No solve is
/// repeated: the series is rescaled. Gives up after `MAX_REJECTIONS` (40) shortenings or
/// when T falls below `min_step`.
pub fn shorten_until_accepted(
    series: &mut Series,
    constants: &LinkConstants,
    tolerance: f64,
    step: f64,
    min_step: f64,
) -> Checked {
    shorten_until_accepted_in(
        dynamic(series),
        series,
        constants,
        tolerance,
        step,
        min_step,
    )
}

/// [`shorten_until_accepted`] for a series of shape `shape`.
#[inline]
pub fn shorten_until_accepted_in<S: Shape>(
    shape: S,
    series: &mut Series,
    constants: &LinkConstants,
    tolerance: f64,
    step: f64,
    min_step: f64,
) -> Checked {
    shorten_until_accepted_with(
        shape,
        series,
        |s| residual_in(shape, s, constants),
        tolerance,
        step,
        min_step,
    )
}

/// [`shorten_until_accepted_in`] with the residuals given by `residual` (the effects'
/// chains check their own equations, [`crate::effects::kernel::residual`]).
#[inline]
pub fn shorten_until_accepted_with<S: Shape, const D: usize>(
    shape: S,
    series: &mut Series<D>,
    mut residual: impl FnMut(&Series<D>) -> Residual,
    tolerance: f64,
    mut step: f64,
    min_step: f64,
) -> Checked {
    let mut rejections = 0;
    loop {
        rescale_in(shape, series, step);
        let residual = residual(series);
        let r = residual.max();
        if r <= tolerance {
            return Checked {
                accepted: true,
                step,
                rejections,
                residual,
            };
        }
        if rejections >= MAX_REJECTIONS || step < min_step {
            return Checked {
                accepted: false,
                step,
                rejections,
                residual,
            };
        }
        rejections += 1;
        let order = (shape.terms() + 1) as f64;
        step *= (0.9 * (tolerance / r).powf(1.0 / order)).clamp(0.2, 0.9);
    }
}

/// Rescales a solved subinterval to length `step`: position and load coefficient j times
/// s^j, scaled force coefficient j times s^(j+2), s = step / T (exact for Taylor series in
/// tau = (t - t_p)/T; see the module docs).
pub fn rescale(series: &mut Series, step: f64) {
    rescale_in(dynamic(series), series, step)
}

/// [`rescale`] for a series of shape `shape`.
#[inline]
pub fn rescale_in<S: Shape, const D: usize>(shape: S, series: &mut Series<D>, step: f64) {
    let s = step / series.step;
    if s == 1.0 {
        return;
    }
    let (pl, fl) = (shape.position_len(), shape.force_len());
    // s^j for j < M + 3 (running products, once); forces use s^(j+2).
    let powers = step_powers(s, pl);
    let powers = &powers[..pl];
    for v in &mut series.pos {
        scale_orders(v, pl, powers);
    }
    for v in &mut series.force {
        scale_orders(v, fl, &powers[2..]);
    }
    scale_orders(&mut series.one_sided.reaction, fl, &powers[2..]);
    scale_orders(&mut series.one_sided.tension, fl, &powers[2..]);
    for v in &mut series.load {
        scale_orders(v, fl, powers);
    }
    for v in &mut series.points.force {
        scale_orders(v, fl, powers);
    }
    series.step = step;
}

/// The residuals of a solved subinterval at tau = 1 (see [`Residual`]). One pass over the
/// nodes: each node's polynomials are evaluated once.
pub fn residual(series: &Series, c: &LinkConstants) -> Residual {
    residual_in(dynamic(series), series, c)
}
