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

pub use crate::initial::State;
use crate::model::Side;
use crate::effects::kernel::{ChainProps, ResidualWork};
use crate::expr::{EvalError, Expr, TaylorWork};
use crate::kernel::{
    Dynamic, Kernel, KernelError, LinkConstants, SIXTH, Series, Shape, continue_coordinate, horner,
};
use crate::model::Model;
pub use crate::numerics::Residual;
use crate::numerics::{at_one, raise_to_magnitude};

/// Step settings (a scene's `[solver]` section).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SolverSettings {
    pub terms: usize,
    pub stepping: Stepping,
    /// Drift control at each subinterval start ([`Projector`]).
    pub projection: bool,
}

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
fn first_non_finite(series: &Series) -> String {
    let (pl, fl) = (series.position_len(), series.force_len());
    let nodes = series.links + 1;
    let bad = |v: &[f64], len: usize, count: usize, order: usize| {
        (0..count).find(|&k| v.get(k * len + order).is_some_and(|c| !c.is_finite()))
    };
    for j in 0..pl {
        if let Some(k) = bad(&series.x, pl, nodes, j).or_else(|| bad(&series.y, pl, nodes, j)) {
            return format!("the position of node {} (order {j} of its series)", k + 1);
        }
        if j >= fl {
            continue;
        }
        if let Some(k) = bad(&series.h, fl, nodes, j).or_else(|| bad(&series.v, fl, nodes, j)) {
            return format!("the pin force at node {} (order {j})", k + 1);
        }
        if let Some(k) = bad(&series.reaction, fl, nodes, j) {
            return format!("the seabed's reaction at node {} (order {j})", k + 1);
        }
        if let Some(l) = bad(&series.tension, fl, series.links, j) {
            return format!("the tension of link {} (order {j})", l + 1);
        }
    }
    "the solution".to_string()
}

/// How each subinterval's length T is chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Stepping {
    /// The same T (s) for every subinterval.
    Fixed { step: f64 },
    /// T chosen per subinterval for a local error `tolerance` (relative: positions to the
    /// link length a, pin forces to the chain's force scale), at most `max_step` (s).
    Adaptive { tolerance: f64, max_step: f64 },
}

/// Counts and extremes of the subintervals taken.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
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
    /// Subintervals ended early at a contact or slack event ([`crate::unilateral`]).
    pub event_cuts: u64,
    /// Subintervals solved a second time because a relative velocity of the drag started
    /// at zero to the motion's scale ([`crate::effects::drag`], "Starts from rest").
    pub drag_resolves: u64,
}

/// Largest growth of T from one subinterval to the next (after the first).
const MAX_GROWTH: f64 = 10.0;
/// Most consecutive shortenings of one subinterval before giving up.
const MAX_REJECTIONS: u32 = 40;

/// An expression with its preallocated Taylor buffers and its output series.
#[derive(Clone, Debug)]
struct TimeSeries {
    expr: Expr,
    what: String,
    work: TaylorWork,
    out: Vec<f64>,
    /// The expression has no variable, and `out` already holds its series.
    constant: bool,
    filled: bool,
}

impl TimeSeries {
    fn new(expr: &Expr, what: &str, len: usize) -> Self {
        Self {
            work: expr.work(len),
            expr: expr.clone(),
            what: what.to_string(),
            out: vec![0.0; len],
            constant: expr.is_constant(),
            filled: false,
        }
    }
    fn fill(&mut self, t0: f64, step: f64) -> Result<(), StepError> {
        if self.constant && self.filled {
            // A constant's series is (c, 0, 0, ...) at any t0 and T.
            return Ok(());
        }
        self.expr
            .taylor_in_time(t0, step, &mut self.out, &mut self.work)
            .map_err(|source| StepError::Expression {
                t: t0,
                what: self.what.clone(),
                source,
            })?;
        if self.out.iter().all(|v| v.is_finite()) {
            self.filled = true;
            Ok(())
        } else {
            Err(StepError::Expression {
                t: t0,
                what: self.what.clone(),
                source: EvalError::NonFinite {
                    op: "the expression",
                },
            })
        }
    }
}

/// One load group's series and the links it acts on.
#[derive(Clone, Debug)]
struct LoadSeries {
    links: Vec<usize>,
    q: Option<TimeSeries>,
    p: Option<TimeSeries>,
}

