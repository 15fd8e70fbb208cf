//! The `chain` command's work: scene file in, streamed CSV files, summary.json and SVG
//! plots out.
//!
//! Output interface (kept stable; later versions only add):
//! * `nodes.csv`: `t,x1,y1,...,x{N+1},y{N+1}` (s, m), one row per output time;
//! * `forces.csv`: `t,H1,V1,...,H{N+1},V{N+1}` (s, N), pin forces in the seed's convention:
//!   the right support pushes the chain with (H{N+1}, V{N+1}), the left with (-H1, -V1);
//! * `summary.json`: the scene as understood, run statistics, warnings, status;
//! * with a `[seabed]`: `seabed.csv`, `t,touchdown_node,touchdown_x,touchdown_y,lying_length,resting_nodes`
//!   (the end of the run of nodes resting on the bed from the anchor: the left end if it
//!   rests there, else the right; empty fields when neither does; the length of the links
//!   with both nodes on the bed, m) and `reactions.csv`, `t,R1,...,R{N+1}` (the bed's
//!   upward reaction on each node, N);
//! * with `[slack]`: `tensions.csv`, `t,T1,...,TN` (each link's mean tension, N) and
//!   `slack.csv`, `t,slack_links,s1,...,sN` (1 for a slack link);
//! * with either: `events.csv`,
//!   `t,kind,index,impulse,energy_loss,end_work,left_impulse_h,left_impulse_v,right_impulse_h,right_impulse_v,elastic_peak`
//!   (landing, lift_off, slack, snap; the node or link number; the impact's impulse, N s;
//!   the energy it dissipated and the work of the ends' impulses, J; those impulses of
//!   (H1, V1) and (H{N+1}, V{N+1}), N s; with `chain.axial_stiffness`, an impact's elastic
//!   peak tension, N, [`chain_core::snap_load`], else empty), written as the events happen;
//! * `initial_shape.svg`, `right_end_trajectory.svg`, `snapshots.svg`, `end_forces.svg`,
//!   `node_displacement.svg`: the seed's Figs. 3 to 8 for the scene;
//! * `report.html` (unless `--no-report`): the page of [`report`], written last.
//!
//! Numbers are written with Rust's `{}` formatting of f64, which round-trips exactly.

mod plots;

pub mod batch;
pub mod report;
use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::run::{Observer, Report, Row, RunOptions};
use chain_core::scene::{InitialSpec, Scene, parse_scene};
use chain_core::stepper::{Stepper, Stepping};
use serde_json::json;

pub use plots::PlotData;

/// Which kernel computes the subintervals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Engine {
    /// The generated kernel when one matches the scene's (N, M, effects), else the generic.
    #[default]
    Auto,
    /// The hand-written generic kernel.
    Generic,
    /// A generated kernel; an error when none matches.
    Generated,
}

/// A run with a kernel known by its type (see [`generated::WithKernel`]).
struct RunWith<'a> {
    model: &'a chain_core::model::Model,
    state: &'a chain_core::stepper::State,
    solver: &'a chain_core::scene::SolverSettings,
    opts: chain_core::run::RunOptions,
    observer: &'a mut dyn chain_core::run::Observer,
}

impl generated::WithKernel for RunWith<'_> {
    type Output = chain_core::run::Report;
    fn call<K: Kernel + Clone>(self, kernel: K) -> Self::Output {
        let mut stepper = Stepper::with_settings(self.model, kernel, self.state, self.solver);
        chain_core::run::run(self.model, &mut stepper, self.opts, self.observer)
    }
}

/// A kernel chosen at run time: the generic one or a generated one (boxed in `AnyKernel`,
/// and handed by value to the stepper of the run, which it lives in for the whole run).
#[allow(clippy::large_enum_variant)]
enum Chosen {
    Generic(GenericKernel),
    Generated(generated::AnyKernel),
    /// A scene with effects beyond the seed's ([`chain_core::effects`]).
    Effects(EffectKernel),
}

