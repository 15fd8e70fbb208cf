//! A whole run: steps, dense output at the exact output times, statistics and warnings.
//!
//! Rows are handed to an [`Observer`] as they are produced (the CLI streams them to files),
//! so memory does not grow with the duration.

use std::time::Instant;

use serde::Serialize;

use crate::kernel::{Kernel, horner, per_coordinate, vertical};
use crate::model::Model;
use crate::numerics::{dot, magnitude};
use crate::stepper::{StepError, StepStats, Stepper, Stepping};
use crate::unilateral::Event;

/// b - a, coordinate by coordinate.
#[inline(always)]
fn difference<const D: usize>(a: [f64; D], b: [f64; D]) -> [f64; D] {
    per_coordinate(|i| b[i] - a[i])
}

/// One output row: time, node positions and pin forces, for nodes with D coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Row<'a, const D: usize = 2> {
    pub t: f64,
    /// (x_k, y_k) in the plane, k = 1..N+1 (m).
    pub nodes: &'a [[f64; D]],
    /// (H_k, V_k) in the plane, k = 1..N+1 (N), seed convention.
    pub forces: &'a [[f64; D]],
    /// With one-sided constraints ([`crate::unilateral`]): the bed reaction of each node
    /// (N, upward; zero off the bed), the mean tension T_l of each link (N), which nodes
    /// rest on the bed and which links are slack. Empty without them.
    pub reactions: &'a [f64],
    pub tensions: &'a [f64],
    pub contact: &'a [bool],
    pub slack: &'a [bool],
}

/// Receives the rows of a run (of nodes with D coordinates).
pub trait Observer<const D: usize = 2> {
    /// One output row; an error stops the run.
    fn row(&mut self, row: &Row<'_, D>) -> Result<(), String>;
    /// Called after each subinterval with the time reached.
    fn progress(&mut self, _t: f64) {}
    /// The events of one-sided constraints, as they happen ([`crate::unilateral`]).
    fn events(&mut self, _events: &[Event<D>]) -> Result<(), String> {
        Ok(())
    }
}

/// The one-sided constraints' events over a run.
#[derive(Clone, Debug, Serialize)]
pub struct EventSummary<const D: usize = 2> {
    /// Counts per kind.
    pub landings: u64,
    pub lift_offs: u64,
    pub slacks: u64,
    pub snaps: u64,
    /// Energy the impacts dissipated in all (J).
    pub energy_loss: f64,
    /// Largest snap impulse (N s) and its time, if any snap.
    pub max_snap_impulse: Option<f64>,
    pub t_of_max_snap: Option<f64>,
    /// Every event, in time order.
    pub events: Vec<Event<D>>,
    /// Each snap with an impulse, and the peak forces in the second after it.
    pub snap_peaks: Vec<SnapPeak>,
    /// With an axial stiffness: the largest elastic peak tension of the impacts (snaps and
    /// landings, [`crate::snap_load`], N), its time and its event's kind and index.
    pub max_elastic_peak_n: Option<f64>,
    pub t_of_max_elastic_peak_s: Option<f64>,
    pub max_elastic_peak_kind: Option<crate::unilateral::EventKind>,
    pub max_elastic_peak_index: Option<usize>,
    #[serde(skip)]
    snap_load: Option<crate::snap_load::SnapLoad>,
}

/// The forces around a snap: their largest values from the snap to one second after it
/// (at subinterval starts and output rows).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SnapPeak {
    /// Time (s), link (from 1) and tension impulse (N s) of the snap.
    pub t: f64,
    pub link: usize,
    pub impulse: f64,
    /// Largest support force magnitude at either prescribed end (N).
    pub peak_support_force: f64,
    /// Largest mean tension of the snapping link (N).
    pub peak_link_tension: f64,
    /// The largest tension of the snapping link and its neighbours just before it (N).
    pub tension_before_n: f64,
    /// With an axial stiffness: the elastic peak tension estimate, Eq. (S2) of
    /// [`crate::snap_load`] (N).
    pub elastic_peak_n: Option<f64>,
}

