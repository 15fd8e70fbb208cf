//! `summary.json` as data: what a run was asked to do and how it went, the one type that
//! the writer of the file ([`crate::run`], [`crate::output`]) and the report
//! ([`crate::report`]) share, so that both sides of the file's keys are checked by the
//! compiler. `chain report DIR` reads the file back into it.
//!
//! The file is written through a [`serde_json::Value`], whose objects (serde_json without
//! `preserve_order`) keep their keys sorted: every object of the file, the scene's and the
//! events' included, lists its keys in alphabetical order, whatever the order of the fields
//! here. JSON has no NaN or infinity: serde_json writes such a number as null, and the
//! numbers a run computes read a null back as NaN ([`real`]); a number that a run may not
//! have (no step taken, no snap) is an `Option`, null when it is none.
//!
//! A run's summary is written twice: when it starts (status `running`: the scene, the
//! model, the solver, the output and the initial state) and when it ends, with
//! [`RunOutcome`] added.

use chain_core::initial::{Initial, InitialInSpace};
use chain_core::run::{EventSummary, Report};
use chain_core::scene::{InitialSpec, OutputSettings, Scene, SceneFile};
use chain_core::settings::{SolverSettings, Stepping};
use chain_core::unilateral::{Event, EventKind};
use serde::{Deserialize, Deserializer, Serialize};

/// The whole of `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    pub status: Status,
    pub completed: bool,
    /// The scene file as the run names it.
    pub scene_file: String,
    /// The scene file as read (before validation).
    pub scene: SceneFile,
    pub model: Model,
    pub solver: Solver,
    pub output: Output,
    pub initial: InitialState,
    /// 3 for a scene in space (its nodes, velocities and forces then have x, y, z);
    /// absent for a planar scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dimensions: Option<usize>,
    /// How the run ended: none while it runs. Its keys sit beside the others in the file.
    #[serde(flatten)]
    pub outcome: Option<RunOutcome>,
}

/// Where a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Running,
    Completed,
    Failed,
}

impl Status {
    /// The status as the file spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Completed => "completed",
            Status::Failed => "failed",
        }
    }
}

/// The chain as understood.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Model {
    pub links: usize,
    pub length_m: f64,
    pub link_length_m: f64,
    pub mass_per_length_kg_m: f64,
    pub weight_per_length_n_m: f64,
    pub gravity_m_s2: f64,
    /// Each link's EA (N), when the scene gives one.
    pub axial_stiffness_n: Option<Vec<f64>>,
    pub effects: Effects,
}

/// The effects on the chain: the seed's two, and the names of the others.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Effects {
    pub self_weight: bool,
    pub distributed_loads: bool,
    pub others: Vec<String>,
    /// The end without a support, if one is free.
    pub free_end: Option<End>,
}

/// An end of the chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum End {
    Left,
    Right,
}

impl End {
    /// The end as the file spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            End::Left => "left",
            End::Right => "right",
        }
    }
}

/// The solver as run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Solver {
    /// The kernel's name (`generic`, `generated n10_m5_weight`, ...).
    pub engine: String,
    pub terms: usize,
    /// The fixed T (s); none when T is chosen per subinterval.
    pub step_s: Option<f64>,
    /// `stepping` and, for tolerance-driven steps, its keys.
    #[serde(flatten)]
    pub stepping: StepControl,
}

/// How T was chosen: the key `stepping` names the kind.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "stepping", rename_all = "lowercase")]
pub enum StepControl {
    Fixed,
    /// Per subinterval, for a local error `tolerance`; T at most `max_step_s` (none: no
    /// cap).
    Tolerance {
        tolerance: f64,
        max_step_s: Option<f64>,
    },
}

/// The output rows asked for.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Output {
    pub duration_s: f64,
    pub interval_s: f64,
    pub rows_planned: u64,
    /// The node of the displacement plot, numbered from 1.
    pub plot_node: usize,
}

/// The state at t = 0, and the static catenary's numbers when it started from one.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InitialState {
    pub shape: Shape,
    pub nodes: Points,
    pub velocities: Points,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_pin_forces_n: Option<StaticPinForces>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub catenary_iterations: Option<usize>,
}

