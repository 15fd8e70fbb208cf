//! A line driven step by step by a host (a vessel simulator, a controller): the coupling
//! API.
//!
//! The host advances its body with its own step and, each step, gives the coupled end's
//! position and velocity (and optionally acceleration) at the step's end; the line answers
//! with the force it puts on the coupled point there. Between two samples the coupled end
//! follows their Hermite interpolant in time (cubic from positions and velocities, quintic
//! when both samples have accelerations), so its velocity is continuous from step to step;
//! inside a host step the solver takes its own tolerance-driven subintervals, with the
//! scene's effects, events and impacts, and the last one ends exactly at the step's end.
//!
//! Signs: the host's force is the force of the line on the coupled point, what the host
//! adds to its body: at a coupled right end -(H_{N+1}, V_{N+1}), at a coupled left end
//! (H_1, V_1), with (H, V) the pin forces of `forces.csv` (docs/physics.md, "Sign
//! convention"); the support force on the chain is its negative. Impulses (snaps, landings)
//! follow the same convention.
//!
//! A step called again with the start time of the last step (a predictor-corrector host's
//! correction) is computed again from the state at that time, not from the last result;
//! a step that fails leaves the line as it was before the call.

use crate::expr::Expr;
use crate::initial::initial_state;
use crate::kernel::Kernel;
use crate::model::{EndMotion, InitialSpec, Model, SceneError, Side};
use crate::numerics::TimePolynomial;
use crate::stepper::{SolverSettings, StepError, Stepper, Stepping};
use crate::unilateral::Event;

/// Why a coupling call failed. The line's state is then what it was before the call.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CouplingError {
    #[error("the scene has no coupled end: give [left] or [right] coupled = true")]
    NotCoupled,
    #[error(
        "coupling needs tolerance-driven steps (solver.tolerance): the subintervals must end where the host's steps do"
    )]
    FixedSteps,
    #[error("the line is not initialised: call init first")]
    NotInitialised,
    #[error("{what} is not finite: {value:?}")]
    NonFinite { what: &'static str, value: [f64; 2] },
    #[error("dt must be a positive number of seconds, got {dt}")]
    BadStep { dt: f64 },
    #[error(
        "a step from t = {t} s, but the line is at t = {at} s (a repeated step starts at {previous} s)"
    )]
    WrongTime { t: f64, at: f64, previous: f64 },
    #[error("initial state: {0}")]
    Initial(#[from] SceneError),
    #[error(transparent)]
    Step(#[from] StepError),
}

/// What one host step gives back.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutput {
    /// Force of the line on the coupled point at the step's end (N, x and y).
    pub force: [f64; 2],
    /// The impulses of the step's impacts on the coupled point (N s, same convention).
    pub impulse: [f64; 2],
    /// The events of the step (landings, lift-offs, slack links, snaps), in time order.
    pub events: Vec<Event>,
    /// Subintervals the step took.
    pub subintervals: u64,
}

/// A sample of the coupled end: position, velocity and, if the host gave it, acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    x: [f64; 2],
    xd: [f64; 2],
    xdd: Option<[f64; 2]>,
}

/// A copy of a line's whole state ([`CoupledLine::checkpoint`]).
#[derive(Clone)]
pub struct Checkpoint<K: Kernel + Clone> {
    t: f64,
    sample: Sample,
    stepper: Stepper<K>,
}

/// A line with one end coupled to a host.
pub struct CoupledLine<K: Kernel + Clone> {
    model: Model,
    side: Side,
    settings: SolverSettings,
    kernel: K,
    state: Option<Checkpoint<K>>,
    /// The state at the start of the last step, for a repeated step.
    previous: Option<Checkpoint<K>>,
    /// Pin forces of every node at one instant.
    forces: Vec<[f64; 2]>,
}