/// Window after a snap over which its peak forces are taken (s).
const SNAP_WINDOW: f64 = 1.0;

impl<const D: usize> EventSummary<D> {
    fn new(model: &Model) -> Self {
        Self {
            max_elastic_peak_n: None,
            t_of_max_elastic_peak_s: None,
            max_elastic_peak_kind: None,
            max_elastic_peak_index: None,
            snap_load: crate::snap_load::SnapLoad::of(model),
            landings: 0,
            lift_offs: 0,
            slacks: 0,
            snaps: 0,
            energy_loss: 0.0,
            max_snap_impulse: None,
            t_of_max_snap: None,
            events: Vec::new(),
            snap_peaks: Vec::new(),
        }
    }

    /// Counts `events` by kind, adds their losses and opens a peak window for each snap
    /// with an impulse (the events themselves are kept by the caller).
    fn count(&mut self, events: &[Event<D>]) {
        use crate::unilateral::EventKind;
        for e in events {
            let peak = self.snap_load.as_ref().and_then(|s| s.peak(e));
            if let Some(p) = peak
                && self.max_elastic_peak_n.is_none_or(|m| p > m)
            {
                self.max_elastic_peak_n = Some(p);
                self.t_of_max_elastic_peak_s = Some(e.t);
                self.max_elastic_peak_kind = Some(e.kind);
                self.max_elastic_peak_index = Some(e.index);
            }
            match e.kind {
                EventKind::Landing => self.landings += 1,
                EventKind::LiftOff => self.lift_offs += 1,
                EventKind::Slack => self.slacks += 1,
                EventKind::Snap => {
                    self.snaps += 1;
                    if e.impulse > 0.0 {
                        self.snap_peaks.push(SnapPeak {
                            t: e.t,
                            link: e.index,
                            impulse: e.impulse,
                            peak_support_force: 0.0,
                            peak_link_tension: 0.0,
                            tension_before_n: e.tension_before,
                            elastic_peak_n: peak,
                        });
                    }
                    if self.max_snap_impulse.is_none_or(|m| e.impulse > m) {
                        self.max_snap_impulse = Some(e.impulse);
                        self.t_of_max_snap = Some(e.t);
                    }
                }
            }
            self.energy_loss += e.energy_loss;
        }
    }

    /// Raises the peaks of the snaps whose window holds `t`.
    fn observe(&mut self, t: f64, forces: &[[f64; D]], tensions: &[f64]) {
        let n = forces.len() - 1;
        let support = magnitude(forces[0]).max(magnitude(forces[n]));
        for p in self.snap_peaks.iter_mut().rev() {
            if t > p.t + SNAP_WINDOW {
                break;
            }
            if t >= p.t {
                p.peak_support_force = p.peak_support_force.max(support);
                if let Some(&tl) = tensions.get(p.link - 1) {
                    p.peak_link_tension = p.peak_link_tension.max(tl);
                }
            }
        }
    }
}

/// Minimum and maximum of a quantity over the output rows.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
}

impl Range {
    fn empty() -> Self {
        Self {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }
    fn add(&mut self, v: f64) {
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }
}

/// Extremes of the end support forces over the output rows (N).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct EndForces {
    /// H_1 and V_1: the left support pushes the chain with (-H_1, -V_1).
    pub left_h: Range,
    pub left_v: Range,
    /// H_{N+1} and V_{N+1}: the right support pushes the chain with them.
    pub right_h: Range,
    pub right_v: Range,
    /// In space, the y components (`left_h`, `right_h` are then the x components and
    /// `left_v`, `right_v` the z); `None` in the plane.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left_y: Option<Range>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub right_y: Option<Range>,
}