/// What `chain run` was asked to do.
#[derive(Clone, Debug)]
pub struct RunArgs {
    pub scene: PathBuf,
    pub out: PathBuf,
    /// Overrides the scene's output.duration.
    pub duration: Option<f64>,
    /// Show a progress bar on stderr when it is a terminal and the run is long.
    pub progress: bool,
    /// Which kernel to use.
    pub engine: Engine,
    /// Write report.html ([`report`]) after the run.
    pub report: bool,
}

/// A scene or set-up error, before any stepping: one line naming what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{path}: cannot read the scene: {source}")]
    ReadScene {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Scene {
        path: String,
        source: chain_core::scene::SceneError,
    },
    #[error("{path}: {source}")]
    MoorDyn {
        path: String,
        source: chain_core::moordyn::MoorDynError,
    },
    #[error("--duration: {0}")]
    Duration(String),
    #[error("{0}")]
    Batch(String),
    #[error("--engine generated: {0}")]
    NoGeneratedKernel(String),
    #[error("{path}: cannot write: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

/// How a run ended.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub completed: bool,
    pub error: Option<String>,
    pub report: Report,
    pub summary: serde_json::Value,
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
    move |source| CliError::Write {
        path: path.display().to_string(),
        source,
    }
}

/// Reads and validates a scene file.
pub fn load_scene(path: &Path) -> Result<Scene, CliError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| CliError::ReadScene {
        path: shown.clone(),
        source,
    })?;
    parse_scene(&text).map_err(|source| CliError::Scene {
        path: shown,
        source,
    })
}

/// A CSV file's header and rows, as text.
pub type Table = (Vec<String>, Vec<Vec<String>>);

/// A CSV file `chain run` wrote, read back: its header and its rows' fields, as text (none
/// when the file is not there: the run's scene has no such output). Written by hand: the
/// files are the command's own, plain commas with no quoting, where a CSV crate would add
/// a dependency for a split.
pub fn read_output(path: &Path) -> std::io::Result<Option<Table>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    Ok(Some((header, rows)))
}

/// What `chain import-moordyn` wrote.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The scene files written, one per chain of lines.
    pub scenes: Vec<PathBuf>,
    pub warnings: Vec<String>,
}

/// Reads a MoorDyn v2 input file and writes the equivalent TOML scene of each chain of its
/// lines into `out` (`line<ID>.toml`, by the chain's first MoorDyn line). Each scene is
/// checked by parsing it back before it is written.
pub fn import_moordyn(path: &Path, out: &Path) -> Result<Imported, CliError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| CliError::ReadScene {
        path: shown.clone(),
        source,
    })?;
    let system = chain_core::moordyn::read_moordyn(&text).map_err(|source| CliError::MoorDyn {
        path: shown.clone(),
        source,
    })?;
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    let mut scenes = Vec::new();
    for chain in &system.chains {
        let toml = chain.toml(&shown);
        let name = format!("line{}.toml", chain.parts[0].id);
        parse_scene(&toml).map_err(|source| CliError::Scene {
            path: format!("{shown} (its {name})"),
            source,
        })?;
        let file = out.join(&name);
        std::fs::write(&file, toml).map_err(write_err(&file))?;
        scenes.push(file);
    }
    Ok(Imported {
        scenes,
        warnings: system.warnings,
    })
}

/// Streams rows to `nodes.csv` and `forces.csv` and keeps a bounded sample for the plots.
struct Writers {
    nodes: BufWriter<File>,
    forces: BufWriter<File>,
    unilateral: Option<UnilateralWriters>,
    plot: PlotData,
    row_index: u64,
    series_stride: u64,
    snapshot_stride: u64,
    bar: Option<indicatif::ProgressBar>,
    progress: bool,
    started: Instant,
    duration: f64,
    /// Calls to `progress` so far and the bar position last shown: the clock is read and
    /// the bar redrawn only when that changes, not at every subinterval.
    progress_calls: u64,
    shown: u64,
}

