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
//! With fixed subintervals (`solver.step` T, as the seed's method and a fixed-rate
//! controller run) each host step must end on a multiple of T; the driver is the same
//! (the stepper with its drift control), on any kernel: the hand-written ones or a
//! generated one (`generated::KernelN10M5Weight` and its kind), which
//! `tests/tests/no_alloc.rs` steps without allocating.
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

mod span;

use crate::expr::Expr;
use crate::initial::initial_state;
use crate::kernel::Kernel;
use crate::model::{EndMotion, InitialSpec, Model, SceneError, Side};
use crate::numerics::TimePolynomial;
use crate::stepper::{SolverSettings, StepError, Stepper, Stepping};
use crate::unilateral::Event;
use span::{Bounds, History, Retry};

/// Why a coupling call failed. The line's state is then what it was before the call.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CouplingError {
    #[error("the scene has no coupled end: give [left] or [right] coupled = true")]
    NotCoupled,
    #[error(
        "with fixed subintervals of {step} s the host's steps must end on one: t + dt = {t_end} s is not a multiple of {step} s"
    )]
    NotOnStep { t_end: f64, step: f64 },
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
    #[error(
        "the coupled end at ({x}, {y}) is {distance} m from the other end, beyond the chain's length {length} m"
    )]
    BeyondReach {
        x: f64,
        y: f64,
        distance: f64,
        length: f64,
    },
    #[error(
        "the step from t = {t} s needs more than {MAX_SUBINTERVALS} subintervals: the coupled end moves too fast for the tolerance (velocities far beyond the chain's, or a path that leaves the chain's reach within the step)"
    )]
    TooManySubintervals { t: f64 },
    #[error("initial state: {0}")]
    Initial(#[from] SceneError),
    #[error(transparent)]
    Step(#[from] StepError),
    #[error("not a saved line state: {0}")]
    BadState(String),
    #[error(
        "the state was saved by chain_core {saved} (format {format}); this is {this} (format {STATE_FORMAT})"
    )]
    StateVersion {
        saved: String,
        format: u32,
        this: &'static str,
    },
    #[error("the state was saved from another line (another scene or solver settings)")]
    OtherLine,
}

/// Most subintervals one host step may take: beyond it the step is refused (a host's
/// kinematics that no chain can follow would otherwise make the step run without end).
pub const MAX_SUBINTERVALS: u64 = 20_000;

/// The saved state's format: raised whenever what [`CoupledLine::to_bytes`] writes changes.
pub const STATE_FORMAT: u32 = 2;

/// What [`CoupledLine::to_bytes`] writes (postcard-encoded): a header naming the format,
/// the crate version and the line, then the line's time, last sample and stepper state.
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    magic: [u8; 8],
    format: u32,
    version: String,
    line: u64,
    t: f64,
    sample: Sample,
    stepper: crate::stepper::StepperState,
    events: Vec<Event>,
    spanning: Spanning,
}

/// The first bytes of a saved state.
const MAGIC: [u8; 8] = *b"chainst\0";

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

/// A spanning subinterval's state ([`span`]): the host's last samples, the path the last
/// subinterval was solved on while the host's samples stay on it, and when to try again.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Spanning {
    history: History,
    /// The extrapolated path of the subinterval that spans the line's time, if one does.
    path: Option<[TimePolynomial; 2]>,
    /// Host samples found on that path.
    held: u32,
    retry: Retry,
}

impl Spanning {
    fn new() -> Self {
        Self {
            history: History::new(),
            path: None,
            held: 0,
            retry: Retry::new(),
        }
    }
}

/// A sample of the coupled end: position, velocity and, if the host gave it, acceleration.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// Events not yet given to the host (those of the start, until the first step).
    events: Vec<Event>,
    spanning: Spanning,
    /// Which contents the stepper holds: a number no other contents had, taken
    /// ([`fresh_generation`]) before each change of the stepper, so that two checkpoints
    /// of equal generation hold equal steppers and copying one onto the other can skip the
    /// stepper (a host step answered from a span changes nothing in it).
    generation: u64,
}

/// A generation no stepper contents had before ([`Checkpoint::generation`]): a count shared
/// by every line of the process, so that a line's clone never reuses its original's.
fn fresh_generation() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