/// Drives a [`Kernel`] from one subinterval to the next.
pub struct Stepper<K: Kernel> {
    kernel: K,
    constants: LinkConstants,
    series: Series,
    /// The prescribed ends' coordinate series (left x, y, right x, y); `None` for a free
    /// end's.
    ends: [Option<TimeSeries>; 4],
    loads: Vec<LoadSeries>,
    /// Point forces: node and series of each component given.
    node_forces: Vec<(usize, Option<TimeSeries>, Option<TimeSeries>)>,
    /// The chain's per-link and per-node properties when it has effects beyond the seed's
    /// ([`crate::effects`]): they set the residual check and the projection.
    props: Option<ChainProps>,
    /// Nodes whose motion is solved for: interior nodes and a free end.
    moving: core::ops::Range<usize>,
    /// The effects' residual buffers (with the drag's crossing search), when the chain has
    /// effects.
    work: Option<ResidualWork>,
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
    projector: Option<Projector>,
    /// One-sided constraints (seabed, slack links), when the chain has them.
    unilateral: Option<crate::unilateral::Unilateral>,
    /// The trial T for the subinterval after an event's cut: the length before the cut.
    resume: Option<f64>,
}

impl<K: Kernel> Stepper<K> {
    /// A stepper with subinterval length `step`, starting at `state`: subinterval p starts
    /// at t_p = state.t + p T.
    pub fn new(model: &Model, kernel: K, state: &State, step: f64) -> Self {
        Self::with_stepping(model, kernel, state, Stepping::Fixed { step })
    }

    /// A stepper as a scene's `[solver]` settings ask for: their stepping and projection
    /// (the kernel brings M).
    pub fn with_settings(
        model: &Model,
        kernel: K,
        state: &State,
        settings: &SolverSettings,
    ) -> Self {
        Self::with_stepping(model, kernel, state, settings.stepping)
            .with_projection(settings.projection)
    }