/// How the initial state was given.
/// Points (or velocities) of every node: (x, y) in the plane, (x, y, z) in space. Written
/// as the arrays alone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Points {
    Plane(Vec<[f64; 2]>),
    Space(Vec<[f64; 3]>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Catenary,
    Explicit,
}

/// The static catenary's pin forces (N): H, V_1 and V_{N+1}.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct StaticPinForces {
    #[serde(rename = "H")]
    pub h: f64,
    #[serde(rename = "V1")]
    pub v1: f64,
    #[serde(rename = "V_last")]
    pub v_last: f64,
    /// In space: the horizontal unit vector (x, y) of the vertical plane the catenary
    /// hangs in, from the left end towards the right; H is the pin forces' horizontal
    /// part along it. Absent in the plane.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizontal_direction: Option<[f64; 2]>,
}

/// How a run ended: its status, counts, times, extremes, warnings and statistics.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunOutcome {
    pub error: Option<String>,
    pub failed_at_s: Option<f64>,
    pub subintervals: u64,
    pub output_rows: u64,
    /// The time of the last output row; none before the first.
    pub last_output_t_s: Option<f64>,
    #[serde(deserialize_with = "real")]
    pub solve_wall_time_s: f64,
    #[serde(deserialize_with = "real")]
    pub run_wall_time_s: f64,
    #[serde(deserialize_with = "real")]
    pub max_link_length_error_m: f64,
    pub end_forces_n: EndForces,
    pub compression: Vec<Compression>,
    pub warnings: Vec<String>,
    pub steps: StepCounts,
    pub projection: Projection,
    pub conditioning: Conditioning,
    /// With one-sided constraints.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_events: Option<ContactEvents>,
}

/// Smallest and largest value over the output rows (NaN in memory, null in the file, when
/// there was none).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Range {
    #[serde(deserialize_with = "real")]
    pub min: f64,
    #[serde(deserialize_with = "real")]
    pub max: f64,
}

/// The extremes of the end pin forces (N): (H1, V1) and (H{N+1}, V{N+1}).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct EndForces {
    pub left_h: Range,
    pub left_v: Range,
    pub right_h: Range,
    pub right_v: Range,
    /// In space, the y components (`left_h`, `right_h` are the x ones and `left_v`,
    /// `right_v` the z); absent in the plane.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left_y: Option<Range>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right_y: Option<Range>,
}

/// Where and when a link carried compression.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Compression {
    pub link: usize,
    #[serde(deserialize_with = "real")]
    pub first_t: f64,
    #[serde(deserialize_with = "real")]
    pub last_t: f64,
    #[serde(deserialize_with = "real")]
    pub min_force: f64,
    #[serde(deserialize_with = "real")]
    pub t_of_min: f64,
}

/// The subintervals: accepted and rejected, their shortest and longest T (none without a
/// step), and those ended early.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct StepCounts {
    pub accepted: u64,
    pub rejected: u64,
    pub min_step_s: Option<f64>,
    pub max_step_s: Option<f64>,
    pub terms: usize,
    pub drag_crossings: u64,
    pub event_cuts: u64,
    pub drag_resolves: u64,
}

/// Drift control: whether it was on and its largest corrections.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Projection {
    pub enabled: bool,
    pub max_position_correction_m: Option<f64>,
    pub max_velocity_correction_m_s: Option<f64>,
}

/// The per-subinterval matrix's pivot ratio over the run.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Conditioning {
    #[serde(deserialize_with = "real")]
    pub max_pivot_ratio: f64,
    pub t_of_max_s: Option<f64>,
    #[serde(deserialize_with = "real")]
    pub threshold: f64,
    pub first_above_threshold_s: Option<f64>,
}