fn write_row(w: &mut impl Write, t: f64, values: &[[f64; 2]]) -> std::io::Result<()> {
    write!(w, "{t}")?;
    for v in values {
        write!(w, ",{},{}", v[0], v[1])?;
    }
    writeln!(w)
}

/// The one-sided constraints' files ([`chain_core::unilateral`]).
struct UnilateralWriters {
    /// `seabed.csv` and `reactions.csv`, with a seabed.
    seabed: Option<(BufWriter<File>, BufWriter<File>)>,
    /// `tensions.csv` and `slack.csv`, with slack links.
    slack: Option<(BufWriter<File>, BufWriter<File>)>,
    events: BufWriter<File>,
    /// The elastic peaks of impacts, with an axial stiffness.
    snap_load: Option<chain_core::snap_load::SnapLoad>,
    bed: f64,
    lengths: Vec<f64>,
    /// Prescribed ends (zero-based nodes) that can rest on the bed.
    ends: Vec<usize>,
    /// Extremes of the touchdown's x and of the lying length over the rows.
    touchdown_x: [f64; 2],
    lying: [f64; 2],
}

impl UnilateralWriters {
    fn row(&mut self, row: &Row) -> std::io::Result<()> {
        let t = row.t;
        if let Some((seabed, reactions)) = &mut self.seabed {
            let n = row.nodes.len() - 1;
            let tol = 1e-9 * self.lengths[0];
            let rests = |k: usize| {
                if k < row.contact.len() && row.contact[k] {
                    return true;
                }
                self.ends.contains(&k) && (row.nodes[k][1] - self.bed).abs() <= tol
            };
            let touchdown = if rests(0) {
                Some((0..=n).take_while(|&k| rests(k)).last().unwrap_or(0))
            } else if rests(n) {
                Some((0..=n).rev().take_while(|&k| rests(k)).last().unwrap_or(n))
            } else {
                None
            };
            let lying: f64 = (0..n)
                .filter(|&l| rests(l) && rests(l + 1))
                .map(|l| self.lengths[l])
                .sum();
            let resting = (0..=n).filter(|&k| rests(k)).count();
            match touchdown {
                Some(k) => {
                    let p = row.nodes[k];
                    writeln!(seabed, "{t},{},{},{},{lying},{resting}", k + 1, p[0], p[1])?;
                    self.touchdown_x[0] = self.touchdown_x[0].min(p[0]);
                    self.touchdown_x[1] = self.touchdown_x[1].max(p[0]);
                }
                None => writeln!(seabed, "{t},,,,{lying},{resting}")?,
            }
            self.lying[0] = self.lying[0].min(lying);
            self.lying[1] = self.lying[1].max(lying);
            write!(reactions, "{t}")?;
            for r in row.reactions {
                write!(reactions, ",{r}")?;
            }
            writeln!(reactions)?;
        }
        if let Some((tensions, slack)) = &mut self.slack {
            write!(tensions, "{t}")?;
            for v in row.tensions {
                write!(tensions, ",{v}")?;
            }
            writeln!(tensions)?;
            let count = row.slack.iter().filter(|&&s| s).count();
            write!(slack, "{t},{count}")?;
            for &s in row.slack {
                write!(slack, ",{}", u8::from(s))?;
            }
            writeln!(slack)?;
        }
        Ok(())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.events.flush()?;
        if let Some((a, b)) = &mut self.seabed {
            a.flush()?;
            b.flush()?;
        }
        if let Some((a, b)) = &mut self.slack {
            a.flush()?;
            b.flush()?;
        }
        Ok(())
    }
}

