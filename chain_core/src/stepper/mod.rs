//! Analytic continuation over subintervals, and dense output inside each.
//!
//! Subinterval p covers `t_p <= t <= t_p + T` with `t_p = p T` and `t = t_p + T tau`
//! (Eq. 19). Its series are computed from the positions and velocities at `t_p`, taken
//! from the previous subinterval's polynomials at tau = 1 (continuation): A_{k0} = x_k(1),
//! A_{k1} = T x_k'(1) / T_prev. The end nodes' coefficients of every order come from
//! Taylor-mode arithmetic on their expressions: coefficient j of f(t_p + T tau) is
//! f^{(j)}(t_p) T^j / j! (docs/physics.md).
//!
//! # Step control
//! With [`Stepping::Fixed`] every subinterval has the same T and t_p = t_0 + p T. With
//! [`Stepping::Adaptive`] each subinterval is first solved with the previous T (the trial),
//! then T is chosen from the series by Jorba and Zou's rule and the solved coefficients are
//! rescaled to it: coefficient j of a Taylor series in tau = (t - t_p)/T is
//! f^{(j)}(t_p) T^j / j!, so changing T to s T multiplies position and load coefficient j
//! by s^j and scaled force coefficient j (H = T^2 C / R) by s^(j+2), exactly, with no
//! second solve. The step is then checked a posteriori by the residuals at tau = 1 (see
//! [`Residual`]); a step that fails is shortened by rescaling again (counted as rejected).

//!
//! # Files
//! This module holds the stepper's loop ([`Stepper::advance`]); `continuation.rs` the series
//! known before a solve (the ends' and loads' Taylor series), `control.rs` the choice of T and
//! the a-posteriori check, `projection.rs` the drift control, `dense.rs` the evaluation inside
//! a subinterval. What equations a scene has is [`crate::equations`]'s.

mod continuation;
mod control;
mod dense;
mod projection;
mod state;

use continuation::KnownSeries;
pub use control::{
    Checked, jorba_zou_step, jorba_zou_step_in, rescale, rescale_in, residual,
    shorten_until_accepted, shorten_until_accepted_in, shorten_until_accepted_with,
};
pub use dense::Dense;
pub use projection::Projector;
pub use state::StepperState;

use crate::block::Dim;
pub use crate::equations::seed_residual as residual_in;
use crate::equations::{Equations, EquationsOf, Resolve};
use crate::expr::EvalError;
pub use crate::initial::State;
use crate::kernel::{Kernel, KernelError, LinkConstants, Series, Shape};
use crate::model::Model;
use crate::model::Side;
pub use crate::numerics::Residual;
use crate::numerics::TimePolynomial;
pub use crate::settings::{SolverSettings, Stepping};

/// Why a subinterval could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("at t = {t} s: {source}")]
    Kernel { t: f64, source: KernelError },
    #[error("at t = {t} s: {what}: {source}")]
    Expression {
        t: f64,
        what: String,
        source: EvalError,
    },
    #[error("at t = {t} s: {what} is no longer finite ({advice})")]
    NonFinite {
        t: f64,
        /// The first quantity found not finite, lowest order first (for example "the
        /// position of node 3 (order 4)").
        what: String,
        /// What to change, for the stepping in use.
        advice: String,
    },
    #[error(
        "at t = {t} s: no step meets solver.tolerance = {tolerance:e} (step shrank to {step:e} s, residual {residual:e}): the motion is too violent for the tolerance, or the tolerance is below what round-off allows here; loosen solver.tolerance or raise solver.terms"
    )]
    StepTooSmall {
        t: f64,
        step: f64,
        tolerance: f64,
        residual: f64,
    },
    #[error(
        "at t = {t} s: the step that meets solver.tolerance = {tolerance:e} has shrunk to {step:e} s, which t can no longer resolve: the solution is singular here (a chain pulled taut, an end accelerating without bound) or the tolerance is below what round-off allows"
    )]
    StepVanishes { t: f64, step: f64, tolerance: f64 },
}