/// Where and when a link carried compression (a negative link force).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Compression {
    /// Link number (1..=N).
    pub link: usize,
    /// First and last output or step-start time with compression (s).
    pub first_t: f64,
    pub last_t: f64,
    /// Most negative link force seen (N) and its time.
    pub min_force: f64,
    pub t_of_min: f64,
}

/// Statistics and status of a run.
#[derive(Clone, Debug, Serialize)]
pub struct Report<const D: usize = 2> {
    pub completed: bool,
    pub error: Option<String>,
    /// Time at which the run failed (s), if it did.
    pub failed_at: Option<f64>,
    pub subintervals: u64,
    pub output_rows: u64,
    /// Time of the last output row (s).
    pub last_output_t: f64,
    /// Wall time of the run's loop less the time spent handing output rows to the
    /// observer (s): the series, the solves, the step control and the per-subinterval
    /// checks. (The clock is read around each subinterval's output rows, not around every
    /// subinterval: reading it costs as much as a small part of a step.)
    pub solve_wall_time_s: f64,
    /// Largest | |x_{k+1} - x_k| - a | over output rows and subinterval starts (m).
    pub max_link_length_error: f64,
    pub end_forces: EndForces,
    pub compression: Vec<Compression>,
    pub warnings: Vec<String>,
    /// Subintervals accepted and rejected, smallest and largest T.
    pub steps: StepStats,
    /// Largest projection corrections (m, m/s), when drift control is on.
    pub projection: Option<[f64; 2]>,
    /// The per-subinterval matrix's pivot ratio over the run.
    pub conditioning: Conditioning,
    /// Contact and slack events, with one-sided constraints.
    pub events: Option<EventSummary<D>>,
}

/// The pivot ratio of the per-subinterval matrix ([`Kernel::pivot_ratio`]) over a run.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Conditioning {
    /// Largest pivot ratio and the start of its subinterval (s).
    pub max_pivot_ratio: f64,
    pub t_of_max: f64,
    /// Ratio above which round-off amplified by the condition number (about the ratio
    /// squared, see [`Kernel::pivot_ratio`]) may exceed the accuracy asked for: the
    /// square root of the tolerance (1e-10 with a fixed step) over the machine epsilon.
    pub threshold: f64,
    /// First subinterval start with the ratio above `threshold` (s), if any.
    pub first_above: Option<f64>,
}

impl Conditioning {
    fn new(stepping: Stepping) -> Self {
        let accuracy = match stepping {
            Stepping::Adaptive { tolerance, .. } => tolerance.max(1e-10),
            Stepping::Fixed { .. } => 1e-10,
        };
        Self {
            max_pivot_ratio: 0.0,
            t_of_max: f64::NAN,
            threshold: (accuracy / f64::EPSILON).sqrt(),
            first_above: None,
        }
    }

    #[inline]
    fn observe(&mut self, t: f64, ratio: f64) {
        if ratio > self.max_pivot_ratio {
            self.max_pivot_ratio = ratio;
            self.t_of_max = t;
        }
        if ratio > self.threshold && self.first_above.is_none() {
            self.first_above = Some(t);
        }
    }
}

/// Output times and duration of a run.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    pub duration: f64,
    pub interval: f64,
}

impl RunOptions {
    /// Number of output rows: t = i * interval for i = 0.. up to the duration.
    pub fn rows(&self) -> u64 {
        (self.duration / self.interval * (1.0 + 1e-12)).floor() as u64 + 1
    }
}

/// Link-length error (relative to a) past which a run is reported as losing accuracy.
pub const LENGTH_ERROR_WARNING: f64 = 1e-6;

struct Stats {
    a: f64,
    /// Each link's length (all a unless the chain has segments), and whether they are all a.
    lengths: Vec<f64>,
    uniform: bool,
    max_len_err: f64,
    /// First time the link-length error passed LENGTH_ERROR_WARNING a.
    drift_at: Option<f64>,
    ends: EndForces,
    compression: Vec<Option<Compression>>,
}