impl Observer for Writers {
    fn events(&mut self, events: &[chain_core::unilateral::Event]) -> Result<(), String> {
        let Some(u) = &mut self.unilateral else {
            return Ok(());
        };
        for e in events {
            let kind = match e.kind {
                chain_core::unilateral::EventKind::Landing => "landing",
                chain_core::unilateral::EventKind::LiftOff => "lift_off",
                chain_core::unilateral::EventKind::Slack => "slack",
                chain_core::unilateral::EventKind::Snap => "snap",
            };
            let peak = u
                .snap_load
                .as_ref()
                .and_then(|s| s.peak(e))
                .map_or(String::new(), |p| p.to_string());
            writeln!(
                u.events,
                "{},{kind},{},{},{},{},{},{},{},{},{peak}",
                e.t,
                e.index,
                e.impulse,
                e.energy_loss,
                e.end_work,
                e.left_impulse[0],
                e.left_impulse[1],
                e.right_impulse[0],
                e.right_impulse[1]
            )
            .map_err(|e| format!("events.csv: {e}"))?;
        }
        Ok(())
    }

    fn row(&mut self, row: &Row) -> Result<(), String> {
        write_row(&mut self.nodes, row.t, row.nodes).map_err(|e| format!("nodes.csv: {e}"))?;
        write_row(&mut self.forces, row.t, row.forces).map_err(|e| format!("forces.csv: {e}"))?;
        if let Some(u) = &mut self.unilateral {
            u.row(row)
                .map_err(|e| format!("seabed or slack files: {e}"))?;
        }
        if self.row_index.is_multiple_of(self.series_stride) {
            self.plot.record(row);
        }
        if self.row_index.is_multiple_of(self.snapshot_stride) {
            self.plot.snapshot(row);
        }
        self.plot.remember(row);
        self.row_index += 1;
        Ok(())
    }

