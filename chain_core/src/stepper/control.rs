//! The choice of each subinterval's length T (Jorba and Zou's rule on the solved series,
//! then rescaling) and its a-posteriori check by the residuals at tau = 1, shortening until
//! they meet the tolerance.

use super::{StepError, Stepper, Stepping};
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
        let (mut step, trial) = self.rule_step(t0, tolerance)?;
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
        let mut carried = None;
        if self.equations.length_dependent() {
            (step, carried) = self.drag_crossing(t0, tolerance, step)?;
        }
        let checked = self.check(carried, tolerance, step, min_step);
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

impl<K: Kernel<D>, const D: usize> Stepper<K, D> {
    /// The residual check at `step` ([`shorten_until_accepted_with`]), or its result when a
    /// carried crossing's residual was checked at this length already.
    fn check(
        &mut self,
        carried: Option<Residual>,
        tolerance: f64,
        step: f64,
        min_step: f64,
    ) -> Checked {
        if let Some(residual) = carried {
            return Checked {
                accepted: true,
                step,
                rejections: 0,
                residual,
            };
        }
        let shape = self.kernel.shape();
        let (equations, constants) = (&mut self.equations, &self.constants);
        shorten_until_accepted_with(
            shape,
            &mut self.series,
            |s| equations.residual(shape, s, constants),
            tolerance,
            step,
            min_step,
        )
    }

    /// With drag: the series at `step`, the drag's branches re-chosen there if a start from
    /// rest asks it, and the step's length after its first crossing. Where a relative
    /// velocity changes sign (effects::drag, "Zero crossings"), the crossing is carried
    /// when the residual at the step's end, with the branch of that instant, meets the
    /// tolerance: the frozen branch's error is within it. Otherwise the step ends where
    /// that error, growing as the square of the time past the crossing, would meet the
    /// tolerance (the residual check verifies it, shortening if need be); at the crossing
    /// itself when carrying is off (docs/physics.md, "Crossings inside a step"). Returns
    /// the length, and the residual there when the crossing was carried (checked already).
    fn drag_crossing(
        &mut self,
        t0: f64,
        tolerance: f64,
        step: f64,
    ) -> Result<(f64, Option<Residual>), StepError> {
        let shape = self.kernel.shape();
        rescale_in(shape, &mut self.series, step);
        self.resolve_drag(t0)?;
        let Some(tau) = self.equations.cut(&self.series, Cut::BeforeCheck) else {
            return Ok((step, None));
        };
        let residual = self
            .equations
            .residual(shape, &self.series, &self.constants);
        let r = residual.max();
        if self.carry_crossings && r <= tolerance {
            self.stats.crossings_carried += 1;
            return Ok((step, Some(residual)));
        }
        self.stats.drag_crossings += 1;
        if self.carry_crossings && r.is_finite() {
            let past = (1.0 - tau) * 0.5 * (tolerance / r).sqrt();
            return Ok((step * (tau + past), None));
        }
        Ok((step * tau, None))
    }

    /// Jorba and Zou's length for the subinterval just solved, and the trial it grows
    /// from. A forced subinterval solved with fewer terms ([`Stepper::fit_orders`]) reads
    /// its length as the one M terms would reach ([`free_length_factor`]) and grows from
    /// its free trial; when the fewer terms do not reach the forced length it is solved
    /// again with all M at the same trial.
    fn rule_step(&mut self, t0: f64, tolerance: f64) -> Result<(f64, f64), StepError> {
        let shape = self.kernel.shape();
        let trial = self.step;
        let (series, constants) = (&self.series, &self.constants);
        let step = jorba_zou_step_terms(shape, series, constants, tolerance, self.orders);
        let Some(free) = self.free_trial.take() else {
            return Ok((step, trial));
        };
        let m = shape.terms();
        if step >= trial {
            return Ok((step * free_length_factor(tolerance, self.orders, m), free));
        }
        self.stats.fit_fallbacks += 1;
        self.orders = m;
        self.solve_orders(t0)?;
        let step = jorba_zou_step_in(shape, &self.series, &self.constants, tolerance);
        Ok((step, free))
    }
}