/// Whether every value is finite: a sum is finite only if every term is (an infinity or
/// NaN propagates; scaled by 1e-150, finite terms cannot overflow). Eight independent
/// partial sums, so that the additions do not wait on each other (one running sum would
/// be a chain of dependent additions as long as the series).
#[inline]
fn all_finite(v: &[f64]) -> bool {
    let mut lanes = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let mut total: f64 = chunks.remainder().iter().map(|c| c * 1e-150).sum();
    for chunk in chunks {
        for (lane, c) in lanes.iter_mut().zip(chunk) {
            *lane += c * 1e-150;
        }
    }
    for lane in lanes {
        total += lane;
    }
    total.is_finite()
}

/// The first coefficient of a solved subinterval that is not finite, by order (the lowest
/// order is the cause, the higher ones follow from it), named as a quantity and a node or
/// link (1-based, as in the output files).
fn first_non_finite<const D: usize>(series: &Series<D>) -> String {
    let (pl, fl) = (series.position_len(), series.force_len());
    let nodes = series.links + 1;
    let bad = |v: &[f64], len: usize, count: usize, order: usize| {
        (0..count).find(|&k| v.get(k * len + order).is_some_and(|c| !c.is_finite()))
    };
    for j in 0..pl {
        if let Some(k) = series.pos.iter().find_map(|c| bad(c, pl, nodes, j)) {
            return format!("the position of node {} (order {j} of its series)", k + 1);
        }
        if j >= fl {
            continue;
        }
        if let Some(k) = series.force.iter().find_map(|c| bad(c, fl, nodes, j)) {
            return format!("the pin force at node {} (order {j})", k + 1);
        }
        if let Some(k) = bad(&series.one_sided.reaction, fl, nodes, j) {
            return format!("the seabed's reaction at node {} (order {j})", k + 1);
        }
        if let Some(l) = bad(&series.one_sided.tension, fl, series.links, j) {
            return format!("the tension of link {} (order {j})", l + 1);
        }
    }
    "the solution".to_string()
}

/// Counts and extremes of the subintervals taken.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepStats {
    /// Subintervals solved and kept.
    pub accepted: u64,
    /// Trial lengths that failed the residual check and were shortened.
    pub rejected: u64,
    /// Smallest and largest accepted T (s).
    pub min_step: f64,
    pub max_step: f64,
    /// Subintervals ended where a relative velocity of the drag changed sign
    /// ([`crate::effects::drag`]).
    pub drag_crossings: u64,
    /// Subintervals that carried such a crossing inside them, its frozen branch within
    /// the tolerance.
    pub crossings_carried: u64,
    /// Subintervals ended early at a contact or slack event ([`crate::unilateral`]).
    pub event_cuts: u64,
    /// Subintervals solved a second time because a relative velocity of the drag started
    /// at zero to the motion's scale ([`crate::effects::drag`], "Starts from rest").
    pub drag_resolves: u64,
    /// Subintervals forced shorter than the series' reach (a coupling step's end) and
    /// solved with fewer terms than M ([`Stepper::fit_orders`]).
    pub fitted: u64,
    /// Of those, the subintervals solved again with all M terms because the fewer did not
    /// reach the forced length.
    pub fit_fallbacks: u64,
}

/// T of the first subinterval: the fixed step, or the first trial of tolerance-driven
/// steps, a fraction of the link's pendulum time (any value works, the solved series is
/// rescaled to the chosen T).
fn first_trial(model: &Model, stepping: Stepping) -> f64 {
    match stepping {
        Stepping::Fixed { step } => step,
        Stepping::Adaptive { max_step, .. } => {
            let a = model.chain.link_length();
            let g = model.chain.gravity;
            let guess = if g > 0.0 { 0.1 * (a / g).sqrt() } else { 0.01 };
            guess.min(max_step)
        }
    }
}

/// The series of the first subinterval, of length `step` and M = `m`, with the parts the
/// model's effects need (point forces, drag signs, the one-sided constraints' state) and
/// orders 0 and 1 from `state` (velocities held as T v).
fn starting_series<const D: usize>(
    model: &Model,
    state: &State<D>,
    m: usize,
    step: f64,
) -> Series<D> {
    let n = model.chain.links;
    let physics = &model.physics;
    let forced = physics
        .points
        .iter()
        .any(|b| b.fx.is_some() || b.fy.is_some());
    let mut series = Series::<D>::new(n, m, model.effects().loads);
    if forced {
        series = series.with_node_forces();
    }
    if physics.drag.is_some() {
        series = series.with_drag_signs();
    }
    if physics.unilateral() {
        series = series.with_unilateral();
    }
    let pl = series.position_len();
    for k in 0..=n {
        for (i, c) in series.pos.iter_mut().enumerate() {
            c[k * pl] = state.nodes[k][i];
            c[k * pl + 1] = step * state.velocities[k][i];
        }
    }
    series.step = step;
    series
}