    fn progress(&mut self, t: f64) {
        if !self.progress {
            return;
        }
        self.progress_calls += 1;
        if self.bar.is_none()
            && self.progress_calls.is_multiple_of(256)
            && self.started.elapsed().as_secs_f64() > 1.0
        {
            let bar = indicatif::ProgressBar::new(1000);
            if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {msg} (eta {eta})")
            {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            let position = (1000.0 * t / self.duration) as u64;
            if position != self.shown {
                self.shown = position;
                bar.set_position(position);
                bar.set_message(format!("t = {t:.3} s"));
            }
        }
    }
}

/// The generated kernels on offer, for error messages.
fn available() -> String {
    let list: Vec<String> = generated::KERNELS
        .iter()
        .map(|(n, m, w, l)| format!("N = {n}, M = {m} (weight {w}, loads {l})"))
        .collect();
    list.join("; ")
}

/// The kernel for `model` with M = `terms`, as `engine` asks: a generated kernel when one
/// matches the model's effect set (and `engine` allows it), else the hand-written kernel
/// of the model's equations (the seed's, or the kernel for effects). Kernels for effects
/// take their chain's constants.
fn choose_kernel(
    model: &chain_core::model::Model,
    engine: Engine,
    terms: usize,
) -> Result<Chosen, CliError> {
    let n = model.chain.links;
    let props = model
        .has_extra_effects()
        .then(|| chain_core::effects::kernel::ChainProps::of(model));
    let found = model
        .effect_set()
        .and_then(|set| generated::kernel_for_set(n, terms, set))
        .and_then(|mut k| match &props {
            Some(p) => k.set_params(&p.params()).ok().map(|_| k),
            None => Some(k),
        });
    match (engine, found) {
        (Engine::Generic, _) | (Engine::Auto, None) => Ok(match props {
            Some(props) => Chosen::Effects(EffectKernel::new(props, terms)),
            None => Chosen::Generic(GenericKernel::new(n, terms)),
        }),
        (Engine::Generated | Engine::Auto, Some(k)) => Ok(Chosen::Generated(k)),
        (Engine::Generated, None) => Err(CliError::NoGeneratedKernel(no_generated_kernel(
            model, terms,
        ))),
    }
}

/// Why no generated kernel serves `model` with M = `terms`, and what to do.
fn no_generated_kernel(model: &chain_core::model::Model, terms: usize) -> String {
    let n = model.chain.links;
    if !model.has_extra_effects() {
        // The seed's set: weight and loads only.
        let names = model.effects().list();
        return format!(
            "no generated kernel for N = {n}, M = {terms}, effects {names}; available: {}; generate one with `cargo xtask gen --links {n} --terms {terms} --effects {names}` and rebuild",
            available()
        );
    }
    let names = model.physics.names().join(", ");
    let hint = match model.effect_set() {
        None if model.physics.slack.is_some() => {
            "slack links (their stretch balances and snaps) are for the generic kernel only"
                .to_string()
        }
        None => "a current given as a profile U(y) is for the generic kernel only".to_string(),
        // The generator's names of the set (`segments` included: every kernel for effects
        // takes each link's constants).
        Some(set) => format!(
            "generate one with `cargo xtask gen --links {n} --terms {terms} --effects {}` and rebuild",
            set.list()
        ),
    };
    format!("no generated kernel for N = {n}, M = {terms} and the effects {names}; {hint}")
}

/// The files of the one-sided constraints, with their headers, when the model has them:
/// `seabed.csv` and `reactions.csv` with a seabed, `tensions.csv` and `slack.csv` with
/// slack links, `events.csv` with either.
fn unilateral_writers(
    out: &Path,
    model: &chain_core::model::Model,
) -> Result<Option<UnilateralWriters>, CliError> {
    if !model.physics.unilateral() {
        return Ok(None);
    }
    let n = model.chain.links;
    let open = |name: &str| open_output(out, name);
    let with_header = |name: &str, header: String| -> Result<BufWriter<File>, CliError> {
        let mut w = open(name)?;
        writeln!(w, "{header}").map_err(write_err(&out.join(name)))?;
        Ok(w)
    };
    let per = |prefix: &str, count: usize| -> String {
        (1..=count).map(|k| format!(",{prefix}{k}")).collect()
    };
    let seabed = match model.physics.seabed {
        Some(_) => Some((
            with_header(
                "seabed.csv",
                "t,touchdown_node,touchdown_x,touchdown_y,lying_length,resting_nodes".into(),
            )?,
            with_header("reactions.csv", format!("t{}", per("R", n + 1)))?,
        )),
        None => None,
    };
    let slack = match model.physics.slack {
        Some(_) => Some((
            with_header("tensions.csv", format!("t{}", per("T", n)))?,
            with_header("slack.csv", format!("t,slack_links{}", per("s", n)))?,
        )),
        None => None,
    };
    let events = with_header(
        "events.csv",
        "t,kind,index,impulse,energy_loss,end_work,left_impulse_h,left_impulse_v,right_impulse_h,right_impulse_v,elastic_peak".into(),
    )?;
    let free = model.physics.free_end;
    Ok(Some(UnilateralWriters {
        seabed,
        slack,
        events,
        snap_load: chain_core::snap_load::SnapLoad::of(model),
        bed: model.physics.seabed.map_or(f64::NAN, |b| b.height),
        lengths: chain_core::model::LinkTable::of(model).length,
        ends: [
            (0, chain_core::model::Side::Left),
            (n, chain_core::model::Side::Right),
        ]
        .into_iter()
        .filter(|(_, side)| free != Some(*side))
        .map(|(k, _)| k)
        .collect(),
        touchdown_x: [f64::INFINITY, f64::NEG_INFINITY],
        lying: [f64::INFINITY, f64::NEG_INFINITY],
    }))
}

/// A buffered writer on the file `name` in `out`, created or truncated.
fn open_output(out: &Path, name: &str) -> Result<BufWriter<File>, CliError> {
    let p = out.join(name);
    File::create(&p)
        .map(BufWriter::new)
        .map_err(|source| CliError::Write {
            path: p.display().to_string(),
            source,
        })
}

/// Runs a scene and writes every output; returns how the run ended. Errors before the run
/// (scene, output directory) are `Err`; a run that fails part-way is `Ok` with
/// `completed == false`, and everything written up to the failure is kept.
pub fn run(args: &RunArgs) -> Result<Outcome, CliError> {
    let started = Instant::now();
    let scene = load_scene(&args.scene)?;
    run_scene(&scene, &args.scene.display().to_string(), args, started)
}

/// [`run`] of a scene already read (from a file named `scene_file`, as `summary.json` and
/// errors name it; `args.scene` is not read), the clock started at `started`: what the
/// Python package runs, so that its numbers are the command's.
pub fn run_scene(
    scene: &Scene,
    scene_file: &str,
    args: &RunArgs,
    started: Instant,
) -> Result<Outcome, CliError> {
    let mut output = scene.output;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::Duration(format!(
                "must be a positive number of seconds, got {d}"
            )));
        }
        chain_core::scene::check_rows(d, output.interval).map_err(CliError::Duration)?;
        output.duration = d;
    }
    let init = initial_state(&scene.model, &scene.initial).map_err(|source| CliError::Scene {
        path: scene_file.to_string(),
        source,
    })?;
    let model = &scene.model;
    let n = model.chain.links;

    let chosen = choose_kernel(model, args.engine, scene.solver.terms)?;

    std::fs::create_dir_all(&args.out).map_err(write_err(&args.out))?;
    let open = |name: &str| open_output(&args.out, name);
    let mut nodes_csv = open("nodes.csv")?;
    let mut forces_csv = open("forces.csv")?;
    let mut header_nodes = String::from("t");
    let mut header_forces = String::from("t");
    for k in 1..=n + 1 {
        header_nodes.push_str(&format!(",x{k},y{k}"));
        header_forces.push_str(&format!(",H{k},V{k}"));
    }
    let nodes_path = args.out.join("nodes.csv");
    let forces_path = args.out.join("forces.csv");
    writeln!(nodes_csv, "{header_nodes}").map_err(write_err(&nodes_path))?;
    writeln!(forces_csv, "{header_forces}").map_err(write_err(&forces_path))?;

    let unilateral = unilateral_writers(&args.out, model)?;

    let opts = RunOptions {
        duration: output.duration,
        interval: output.interval,
    };
    let rows = opts.rows();
    let mut summary = json!({
        "status": "running",
        "completed": false,
        "scene_file": scene_file,
        "scene": scene.file,
        "model": {
            "links": n,
            "length_m": model.chain.length,
            "link_length_m": model.chain.link_length(),
            "mass_per_length_kg_m": model.chain.mass_per_length,
            "weight_per_length_n_m": model.chain.weight_per_length(),
            "gravity_m_s2": model.chain.gravity,
            "axial_stiffness_n": model.axial_stiffness,
            "effects": {
                "self_weight": model.effects().weight,
                "distributed_loads": model.effects().loads,
                "others": model.physics.names(),
                "free_end": model.physics.free_end,
            },
        },
        "solver": solver_json(scene, match &chosen { Chosen::Generic(k) => k.engine().to_string(), Chosen::Generated(k) => k.engine().to_string(), Chosen::Effects(k) => k.engine().to_string() }),
        "output": { "duration_s": output.duration, "interval_s": output.interval, "rows_planned": rows, "plot_node": output.node + 1 },
        "initial": initial_json(scene, &init),
    });
    let summary_path = args.out.join("summary.json");
    write_summary(&summary_path, &summary)?;

    let mut writers = Writers {
        nodes: nodes_csv,
        forces: forces_csv,
        unilateral,
        // At most 4000 plot samples and 41 snapshots, reserved up front: the memory of a
        // run does not depend on its duration.
        plot: PlotData::with_capacity(
            &init.state.nodes,
            output.node,
            rows.div_ceil(rows.div_ceil(4000).max(1)) as usize + 1,
            rows.div_ceil(rows.div_ceil(40).max(1)) as usize + 1,
        ),
        row_index: 0,
        series_stride: rows.div_ceil(4000).max(1),
        snapshot_stride: rows.div_ceil(40).max(1),
        bar: None,
        progress_calls: 0,
        shown: u64::MAX,
        progress: args.progress && std::io::stderr().is_terminal(),
        started,
        duration: output.duration,
    };
    let report = match chosen {
        Chosen::Generic(k) => chain_core::run::run(
            model,
            &mut Stepper::with_settings(model, k, &init.state, &scene.solver),
            opts,
            &mut writers,
        ),
        Chosen::Effects(k) => chain_core::run::run(
            model,
            &mut Stepper::with_settings(model, k, &init.state, &scene.solver),
            opts,
            &mut writers,
        ),
        // By the kernel's own type, so the stepper is compiled for its fixed sizes.
        Chosen::Generated(k) => k.with(RunWith {
            model,
            state: &init.state,
            solver: &scene.solver,
            opts,
            observer: &mut writers,
        }),
    };
    if let Some(bar) = writers.bar.take() {
        bar.finish_and_clear();
    }
    let mut error = report.error.clone();
    for (w, p) in [
        (&mut writers.nodes, &nodes_path),
        (&mut writers.forces, &forces_path),
    ] {
        if let Err(e) = w.flush() {
            error.get_or_insert(format!("{}: {e}", p.display()));
        }
    }
    if let Some(u) = &mut writers.unilateral
        && let Err(e) = u.flush()
    {
        error.get_or_insert(format!("seabed, slack or events files: {e}"));
    }
    writers.plot.finish();
    if let Err(e) = plots::draw_all(&writers.plot, &args.out) {
        error.get_or_insert(format!("plots: {e}"));
    }
    record_outcome(&mut summary, scene, &report, &writers, &error, started);
    if args.report
        && let Err(e) = report::write_with(&args.out, &summary)
    {
        error.get_or_insert(format!("report.html: {e}"));
        record_outcome(&mut summary, scene, &report, &writers, &error, started);
    }
    let completed = error.is_none();
    write_summary(&summary_path, &summary)?;
    Ok(Outcome {
        completed,
        error,
        report,
        summary,
    })
}

