//! A stepper's state between two subintervals, as plain data: what its continuation reads
//! (the series of the last subinterval, the active set, the step control's memory), for a
//! coupled line's saved state ([`crate::coupling::CoupledLine::to_bytes`]). The scene's
//! expressions, the kernel and the buffers are not in it: a stepper built from the same
//! scene takes it back ([`Stepper::set_state`]) and continues to the same numbers, to the
//! last bit.

use serde::{Deserialize, Serialize};

use super::{StepStats, Stepper};
use crate::kernel::{Kernel, Series};
use crate::unilateral::EventKind;

/// See the module's documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepperState {
    series: SeriesState,
    step: f64,
    t_start: f64,
    t0: f64,
    t_next: f64,
    next: u64,
    solved: bool,
    stats: StepStats,
    resume: Option<f64>,
    stop: Option<f64>,
    projection: Option<[f64; 2]>,
    pending: Option<(EventKind, usize)>,
}

/// Every coefficient and flag of [`Series`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct SeriesState {
    step: f64,
    t0: f64,
    drag_zero: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    h: Vec<f64>,
    v: Vec<f64>,
    q: Vec<f64>,
    p: Vec<f64>,
    gx: Vec<f64>,
    gy: Vec<f64>,
    signs: Vec<f64>,
    contact: Vec<bool>,
    slack: Vec<bool>,
    reaction: Vec<f64>,
    tension: Vec<f64>,
}

impl SeriesState {
    fn of(s: &Series) -> Self {
        Self {
            step: s.step,
            t0: s.t0,
            drag_zero: s.drag.zero,
            x: s.pos[0].clone(),
            y: s.pos[1].clone(),
            h: s.force[0].clone(),
            v: s.force[1].clone(),
            q: s.load[0].clone(),
            p: s.load[1].clone(),
            gx: s.points.force[0].clone(),
            gy: s.points.force[1].clone(),
            signs: s.drag.signs.clone(),
            contact: s.one_sided.contact.clone(),
            slack: s.one_sided.slack.clone(),
            reaction: s.one_sided.reaction.clone(),
            tension: s.one_sided.tension.clone(),
        }
    }

    /// Copies into `s`, whose sizes must be these (a series of the same scene).
    fn apply(&self, s: &mut Series) -> Result<(), String> {
        fn copy<T: Copy>(name: &str, from: &[T], to: &mut [T]) -> Result<(), String> {
            if from.len() != to.len() {
                return Err(format!(
                    "the saved {name} has {} values, this line's {}",
                    from.len(),
                    to.len()
                ));
            }
            to.copy_from_slice(from);
            Ok(())
        }
        copy("x", &self.x, &mut s.pos[0])?;
        copy("y", &self.y, &mut s.pos[1])?;
        copy("h", &self.h, &mut s.force[0])?;
        copy("v", &self.v, &mut s.force[1])?;
        copy("q", &self.q, &mut s.load[0])?;
        copy("p", &self.p, &mut s.load[1])?;
        copy("gx", &self.gx, &mut s.points.force[0])?;
        copy("gy", &self.gy, &mut s.points.force[1])?;
        copy("signs", &self.signs, &mut s.drag.signs)?;
        copy("contact", &self.contact, &mut s.one_sided.contact)?;
        copy("slack", &self.slack, &mut s.one_sided.slack)?;
        copy("reaction", &self.reaction, &mut s.one_sided.reaction)?;
        copy("tension", &self.tension, &mut s.one_sided.tension)?;
        s.step = self.step;
        s.t0 = self.t0;
        s.drag.zero = self.drag_zero;
        Ok(())
    }
}

impl<K: Kernel> Stepper<K> {
    /// Takes the state of `other`, a stepper of the same scene and kernel, without
    /// allocating: the series' values, the step control's memory, the pending event and
    /// the ends' paths (a coupled line's step starts from a copy this way).
    pub fn copy_from(&mut self, other: &Stepper<K>) {
        self.series.copy_from(&other.series);
        self.known.copy_paths_from(&other.known);
        self.step = other.step;
        self.t_start = other.t_start;
        self.t0 = other.t0;
        self.t_next = other.t_next;
        self.next = other.next;
        self.solved = other.solved;
        self.stats = other.stats;
        self.resume = other.resume;
        self.stop = other.stop;
        if let (Some(p), Some(q)) = (&mut self.projector, &other.projector) {
            p.max_position = q.max_position;
            p.max_velocity = q.max_velocity;
        }
        let copied = self.equations.set_pending(other.equations.pending());
        debug_assert!(copied, "steppers of the same scene have the same equations");
    }

    /// The state between subintervals (see [`StepperState`]).
    pub fn state(&self) -> StepperState {
        StepperState {
            series: SeriesState::of(&self.series),
            step: self.step,
            t_start: self.t_start,
            t0: self.t0,
            t_next: self.t_next,
            next: self.next,
            solved: self.solved,
            stats: self.stats,
            resume: self.resume,
            stop: self.stop,
            projection: self.projection_corrections(),
            pending: self.equations.pending(),
        }
    }

    /// Takes `state` back: a stepper built from the same scene then continues as the one
    /// it was taken from. On an error (a state of another line's sizes or equations) the
    /// stepper is unchanged.
    pub fn set_state(&mut self, state: &StepperState) -> Result<(), String> {
        if state.projection.is_some() != self.projector.is_some() {
            return Err("the saved state's drift projection is not this line's".into());
        }
        let mut series = self.series.clone();
        state.series.apply(&mut series)?;
        if !self.equations.set_pending(state.pending) {
            return Err("the saved state has a one-sided event this line cannot have".into());
        }
        self.series = series;
        self.step = state.step;
        self.t_start = state.t_start;
        self.t0 = state.t0;
        self.t_next = state.t_next;
        self.next = state.next;
        self.solved = state.solved;
        self.stats = state.stats;
        self.resume = state.resume;
        self.stop = state.stop;
        if let (Some(p), Some([position, velocity])) = (&mut self.projector, state.projection) {
            p.max_position = position;
            p.max_velocity = velocity;
        }
        Ok(())
    }
}