impl<K: Kernel + Clone> CoupledLine<K> {
    /// The line of `model` (which must have a coupled end) with the scene's solver
    /// `settings` (tolerance-driven) and `kernel`; [`CoupledLine::init`] gives its start.
    pub fn new(model: &Model, settings: &SolverSettings, kernel: K) -> Result<Self, CouplingError> {
        let side = model.coupled.ok_or(CouplingError::NotCoupled)?;
        if matches!(settings.stepping, Stepping::Fixed { .. }) {
            return Err(CouplingError::FixedSteps);
        }
        Ok(Self {
            model: model.clone(),
            side,
            settings: *settings,
            kernel,
            state: None,
            previous: None,
            forces: vec![[0.0; 2]; model.chain.links + 1],
        })
    }

    /// Which end is coupled.
    pub fn side(&self) -> Side {
        self.side
    }

    /// The static state at t = 0 with the coupled end at `x` (the catenary, or the statics
    /// on the seabed), and velocities of least kinetic energy consistent with its velocity
    /// `xd` (and the other end's). Returns the force on the coupled point there with the
    /// coupled end not accelerating (at rest: the static force).
    pub fn init(&mut self, x: [f64; 2], xd: [f64; 2]) -> Result<[f64; 2], CouplingError> {
        finite("x", x)?;
        finite("xd", xd)?;
        // The coupled end's motion as the initial state reads it: x + xd t, written with
        // Rust's shortest round-trip formatting, so the expression holds x and xd exactly.
        let line = |p: f64, v: f64| {
            Expr::parse(&format!("{p} + ({v})*t"), &["t"]).expect("a linear expression")
        };
        let mut model = self.model.clone();
        let end = EndMotion {
            x: line(x[0], xd[0]),
            y: line(x[1], xd[1]),
        };
        match self.side {
            Side::Left => model.left = end,
            Side::Right => model.right = end,
        }
        let init = initial_state(&model, &InitialSpec::Catenary)?;
        let stepper =
            Stepper::with_settings(&model, self.kernel.clone(), &init.state, &self.settings);
        self.state = Some(Checkpoint {
            t: 0.0,
            sample: Sample { x, xd, xdd: None },
            stepper,
        });
        self.previous = None;
        // The force at t = 0: order 0 of the first subinterval, solved on a copy.
        let mut probe = self.state.clone().expect("just set");
        self.force_at_start(&mut probe)
    }