/// The run's outcome into `summary`: the status and error, the counts and times, the
/// extremes, the warnings, the steps, the projection's corrections, the conditioning and,
/// with one-sided constraints, the events with the slack intervals and the touchdown's
/// range.
fn record_outcome(
    summary: &mut serde_json::Value,
    scene: &Scene,
    report: &chain_core::run::Report,
    writers: &Writers,
    error: &Option<String>,
    started: Instant,
) {
    let completed = error.is_none();
    let s = summary.as_object_mut().expect("summary is an object");
    s.insert(
        "status".into(),
        json!(if completed { "completed" } else { "failed" }),
    );
    s.insert("completed".into(), json!(completed));
    s.insert("error".into(), json!(error));
    s.insert("failed_at_s".into(), json!(report.failed_at));
    s.insert("subintervals".into(), json!(report.subintervals));
    s.insert("output_rows".into(), json!(report.output_rows));
    s.insert(
        "last_output_t_s".into(),
        json!(if report.last_output_t.is_nan() {
            None
        } else {
            Some(report.last_output_t)
        }),
    );
    s.insert("solve_wall_time_s".into(), json!(report.solve_wall_time_s));
    s.insert(
        "run_wall_time_s".into(),
        json!(started.elapsed().as_secs_f64()),
    );
    s.insert(
        "max_link_length_error_m".into(),
        json!(report.max_link_length_error),
    );
    s.insert("end_forces_n".into(), json!(report.end_forces));
    s.insert("compression".into(), json!(report.compression));
    s.insert("warnings".into(), json!(report.warnings));
    let st = report.steps;
    s.insert(
        "steps".into(),
        json!({
            "accepted": st.accepted,
            "rejected": st.rejected,
            "min_step_s": if st.accepted > 0 { Some(st.min_step) } else { None },
            "max_step_s": if st.accepted > 0 { Some(st.max_step) } else { None },
            "terms": scene.solver.terms,
            "drag_crossings": st.drag_crossings,
            "event_cuts": st.event_cuts,
            "drag_resolves": st.drag_resolves,
        }),
    );
    s.insert(
        "projection".into(),
        json!({
            "enabled": scene.solver.projection,
            "max_position_correction_m": report.projection.map(|p| p[0]),
            "max_velocity_correction_m_s": report.projection.map(|p| p[1]),
        }),
    );
    let c = report.conditioning;
    s.insert(
        "conditioning".into(),
        json!({
            "max_pivot_ratio": c.max_pivot_ratio,
            "t_of_max_s": if c.t_of_max.is_finite() { Some(c.t_of_max) } else { None },
            "threshold": c.threshold,
            "first_above_threshold_s": c.first_above,
        }),
    );
    if let Some(ev) = &report.events {
        let mut value = json!(ev);
        // Slack intervals per link: from its going slack to its next snap (or the end).
        let mut open_since: std::collections::BTreeMap<usize, f64> = Default::default();
        let mut intervals = Vec::new();
        for e in &ev.events {
            use chain_core::unilateral::EventKind;
            match e.kind {
                EventKind::Slack => {
                    open_since.entry(e.index).or_insert(e.t);
                }
                EventKind::Snap => {
                    if let Some(from) = open_since.remove(&e.index) {
                        intervals.push(json!({"link": e.index, "from_s": from, "to_s": e.t}));
                    }
                }
                _ => {}
            }
        }
        for (link, from) in open_since {
            intervals.push(json!({"link": link, "from_s": from, "to_s": null}));
        }
        let v = value.as_object_mut().expect("an object");
        v.insert("slack_intervals".into(), json!(intervals));
        if let Some(u) = &writers.unilateral
            && u.seabed.is_some()
            && u.lying[0].is_finite()
        {
            v.insert(
                "touchdown_x_m".into(),
                json!({"min": u.touchdown_x[0], "max": u.touchdown_x[1]}),
            );
            v.insert(
                "lying_length_m".into(),
                json!({"min": u.lying[0], "max": u.lying[1]}),
            );
        }
        s.insert("contact_events".into(), value);
    }
}