/// Drives a [`Kernel`] from one subinterval to the next, for nodes with D coordinates (the
/// plane: D = 2). Nothing here names a coordinate: the equations of a dimension come from
/// [`EquationsOf`], its kernel is a `Kernel<D>`.
pub struct Stepper<K: Kernel<D>, const D: usize = 2> {
    kernel: K,
    constants: LinkConstants,
    series: Series<D>,
    /// The prescribed ends', loads' and point forces' expressions, as Taylor series.
    known: KnownSeries<D>,
    /// What equations the scene has ([`crate::equations`]): their residual check, step cuts,
    /// impacts and the geometry of the projection.
    equations: Box<dyn Equations<K, D>>,
    /// Nodes whose motion is solved for: interior nodes and a free end.
    moving: core::ops::Range<usize>,
    stepping: Stepping,
    /// T of the last solved subinterval (fixed: the step; adaptive: the next trial).
    step: f64,
    /// Start of subinterval 0 (s).
    t_start: f64,
    /// Start of the last solved subinterval and of the next one (s).
    t0: f64,
    t_next: f64,
    /// Index p of the next subinterval to compute.
    next: u64,
    /// Whether `series` holds a solved subinterval.
    solved: bool,
    stats: StepStats,
    /// Projection onto the constraints at each subinterval start, when on.
    projector: Option<Projector<D>>,
    /// The trial T for the subinterval after an event's cut: the length before the cut.
    resume: Option<f64>,
    /// A time the tolerance-driven subintervals end at exactly (a coupling step's end).
    stop: Option<f64>,
    /// Terms solved in the present subinterval: M, or fewer when the subinterval is forced
    /// shorter than the series reach ([`Stepper::fit_orders`]).
    orders: usize,
    /// The trial T the present subinterval would have had when it is forced shorter and
    /// solved with fewer terms (the length to resume after it).
    free_trial: Option<f64>,
    /// Whether forced subintervals take the terms that fit them ([`Stepper::fit_orders`]).
    fitting: bool,
    /// Whether a drag crossing whose frozen branch meets the tolerance stays inside the
    /// subinterval ([`Stepper::with_carried_crossings`]).
    carry_crossings: bool,
}

impl<K: Kernel<D> + Clone, const D: usize> Clone for Stepper<K, D> {
    /// The whole state: continuing the copy gives the numbers the original would, to the
    /// last bit (a coupling step's checkpoint).
    fn clone(&self) -> Self {
        Self {
            kernel: self.kernel.clone(),
            constants: self.constants,
            series: self.series.clone(),
            known: self.known.clone(),
            equations: self.equations.clone_box(),
            moving: self.moving.clone(),
            stepping: self.stepping,
            step: self.step,
            t_start: self.t_start,
            t0: self.t0,
            t_next: self.t_next,
            next: self.next,
            solved: self.solved,
            stats: self.stats,
            projector: self.projector.clone(),
            resume: self.resume,
            stop: self.stop,
            orders: self.orders,
            free_trial: self.free_trial,
            fitting: self.fitting,
            carry_crossings: self.carry_crossings,
        }
    }
}

impl<K: Kernel<D>, const D: usize> Stepper<K, D>
where
    Dim<D>: EquationsOf<D>,
{
    /// A stepper with subinterval length `step`, starting at `state`: subinterval p starts
    /// at t_p = state.t + p T.
    pub fn new(model: &Model, kernel: K, state: &State<D>, step: f64) -> Self {
        Self::with_stepping(model, kernel, state, Stepping::Fixed { step })
    }

    /// A stepper as a scene's `[solver]` settings ask for: their stepping and projection
    /// (the kernel brings M).
    pub fn with_settings(
        model: &Model,
        kernel: K,
        state: &State<D>,
        settings: &SolverSettings,
    ) -> Self {
        Self::with_stepping(model, kernel, state, settings.stepping)
            .with_projection(settings.projection)
    }

    /// A stepper whose subinterval lengths follow `stepping`, starting at `state`, with the
    /// equations of `model` ([`EquationsOf`]).
    pub fn with_stepping(model: &Model, kernel: K, state: &State<D>, stepping: Stepping) -> Self {
        Self::with_equations(model, kernel, state, stepping, |moving, terms| {
            Dim::<D>::equations::<K>(model, moving, terms)
        })
    }
}