impl Stats {
    fn new(model: &Model) -> Self {
        Self {
            a: model.chain.link_length(),
            lengths: crate::model::LinkTable::of(model).length,
            uniform: model.physics.segments.is_empty(),
            max_len_err: 0.0,
            drift_at: None,
            ends: EndForces {
                left_h: Range::empty(),
                left_v: Range::empty(),
                right_h: Range::empty(),
                right_v: Range::empty(),
                left_y: None,
                right_y: None,
            },
            compression: vec![None; model.chain.links],
        }
    }

    fn observe_geometry<const D: usize>(&mut self, t: f64, nodes: &[[f64; D]], slack: &[bool]) {
        if !slack.is_empty() {
            // Slack links are shorter than a by design: only taut ones count.
            for (l, w) in nodes.windows(2).enumerate() {
                if !slack[l] {
                    let len = magnitude(difference(w[0], w[1]));
                    self.max_len_err = self.max_len_err.max((len - self.lengths[l]).abs());
                }
            }
            if self.drift_at.is_none() && self.max_len_err > LENGTH_ERROR_WARNING * self.a {
                self.drift_at = Some(t);
            }
            return;
        }
        // sqrt of the sum of squares (not hypot): lengths near a cannot overflow, and this
        // runs at every subinterval start. The uniform chain's loop apart (no per-link
        // length to load).
        let len = |w: &[[f64; D]]| {
            let d = difference(w[0], w[1]);
            dot(d, d).sqrt()
        };
        if self.uniform {
            for w in nodes.windows(2) {
                self.max_len_err = self.max_len_err.max((len(w) - self.a).abs());
            }
        } else {
            for (w, a) in nodes.windows(2).zip(&self.lengths) {
                self.max_len_err = self.max_len_err.max((len(w) - a).abs());
            }
        }
        if self.drift_at.is_none() && self.max_len_err > LENGTH_ERROR_WARNING * self.a {
            self.drift_at = Some(t);
        }
    }
    /// Link force at both ends of each link: the pin force along the link direction.
    fn observe_forces<const D: usize>(
        &mut self,
        t: f64,
        nodes: &[[f64; D]],
        forces: &[[f64; D]],
        slack: bool,
    ) {
        if slack {
            // Links go slack instead of carrying compression.
            return;
        }
        for l in 0..nodes.len() - 1 {
            let d = difference(nodes[l], nodes[l + 1]);
            let least_along = dot(forces[l], d).min(dot(forces[l + 1], d));
            if least_along < 0.0 {
                let least = least_along / dot(d, d).sqrt();
                let c = self.compression[l].get_or_insert(Compression {
                    link: l + 1,
                    first_t: t,
                    last_t: t,
                    min_force: least,
                    t_of_min: t,
                });
                c.last_t = t;
                if least < c.min_force {
                    c.min_force = least;
                    c.t_of_min = t;
                }
            }
        }
    }
    /// The ends' horizontal (coordinate 0) and vertical pin forces.
    fn observe_ends<const D: usize>(&mut self, forces: &[[f64; D]]) {
        let (n, up) = (forces.len() - 1, vertical(D));
        self.ends.left_h.add(forces[0][0]);
        self.ends.left_v.add(forces[0][up]);
        self.ends.right_h.add(forces[n][0]);
        self.ends.right_v.add(forces[n][up]);
        if D == 3 {
            self.ends
                .left_y
                .get_or_insert_with(Range::empty)
                .add(forces[0][1]);
            self.ends
                .right_y
                .get_or_insert_with(Range::empty)
                .add(forces[n][1]);
        }
    }
}