impl<K: Kernel + Clone> Checkpoint<K> {
    /// Takes `other`'s state without allocating (events aside: none between steps but
    /// the start's), its stepper only if its generation differs.
    fn copy_from(&mut self, other: &Checkpoint<K>) {
        self.t = other.t;
        self.sample = other.sample;
        if self.generation != other.generation {
            self.stepper.copy_from(&other.stepper);
            self.generation = other.generation;
        }
        self.events.clear();
        self.events.extend_from_slice(&other.events);
        self.spanning = other.spanning;
    }
}

/// A line with one end coupled to a host.
#[derive(Clone)]
pub struct CoupledLine<K: Kernel + Clone> {
    model: Model,
    side: Side,
    settings: SolverSettings,
    kernel: K,
    // The three states are boxed: a step swaps them (pointers, not the states' bytes).
    state: Option<Box<Checkpoint<K>>>,
    /// The state at the start of the last step, for a repeated step (when
    /// `has_previous`; otherwise a buffer).
    previous: Option<Box<Checkpoint<K>>>,
    has_previous: bool,
    /// How the last step changed the states, for [`CoupledLine::undo_step`]: whether it
    /// was a repeat and whether a previous state was kept before it (none: nothing to undo).
    last_step: Option<(bool, bool)>,
    /// Where a step is computed (a copy of the state it starts from), so that a failed step
    /// changes nothing; its buffers are reused from step to step.
    scratch: Option<Box<Checkpoint<K>>>,
    /// Pin forces of every node at one instant.
    forces: Vec<[f64; 2]>,
    /// Pin forces of every node at init's state (the coupled end not accelerating).
    start_forces: Vec<[f64; 2]>,
    /// The other end's x and y expressions with their Taylor buffers, for the reach check
    /// (none when it is free).
    other_end: Option<[(Expr, crate::expr::TaylorWork); 2]>,
    /// Whether host steps shorter than the series' reach are solved with the terms that
    /// fit them ([`Stepper::with_order_fitting`]).
    fitting: bool,
    /// Whether a subinterval may span several host steps ([`CoupledLine::with_spanning`]).
    spanning: bool,
    /// The stepper before a spanning subinterval's try, to go back to when it fails.
    rewind: Option<Stepper<K>>,
}

impl<K: Kernel + Clone> CoupledLine<K> {
    /// The line of `model` (which must have a coupled end) with the scene's solver
    /// `settings` (tolerance-driven or fixed subintervals) and `kernel`;
    /// [`CoupledLine::init`] gives its start.
    pub fn new(model: &Model, settings: &SolverSettings, kernel: K) -> Result<Self, CouplingError> {
        let side = model.coupled.ok_or(CouplingError::NotCoupled)?;
        Ok(Self {
            model: model.clone(),
            side,
            settings: *settings,
            kernel,
            state: None,
            previous: None,
            has_previous: false,
            last_step: None,
            scratch: None,
            forces: vec![[0.0; 2]; model.chain.links + 1],
            start_forces: vec![[0.0; 2]; model.chain.links + 1],
            other_end: model.physics.free_end.is_none().then(|| {
                let other = match side {
                    Side::Left => &model.right,
                    Side::Right => &model.left,
                };
                [other.x.clone(), other.y.clone()].map(|e| {
                    let work = e.work(1);
                    (e, work)
                })
            }),
            fitting: true,
            spanning: true,
            rewind: None,
        })
    }

    /// Whether host steps shorter than the series' reach are solved with the fewest terms
    /// that meet the tolerance at their length (on by default; off solves every
    /// subinterval with all M, for comparisons). Takes effect at [`CoupledLine::init`].
    pub fn with_order_fitting(mut self, on: bool) -> Self {
        self.fitting = on;
        self
    }

    /// Whether a subinterval may span several host steps when they are much shorter than
    /// the series' reach (on by default; off: each host step ends a subinterval). See
    /// docs/coupling.md, "Spanning subintervals".
    pub fn with_spanning(mut self, on: bool) -> Self {
        self.spanning = on;
        self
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
        self.init_with_acceleration(x, xd, None)
    }