/// The one-sided constraints' events: counts, losses, every event, the snaps' peaks, the
/// slack intervals and, with a seabed, the touchdown's range.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ContactEvents {
    pub landings: u64,
    pub lift_offs: u64,
    pub slacks: u64,
    pub snaps: u64,
    #[serde(deserialize_with = "real")]
    pub energy_loss: f64,
    pub max_snap_impulse: Option<f64>,
    pub t_of_max_snap: Option<f64>,
    pub events: Vec<Event>,
    pub snap_peaks: Vec<SnapPeak>,
    pub max_elastic_peak_n: Option<f64>,
    pub t_of_max_elastic_peak_s: Option<f64>,
    pub max_elastic_peak_kind: Option<EventKind>,
    pub max_elastic_peak_index: Option<usize>,
    pub slack_intervals: Vec<SlackInterval>,
    /// The touchdown's x and the lying length (m), with a seabed and rows that had them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub touchdown_x_m: Option<Range>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lying_length_m: Option<Range>,
}

/// A snap with an impulse and the peak forces in the second after it.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct SnapPeak {
    #[serde(deserialize_with = "real")]
    pub t: f64,
    pub link: usize,
    #[serde(deserialize_with = "real")]
    pub impulse: f64,
    #[serde(deserialize_with = "real")]
    pub peak_support_force: f64,
    #[serde(deserialize_with = "real")]
    pub peak_link_tension: f64,
    #[serde(deserialize_with = "real")]
    pub tension_before_n: f64,
    pub elastic_peak_n: Option<f64>,
}

/// A link slack from `from_s` to its next snap (none: to the end of the run).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct SlackInterval {
    pub link: usize,
    #[serde(deserialize_with = "real")]
    pub from_s: f64,
    pub to_s: Option<f64>,
}

/// A number the run computed, read back: null (how serde_json writes NaN and the
/// infinities) as NaN.
fn real<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl Summary {
    /// The summary of a run of `scene` (read from `scene_file`) about to start with the
    /// kernel named `engine`, the rows of `output`, from `init`.
    pub fn start(
        scene: &Scene,
        scene_file: &str,
        engine: String,
        output: &OutputSettings,
        initial: InitialState,
    ) -> Self {
        let rows = chain_core::run::RunOptions {
            duration: output.duration,
            interval: output.interval,
        }
        .rows();
        Self {
            status: Status::Running,
            completed: false,
            scene_file: scene_file.to_string(),
            scene: scene.file.clone(),
            model: Model::of(&scene.model),
            solver: Solver::of(&scene.solver, engine),
            output: Output {
                duration_s: output.duration,
                interval_s: output.interval,
                rows_planned: rows,
                plot_node: output.node + 1,
            },
            dimensions: (scene.model.dimension() == 3).then_some(3),
            initial,
            outcome: None,
        }
    }

    /// Records how the run ended: `completed` without an error, else `failed`.
    pub fn record(&mut self, outcome: RunOutcome) {
        let completed = outcome.error.is_none();
        self.status = if completed {
            Status::Completed
        } else {
            Status::Failed
        };
        self.completed = completed;
        self.outcome = Some(outcome);
    }

    /// The summary as a JSON value, every object's keys sorted.
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a summary serialises")
    }

    /// The text of `summary.json`: pretty-printed, with a final line break.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.to_value()).expect("json values serialise") + "\n"
    }

    /// A summary read back from the text of `summary.json`. A run that has ended has its
    /// outcome: when that does not read, the error says why.
    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        let summary: Self = serde_json::from_str(text)?;
        if summary.status != Status::Running && summary.outcome.is_none() {
            // The flattened outcome reads as none when any of its keys is wrong: read it
            // alone for the error.
            serde_json::from_str::<RunOutcome>(text)?;
        }
        Ok(summary)
    }
}

impl Model {
    /// The chain of `model`.
    fn of(model: &chain_core::model::Model) -> Self {
        let chain = &model.chain;
        Self {
            links: chain.links,
            length_m: chain.length,
            link_length_m: chain.link_length(),
            mass_per_length_kg_m: chain.mass_per_length,
            weight_per_length_n_m: chain.weight_per_length(),
            gravity_m_s2: chain.gravity,
            axial_stiffness_n: model.axial_stiffness.clone(),
            effects: Effects {
                self_weight: model.effects().weight,
                distributed_loads: model.effects().loads,
                others: model
                    .physics
                    .names()
                    .into_iter()
                    .map(String::from)
                    .collect(),
                free_end: model.physics.free_end.map(|side| match side {
                    chain_core::model::Side::Left => End::Left,
                    chain_core::model::Side::Right => End::Right,
                }),
            },
        }
    }
}