/// A number for a message: plain when of ordinary size, else in exponent form.
fn readable(v: f64) -> String {
    if v == 0.0 || (1e-4..1e12).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Distance between the ends at local time tau of the stepper's current subinterval.
fn chord<K: Kernel<D>, const D: usize>(stepper: &Stepper<K, D>, tau: f64) -> f64 {
    let s = stepper.series();
    let ev = |c: &[f64]| horner(c, tau);
    let n = s.links;
    magnitude::<D>(per_coordinate(|i| {
        ev(s.node_position(i, n)) - ev(s.node_position(i, 0))
    }))
}

/// The distance between the prescribed ends at time t when it is within 1e-6 of the chain
/// length L or beyond (the chain is then pulled taut), else `None`.
fn taut_at(model: &Model, t: f64) -> Option<f64> {
    if model.physics.free_end.is_some() {
        return None;
    }
    let chord = if model.dimension() == 3 {
        let at = |e| crate::initial::end_kinematics_of::<3>(e, t).map(|k| k[0]);
        magnitude(difference(at(&model.left).ok()?, at(&model.right).ok()?))
    } else {
        let at = |e| crate::initial::end_kinematics(e, t).map(|k| k[0]);
        magnitude(difference(at(&model.left).ok()?, at(&model.right).ok()?))
    };
    (chord >= (1.0 - 1e-6) * model.chain.length).then_some(chord)
}

/// Whether the ends may be farther apart than `length` somewhere in the current
/// subinterval: |d(tau)| <= sum_j |d_j| componentwise for tau in [0, 1] (d the ends'
/// difference), a bound of O(M) cost that clears almost every subinterval.
fn may_reach<K: Kernel<D>, const D: usize>(stepper: &Stepper<K, D>, length: f64) -> bool {
    let s = stepper.series();
    let n = s.links;
    let bound = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| (q - p).abs()).sum::<f64>();
    let b: [f64; D] = per_coordinate(|i| bound(s.node_position(i, 0), s.node_position(i, n)));
    dot(b, b) > length * length
}

/// First local time in the current subinterval where the ends are farther apart than
/// `length`, sampled at 16 points and refined by bisection.
fn beyond_reach<K: Kernel<D>, const D: usize>(stepper: &Stepper<K, D>, length: f64) -> Option<f64> {
    const SAMPLES: usize = 16;
    if !may_reach(stepper, length) {
        return None;
    }
    let mut prev = 0.0;
    if chord(stepper, 0.0) > length {
        return Some(0.0);
    }
    for i in 1..=SAMPLES {
        let tau = i as f64 / SAMPLES as f64;
        if chord(stepper, tau) > length {
            let (mut lo, mut hi) = (prev, tau);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if chord(stepper, mid) > length {
                    hi = mid
                } else {
                    lo = mid
                }
            }
            return Some(hi);
        }
        prev = tau;
    }
    None
}

/// The chain at one instant, in the buffers an output row points into (allocated once per
/// run): positions, pin forces and, with one-sided constraints, the multipliers and the
/// active set.
struct Frame<const D: usize> {
    nodes: Vec<[f64; D]>,
    forces: Vec<[f64; D]>,
    reactions: Vec<f64>,
    tensions: Vec<f64>,
    contact: Vec<bool>,
    slack: Vec<bool>,
}

impl<const D: usize> Frame<D> {
    fn new(n: usize, unilateral: bool) -> Self {
        let (nodes, links) = if unilateral { (n + 1, n) } else { (0, 0) };
        Self {
            nodes: vec![[0.0; D]; n + 1],
            forces: vec![[0.0; D]; n + 1],
            reactions: vec![0.0; nodes],
            tensions: vec![0.0; links],
            contact: vec![false; nodes],
            slack: vec![false; links],
        }
    }

    /// Positions and pin forces at `tau` of the subinterval in `dense`, and the bed
    /// reactions and link tensions when `multipliers`.
    fn sample(&mut self, dense: &crate::stepper::Dense<'_, D>, tau: f64, multipliers: bool) {
        dense.positions(tau, &mut self.nodes);
        dense.pin_forces(tau, &mut self.forces);
        if multipliers {
            dense.reactions(tau, &mut self.reactions);
            dense.tensions(tau, &mut self.tensions);
        }
    }