    /// [`CoupledLine::init`] with the coupled end's acceleration `xdd` at t = 0, when the
    /// host knows it: the first step's path is then quintic too (the start itself does not
    /// depend on it: an inextensible chain's velocities follow from the end's velocity).
    pub fn init_with_acceleration(
        &mut self,
        x: [f64; 2],
        xd: [f64; 2],
        xdd: Option<[f64; 2]>,
    ) -> Result<[f64; 2], CouplingError> {
        finite("x", x)?;
        finite("xd", xd)?;
        if let Some(a) = xdd {
            finite("xdd", a)?;
        }
        // The coupled end's motion as the initial state reads it: x + xd t, written with
        // Rust's shortest round-trip formatting, so the expression holds x and xd exactly.
        let line = |p: f64, v: f64| {
            Expr::parse(&format!("{p} + ({v})*t"), &["t"]).expect("a linear expression")
        };
        let mut model = self.model.clone();
        let end = EndMotion {
            x: line(x[0], xd[0]),
            y: line(x[1], xd[1]),
            z: None,
        };
        match self.side {
            Side::Left => model.left = end,
            Side::Right => model.right = end,
        }
        let init = initial_state(&model, &InitialSpec::Catenary)?;
        let mut stepper =
            Stepper::with_settings(&model, self.kernel.clone(), &init.state, &self.settings)
                .with_order_fitting(self.fitting);
        // The start's events (a node the start lifts off, a link it leaves slack) go to
        // the host with the first step's.
        let events = stepper.drain_events();
        // The forces at t = 0: order 0 of the first subinterval, solved on a copy (before
        // anything changes, so that a failure leaves the line as it was).
        let mut probe = stepper.clone();
        probe.advance()?;
        probe.dense().pin_forces(0.0, &mut self.start_forces);
        let sample = Sample { x, xd, xdd };
        let mut spanning = Spanning::new();
        spanning.history.push(0.0, sample);
        self.state = Some(Box::new(Checkpoint {
            t: 0.0,
            sample,
            stepper,
            events,
            spanning,
            generation: fresh_generation(),
        }));
        self.spare_buffers();
        Ok(end_force(self.side, &self.start_forces))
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
        if let Stepping::Fixed { step } = self.settings.stepping {
            // Fixed subintervals t_p = p T (the line starts at t = 0): a host step ends on
            // one, to round-off.
            let t_end = t + dt;
            let p = (t_end / step).round();
            if p < 1.0 || (p * step - t_end).abs() > 1e-9 * step {
                return Err(CouplingError::NotOnStep { t_end, step });
            }
        }
        self.within_reach(x, t + dt)?;
        let now = self.state.as_ref().ok_or(CouplingError::NotInitialised)?;
        // A new step starts from the line's state; a repeated one from the state at the
        // last step's start. Either way on a copy (the scratch state, whose buffers are
        // reused: no allocation in a step without events), so that a failure changes
        // nothing.
        let repeat = !same_time(t, now.t);
        let previous = self.previous.as_ref().filter(|_| self.has_previous);
        let from = match previous {
            _ if !repeat => now,
            Some(p) if same_time(p.t, t) => p,
            _ => {
                return Err(CouplingError::WrongTime {
                    t,
                    at: now.t,
                    previous: previous.map_or(f64::NAN, |p| p.t),
                });
            }
        };
        let run = match &mut self.scratch {
            Some(scratch) => {
                scratch.copy_from(from);
                scratch
            }
            None => self.scratch.insert(from.clone()),
        };
        let mut context = StepContext {
            side: self.side,
            forces: &mut self.forces,
            rewind: self.rewind.as_mut().filter(|_| self.spanning),
            limits: span_limits(&self.model, &self.settings),
        };
        let output = advance(&mut context, run, t + dt, Sample { x, xd, xdd })?;
        // The computed state becomes the line's; the one it started from, the previous.
        self.last_step = Some((repeat, self.has_previous));
        if !repeat {
            std::mem::swap(&mut self.previous, &mut self.state);
            self.has_previous = true;
        }
        std::mem::swap(&mut self.state, &mut self.scratch);
        Ok(output)
    }

    /// Takes back the last successful [`CoupledLine::step`]: the line is again as it was
    /// before it, to the last bit (the states only change places, nothing is recomputed or
    /// allocated). A system of several lines uses it to leave every line as it was when one
    /// of them fails. Returns whether there was a step to take back (one at most: after a
    /// step, a restore, a `from_bytes` or an `init`, a second call does nothing).
    pub fn undo_step(&mut self) -> bool {
        let Some((repeat, had_previous)) = self.last_step.take() else {
            return false;
        };
        // After a new step: state = computed, previous = its start, scratch = the previous
        // before it. After a repeat: state = computed, scratch = the state it replaced.
        std::mem::swap(&mut self.state, &mut self.scratch);
        if !repeat {
            std::mem::swap(&mut self.previous, &mut self.state);
            self.has_previous = had_previous;
        }
        true
    }