    /// A stepper whose subinterval lengths follow `stepping`, starting at `state`.
    pub fn with_stepping(model: &Model, kernel: K, state: &State, stepping: Stepping) -> Self {
        let step = match stepping {
            Stepping::Fixed { step } => step,
            // The first trial: a fraction of the link's pendulum time (any value works,
            // the solved series is rescaled to the chosen T).
            Stepping::Adaptive { max_step, .. } => {
                let a = model.chain.link_length();
                let g = model.chain.gravity;
                let guess = if g > 0.0 { 0.1 * (a / g).sqrt() } else { 0.01 };
                guess.min(max_step)
            }
        };
        let n = model.chain.links;
        let m = kernel.terms();
        assert_eq!(kernel.links(), n, "kernel and model disagree on N");
        let effects = model.effects();
        let physics = &model.physics;
        let forced = physics
            .points
            .iter()
            .any(|b| b.fx.is_some() || b.fy.is_some());
        let mut series = Series::new(n, m, effects.distributed_loads);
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
            series.x[k * pl] = state.nodes[k][0];
            series.y[k * pl] = state.nodes[k][1];
            series.x[k * pl + 1] = step * state.velocities[k][0];
            series.y[k * pl + 1] = step * state.velocities[k][1];
        }
        series.step = step;
        let free = physics.free_end;
        let left = (free != Some(Side::Left)).then_some(&model.left);
        let right = (free != Some(Side::Right)).then_some(&model.right);
        let ends = [
            left.map(|e| TimeSeries::new(&e.x, "left.x", pl)),
            left.map(|e| TimeSeries::new(&e.y, "left.y", pl)),
            right.map(|e| TimeSeries::new(&e.x, "right.x", pl)),
            right.map(|e| TimeSeries::new(&e.y, "right.y", pl)),
        ];
        let node_forces = physics
            .points
            .iter()
            .enumerate()
            .filter(|(_, b)| b.fx.is_some() || b.fy.is_some())
            .map(|(i, b)| {
                let series = |e: &Option<Expr>, c: &str| {
                    e.as_ref()
                        .map(|e| TimeSeries::new(e, &format!("points[{i}].{c}"), m + 1))
                };
                (b.node, series(&b.fx, "fx"), series(&b.fy, "fy"))
            })
            .collect();
        let props = model.has_extra_effects().then(|| ChainProps::of(model));
        let work = props.as_ref().map(|p| ResidualWork::new(p, m));
        let moving = match free {
            None => 1..n,
            Some(Side::Left) => 0..n,
            Some(Side::Right) => 1..n + 1,
        };
        let unilateral = props
            .as_ref()
            .filter(|p| p.unilateral())
            .map(|p| crate::unilateral::Unilateral::new(p, moving.clone(), m));
        let mut kernel = kernel;
        let mut unilateral = unilateral;
        if let Some(u) = &mut unilateral {
            u.start(&mut series);
            // Velocities consistent with the one-sided constraints (the impulse problem of
            // an impact, one-sided, its energy not counted: it is the initial state's).
            // From `initial::initial_state` they already are, and nothing changes. A
            // kernel without impacts has no one-sided constraints to start.
            let moving = state.velocities.iter().any(|v| v[0] != 0.0 || v[1] != 0.0);
            if moving {
                let _ = u.start_impact(&mut kernel, &mut series, state.t);
            }
        }
        let loads = model
            .loads
            .iter()
            .enumerate()
            .map(|(i, load)| LoadSeries {
                links: load.links.clone(),
                q: load
                    .q
                    .as_ref()
                    .map(|e| TimeSeries::new(e, &format!("loads[{i}].q"), m + 1)),
                p: load
                    .p
                    .as_ref()
                    .map(|e| TimeSeries::new(e, &format!("loads[{i}].p"), m + 1)),
            })
            .collect();
        let constants = LinkConstants {
            link_length: model.chain.link_length(),
            mass_per_length: model.chain.mass_per_length,
            gravity: if effects.self_weight {
                model.chain.gravity
            } else {
                0.0
            },
        };
        Self {
            kernel,
            constants,
            series,
            ends,
            loads,
            node_forces,
            props,
            moving,
            work,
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
                event_cuts: 0,
                drag_resolves: 0,
            },
            projector: None,
            unilateral,
            resume: None,
        }
    }

    /// The one-sided constraints' state, when the chain has them.
    pub fn unilateral(&self) -> Option<&crate::unilateral::Unilateral> {
        self.unilateral.as_ref()
    }

    /// Takes the events recorded since the last call (none without one-sided constraints).
    pub fn drain_events(&mut self) -> Vec<crate::unilateral::Event> {
        match &mut self.unilateral {
            Some(u) => u.drain_events().collect(),
            None => Vec::new(),
        }
    }

    /// Turns the projection of each subinterval's starting positions and velocities onto
    /// the length constraints (14) and their rate (16) on or off (off by default: the
    /// seed's method as published). See [`Projector`].
    pub fn with_projection(mut self, on: bool) -> Self {
        // With one-sided constraints the projection is onto the active ones (the resting
        // nodes stay on the bed, the slack links free): Projector::project_in.
        self.projector = on.then(|| {
            let p = Projector::new(self.series.links);
            match &self.props {
                Some(props) => p.with_geometry(props.a.clone(), props.free),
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
    pub fn series(&self) -> &Series {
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
        let n = shape.links();
        let pl = shape.position_len();
        let p = self.next;
        let t0 = match self.stepping {
            Stepping::Fixed { step } => self.t_start + p as f64 * step,
            Stepping::Adaptive { .. } => self.t_next,
        };
        if self.solved {
            // Continuation: position and velocity at tau = 1 become orders 0 and 1.
            for k in self.moving.clone() {
                continue_coordinate(&mut self.series.x[k * pl..(k + 1) * pl]);
                continue_coordinate(&mut self.series.y[k * pl..(k + 1) * pl]);
            }
        }
        self.solved = false;
        if let Some(trial) = self.resume.take() {
            // Velocities are held as T v: to the new trial T.
            let ratio = trial / self.step;
            for k in self.moving.clone() {
                self.series.x[k * pl + 1] *= ratio;
                self.series.y[k * pl + 1] *= ratio;
            }
            self.step = trial;
        }
        let step = self.step;
        for (i, end) in self.ends.iter_mut().enumerate() {
            let Some(end) = end else { continue };
            end.fill(t0, step)?;
            let (k, coords) = match i {
                0 => (0, &mut self.series.x),
                1 => (0, &mut self.series.y),
                2 => (n, &mut self.series.x),
                _ => (n, &mut self.series.y),
            };
            coords[k * pl..(k + 1) * pl].copy_from_slice(&end.out);
        }
        if !self.loads.is_empty() {
            let fl = shape.force_len();
            self.series.q.fill(0.0);
            self.series.p.fill(0.0);
            for load in &mut self.loads {
                for (series, dst) in [
                    (&mut load.q, &mut self.series.q),
                    (&mut load.p, &mut self.series.p),
                ] {
                    if let Some(series) = series {
                        series.fill(t0, step)?;
                        for &l in &load.links {
                            for (d, v) in dst[l * fl..(l + 1) * fl].iter_mut().zip(&series.out) {
                                *d += v;
                            }
                        }
                    }
                }
            }
        }
        if !self.node_forces.is_empty() {
            let fl = shape.force_len();
            self.series.gx.fill(0.0);
            self.series.gy.fill(0.0);
            for (k, fx, fy) in &mut self.node_forces {
                for (series, dst) in [(fx, &mut self.series.gx), (fy, &mut self.series.gy)] {
                    if let Some(series) = series {
                        series.fill(t0, step)?;
                        for (d, v) in dst[*k * fl..(*k + 1) * fl].iter_mut().zip(&series.out) {
                            *d += v;
                        }
                    }
                }
            }
        }
        self.series.step = step;
        self.series.t0 = t0;
        if let Some(projector) = &mut self.projector {
            projector.project_in(shape, &mut self.series, self.constants.link_length);
        }
        if let Some(u) = &mut self.unilateral {
            u.apply_pending(&mut self.kernel, &mut self.series, t0)
                .map_err(|source| StepError::Kernel { t: t0, source })?;
        }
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
        if let Some(ResidualWork {
            drag: Some(check), ..
        }) = &self.work
        {
            // The next subinterval's threshold: this one's motion.
            self.series.drag_zero = crate::effect_terms::ZERO_SPEED * check.motion_scale();
        }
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
        self.kernel
            .solve(&self.constants, self.series.view())
            .map_err(|source| StepError::Kernel { t: t0, source })?;
        if let Some(u) = &mut self.unilateral {
            // Release what the solve says pulls the wrong way, and solve again.
            while u.release(&mut self.series, t0) {
                self.kernel
                    .solve(&self.constants, self.series.view())
                    .map_err(|source| StepError::Kernel { t: t0, source })?;
            }
        }
        let shape = self.kernel.shape();
        let (xl, hl) = (
            shape.nodes() * shape.position_len(),
            shape.nodes() * shape.force_len(),
        );
        let finite = all_finite(&self.series.x[..xl])
            && all_finite(&self.series.y[..xl])
            && all_finite(&self.series.h[..hl])
            && all_finite(&self.series.v[..hl])
            && all_finite(&self.series.reaction)
            && all_finite(&self.series.tension);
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

    /// A relative velocity of the drag that starts at zero to the motion's scale takes the
    /// branch of the motion that follows (effects::drag, "Starts from rest"): the subinterval
    /// is solved again, at its present length, with the motion's threshold when the kernel
    /// took a branch of its own for it. With tolerance-driven steps this runs at the chosen
    /// length, where the series converge and the motion's scale means something.
    fn resolve_drag(&mut self, t0: f64) -> Result<(), StepError> {
        let zero = match (&mut self.work, &self.props) {
            (
                Some(ResidualWork {
                    drag: Some(check), ..
                }),
                Some(props),
            ) => check.resolve_threshold(props, &self.series),
            _ => None,
        };
        if let Some(zero) = zero {
            self.series.drag_zero = zero;
            self.solve_orders(t0)?;
            self.stats.drag_resolves += 1;
            if let (Some(work), Some(props)) = (&mut self.work, &self.props)
                && let Some(check) = &mut work.drag
            {
                check.velocities(props.current.as_ref(), &self.series);
            }
        }
        Ok(())
    }

    /// Chooses T for the subinterval just solved with the trial `self.step`, rescales the
    /// series to it and checks the residuals, shortening until they meet `tolerance`.
    fn control(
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
        if self.work.as_ref().is_some_and(|w| w.drag.is_some()) {
            rescale_in(shape, &mut self.series, step);
            self.resolve_drag(t0)?;
        }
        let checked = match &self.props {
            None => shorten_until_accepted_in(
                shape,
                &mut self.series,
                &self.constants,
                tolerance,
                step,
                min_step,
            ),
            Some(props) => {
                let mut step = step;
                let work = self.work.as_mut().expect("buffers with the properties");
                if let Some(check) = &mut work.drag {
                    // End the subinterval where a relative velocity changes sign
                    // (effects::drag, "Zero crossings"); the series are at `step` already.
                    if let Some(tau) = check.first_crossing(props, &self.series) {
                        step *= tau;
                        self.stats.drag_crossings += 1;
                    }
                }
                shorten_until_accepted_with(
                    shape,
                    &mut self.series,
                    |s| crate::effects::kernel::residual(props, s, work),
                    tolerance,
                    step,
                    min_step,
                )
            }
        };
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
        if let Some(u) = &mut self.unilateral {
            // End the subinterval at the first contact or slack event (unilateral); the
            // next one starts from the uncut length again, so an event costs no run of
            // short steps. An event at the very start (its function at zero to round-off,
            // heading across) is taken 1e-9 of the step on, not at a step of zero length.
            if let Some(tau) = u.first_event(&self.series) {
                self.resume = Some(step);
                self.stats.event_cuts += 1;
                step *= tau.max(1e-9);
                rescale_in(shape, &mut self.series, step);
            }
        }
        self.step = step;
        Ok(())
    }

    /// Dense output of the last solved subinterval at local time tau in [0, 1].
    pub fn dense(&self) -> Dense<'_> {
        Dense {
            series: &self.series,
            constants: &self.constants,
        }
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
fn dynamic(series: &Series) -> Dynamic {
    Dynamic {
        links: series.links,
        terms: series.terms,
    }
}

/// [`jorba_zou_step`] for a series of shape `shape`.
#[inline]
pub fn jorba_zou_step_in<S: Shape>(
    shape: S,
    series: &Series,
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
        let (x, y) = (
            &series.x[k * pl..(k + 1) * pl],
            &series.y[k * pl..(k + 1) * pl],
        );
        let (h, v) = (
            &series.h[k * fl..(k + 1) * fl],
            &series.v[k * fl..(k + 1) * fl],
        );
        raise_to_magnitude(&mut force_scale, h[0]);
        raise_to_magnitude(&mut force_scale, v[0]);
        // X_{k0} = phi_0 A_{k2} = 2 A_{k2}.
        raise_to_magnitude(&mut force_scale, 2.0 * x[2]);
        raise_to_magnitude(&mut force_scale, 2.0 * y[2]);
        raise_to_magnitude(&mut c1, x[m + 1]);
        raise_to_magnitude(&mut c1, y[m + 1]);
        raise_to_magnitude(&mut c2, x[m + 2]);
        raise_to_magnitude(&mut c2, y[m + 2]);
        raise_to_magnitude(&mut cm, h[m]);
        raise_to_magnitude(&mut cm, v[m]);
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

/// Drift control: brings the interior nodes' positions and velocities at a subinterval's
/// start (orders 0 and 1 of its series, after continuation) back onto the length
/// constraints (14), |d_k|^2 = a^2, and their rate (16), d_k . d_k' = 0, with the ends
/// as prescribed.
///
/// Positions: Gauss-Newton on phi_k = (|d_k|^2 - a^2)/2 with the least-squares (minimum
/// Euclidean norm) correction dz = -J^T (J J^T)^-1 phi, J the constraints' Jacobian (row
/// k: -d_k at node k, +d_k at node k+1, interior nodes only). J J^T is tridiagonal (links
/// share one node), so each iteration is O(N) (Thomas' algorithm, no pivoting: J J^T is
/// symmetric positive definite while the chain is not folded onto itself); at most three
/// iterations, stopping once every |phi_k| <= 1e-15 a^2. J J^T is factorised once, at the
/// configuration before the correction, and the factors are reused by the later
/// iterations (a chord iteration: each one multiplies the error by about the relative
/// size of the correction, 1e-10 or less here) and by the velocity projection onto
/// J v = 0 (with the ends' prescribed velocities on the right), whose residual is then
/// that relative size times the velocity drift. A correction larger than 1e-6 a is
/// refactorised. Hand-written: the tridiagonal structure is what makes it O(N) and
/// allocation-free.
#[derive(Clone, Debug)]
pub struct Projector {
    /// Link vectors d_k of the configuration J is taken at.
    d: Vec<[f64; 2]>,
    /// Thomas factors of J J^T: the off-diagonal, the elimination multipliers and the
    /// reciprocals of the eliminated diagonal.
    off: Vec<f64>,
    mult: Vec<f64>,
    inv_diag: Vec<f64>,
    rhs: Vec<f64>,
    /// Each link's length when they differ (segments); `None`: all equal to the `a` given.
    lengths: Option<Vec<f64>>,
    /// A free end, whose node is projected like an interior one.
    free: Option<Side>,
    /// The one-sided constraints' active set of the subinterval projected (resting nodes,
    /// slack links), copied from the series; empty without them.
    contact: Vec<bool>,
    slack: Vec<bool>,
    /// Largest position (m) and velocity (m/s) corrections so far.
    pub max_position: f64,
    pub max_velocity: f64,
}

/// Corrections above this fraction of a are followed by a fresh factorisation of J J^T.
const REFACTOR: f64 = 1e-6;

impl Projector {
    pub fn new(links: usize) -> Self {
        Self {
            d: vec![[0.0; 2]; links],
            off: vec![0.0; links],
            mult: vec![0.0; links],
            inv_diag: vec![0.0; links],
            rhs: vec![0.0; links],
            lengths: None,
            free: None,
            contact: Vec::with_capacity(links + 1),
            slack: Vec::with_capacity(links),
            max_position: 0.0,
            max_velocity: 0.0,
        }
    }

    /// Projects onto links of lengths `lengths` (the `a` of [`Projector::project`] is then
    /// only the scale of its thresholds), with `free`'s node moving too.
    pub fn with_geometry(mut self, lengths: Vec<f64>, free: Option<Side>) -> Self {
        self.lengths = Some(lengths);
        self.free = free;
        self
    }

    /// Link vectors of order 0 of `series` into `d`.
    #[inline]
    fn load_links<S: Shape>(&mut self, shape: S, series: &Series) {
        let pl = shape.position_len();
        for k in 0..shape.links() {
            self.d[k] = [
                series.x[(k + 1) * pl] - series.x[k * pl],
                series.y[(k + 1) * pl] - series.y[k * pl],
            ];
        }
    }

    /// Factorises J J^T at `d` (Thomas' forward elimination). With `ONE_SIDED`, J has no
    /// row for a slack link (an identity row in its place) and no column for the vertical
    /// coordinate of a node resting on the bed (`self.contact`, `self.slack`).
    #[inline]
    fn factor<S: Shape, const ONE_SIDED: bool>(&mut self, shape: S) {
        let n = shape.links();
        let dot = |u: [f64; 2], w: [f64; 2]| u[0] * w[0] + u[1] * w[1];
        // The products over node k's coordinates that the projection moves.
        let dot_at = |k: usize, u: [f64; 2], w: [f64; 2]| {
            if ONE_SIDED && self.contact[k] {
                u[0] * w[0]
            } else {
                dot(u, w)
            }
        };
        let mut prev_inv = 0.0;
        let (free_left, free_right) = (
            self.free == Some(Side::Left),
            self.free == Some(Side::Right),
        );
        for k in 0..n {
            // The end links touch one moving node (two at a free end), the others two.
            let (near, far) = (k > 0 || free_left, k + 1 < n || free_right);
            // Links k and k+1 share interior node k+1: J_k J_{k+1}^T = -d_k . d_{k+1}.
            self.off[k] = if k + 1 < n {
                if ONE_SIDED && (self.slack[k] || self.slack[k + 1]) {
                    0.0
                } else {
                    -dot_at(k + 1, self.d[k], self.d[k + 1])
                }
            } else {
                0.0
            };
            let mut diag = if !ONE_SIDED {
                f64::from(near as u8 + far as u8) * dot(self.d[k], self.d[k])
            } else if self.slack[k] {
                1.0
            } else {
                let d = self.d[k];
                let part = |moves: bool, node: usize| if moves { dot_at(node, d, d) } else { 0.0 };
                part(near, k) + part(far, k + 1)
            };
            if k > 0 {
                let w = self.off[k - 1] * prev_inv;
                self.mult[k] = w;
                diag -= w * self.off[k - 1];
            }
            prev_inv = 1.0 / diag;
            self.inv_diag[k] = prev_inv;
        }
    }

    /// Solves (J J^T) lambda = rhs in place with the factors (`rhs` becomes lambda).
    #[inline]
    fn solve<S: Shape>(&mut self, shape: S) {
        let n = shape.links();
        for k in 1..n {
            self.rhs[k] -= self.mult[k] * self.rhs[k - 1];
        }
        self.rhs[n - 1] *= self.inv_diag[n - 1];
        for k in (0..n - 1).rev() {
            self.rhs[k] = (self.rhs[k] - self.off[k] * self.rhs[k + 1]) * self.inv_diag[k];
        }
    }

    /// Subtracts J^T lambda (lambda in `rhs`, J at the current `d`) from coefficient
    /// `order` of the interior nodes: node i moves by d_i lambda_i - d_{i-1} lambda_{i-1}
    /// (with `ONE_SIDED`, a resting node only along the bed; a slack link's lambda is
    /// zero). Returns the largest component moved.
    #[inline]
    fn correct<S: Shape, const ONE_SIDED: bool>(
        &self,
        shape: S,
        series: &mut Series,
        order: usize,
    ) -> f64 {
        let pl = shape.position_len();
        let n = shape.links();
        let mut largest = 0.0f64;
        for i in 1..n {
            let delta = [
                self.d[i][0] * self.rhs[i] - self.d[i - 1][0] * self.rhs[i - 1],
                self.d[i][1] * self.rhs[i] - self.d[i - 1][1] * self.rhs[i - 1],
            ];
            series.x[i * pl + order] += delta[0];
            largest = largest.max(delta[0].abs());
            if !(ONE_SIDED && self.contact[i]) {
                series.y[i * pl + order] += delta[1];
                largest = largest.max(delta[1].abs());
            }
        }
        // A free end moves with its one link: +d_0 lambda_0 at node 1, -d_{N-1} lambda_{N-1}
        // at node N+1.
        let end = match self.free {
            None => None,
            Some(Side::Left) => Some((0, [self.d[0][0] * self.rhs[0], self.d[0][1] * self.rhs[0]])),
            Some(Side::Right) => Some((
                n,
                [
                    -self.d[n - 1][0] * self.rhs[n - 1],
                    -self.d[n - 1][1] * self.rhs[n - 1],
                ],
            )),
        };
        if let Some((i, delta)) = end {
            series.x[i * pl + order] += delta[0];
            largest = largest.max(delta[0].abs());
            if !(ONE_SIDED && self.contact[i]) {
                series.y[i * pl + order] += delta[1];
                largest = largest.max(delta[1].abs());
            }
        }
        largest
    }

    /// Projects orders 0 (positions) and 1 (tau-velocities, T v) of `series`' interior
    /// nodes; records the largest corrections.
    pub fn project(&mut self, series: &mut Series, a: f64) {
        self.project_in(dynamic(series), series, a)
    }

    /// [`Projector::project`] for a series of shape `shape`. With one-sided constraints
    /// (`series.contact`, `series.slack` not empty) onto the active ones: the taut links'
    /// lengths and rates, the resting nodes staying on the bed (their vertical coordinate
    /// and velocity, exactly the bed's and zero, are not moved), the slack links free.
    #[inline]
    pub fn project_in<S: Shape>(&mut self, shape: S, series: &mut Series, a: f64) {
        if series.contact.is_empty() && series.slack.is_empty() {
            self.project_with::<S, false>(shape, series, a);
        } else {
            let n = shape.links();
            self.contact.clear();
            self.contact.extend_from_slice(&series.contact);
            self.contact.resize(n + 1, false);
            self.slack.clear();
            self.slack.extend_from_slice(&series.slack);
            self.slack.resize(n, false);
            self.project_with::<S, true>(shape, series, a);
        }
    }

    /// [`Projector::project_in`], the one-sided rows compiled in or out.
    #[inline]
    fn project_with<S: Shape, const ONE_SIDED: bool>(
        &mut self,
        shape: S,
        series: &mut Series,
        a: f64,
    ) {
        let n = shape.links();
        let pl = shape.position_len();
        let t = series.step;
        let mut factored = false;
        let mut moved = 0.0f64;
        for _ in 0..3 {
            self.load_links(shape, series);
            let mut worst = 0.0f64;
            // The uniform chain's loop apart: no per-link length to load.
            match &self.lengths {
                None => {
                    for k in 0..n {
                        let d = self.d[k];
                        let phi = 0.5 * (d[0] * d[0] + d[1] * d[1] - a * a);
                        self.rhs[k] = phi;
                        worst = worst.max(phi.abs());
                    }
                }
                Some(lengths) => {
                    for k in 0..n {
                        let (d, ak) = (self.d[k], lengths[k]);
                        let phi = 0.5 * (d[0] * d[0] + d[1] * d[1] - ak * ak);
                        self.rhs[k] = phi;
                        worst = worst.max(phi.abs());
                    }
                }
            }
            if ONE_SIDED {
                // A slack link is free within its length: no row.
                worst = 0.0;
                for k in 0..n {
                    if self.slack[k] {
                        self.rhs[k] = 0.0;
                    }
                    worst = worst.max(self.rhs[k].abs());
                }
            }
            if worst <= 1e-15 * a * a {
                break;
            }
            if !factored {
                self.factor::<S, ONE_SIDED>(shape);
                factored = true;
            }
            self.solve(shape);
            let dz = self.correct::<S, ONE_SIDED>(shape, series, 0);
            moved = moved.max(dz);
        }
        self.max_position = self.max_position.max(moved);
        // Velocities at the projected positions.
        self.load_links(shape, series);
        for k in 0..n {
            let dv = [
                series.x[(k + 1) * pl + 1] - series.x[k * pl + 1],
                series.y[(k + 1) * pl + 1] - series.y[k * pl + 1],
            ];
            self.rhs[k] = if ONE_SIDED && self.slack[k] {
                0.0
            } else {
                self.d[k][0] * dv[0] + self.d[k][1] * dv[1]
            };
        }
        if !factored || moved > REFACTOR * a {
            self.factor::<S, ONE_SIDED>(shape);
        }
        self.solve(shape);
        let dv = self.correct::<S, ONE_SIDED>(shape, series, 1);
        self.max_velocity = self.max_velocity.max(dv / t);
    }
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
/// repeated: the series is rescaled. Gives up after [`MAX_REJECTIONS`] shortenings or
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
pub fn shorten_until_accepted_with<S: Shape>(
    shape: S,
    series: &mut Series,
    mut residual: impl FnMut(&Series) -> Residual,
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
pub fn rescale_in<S: Shape>(shape: S, series: &mut Series, step: f64) {
    let s = step / series.step;
    if s == 1.0 {
        return;
    }
    let (pl, fl) = (shape.position_len(), shape.force_len());
    // s^j for j < M + 3 (running products, once); forces use s^(j+2).
    let mut powers = [0.0; crate::numerics::MAX_TERMS + 3];
    let powers = &mut powers[..pl];
    let mut w = 1.0;
    for p in powers.iter_mut() {
        *p = w;
        w *= s;
    }
    let powers = &*powers;
    for v in [&mut series.x, &mut series.y] {
        for node in v.chunks_exact_mut(pl) {
            for (c, w) in node.iter_mut().zip(powers) {
                *c *= w;
            }
        }
    }
    for v in [
        &mut series.h,
        &mut series.v,
        &mut series.reaction,
        &mut series.tension,
    ] {
        for node in v.chunks_exact_mut(fl) {
            for (c, w) in node.iter_mut().zip(&powers[2..]) {
                *c *= w;
            }
        }
    }
    for v in [&mut series.q, &mut series.p, &mut series.gx, &mut series.gy] {
        for link in v.chunks_exact_mut(fl) {
            for (c, w) in link.iter_mut().zip(powers) {
                *c *= w;
            }
        }
    }
    series.step = step;
}

/// The residuals of a solved subinterval at tau = 1 (see [`Residual`]). One pass over the
/// nodes: each node's polynomials are evaluated once.
pub fn residual(series: &Series, c: &LinkConstants) -> Residual {
    residual_in(dynamic(series), series, c)
}

/// [`residual`] for a series of shape `shape`.
#[inline]
pub fn residual_in<S: Shape>(shape: S, series: &Series, c: &LinkConstants) -> Residual {
    let n = shape.links();
    let a = c.link_length;
    let t = series.step;
    let (pl, fl) = (shape.position_len(), shape.force_len());
    let loads = !series.q.is_empty();
    let dot = |u: [f64; 2], w: [f64; 2]| u[0] * w[0] + u[1] * w[1];
    let sub = |u: [f64; 2], w: [f64; 2]| [u[0] - w[0], u[1] - w[1]];
    // Position, tau-velocity and X, Y (second tau-derivatives) at tau = 1, orders 0 and 1.
    let node = |k: usize| {
        let (xs, ys) = (
            &series.x[k * pl..(k + 1) * pl],
            &series.y[k * pl..(k + 1) * pl],
        );
        let hx = at_one(xs);
        let hy = at_one(ys);
        (
            [hx[0], hy[0]],
            [hx[1], hy[1]],
            [hx[2], hy[2]],
            [xs[0], ys[0]],
            [xs[1], ys[1]],
        )
    };
    // Reciprocals once: divisions in the loop would cost more than the rest of it.
    let (inv_a, inv_a2) = (1.0 / a, 1.0 / (a * a));
    let weight_moment = 0.5 * t * t * c.gravity * inv_a;
    let load_moment = if loads {
        0.5 * t * t * inv_a / c.mass_per_length
    } else {
        0.0
    };
    let mut scale = t * t * c.gravity;
    let mut moment_max = 0.0f64;
    let mut r = Residual::default();
    let mut left = node(0);
    raise_to_magnitude(&mut scale, left.2[0]);
    raise_to_magnitude(&mut scale, left.2[1]);
    for k in 0..n {
        let right = node(k + 1);
        let d = sub(right.0, left.0);
        let dv = sub(right.1, left.1);
        let d0 = sub(right.3, left.3);
        let d1 = sub(right.4, left.4);
        let inherited = dot(d0, d0) + 2.0 * dot(d0, d1);
        raise_to_magnitude(&mut r.length, (dot(d, d) - inherited) * (0.5 * inv_a2));
        raise_to_magnitude(&mut r.rate, (dot(d, dv) - dot(d0, d1)) * inv_a2);
        let sum = |c: &[f64]| c.iter().sum::<f64>();
        let h1 = sum(&series.h[(k + 1) * fl..(k + 2) * fl]);
        let v1 = sum(&series.v[(k + 1) * fl..(k + 2) * fl]);
        if k == 0 {
            let h0 = sum(&series.h[..fl]);
            let v0 = sum(&series.v[..fl]);
            raise_to_magnitude(&mut scale, h0);
            raise_to_magnitude(&mut scale, v0);
        }
        raise_to_magnitude(&mut scale, h1);
        raise_to_magnitude(&mut scale, v1);
        raise_to_magnitude(&mut scale, right.2[0]);
        raise_to_magnitude(&mut scale, right.2[1]);
        let fx = h1 - (2.0 * right.2[0] + left.2[0]) * SIXTH;
        let fy = v1 - (2.0 * right.2[1] + left.2[1]) * SIXTH;
        let mut moment = (d[1] * fx - d[0] * fy) * inv_a + weight_moment * d[0];
        if loads {
            let q = horner(&series.q[k * fl..(k + 1) * fl], 1.0);
            let p = horner(&series.p[k * fl..(k + 1) * fl], 1.0);
            moment += load_moment * (q * d[1] + p * d[0]);
        }
        raise_to_magnitude(&mut moment_max, moment);
        left = right;
    }
    if scale > 0.0 {
        r.moment = moment_max / scale;
    }
    r
}

/// Evaluation of one subinterval's polynomials (positions to tau^(M+2), pin forces to
/// tau^M) at any tau, with no extra solve.
pub struct Dense<'a> {
    series: &'a Series,
    constants: &'a LinkConstants,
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