    fn row(&self, t: f64) -> Row<'_, D> {
        Row {
            t,
            nodes: &self.nodes,
            forces: &self.forces,
            reactions: &self.reactions,
            tensions: &self.tensions,
            contact: &self.contact,
            slack: &self.slack,
        }
    }
}

/// What a run that stops with `e` at `t` says: the error, or, for steps that vanish as
/// the ends reach the chain's length, that the chain is pulled taut.
fn step_failure(model: &Model, e: &StepError, t: f64) -> String {
    match (e, taut_at(model, t)) {
        (StepError::StepVanishes { .. }, Some(chord)) => format!(
            "at t = {t} s: the prescribed ends are {chord} m apart, the chain length {} m: the chain is pulled taut (the steps the tolerance allows vanish there)",
            model.chain.length
        ),
        _ => e.to_string(),
    }
}

/// Runs `stepper` for `opts.duration`, handing each output row to `observer`.
pub fn run<K: Kernel<D>, const D: usize>(
    model: &Model,
    stepper: &mut Stepper<K, D>,
    opts: RunOptions,
    observer: &mut dyn Observer<D>,
) -> Report<D> {
    let mut recording = Recording::new(model, stepper.stepping(), opts);
    let loop_started = Instant::now();
    let mut stop = None;
    while recording.next_row < recording.rows {
        if let Err(e) = stepper.advance() {
            let t = stepper.next_start();
            stop = Some((step_failure(model, &e, t), t));
            break;
        }
        if let Err(s) = recording.subinterval(model, stepper, observer) {
            stop = Some(s);
            break;
        }
        observer.progress(stepper.span().1.min(opts.duration));
    }
    recording.report(model, stepper, loop_started, stop)
}

/// A run as it goes: the frame its rows point into, the statistics, the events' summary
/// (with one-sided constraints), the matrix's conditioning, and the counts of rows and
/// subintervals.
struct Recording<const D: usize> {
    stats: Stats,
    unilateral: bool,
    slack_on: bool,
    frame: Frame<D>,
    summary: Option<EventSummary<D>>,
    conditioning: Conditioning,
    opts: RunOptions,
    /// The run's number of output rows and the next one's index.
    rows: u64,
    next_row: u64,
    subintervals: u64,
    /// Time of the last output row (s).
    last_output_t: f64,
    /// Wall time spent handing output rows to the observer (s).
    output_time: f64,
}

impl<const D: usize> Recording<D> {
    fn new(model: &Model, stepping: Stepping, opts: RunOptions) -> Self {
        let stats = Stats::new(model);
        let unilateral = model.physics.unilateral();
        Self {
            stats,
            unilateral,
            slack_on: model.physics.slack.is_some(),
            frame: Frame::new(model.chain.links, unilateral),
            summary: unilateral.then(|| EventSummary::new(model)),
            conditioning: Conditioning::new(stepping),
            opts,
            rows: opts.rows(),
            next_row: 0,
            subintervals: 0,
            last_output_t: f64::NAN,
            output_time: 0.0,
        }
    }