    /// Whether the coupled end at `x` is within the chain's length of the other end at
    /// time `t` (a free other end is always within reach).
    fn within_reach(&mut self, x: [f64; 2], t: f64) -> Result<(), CouplingError> {
        let Some(other) = &mut self.other_end else {
            return Ok(());
        };
        let mut p = [0.0; 2];
        for (c, (e, work)) in p.iter_mut().zip(other.iter_mut()) {
            // An anchor's constant coordinates need no evaluation (most lines' other end).
            if let Some(value) = e.constant_value() {
                *c = value;
                continue;
            }
            let mut value = [0.0];
            if e.taylor_in_time(t, 1.0, &mut value, work).is_err() {
                // The step reports an end that cannot be evaluated, naming it.
                return Ok(());
            }
            *c = value[0];
        }
        let distance = (x[0] - p[0]).hypot(x[1] - p[1]);
        let length = self.model.chain.length;
        if distance > length {
            return Err(CouplingError::BeyondReach {
                x: x[0],
                y: x[1],
                distance,
                length,
            });
        }
        Ok(())
    }

    /// Node positions (m) at the line's time into `out` (N + 1 nodes).
    pub fn positions(&self, out: &mut [[f64; 2]]) -> Result<(), CouplingError> {
        let (stepper, tau) = self.at_time()?;
        stepper.dense().positions(tau, out);
        Ok(())
    }

    /// Pin forces (H_k, V_k) (N, the seed's convention) at the line's time into `out`.
    pub fn pin_forces(&self, out: &mut [[f64; 2]]) -> Result<(), CouplingError> {
        let (stepper, tau) = self.at_time()?;
        if stepper.stats().accepted == 0 {
            // Before the first step: init's forces (its series are not solved yet).
            out.copy_from_slice(&self.start_forces);
        } else {
            stepper.dense().pin_forces(tau, out);
        }
        Ok(())
    }

    /// The stepper and the tau of the line's time in its last subinterval (0 before the
    /// first step: the start of the first subinterval, not yet solved, is the state).
    fn at_time(&self) -> Result<(&Stepper<K>, f64), CouplingError> {
        let state = self.state.as_ref().ok_or(CouplingError::NotInitialised)?;
        let stepper = &state.stepper;
        if stepper.stats().accepted == 0 {
            return Ok((stepper, 0.0));
        }
        let (t0, _) = stepper.span();
        Ok((stepper, ((state.t - t0) / stepper.step()).clamp(0.0, 1.0)))
    }

    /// After a new state (init, restore, from_bytes): no previous step to repeat, and the
    /// previous and scratch states allocated as copies of it, so that steps allocate
    /// nothing.
    fn spare_buffers(&mut self) {
        self.has_previous = false;
        self.last_step = None;
        let state = self.state.as_ref().expect("a state");
        for spare in [&mut self.previous, &mut self.scratch] {
            match spare {
                Some(s) => s.copy_from(state),
                None => *spare = Some(state.clone()),
            }
        }
        match &mut self.rewind {
            Some(r) => r.copy_from(&state.stepper),
            None => self.rewind = Some(state.stepper.clone()),
        }
    }

    /// The line's whole state, to give back to [`CoupledLine::restore`].
    pub fn checkpoint(&self) -> Result<Checkpoint<K>, CouplingError> {
        self.state
            .as_deref()
            .cloned()
            .ok_or(CouplingError::NotInitialised)
    }

    /// Goes back to `checkpoint`: the steps after it give the numbers they gave, to the
    /// last bit.
    pub fn restore(&mut self, checkpoint: &Checkpoint<K>) {
        self.state = Some(Box::new(checkpoint.clone()));
        self.spare_buffers();
    }