impl<K: Kernel<D>, const D: usize> Stepper<K, D> {
    /// A stepper whose subinterval lengths follow `stepping`, starting at `state`, with the
    /// equations `equations` gives for the moving nodes and M (a dimension or a set of
    /// equations of the caller's own, beside those of [`EquationsOf`]).
    pub fn with_equations(
        model: &Model,
        kernel: K,
        state: &State<D>,
        stepping: Stepping,
        equations: impl FnOnce(core::ops::Range<usize>, usize) -> Box<dyn Equations<K, D>>,
    ) -> Self {
        let step = first_trial(model, stepping);
        let n = model.chain.links;
        let m = kernel.terms();
        assert_eq!(kernel.links(), n, "kernel and model disagree on N");
        let effects = model.effects();
        let mut series = starting_series(model, state, m, step);
        let free = model.physics.free_end;
        let known = KnownSeries::of(model, m);
        let moving = match free {
            None => 1..n,
            Some(Side::Left) => 0..n,
            Some(Side::Right) => 1..n + 1,
        };
        let mut equations = equations(moving.clone(), m);
        let mut kernel = kernel;
        let in_motion = state.velocities.iter().flatten().any(|&v| v != 0.0);
        equations.start(&mut kernel, &mut series, state.t, in_motion);
        let constants = LinkConstants {
            link_length: model.chain.link_length(),
            mass_per_length: model.chain.mass_per_length,
            gravity: if effects.weight {
                model.chain.gravity
            } else {
                0.0
            },
        };
        Self {
            kernel,
            constants,
            series,
            known,
            equations,
            moving,
            stepping,
            step,
            t_start: state.t,
            t0: state.t,
            t_next: state.t,
            next: 0,
            solved: false,
            stats: StepStats {
                accepted: 0,
                rejected: 0,
                min_step: f64::INFINITY,
                max_step: 0.0,
                drag_crossings: 0,
                crossings_carried: 0,
                event_cuts: 0,
                drag_resolves: 0,
                fitted: 0,
                fit_fallbacks: 0,
            },
            projector: None,
            resume: None,
            stop: None,
            orders: m,
            free_trial: None,
            fitting: true,
            carry_crossings: true,
        }
    }

    /// Whether subintervals forced shorter than the series' reach (a coupling step's end)
    /// are solved with the terms that fit them ([`Stepper::fit_orders`]; on unless turned
    /// off, for comparisons).
    pub fn with_order_fitting(mut self, on: bool) -> Self {
        self.fitting = on;
        self
    }

    /// Whether a relative velocity of the drag that changes sign inside a subinterval stays
    /// inside it when the residual at its end, with the branch of that instant, meets the
    /// tolerance (on unless turned off, for comparisons; off: every crossing ends its
    /// subinterval). See docs/physics.md, "Crossings inside a step".
    pub fn with_carried_crossings(mut self, on: bool) -> Self {
        self.carry_crossings = on;
        self
    }

    /// Makes the prescribed end at `side` follow the paths `path` (one per coordinate)
    /// instead of its expressions from the next subinterval on (a coupled end,
    /// [`crate::coupling`]); false when that end is free.
    pub fn set_end_path(&mut self, side: Side, path: [TimePolynomial; D]) -> bool {
        self.known.set_end_path(side, path)
    }

    /// With tolerance-driven steps, ends the subinterval that would pass `t` exactly there
    /// (none: no such time). Fixed steps ignore it.
    pub fn stop_at(&mut self, t: Option<f64>) {
        self.stop = t;
    }

    /// The one-sided constraints' state, when the chain has them.
    pub fn unilateral(&self) -> Option<&crate::unilateral::Unilateral<D>> {
        self.equations.unilateral()
    }

    /// Takes the events recorded since the last call (none without one-sided constraints).
    pub fn drain_events(&mut self) -> Vec<crate::unilateral::Event<D>> {
        self.equations.drain_events()
    }