    /// Records the subinterval `stepper` has just computed: its events, its matrix's
    /// conditioning, its start (for the statistics and the snaps' peaks) and the output
    /// rows in it, up to where the prescribed ends get farther apart than the chain's
    /// length. An error (its message and time) stops the run: an output the observer
    /// refused, or the ends out of reach.
    fn subinterval<K: Kernel<D>>(
        &mut self,
        model: &Model,
        stepper: &mut Stepper<K, D>,
        observer: &mut dyn Observer<D>,
    ) -> Result<(), (String, f64)> {
        self.subintervals += 1;
        let (t0, t1) = stepper.span();
        if let Some(summary) = &mut self.summary {
            take_events(stepper, summary, &mut self.frame, observer).map_err(|e| (e, t0))?;
        }
        self.conditioning
            .observe(t0, stepper.kernel().pivot_ratio());
        let step = stepper.step();
        // With a free end nothing holds the chain's ends apart.
        let reach = if model.physics.free_end.is_none() {
            beyond_reach(stepper, model.chain.length)
        } else {
            None
        };
        let limit = reach.map_or(t1, |tau| t0 + tau * step);
        // The subinterval's start, for the statistics and the snaps' peaks.
        let frame = &mut self.frame;
        frame.sample(&stepper.dense(), 0.0, self.unilateral);
        if let Some(summary) = &mut self.summary {
            summary.observe(t0, &frame.forces, &frame.tensions);
        }
        self.stats.observe_geometry(t0, &frame.nodes, &frame.slack);
        self.stats
            .observe_forces(t0, &frame.nodes, &frame.forces, self.slack_on);
        let rows_started = (self.next_row < self.rows
            && (self.next_row as f64 * self.opts.interval) <= t1)
            .then(Instant::now);
        self.output_rows(stepper, reach.map(|_| limit), observer)?;
        if let Some(started) = rows_started {
            self.output_time += started.elapsed().as_secs_f64();
        }
        if reach.is_some() {
            let e = format!(
                "at t = {limit} s: the prescribed ends are farther apart than the chain length {} m",
                model.chain.length
            );
            return Err((e, limit));
        }
        Ok(())
    }

    /// The output rows in the current subinterval of `stepper` (up to its end, or before
    /// `end` when the run stops there): each sampled at its exact time, observed by the
    /// statistics and the snaps' peaks, and handed to `observer` (an error, its message and
    /// the row's time, when it refuses one).
    fn output_rows<K: Kernel<D>>(
        &mut self,
        stepper: &Stepper<K, D>,
        end: Option<f64>,
        observer: &mut dyn Observer<D>,
    ) -> Result<(), (String, f64)> {
        let (t0, t1) = stepper.span();
        let step = stepper.step();
        let frame = &mut self.frame;
        while self.next_row < self.rows {
            let t = self.next_row as f64 * self.opts.interval;
            if t > t1 || end.is_some_and(|limit| t >= limit) {
                break;
            }
            let tau = ((t - t0) / step).clamp(0.0, 1.0);
            frame.sample(&stepper.dense(), tau, self.unilateral);
            self.stats.observe_geometry(t, &frame.nodes, &frame.slack);
            self.stats
                .observe_forces(t, &frame.nodes, &frame.forces, self.slack_on);
            self.stats.observe_ends(&frame.forces);
            if let Some(summary) = &mut self.summary {
                summary.observe(t, &frame.forces, &frame.tensions);
            }
            if let Err(e) = observer.row(&frame.row(t)) {
                return Err((format!("writing output at t = {t} s: {e}"), t));
            }
            self.last_output_t = t;
            self.next_row += 1;
        }
        Ok(())
    }

    /// The run's report: how it ended (`stop`: why and when it stopped early), its
    /// statistics and warnings, the stepper's counts and the events.
    fn report<K: Kernel<D>>(
        self,
        model: &Model,
        stepper: &Stepper<K, D>,
        loop_started: Instant,
        stop: Option<(String, f64)>,
    ) -> Report<D> {
        let stats = self.stats;
        let compression: Vec<Compression> = stats.compression.iter().flatten().copied().collect();
        let warnings = warnings(
            model,
            stepper.stepping(),
            &stats,
            &compression,
            &self.conditioning,
        );
        let (error, failed_at) = stop.unzip();
        Report {
            completed: error.is_none(),
            error,
            failed_at,
            subintervals: self.subintervals,
            output_rows: self.next_row,
            last_output_t: self.last_output_t,
            solve_wall_time_s: (loop_started.elapsed().as_secs_f64() - self.output_time).max(0.0),
            max_link_length_error: stats.max_len_err,
            end_forces: stats.ends,
            compression,
            warnings,
            steps: stepper.stats(),
            projection: stepper.projection_corrections(),
            conditioning: self.conditioning,
            events: self.summary,
        }
    }
}