    /// The line's state as bytes: its time, the coupled end's last sample and the stepper's
    /// state, after a header with the format, the crate's version and a fingerprint of the
    /// line (its model and solver settings). [`CoupledLine::from_bytes`] on a line of the
    /// same scene continues from it to the same numbers, to the last bit.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CouplingError> {
        let state = self.state.as_ref().ok_or(CouplingError::NotInitialised)?;
        let saved = Saved {
            magic: MAGIC,
            format: STATE_FORMAT,
            version: env!("CARGO_PKG_VERSION").to_string(),
            line: self.fingerprint(),
            t: state.t,
            sample: state.sample,
            stepper: state.stepper.state(),
            events: state.events.clone(),
            spanning: state.spanning,
        };
        postcard::to_allocvec(&saved).map_err(|e| CouplingError::BadState(e.to_string()))
    }

    /// Takes back a state from [`CoupledLine::to_bytes`]. Refused, with the line unchanged,
    /// when the bytes are not such a state (truncated, corrupt), come from another version
    /// or format, or from another line. The line need not be initialised.
    pub fn from_bytes(&mut self, bytes: &[u8]) -> Result<(), CouplingError> {
        let saved: Saved = postcard::from_bytes(bytes)
            .map_err(|e| CouplingError::BadState(format!("{e} ({} bytes)", bytes.len())))?;
        if saved.magic != MAGIC {
            return Err(CouplingError::BadState("no state header".into()));
        }
        let this = env!("CARGO_PKG_VERSION");
        if saved.format != STATE_FORMAT || saved.version != this {
            return Err(CouplingError::StateVersion {
                saved: saved.version,
                format: saved.format,
                this,
            });
        }
        if saved.line != self.fingerprint() {
            return Err(CouplingError::OtherLine);
        }
        // A stepper of this line to take the state: the present one, or one built at the
        // saved sample (its statics are then overwritten).
        let (mut stepper, start_forces) = match &self.state {
            Some(s) => (s.stepper.clone(), None),
            None => {
                let mut fresh = Self::new(&self.model, &self.settings, self.kernel.clone())?;
                fresh.init(saved.sample.x, saved.sample.xd)?;
                let forces = fresh.start_forces;
                let state = *fresh.state.expect("initialised");
                (state.stepper, Some(forces))
            }
        };
        stepper
            .set_state(&saved.stepper)
            .map_err(CouplingError::BadState)?;
        // Events the stepper holds are its own start's, not the saved line's.
        stepper.drain_events();
        if let Some(forces) = start_forces {
            self.start_forces = forces;
        }
        self.state = Some(Box::new(Checkpoint {
            t: saved.t,
            sample: saved.sample,
            stepper,
            events: saved.events,
            spanning: saved.spanning,
            generation: fresh_generation(),
        }));
        self.spare_buffers();
        Ok(())
    }

    /// A fingerprint of the line: FNV-1a ([`crate::numerics::fnv1a`]) over the debug text of
    /// its model and solver settings (stable within a version, which the state's header also
    /// checks).
    fn fingerprint(&self) -> u64 {
        crate::numerics::fnv1a(&format!(
            "{:?}|{:?}|{:?}",
            self.model, self.settings, self.side
        ))
    }

    /// The kernel's name: `generic` (the hand-written kernels) or a generated kernel's
    /// ([`Kernel::engine`]).
    pub fn engine(&self) -> &str {
        self.kernel.engine()
    }

    /// The line's time (s): the end of the last step.
    pub fn time(&self) -> Option<f64> {
        self.state.as_ref().map(|s| s.t)
    }

    /// The stepper at the line's time, for its positions and forces.
    pub fn stepper(&self) -> Option<&Stepper<K>> {
        self.state.as_ref().map(|s| &s.stepper)
    }
}

/// What a step needs beside the state it runs on.
struct StepContext<'a, K: Kernel + Clone> {
    side: Side,
    /// Pin forces of every node at the step's end.
    forces: &'a mut [[f64; 2]],
    /// The buffer a spanning subinterval's try is undone from; none without spanning.
    rewind: Option<&'a mut Stepper<K>>,
    /// The tolerance, the link's length and gravity, for the spanning bounds ([`Bounds`]);
    /// none with fixed subintervals (no spanning).
    limits: Option<[f64; 3]>,
}

/// The tolerance, link length and gravity of [`StepContext::limits`].
fn span_limits(model: &Model, settings: &SolverSettings) -> Option<[f64; 3]> {
    match settings.stepping {
        Stepping::Adaptive { tolerance, .. } => {
            Some([tolerance, model.chain.link_length(), model.chain.gravity])
        }
        Stepping::Fixed { .. } => None,
    }
}

