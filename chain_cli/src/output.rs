//! The command's writers: the CSV files streamed as the run goes, the one-sided
//! constraints' files, `summary.json` and the reading back of what was written.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use chain_core::run::{Observer, Report, Row, RunOptions};
use chain_core::scene::{OutputSettings, SolverSettings};

use crate::error::{CliError, write_err};
use crate::plots::{self, PlotData};
use crate::plots_space::{self, SpacePlots};
use crate::summary::{ContactEvents, Range, RunOutcome, Summary};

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

/// Streams rows to `nodes.csv` and `forces.csv` and keeps a bounded sample for the plots,
/// of a run in the plane ([`Observer`]) or in space ([`Observer<3>`]).
pub(crate) struct Writers {
    nodes: BufWriter<File>,
    forces: BufWriter<File>,
    unilateral: Option<UnilateralWriters>,
    plot: Plots,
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

/// The figures' samples: the plane's, or those of a run in space.
enum Plots {
    Plane(PlotData),
    Space(Box<SpacePlots>),
}

/// Most rows sampled for the plots' curves (every k-th row).
const PLOT_SAMPLES: u64 = 4000;
/// Most snapshots of the chain, less one (every k-th row, the first included).
const SNAPSHOTS: u64 = 40;

impl Writers {
    /// The writers of a run of `model` into `out`: nodes.csv and forces.csv with their
    /// headers, the one-sided constraints' files when the model has them, and the plots'
    /// samples of the rows of `output` from the nodes `start`. At most [`PLOT_SAMPLES`]
    /// samples and [`SNAPSHOTS`] + 1 snapshots, reserved up front: the memory of a run does
    /// not depend on its duration. A progress bar when `progress` and the run is long.
    pub(crate) fn open(
        out: &Path,
        model: &chain_core::model::Model,
        output: &OutputSettings,
        start: &[[f64; 2]],
        progress: bool,
        started: Instant,
    ) -> Result<Self, CliError> {
        let n = model.chain.links;
        let nodes = row_file(out, "nodes.csv", &["x", "y"], n)?;
        let forces = row_file(out, "forces.csv", &["H", "V"], n)?;
        let unilateral = unilateral_writers(out, model)?;
        let (series, snapshots) = Self::samples(output);
        let plot = Plots::Plane(PlotData::with_capacity(
            start,
            output.node,
            series,
            snapshots,
        ));
        Ok(Self::with_files(
            [nodes, forces],
            unilateral,
            plot,
            output,
            progress,
            started,
        ))
    }

    /// [`Writers::open`] for a run in space from the nodes `start`: nodes.csv with x, y, z
    /// of each node, forces.csv with Fx, Fy, Fz, and the figures in space.
    pub(crate) fn open_in_space(
        out: &Path,
        model: &chain_core::model::Model,
        output: &OutputSettings,
        start: &[[f64; 3]],
        progress: bool,
        started: Instant,
    ) -> Result<Self, CliError> {
        let n = model.chain.links;
        let nodes = row_file(out, "nodes.csv", &["x", "y", "z"], n)?;
        let forces = row_file(out, "forces.csv", &["Fx", "Fy", "Fz"], n)?;
        let (series, snapshots) = Self::samples(output);
        let plot = Plots::Space(Box::new(SpacePlots::with_capacity(
            start,
            output.node,
            series,
            snapshots,
        )));
        Ok(Self::with_files(
            [nodes, forces],
            None,
            plot,
            output,
            progress,
            started,
        ))
    }

    /// The number of curve samples and of snapshots of the rows of `output`.
    fn samples(output: &OutputSettings) -> (usize, usize) {
        let rows = Self::rows(output);
        let (series_stride, snapshot_stride) = Self::strides(rows);
        (
            rows.div_ceil(series_stride) as usize + 1,
            rows.div_ceil(snapshot_stride) as usize + 1,
        )
    }

    fn rows(output: &OutputSettings) -> u64 {
        RunOptions {
            duration: output.duration,
            interval: output.interval,
        }
        .rows()
    }

    /// Every how many rows a curve sample and a snapshot are taken.
    fn strides(rows: u64) -> (u64, u64) {
        (
            rows.div_ceil(PLOT_SAMPLES).max(1),
            rows.div_ceil(SNAPSHOTS).max(1),
        )
    }

    fn with_files(
        [nodes, forces]: [BufWriter<File>; 2],
        unilateral: Option<UnilateralWriters>,
        plot: Plots,
        output: &OutputSettings,
        progress: bool,
        started: Instant,
    ) -> Self {
        let (series_stride, snapshot_stride) = Self::strides(Self::rows(output));
        Self {
            nodes,
            forces,
            unilateral,
            plot,
            row_index: 0,
            series_stride,
            snapshot_stride,
            bar: None,
            progress_calls: 0,
            shown: u64::MAX,
            progress,
            started,
            duration: output.duration,
        }
    }