/// The events of the one-sided constraints in the subinterval `stepper` has just computed:
/// counted, handed to `observer` (an error when it refuses them) and kept in `summary`;
/// and the active set they leave, for the frame's rows.
fn take_events<K: Kernel<D>, const D: usize>(
    stepper: &mut Stepper<K, D>,
    summary: &mut EventSummary<D>,
    frame: &mut Frame<D>,
    observer: &mut dyn Observer<D>,
) -> Result<(), String> {
    let t0 = stepper.span().0;
    let events = stepper.drain_events();
    summary.count(&events);
    if !events.is_empty()
        && let Err(e) = observer.events(&events)
    {
        summary.events.extend(events);
        return Err(format!("writing events at t = {t0} s: {e}"));
    }
    summary.events.extend(events);
    let s = stepper.series();
    frame.contact.copy_from_slice(&s.one_sided.contact);
    frame.slack.copy_from_slice(&s.one_sided.slack);
    Ok(())
}

/// The run's warnings, one line each: links in compression, an ill-conditioned matrix,
/// link lengths drifting past [`LENGTH_ERROR_WARNING`], drag with fixed steps.
fn warnings(
    model: &Model,
    stepping: Stepping,
    stats: &Stats,
    compression: &[Compression],
    conditioning: &Conditioning,
) -> Vec<String> {
    let mut warnings = Vec::new();
    // One line for all links (per-link details are in `compression`).
    if let Some(worst) = compression
        .iter()
        .min_by(|a, b| a.min_force.total_cmp(&b.min_force))
    {
        let first = compression
            .iter()
            .map(|c| c.first_t)
            .fold(f64::INFINITY, f64::min);
        let last = compression
            .iter()
            .map(|c| c.last_t)
            .fold(f64::NEG_INFINITY, f64::max);
        let links = if compression.len() == 1 {
            format!("link {}", worst.link)
        } else {
            format!("{} links", compression.len())
        };
        warnings.push(format!(
            "compression: {links} carry a negative link force between t = {first} s and t = {last} s (most negative {} N, link {} at t = {} s); a real chain would go slack",
            readable(worst.min_force),
            worst.link,
            worst.t_of_min
        ));
    }
    if let Some(t) = conditioning.first_above {
        warnings.push(format!(
            "conditioning: the per-step matrix's pivot ratio exceeded {:e} from t = {t} s on (largest {:e} at t = {} s, a condition number near {:e}): round-off amplified this much may exceed the accuracy asked for; the chain is nearly taut or folded straight there",
            conditioning.threshold,
            conditioning.max_pivot_ratio,
            conditioning.t_of_max,
            conditioning.max_pivot_ratio * conditioning.max_pivot_ratio
        ));
    }
    if let Some(t) = stats.drift_at {
        let advice = match stepping {
            Stepping::Fixed { .. } => {
                "the step is too long for this motion; reduce solver.step or raise solver.terms"
            }
            Stepping::Adaptive { .. } => {
                "the local errors have accumulated; tighten solver.tolerance"
            }
        };
        warnings.push(format!(
            "accuracy: a link's length is off by more than {LENGTH_ERROR_WARNING:e} a from t = {t} s on (largest error {:e} m): {advice}",
            stats.max_len_err
        ));
    }
    if model.physics.drag.is_some() && matches!(stepping, Stepping::Fixed { .. }) {
        warnings.push(
            "drag with a fixed solver.step: the subintervals do not stop where a node's velocity relative to the water changes sign, so the drag's kink is crossed inside them (an error of order T^2 there); give solver.tolerance instead".to_string(),
        );
    }
    warnings
}