/// Runs `run` to `t_end`, the coupled end reaching `end` there: on the spanning
/// subinterval's path while the host's sample is on it ([`follow_span`]), on a new one
/// if it can span the host's steps ([`start_span`]), else along the Hermite interpolant
/// from `run`'s sample to `end` ([`along_samples`]).
fn advance<K: Kernel + Clone>(
    context: &mut StepContext<'_, K>,
    run: &mut Checkpoint<K>,
    t_end: f64,
    end: Sample,
) -> Result<StepOutput, CouplingError> {
    let output = match follow_span(context, run, t_end, &end) {
        Some(output) => output,
        None => match start_span(context, run, t_end, &end) {
            Some(output) => output,
            None => {
                run.spanning.retry.tick();
                along_samples(context, run, t_end, end)?
            }
        },
    };
    run.spanning.history.push(t_end, end);
    Ok(output)
}

/// The step's answer from the last subinterval's dense output at `t_end` (the coupled
/// end's pin force alone), the line's end then at `sample`, with the step's events.
fn answer<K: Kernel + Clone>(
    context: &mut StepContext<'_, K>,
    run: &mut Checkpoint<K>,
    t_end: f64,
    sample: Sample,
    subintervals: u64,
) -> StepOutput {
    let (t0, _) = run.stepper.span();
    let tau = ((t_end - t0) / run.stepper.step()).clamp(0.0, 1.0);
    let k = end_node(context.side, context.forces.len());
    let pin = run.stepper.dense().pin_force(tau, k);
    run.t = t_end;
    run.sample = sample;
    StepOutput {
        force: on_point(context.side, pin),
        impulse: [0.0; 2],
        events: std::mem::take(&mut run.events),
        subintervals,
    }
}

/// The line's end on `path` at `t`, as a sample (with its acceleration when the host
/// gives accelerations, so that the next Hermite step is quintic as the host's are).
fn on_path_sample(path: &[TimePolynomial; 2], t: f64, accelerations: bool) -> Sample {
    let [x, y] = span::kinematics(path, t);
    Sample {
        x: [x[0], y[0]],
        xd: [x[1], y[1]],
        xdd: accelerations.then_some([x[2], y[2]]),
    }
}

/// Whether the host's sample `end` at `t_end` falls inside the last subinterval and on its
/// `path` within the bounds ([`Bounds`] for `limits`, the subinterval's length and the
/// host's previous sample). A subinterval that ends at a one-sided event answers only the
/// samples before its end: the event itself is met on the host's own samples (the span is
/// truncated at the last sample before it, which drops the event).
fn on_span<K: Kernel + Clone>(
    [tolerance, link, gravity]: [f64; 3],
    run: &Checkpoint<K>,
    path: &[TimePolynomial; 2],
    t_end: f64,
    end: &Sample,
) -> bool {
    let (t0, t1) = run.stepper.span();
    let Some((_, last)) = run.spanning.history.newest() else {
        return false;
    };
    let bounds = Bounds::new(tolerance, link, gravity, t1 - t0);
    let inside = if run.stepper.ends_at_event() {
        t_end < t1 && !same_time(t_end, t1)
    } else {
        t_end <= t1 || same_time(t_end, t1)
    };
    inside && span::on_path(path, &bounds, (run.t, last), t_end, end)
}

/// With a spanning subinterval past the line's time: the step's answer from its dense
/// output when the host's sample at `t_end` is on its path within the bounds and inside
/// it. Otherwise the subinterval ends at the line's time ([`Stepper::truncate_at`]: the
/// last sample that was on the path) and None.
fn follow_span<K: Kernel + Clone>(
    context: &mut StepContext<'_, K>,
    run: &mut Checkpoint<K>,
    t_end: f64,
    end: &Sample,
) -> Option<StepOutput> {
    let path = run.spanning.path?;
    let limits = context.limits?;
    if on_span(limits, run, &path, t_end, end) {
        run.spanning.held += 1;
        let sample = on_path_sample(&path, t_end, end.xdd.is_some());
        return Some(answer(context, run, t_end, sample, 0));
    }
    if run.spanning.held >= 2 {
        run.spanning.retry.held();
    }
    run.generation = fresh_generation();
    run.stepper.truncate_at(run.t);
    run.spanning.path = None;
    run.spanning.held = 0;
    None
}