/// The solver settings as run: the keys of fixed stepping (`engine`, `terms`, `step_s`)
/// first, then `stepping` and, for tolerance-driven steps, `tolerance` and `max_step_s`
/// (null: no cap); `step_s` is null when T is chosen per subinterval.
fn solver_json(scene: &Scene, engine: String) -> serde_json::Value {
    match scene.solver.stepping {
        Stepping::Fixed { step } => json!({
            "engine": engine,
            "terms": scene.solver.terms,
            "step_s": step,
            "stepping": "fixed",
        }),
        Stepping::Adaptive {
            tolerance,
            max_step,
        } => json!({
            "engine": engine,
            "terms": scene.solver.terms,
            "step_s": null,
            "stepping": "tolerance",
            "tolerance": tolerance,
            "max_step_s": if max_step.is_finite() { Some(max_step) } else { None },
        }),
    }
}

fn initial_json(scene: &Scene, init: &chain_core::initial::Initial) -> serde_json::Value {
    let shape = match scene.initial {
        InitialSpec::Catenary => "catenary",
        InitialSpec::Explicit { .. } => "explicit",
    };
    let mut v =
        json!({ "shape": shape, "nodes": init.state.nodes, "velocities": init.state.velocities });
    if let Some(c) = &init.catenary {
        let n = c.pin_forces.len() - 1;
        v["static_pin_forces_n"] = json!({ "H": c.pin_forces[0][0], "V1": c.pin_forces[0][1], "V_last": c.pin_forces[n][1] });
        v["catenary_iterations"] = json!(c.iterations);
    }
    v
}

fn write_summary(path: &Path, summary: &serde_json::Value) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(summary).expect("json values serialise");
    std::fs::write(path, text + "\n").map_err(write_err(path))
}