    /// Turns the projection of each subinterval's starting positions and velocities onto
    /// the length constraints (14) and their rate (16) on or off (off by default: the
    /// seed's method as published). See [`Projector`].
    pub fn with_projection(mut self, on: bool) -> Self {
        // With one-sided constraints the projection is onto the active ones (the resting
        // nodes stay on the bed, the slack links free): Projector::project_in.
        self.projector = on.then(|| {
            let p = Projector::<D>::new(self.series.links);
            match self.equations.geometry() {
                Some((lengths, free)) => p.with_geometry(lengths.to_vec(), free),
                None => p,
            }
        });
        self
    }

    /// Largest corrections the projection has made (positions in m, velocities in m/s),
    /// if it is on.
    pub fn projection_corrections(&self) -> Option<[f64; 2]> {
        self.projector
            .as_ref()
            .map(|p| [p.max_position, p.max_velocity])
    }

    /// Length T (s) of the last solved subinterval.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// How subinterval lengths are chosen.
    pub fn stepping(&self) -> Stepping {
        self.stepping
    }

    /// Start and end time of the last solved subinterval (s). With fixed steps the ends
    /// are t_0 + p T and t_0 + (p + 1) T exactly.
    pub fn span(&self) -> (f64, f64) {
        (self.t0, self.t_next)
    }

    /// Start time of the subinterval [`Stepper::advance`] computes next (s).
    pub fn next_start(&self) -> f64 {
        self.t_next
    }

    /// Subintervals accepted and rejected, smallest and largest T.
    pub fn stats(&self) -> StepStats {
        self.stats
    }

    /// Index of the last solved subinterval.
    pub fn current(&self) -> Option<u64> {
        if self.solved {
            Some(self.next - 1)
        } else {
            None
        }
    }

    /// The series of the last solved subinterval.
    pub fn series(&self) -> &Series<D> {
        &self.series
    }

    /// The kernel (for diagnostics).
    pub fn kernel(&self) -> &K {
        &self.kernel
    }

    /// Link constants used by the kernel.
    pub fn constants(&self) -> &LinkConstants {
        &self.constants
    }

    /// Computes the next subinterval: continuation from the previous one (if any), end and
    /// load series, then the kernel's M + 1 solves.
    pub fn advance(&mut self) -> Result<(), StepError> {
        let shape = self.kernel.shape();
        let p = self.next;
        let t0 = match self.stepping {
            Stepping::Fixed { step } => self.t_start + p as f64 * step,
            Stepping::Adaptive { .. } => self.t_next,
        };
        self.continue_series();
        self.orders = self.fit_orders(t0, p);
        self.fill_known(t0)?;
        let step = self.step;
        self.series.step = step;
        self.series.t0 = t0;
        if let Some(projector) = &mut self.projector {
            projector.project_in(shape, &mut self.series, self.constants.link_length);
        }
        self.equations
            .reset(&mut self.kernel, &mut self.series, t0)
            .map_err(|source| StepError::Kernel { t: t0, source })?;
        self.solve_orders(t0)?;
        let t1 = match self.stepping {
            Stepping::Fixed { step } => {
                self.resolve_drag(t0)?;
                self.t_start + (p + 1) as f64 * step
            }
            Stepping::Adaptive {
                tolerance,
                max_step,
            } => {
                self.control(t0, p == 0, tolerance, max_step)?;
                t0 + self.step
            }
        };
        self.equations.accepted(&mut self.series);
        self.t0 = t0;
        self.t_next = t1;
        self.stats.accepted += 1;
        self.stats.min_step = self.stats.min_step.min(self.step);
        self.stats.max_step = self.stats.max_step.max(self.step);
        self.next += 1;
        self.solved = true;
        Ok(())
    }