/// A spanning subinterval from the line's time, on the path extrapolated from the host's
/// samples ([`span::extrapolated`]), when the series' reach spans [`span::MIN_SPAN`] host
/// steps of this one's length, no earlier failure asks to wait, and the subinterval
/// reaches `t_end` without an event with the host's sample there on its path. Otherwise
/// the stepper is as it was and None.
fn start_span<K: Kernel + Clone>(
    context: &mut StepContext<'_, K>,
    run: &mut Checkpoint<K>,
    t_end: f64,
    end: &Sample,
) -> Option<StepOutput> {
    let limits = context.limits?;
    let stepper = &mut run.stepper;
    let ready = run.spanning.retry.wait == 0
        && stepper.stats().accepted > 0
        && same_time(stepper.next_start(), run.t);
    let trial = stepper.trial_step();
    if !ready || trial < span::MIN_SPAN * (t_end - run.t) {
        return None;
    }
    let path = span::extrapolated(&run.spanning.history, run.t, &run.sample, trial)?;
    let rewind = context.rewind.as_deref_mut()?;
    rewind.copy_from(stepper);
    run.generation = fresh_generation();
    stepper.set_end_path(context.side, path);
    stepper.stop_at(None);
    let solved = stepper.advance().is_ok();
    // Events (drained either way: a failed try's must not reach the next step). A
    // subinterval that starts at a one-sided event is not a span. One that ends at one
    // answers the samples before it only (on_span): the event is met by the steps on the
    // host's own samples, as without spanning (a span's path is off them by up to the
    // bounds, and a landing or a lift-off near its threshold, a grazing touch, turns on
    // differences far smaller than the tolerance).
    let quiet = stepper.drain_events().is_empty();
    if solved && quiet && on_span(limits, run, &path, t_end, end) {
        run.spanning.path = Some(path);
        run.spanning.held = 1;
        let sample = on_path_sample(&path, t_end, end.xdd.is_some());
        return Some(answer(context, run, t_end, sample, 1));
    }
    run.stepper.copy_from(rewind);
    run.spanning.retry.failed();
    None
}

/// Runs `run` to `t_end`, the coupled end following the Hermite interpolant from
/// `run`'s sample to `end`.
fn along_samples<K: Kernel + Clone>(
    context: &mut StepContext<'_, K>,
    run: &mut Checkpoint<K>,
    t_end: f64,
    end: Sample,
) -> Result<StepOutput, CouplingError> {
    let (side, forces) = (context.side, &mut *context.forces);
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
    run.generation = fresh_generation();
    let stepper = &mut run.stepper;
    stepper.set_end_path(side, [px, py]);
    stepper.stop_at(Some(t_end));
    let mut events = std::mem::take(&mut run.events);
    let mut subintervals = 0;
    // A step ends when the subintervals reach t_end to round-off.
    let reached = |t: f64| t_end - t <= 1e-12 * t_end.abs().max(1.0);
    while !reached(stepper.next_start()) {
        if subintervals >= MAX_SUBINTERVALS {
            return Err(CouplingError::TooManySubintervals { t: run.t });
        }
        stepper.advance()?;
        subintervals += 1;
        events.extend(stepper.drain_events());
    }
    stepper.stop_at(None);
    let (t0, _) = stepper.span();
    let tau = ((t_end - t0) / stepper.step()).clamp(0.0, 1.0);
    stepper.dense().pin_forces(tau, forces);
    let force = end_force(side, forces);
    let mut impulse = [0.0; 2];
    let sign = sign(side);
    for e in &events {
        let i = match side {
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
fn sign(side: Side) -> f64 {
    match side {
        Side::Left => 1.0,
        Side::Right => -1.0,
    }
}

/// The line's force on the coupled point at `side` from every node's pin force.
fn end_force(side: Side, forces: &[[f64; 2]]) -> [f64; 2] {
    on_point(side, forces[end_node(side, forces.len())])
}

/// The coupled end's node among `nodes`: the first at a left end, the last at a right one.
fn end_node(side: Side, nodes: usize) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => nodes - 1,
    }
}

/// The line's force on the coupled point at `side` from the pin force `pin` of its node.
fn on_point(side: Side, pin: [f64; 2]) -> [f64; 2] {
    let s = sign(side);
    [s * pin[0], s * pin[1]]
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