    /// Ends the run's files: the progress bar cleared, every file flushed, the plots drawn
    /// into `out`; the first failure goes into `error` unless it holds one already.
    pub(crate) fn finish(&mut self, out: &Path, error: &mut Option<String>) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        for (w, name) in [
            (&mut self.nodes, "nodes.csv"),
            (&mut self.forces, "forces.csv"),
        ] {
            if let Err(e) = w.flush() {
                error.get_or_insert(format!("{}: {e}", out.join(name).display()));
            }
        }
        if let Some(u) = &mut self.unilateral
            && let Err(e) = u.flush()
        {
            error.get_or_insert(format!("seabed, slack or events files: {e}"));
        }
        let drawn = match &mut self.plot {
            Plots::Plane(p) => {
                p.finish();
                plots::draw_all(p, out)
            }
            Plots::Space(p) => {
                p.finish();
                plots_space::draw_all(p, out)
            }
        };
        if let Err(e) = drawn {
            error.get_or_insert(format!("plots: {e}"));
        }
    }

    /// How the run that `report` tells of ended, for summary.json: run with `solver`,
    /// failed with `error` if any, started at `started`; with a seabed, the touchdown's x
    /// and the lying length these writers saw.
    pub(crate) fn outcome(
        &self,
        report: &Report,
        solver: &SolverSettings,
        error: &Option<String>,
        started: Instant,
    ) -> RunOutcome {
        let seabed = self.unilateral.as_ref().and_then(|u| {
            (u.seabed.is_some() && u.lying[0].is_finite()).then_some([
                Range {
                    min: u.touchdown_x[0],
                    max: u.touchdown_x[1],
                },
                Range {
                    min: u.lying[0],
                    max: u.lying[1],
                },
            ])
        });
        RunOutcome::of(
            report,
            solver,
            error.clone(),
            started.elapsed().as_secs_f64(),
            report
                .events
                .as_ref()
                .map(|ev| ContactEvents::of(ev, seabed)),
        )
    }

    /// [`Writers::outcome`] of a run in space (no one-sided constraints).
    pub(crate) fn outcome_in_space(
        &self,
        report: &Report<3>,
        solver: &SolverSettings,
        error: &Option<String>,
        started: Instant,
    ) -> RunOutcome {
        RunOutcome::of(
            report,
            solver,
            error.clone(),
            started.elapsed().as_secs_f64(),
            None,
        )
    }
}

/// The file `name` of a row per output time in `out`, for a chain of `n` links, with its
/// header: `t` and each node's columns `{c}k` for each of `columns` (`x, y` or `H, V` in
/// the plane; `x, y, z` or `Fx, Fy, Fz` in space).
fn row_file(
    out: &Path,
    name: &str,
    columns: &[&str],
    n: usize,
) -> Result<BufWriter<File>, CliError> {
    let mut w = open_output(out, name)?;
    let mut header = String::from("t");
    for k in 1..=n + 1 {
        for c in columns {
            header.push_str(&format!(",{c}{k}"));
        }
    }
    writeln!(w, "{header}").map_err(write_err(&out.join(name)))?;
    Ok(w)
}

/// One row: `t` and each node's D values. One formatting call per node (not per value):
/// the rows are most of what a run's writers cost.
fn write_row<const D: usize>(
    w: &mut impl Write,
    t: f64,
    values: &[[f64; D]],
) -> std::io::Result<()> {
    write!(w, "{t}")?;
    for v in values {
        match v.as_slice() {
            [x, y] => write!(w, ",{x},{y}")?,
            [x, y, z] => write!(w, ",{x},{y},{z}")?,
            other => {
                for c in other {
                    write!(w, ",{c}")?;
                }
            }
        }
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
        self.write_files(row)?;
        if let Some(u) = &mut self.unilateral {
            u.row(row)
                .map_err(|e| format!("seabed or slack files: {e}"))?;
        }
        let (record, snapshot) = self.samples_due();
        if let Plots::Plane(p) = &mut self.plot {
            if record {
                p.record(row);
            }
            if snapshot {
                p.snapshot(row);
            }
            p.remember(row);
        }
        self.row_index += 1;
        Ok(())
    }

    fn progress(&mut self, t: f64) {
        self.show_progress(t);
    }
}

impl Observer<3> for Writers {
    fn row(&mut self, row: &Row<'_, 3>) -> Result<(), String> {
        self.write_files(row)?;
        let (record, snapshot) = self.samples_due();
        if let Plots::Space(p) = &mut self.plot {
            if record {
                p.record(row);
            }
            if snapshot {
                p.snapshot(row);
            }
            p.remember(row);
        }
        self.row_index += 1;
        Ok(())
    }

    fn progress(&mut self, t: f64) {
        self.show_progress(t);
    }
}

impl Writers {
    /// The row's line in nodes.csv and in forces.csv.
    fn write_files<const D: usize>(&mut self, row: &Row<'_, D>) -> Result<(), String> {
        write_row(&mut self.nodes, row.t, row.nodes).map_err(|e| format!("nodes.csv: {e}"))?;
        write_row(&mut self.forces, row.t, row.forces).map_err(|e| format!("forces.csv: {e}"))
    }

    /// Whether this row is sampled for the curves, and for the snapshots.
    fn samples_due(&self) -> (bool, bool) {
        (
            self.row_index.is_multiple_of(self.series_stride),
            self.row_index.is_multiple_of(self.snapshot_stride),
        )
    }

    /// The progress bar at time `t`, when asked for and the run is long.
    fn show_progress(&mut self, t: f64) {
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

/// Writes `summary.json` at `path`.
pub(crate) fn write_summary(path: &Path, summary: &Summary) -> Result<(), CliError> {
    std::fs::write(path, summary.to_json()).map_err(write_err(path))
}
