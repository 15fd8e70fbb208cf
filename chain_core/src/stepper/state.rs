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

/// See the module's documentation. For nodes with D coordinates; in the plane its encoding
/// is the one saved lines have always had (each array of D series is written as its D
/// series in order: x, y; h, v; q, p; gx, gy).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepperState<const D: usize = 2> {
    series: SeriesState<D>,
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
struct SeriesState<const D: usize> {
    step: f64,
    t0: f64,
    drag_zero: f64,
    #[serde(with = "serde_arrays")]
    pos: [Vec<f64>; D],
    #[serde(with = "serde_arrays")]
    force: [Vec<f64>; D],
    #[serde(with = "serde_arrays")]
    load: [Vec<f64>; D],
    #[serde(with = "serde_arrays")]
    point_force: [Vec<f64>; D],
    signs: Vec<f64>,
    contact: Vec<bool>,
    slack: Vec<bool>,
    reaction: Vec<f64>,
    tension: Vec<f64>,
}

/// The saved series' names in messages, by coordinate: position, pin force, load, point
/// force.
const NAMES: [[&str; 4]; 3] = [
    ["x", "h", "q", "gx"],
    ["y", "v", "p", "gy"],
    ["z", "pin force z", "load z", "gz"],
];

impl<const D: usize> SeriesState<D> {
    fn of(s: &Series<D>) -> Self {
        Self {
            step: s.step,
            t0: s.t0,
            drag_zero: s.drag.zero,
            pos: s.pos.clone(),
            force: s.force.clone(),
            load: s.load.clone(),
            point_force: s.points.force.clone(),
            signs: s.drag.signs.clone(),
            contact: s.one_sided.contact.clone(),
            slack: s.one_sided.slack.clone(),
            reaction: s.one_sided.reaction.clone(),
            tension: s.one_sided.tension.clone(),
        }
    }

    /// Copies into `s`, whose sizes must be these (a series of the same scene).
    fn apply(&self, s: &mut Series<D>) -> Result<(), String> {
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
        for i in 0..D {
            let [pos, force, load, point] = NAMES[i];
            copy(pos, &self.pos[i], &mut s.pos[i])?;
            copy(force, &self.force[i], &mut s.force[i])?;
            copy(load, &self.load[i], &mut s.load[i])?;
            copy(point, &self.point_force[i], &mut s.points.force[i])?;
        }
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

impl<K: Kernel<D>, const D: usize> Stepper<K, D> {
    /// Takes the state of `other`, a stepper of the same scene and kernel, without
    /// allocating: the series' values, the step control's memory, the pending event and
    /// the ends' paths (a coupled line's step starts from a copy this way).
    pub fn copy_from(&mut self, other: &Stepper<K, D>) {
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
    pub fn state(&self) -> StepperState<D> {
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
    pub fn set_state(&mut self, state: &StepperState<D>) -> Result<(), String> {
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