impl Solver {
    /// The settings `solver` as run by the kernel named `engine`.
    fn of(solver: &SolverSettings, engine: String) -> Self {
        let (step_s, stepping) = match solver.stepping {
            Stepping::Fixed { step } => (Some(step), StepControl::Fixed),
            Stepping::Adaptive {
                tolerance,
                max_step,
            } => (
                None,
                StepControl::Tolerance {
                    tolerance,
                    max_step_s: max_step.is_finite().then_some(max_step),
                },
            ),
        };
        Self {
            engine,
            terms: solver.terms,
            step_s,
            stepping,
        }
    }
}

impl InitialState {
    /// The planar start `init` of a scene whose `[initial]` is `spec`.
    pub fn of(spec: &InitialSpec, init: &Initial) -> Self {
        let catenary = init.catenary.as_ref();
        Self {
            shape: Shape::of(spec),
            nodes: Points::Plane(init.state.nodes.clone()),
            velocities: Points::Plane(init.state.velocities.clone()),
            static_pin_forces_n: catenary.map(|c| {
                let n = c.pin_forces.len() - 1;
                StaticPinForces {
                    h: c.pin_forces[0][0],
                    v1: c.pin_forces[0][1],
                    v_last: c.pin_forces[n][1],
                    horizontal_direction: None,
                }
            }),
            catenary_iterations: catenary.map(|c| c.iterations),
        }
    }

    /// The start in space `init`: the static pin forces are the catenary's in its plane
    /// (H along `horizontal_direction`, V up).
    pub fn in_space(spec: &InitialSpec, init: &InitialInSpace) -> Self {
        let catenary = init.catenary.as_ref();
        Self {
            shape: Shape::of(spec),
            nodes: Points::Space(init.state.nodes.clone()),
            velocities: Points::Space(init.state.velocities.clone()),
            static_pin_forces_n: catenary.map(|c| {
                let n = c.pin_forces.len() - 1;
                let u = c.direction;
                let f = c.pin_forces[0];
                StaticPinForces {
                    h: f[0] * u[0] + f[1] * u[1],
                    v1: f[2],
                    v_last: c.pin_forces[n][2],
                    horizontal_direction: Some(u),
                }
            }),
            catenary_iterations: catenary.map(|c| c.iterations),
        }
    }
}

impl Shape {
    fn of(spec: &InitialSpec) -> Self {
        match spec {
            InitialSpec::Catenary => Shape::Catenary,
            InitialSpec::Explicit { .. } | InitialSpec::ExplicitInSpace { .. } => Shape::Explicit,
        }
    }
}

impl RunOutcome {
    /// The outcome of the run that `report` tells of, run with `solver`: `error` when it
    /// failed (or its files did), `run_wall_time_s` from the start, and with one-sided
    /// constraints their events ([`ContactEvents::of`]).
    pub fn of<const D: usize>(
        report: &Report<D>,
        solver: &SolverSettings,
        error: Option<String>,
        run_wall_time_s: f64,
        contact_events: Option<ContactEvents>,
    ) -> Self {
        let st = report.steps;
        let stepped = st.accepted > 0;
        let c = report.conditioning;
        Self {
            error,
            failed_at_s: report.failed_at,
            subintervals: report.subintervals,
            output_rows: report.output_rows,
            last_output_t_s: (!report.last_output_t.is_nan()).then_some(report.last_output_t),
            solve_wall_time_s: report.solve_wall_time_s,
            run_wall_time_s,
            max_link_length_error_m: report.max_link_length_error,
            end_forces_n: EndForces::of(&report.end_forces),
            compression: report.compression.iter().map(Compression::of).collect(),
            warnings: report.warnings.clone(),
            steps: StepCounts {
                accepted: st.accepted,
                rejected: st.rejected,
                min_step_s: stepped.then_some(st.min_step),
                max_step_s: stepped.then_some(st.max_step),
                terms: solver.terms,
                drag_crossings: st.drag_crossings,
                event_cuts: st.event_cuts,
                drag_resolves: st.drag_resolves,
            },
            projection: Projection {
                enabled: solver.projection,
                max_position_correction_m: report.projection.map(|p| p[0]),
                max_velocity_correction_m_s: report.projection.map(|p| p[1]),
            },
            conditioning: Conditioning {
                max_pivot_ratio: c.max_pivot_ratio,
                t_of_max_s: c.t_of_max.is_finite().then_some(c.t_of_max),
                threshold: c.threshold,
                first_above_threshold_s: c.first_above,
            },
            contact_events,
        }
    }
}