    /// The kernel's M + 1 solves of the subinterval starting at `t0`, with the one-sided
    /// constraints' releases (each round releases at least one, so this ends), then the
    /// check that every coefficient is finite.
    fn solve_orders(&mut self, t0: f64) -> Result<(), StepError> {
        self.solve_terms(t0)?;
        // Release what the solve says pulls the wrong way, and solve again.
        while self
            .equations
            .resolve(&mut self.series, t0, Resolve::AfterSolve)
        {
            self.solve_terms(t0)?;
        }
        let shape = self.kernel.shape();
        let (xl, hl) = (
            shape.nodes() * shape.position_len(),
            shape.nodes() * shape.force_len(),
        );
        let finite = self.series.pos.iter().all(|c| all_finite(&c[..xl]))
            && self.series.force.iter().all(|c| all_finite(&c[..hl]))
            && all_finite(&self.series.one_sided.reaction)
            && all_finite(&self.series.one_sided.tension);
        if finite {
            return Ok(());
        }
        Err(StepError::NonFinite {
            t: t0,
            what: first_non_finite(&self.series),
            advice: match self.stepping {
                Stepping::Fixed { step } => format!(
                    "the series diverged with the fixed step T = {step} s: reduce solver.step or raise solver.terms, or give solver.tolerance"
                ),
                Stepping::Adaptive { .. } => format!(
                    "tolerance-driven steps: the solve with the trial step T = {} s gave it; the step control cannot remove a value that is not finite at the subinterval's start, such as a load or current expression undefined here or a chain folded onto itself",
                    self.step
                ),
            },
        })
    }

    /// One solve of the kernel: all M terms, or the present subinterval's fewer
    /// ([`Stepper::fit_orders`]), `orders` then the terms the kernel solved.
    fn solve_terms(&mut self, t0: f64) -> Result<(), StepError> {
        let kernel_error = |source| StepError::Kernel { t: t0, source };
        if self.orders >= self.kernel.terms() {
            self.kernel
                .solve(&self.constants, self.series.view())
                .map_err(kernel_error)
        } else {
            let (m, moving) = (self.kernel.terms(), self.moving.clone());
            self.orders = self
                .kernel
                .solve_terms(&self.constants, self.series.view(), self.orders)
                .map_err(kernel_error)?;
            if self.orders < m {
                self.series
                    .view()
                    .clear_orders_above(self.orders, m, |k| moving.contains(&k));
            }
            Ok(())
        }
    }

    /// A relative velocity of the drag that starts at zero to the motion's scale takes the
    /// branch of the motion that follows (effects::drag, "Starts from rest"): the subinterval
    /// is solved again, at its present length, with the motion's threshold when the kernel
    /// took a branch of its own for it. With tolerance-driven steps this runs at the chosen
    /// length, where the series converge and the motion's scale means something.
    fn resolve_drag(&mut self, t0: f64) -> Result<(), StepError> {
        if self
            .equations
            .resolve(&mut self.series, t0, Resolve::AtStep)
        {
            self.solve_orders(t0)?;
            self.stats.drag_resolves += 1;
            self.equations.resolved(&self.series);
        }
        Ok(())
    }

    /// Whether the last subinterval ended at a one-sided event (a landing, a lift-off, a
    /// link going slack or taut) that the next one starts with.
    pub fn ends_at_event(&self) -> bool {
        self.equations.pending().is_some()
    }

    /// The length the next tolerance-driven subinterval is tried with (s): the last one's,
    /// or the length before a cut or a stop shortened it.
    pub fn trial_step(&self) -> f64 {
        self.resume.unwrap_or(self.step)
    }

    /// Ends the last solved subinterval at `t` instead of its end (its start < `t` < its
    /// end), so that the next one starts from the state at `t`: its series are rescaled to
    /// the shorter length ([`rescale_in`]: the same Taylor series, read over less time).
    /// A one-sided event found at its old end is dropped (the next subinterval finds it
    /// again if it still happens), and the next one is tried with the length before. For a
    /// coupled line whose host has left the path a subinterval was solved on
    /// ([`crate::coupling`], "Spanning subintervals"). Tolerance-driven steps only: with
    /// fixed steps, or `t` outside the subinterval, nothing changes and it returns false.
    pub fn truncate_at(&mut self, t: f64) -> bool {
        let Stepping::Adaptive { .. } = self.stepping else {
            return false;
        };
        if !(self.solved && t > self.t0 && t < self.t_next) {
            return false;
        }
        let trial = self.trial_step();
        let step = t - self.t0;
        rescale_in(self.kernel.shape(), &mut self.series, step);
        self.step = step;
        self.t_next = t;
        self.resume = Some(trial.max(step));
        self.equations.set_pending(None);
        true
    }

    /// Dense output of the last solved subinterval at local time tau in [0, 1].
    pub fn dense(&self) -> Dense<'_, D> {
        Dense {
            series: &self.series,
            constants: &self.constants,
        }
    }
}