/// The terms that fit a subinterval forced to `forced` (s) where the series would reach
/// `free` with all `m` (Jorba and Zou's length, [`jorba_zou_step`]): the position series'
/// last order M + 2 has its term at the tolerance at `free`, so, with the geometric decay
/// the rule assumes, |c_j| T^j = (T / rho)^j with rho = free tol^(-1/(M+2)). The fewest
/// terms q whose last position order q + 2 is below the tolerance at `forced`, plus one
/// for the margin the rule's safety factor keeps, at least 2 and at most `m`
/// (docs/physics.md, "Orders that fit the step").
pub fn fitting_terms(m: usize, tolerance: f64, free: f64, forced: f64) -> usize {
    if !(forced > 0.0 && forced < free && tolerance > 0.0 && tolerance < 1.0) {
        return m;
    }
    let ln_tol = tolerance.ln();
    let ln_rho = free.ln() - ln_tol / (m + 2) as f64;
    let orders = ln_tol / (forced.ln() - ln_rho);
    if !orders.is_finite() {
        return m;
    }
    let last = orders.ceil() as usize;
    (last.saturating_sub(2) + 1).clamp(2, m)
}

/// Over the length the rule gives with `terms` terms, the length it would give with all
/// `m` for the same series (the same geometric decay as [`fitting_terms`]): the position
/// order reaches the tolerance at rho tol^(1/(q+2)), so the ratio is
/// tol^(1/(M+2) - 1/(q+2)), at least 1.
pub fn free_length_factor(tolerance: f64, terms: usize, m: usize) -> f64 {
    if terms >= m || !(tolerance > 0.0 && tolerance < 1.0) {
        return 1.0;
    }
    let exponent = 1.0 / (m + 2) as f64 - 1.0 / (terms + 2) as f64;
    tolerance.powf(exponent).max(1.0)
}

impl<K: Kernel<D>, const D: usize> Stepper<K, D> {
    /// The terms to solve the subinterval starting at `t0` (index `p`) with: M, or fewer
    /// when tolerance-driven steps must end at a stop (a coupling step's end) sooner than
    /// the trial T ([`fitting_terms`]). Then the trial becomes the forced length (the
    /// velocities, held as T v, rescaled to it) and the free trial is kept to resume
    /// after it. The first subinterval, whose trial is a guess, takes M.
    pub(super) fn fit_orders(&mut self, t0: f64, p: u64) -> usize {
        let m = self.kernel.terms();
        let (Stepping::Adaptive { tolerance, .. }, Some(stop)) = (self.stepping, self.stop) else {
            return m;
        };
        let forced = stop - t0;
        let terms = fitting_terms(m, tolerance, self.step, forced);
        if p == 0 || terms >= m || !self.fitting {
            return m;
        }
        self.free_trial = Some(self.step);
        self.retrial(forced);
        self.stats.fitted += 1;
        terms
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
    jorba_zou_step_terms(shape, series, c, tolerance, shape.terms())
}

/// [`jorba_zou_step_in`] for a series solved with `terms` terms (at most M, the higher
/// orders zero): its last orders are those of `terms`.
#[inline]
pub fn jorba_zou_step_terms<S: Shape, const D: usize>(
    shape: S,
    series: &Series<D>,
    c: &LinkConstants,
    tolerance: f64,
    terms: usize,
) -> f64 {
    let m = terms.min(shape.terms());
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The terms chosen are the fewest whose last position order is below the tolerance
    /// at the forced length under the rule's geometric decay, plus one: one fewer (the
    /// margin taken off) would still be below it, two fewer would not. All M when the step
    /// is not forced shorter.
    #[test]
    fn fitting_terms_are_the_fewest_that_reach_the_tolerance() {
        for (m, tol, free, forced) in [
            (12, 1e-9, 0.1, 0.005),
            (7, 1e-9, 0.25, 0.005),
            (7, 1e-5, 0.3, 0.025),
            (12, 1e-12, 0.05, 0.001),
        ] {
            let q = fitting_terms(m, tol, free, forced);
            assert!((2..m).contains(&q), "{q} of {m}");
            let rho = free * f64::powf(tol, -1.0 / (m + 2) as f64);
            let term = |terms: usize| (forced / rho).powi(terms as i32 + 2);
            assert!(term(q - 1) <= tol, "{q}: one fewer is still below {tol}");
            if q > 2 {
                assert!(term(q - 2) > tol, "{q}: two fewer would be below {tol}");
            }
            // The length the fewer terms reach, read back with all M, is the free one.
            let reach = rho * tol.powf(1.0 / (q + 2) as f64);
            let back = reach * free_length_factor(tol, q, m);
            assert!((back / free - 1.0).abs() < 1e-12, "{back} for {free}");
        }
        assert_eq!(fitting_terms(7, 1e-9, 0.1, 0.2), 7);
        assert_eq!(fitting_terms(7, 1e-9, 0.1, 0.0), 7);
        assert_eq!(free_length_factor(1e-9, 7, 7), 1.0);
    }
}