impl Range {
    /// The extremes `r`.
    pub fn of(r: &chain_core::run::Range) -> Self {
        Self {
            min: r.min,
            max: r.max,
        }
    }
}

impl EndForces {
    fn of(f: &chain_core::run::EndForces) -> Self {
        Self {
            left_h: Range::of(&f.left_h),
            left_v: Range::of(&f.left_v),
            right_h: Range::of(&f.right_h),
            right_v: Range::of(&f.right_v),
            left_y: f.left_y.as_ref().map(Range::of),
            right_y: f.right_y.as_ref().map(Range::of),
        }
    }
}

impl Compression {
    fn of(c: &chain_core::run::Compression) -> Self {
        Self {
            link: c.link,
            first_t: c.first_t,
            last_t: c.last_t,
            min_force: c.min_force,
            t_of_min: c.t_of_min,
        }
    }
}

impl ContactEvents {
    /// The events `ev` with their slack intervals, and the touchdown's ranges `seabed`.
    pub fn of(ev: &EventSummary, seabed: Option<[Range; 2]>) -> Self {
        Self {
            landings: ev.landings,
            lift_offs: ev.lift_offs,
            slacks: ev.slacks,
            snaps: ev.snaps,
            energy_loss: ev.energy_loss,
            max_snap_impulse: ev.max_snap_impulse,
            t_of_max_snap: ev.t_of_max_snap,
            events: ev.events.clone(),
            snap_peaks: ev.snap_peaks.iter().map(SnapPeak::of).collect(),
            max_elastic_peak_n: ev.max_elastic_peak_n,
            t_of_max_elastic_peak_s: ev.t_of_max_elastic_peak_s,
            max_elastic_peak_kind: ev.max_elastic_peak_kind,
            max_elastic_peak_index: ev.max_elastic_peak_index,
            slack_intervals: slack_intervals(&ev.events),
            touchdown_x_m: seabed.map(|s| s[0]),
            lying_length_m: seabed.map(|s| s[1]),
        }
    }
}

impl SnapPeak {
    fn of(p: &chain_core::run::SnapPeak) -> Self {
        Self {
            t: p.t,
            link: p.link,
            impulse: p.impulse,
            peak_support_force: p.peak_support_force,
            peak_link_tension: p.peak_link_tension,
            tension_before_n: p.tension_before_n,
            elastic_peak_n: p.elastic_peak_n,
        }
    }
}

/// Each link's slack intervals: from its going slack to its next snap, in the order of the
/// snaps, then those still open at the end, by link.
fn slack_intervals(events: &[Event]) -> Vec<SlackInterval> {
    let mut open_since = std::collections::BTreeMap::<usize, f64>::new();
    let mut intervals = Vec::new();
    for e in events {
        match e.kind {
            EventKind::Slack => {
                open_since.entry(e.index).or_insert(e.t);
            }
            EventKind::Snap => {
                if let Some(from_s) = open_since.remove(&e.index) {
                    intervals.push(SlackInterval {
                        link: e.index,
                        from_s,
                        to_s: Some(e.t),
                    });
                }
            }
            EventKind::Landing | EventKind::LiftOff => {}
        }
    }
    intervals.extend(open_since.into_iter().map(|(link, from_s)| SlackInterval {
        link,
        from_s,
        to_s: None,
    }));
    intervals
}