    /// Advances the line from `t` to `t + dt`, the coupled end reaching `x`, `xd` (and
    /// `xdd`) at `t + dt`. `t` is the line's time (the end of the last step) or, to repeat
    /// the last step, its start.
    pub fn step(
        &mut self,
        t: f64,
        dt: f64,
        x: [f64; 2],
        xd: [f64; 2],
        xdd: Option<[f64; 2]>,
    ) -> Result<StepOutput, CouplingError> {
        finite("x", x)?;
        finite("xd", xd)?;
        if let Some(a) = xdd {
            finite("xdd", a)?;
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CouplingError::BadStep { dt });
        }
        let now = self.state.as_ref().ok_or(CouplingError::NotInitialised)?;
        // A new step starts from the line's state; a repeated one from the state at the
        // last step's start. Either way on a copy, so that a failure changes nothing.
        let repeat = !same_time(t, now.t);
        let mut run = match &self.previous {
            _ if !repeat => now.clone(),
            Some(p) if same_time(p.t, t) => p.clone(),
            _ => {
                return Err(CouplingError::WrongTime {
                    t,
                    at: now.t,
                    previous: self.previous.as_ref().map_or(f64::NAN, |p| p.t),
                });
            }
        };
        let output = self.advance(&mut run, t + dt, Sample { x, xd, xdd })?;
        if !repeat {
            self.previous = self.state.take();
        }
        self.state = Some(run);
        Ok(output)
    }

    /// The line's whole state, to give back to [`CoupledLine::restore`].
    pub fn checkpoint(&self) -> Result<Checkpoint<K>, CouplingError> {
        self.state.clone().ok_or(CouplingError::NotInitialised)
    }

    /// Goes back to `checkpoint`: the steps after it give the numbers they gave, to the
    /// last bit.
    pub fn restore(&mut self, checkpoint: &Checkpoint<K>) {
        self.state = Some(checkpoint.clone());
        self.previous = None;
    }

    /// The line's time (s): the end of the last step.
    pub fn time(&self) -> Option<f64> {
        self.state.as_ref().map(|s| s.t)
    }

    /// The stepper at the line's time, for its positions and forces.
    pub fn stepper(&self) -> Option<&Stepper<K>> {
        self.state.as_ref().map(|s| &s.stepper)
    }

    /// Runs `run` to `t_end`, the coupled end following the Hermite interpolant from
    /// `run`'s sample to `end`.
    fn advance(
        &mut self,
        run: &mut Checkpoint<K>,
        t_end: f64,
        end: Sample,
    ) -> Result<StepOutput, CouplingError> {
        let start = run.sample;
        let quintic = start.xdd.is_some() && end.xdd.is_some();
        let path = |i: usize| {
            TimePolynomial::hermite(
                run.t,
                t_end,
                [start.x[i], start.xd[i], start.xdd.map_or(0.0, |a| a[i])],
                [end.x[i], end.xd[i], end.xdd.map_or(0.0, |a| a[i])],
                quintic,
            )
        };
        let (px, py) = (path(0), path(1));
        let stepper = &mut run.stepper;
        stepper.set_end_path(self.side, px, py);
        stepper.stop_at(Some(t_end));
        let mut events = Vec::new();
        let mut subintervals = 0;
        // A step ends when the subintervals reach t_end to round-off.
        let reached = |t: f64| t_end - t <= 1e-12 * t_end.abs().max(1.0);
        while !reached(stepper.next_start()) {
            stepper.advance()?;
            subintervals += 1;
            events.extend(stepper.drain_events());
        }
        stepper.stop_at(None);
        let (t0, _) = stepper.span();
        let tau = ((t_end - t0) / stepper.step()).clamp(0.0, 1.0);
        stepper.dense().pin_forces(tau, &mut self.forces);
        let force = self.end_force_of_forces();
        let mut impulse = [0.0; 2];
        let sign = self.sign();
        for e in &events {
            let i = match self.side {
                Side::Left => e.left_impulse,
                Side::Right => e.right_impulse,
            };
            impulse[0] += sign * i[0];
            impulse[1] += sign * i[1];
        }
        run.t = t_end;
        run.sample = end;
        Ok(StepOutput {
            force,
            impulse,
            events,
            subintervals,
        })
    }

    /// +1 at a coupled left end, -1 at a right one: the line's force on the point from the
    /// pin force there.
    fn sign(&self) -> f64 {
        match self.side {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    fn end_force_of_forces(&self) -> [f64; 2] {
        let k = match self.side {
            Side::Left => 0,
            Side::Right => self.forces.len() - 1,
        };
        let s = self.sign();
        [s * self.forces[k][0], s * self.forces[k][1]]
    }

    /// The force on the coupled point at the start of `probe`'s first subinterval, which
    /// is solved (and discarded) for it.
    fn force_at_start(&mut self, probe: &mut Checkpoint<K>) -> Result<[f64; 2], CouplingError> {
        let stepper = &mut probe.stepper;
        stepper.advance()?;
        stepper.dense().pin_forces(0.0, &mut self.forces);
        Ok(self.end_force_of_forces())
    }
}

/// Whether a host's time `a` is the line's time `b`: equal to round-off (a host that
/// adds its steps and one that multiplies them differ by a few units in the last place).
fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

fn finite(what: &'static str, value: [f64; 2]) -> Result<(), CouplingError> {
    if value[0].is_finite() && value[1].is_finite() {
        Ok(())
    } else {
        Err(CouplingError::NonFinite { what, value })
    }
}
