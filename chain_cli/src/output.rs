//! The command's writers: the CSV files streamed as the run goes, the one-sided
//! constraints' files, `summary.json` and the reading back of what was written.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use chain_core::run::{Observer, Row};
use chain_core::scene::{InitialSpec, Scene};
use chain_core::stepper::Stepping;
use serde_json::json;

use crate::error::{CliError, write_err};
use crate::plots::PlotData;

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

/// Streams rows to `nodes.csv` and `forces.csv` and keeps a bounded sample for the plots.
pub(crate) struct Writers {
    pub(crate) nodes: BufWriter<File>,
    pub(crate) forces: BufWriter<File>,
    pub(crate) unilateral: Option<UnilateralWriters>,
    pub(crate) plot: PlotData,
    pub(crate) row_index: u64,
    pub(crate) series_stride: u64,
    pub(crate) snapshot_stride: u64,
    pub(crate) bar: Option<indicatif::ProgressBar>,
    pub(crate) progress: bool,
    pub(crate) started: Instant,
    pub(crate) duration: f64,
    /// Calls to `progress` so far and the bar position last shown: the clock is read and
    /// the bar redrawn only when that changes, not at every subinterval.
    pub(crate) progress_calls: u64,
    pub(crate) shown: u64,
}

pub(crate) fn write_row(w: &mut impl Write, t: f64, values: &[[f64; 2]]) -> std::io::Result<()> {
    write!(w, "{t}")?;
    for v in values {
        write!(w, ",{},{}", v[0], v[1])?;
    }
    writeln!(w)
}

/// The one-sided constraints' files ([`chain_core::unilateral`]).
pub(crate) struct UnilateralWriters {
    /// `seabed.csv` and `reactions.csv`, with a seabed.
    pub(crate) seabed: Option<(BufWriter<File>, BufWriter<File>)>,
    /// `tensions.csv` and `slack.csv`, with slack links.
    pub(crate) slack: Option<(BufWriter<File>, BufWriter<File>)>,
    pub(crate) events: BufWriter<File>,
    /// The elastic peaks of impacts, with an axial stiffness.
    pub(crate) snap_load: Option<chain_core::snap_load::SnapLoad>,
    pub(crate) bed: f64,
    pub(crate) lengths: Vec<f64>,
    /// Prescribed ends (zero-based nodes) that can rest on the bed.
    pub(crate) ends: Vec<usize>,
    /// Extremes of the touchdown's x and of the lying length over the rows.
    pub(crate) touchdown_x: [f64; 2],
    pub(crate) lying: [f64; 2],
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

    pub(crate) fn flush(&mut self) -> std::io::Result<()> {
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

/// The files of the one-sided constraints, with their headers, when the model has them:
/// `seabed.csv` and `reactions.csv` with a seabed, `tensions.csv` and `slack.csv` with
/// slack links, `events.csv` with either.
pub(crate) fn unilateral_writers(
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
pub(crate) fn open_output(out: &Path, name: &str) -> Result<BufWriter<File>, CliError> {
    let p = out.join(name);
    File::create(&p)
        .map(BufWriter::new)
        .map_err(|source| CliError::Write {
            path: p.display().to_string(),
            source,
        })
}

/// The run's outcome into `summary`: the status and error, the counts and times, the
/// extremes, the warnings, the steps, the projection's corrections, the conditioning and,
/// with one-sided constraints, the events with the slack intervals and the touchdown's
/// range.
pub(crate) fn record_outcome(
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
pub(crate) fn solver_json(scene: &Scene, engine: String) -> serde_json::Value {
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

pub(crate) fn initial_json(
    scene: &Scene,
    init: &chain_core::initial::Initial,
) -> serde_json::Value {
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

pub(crate) fn write_summary(path: &Path, summary: &serde_json::Value) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(summary).expect("json values serialise");
    std::fs::write(path, text + "\n").map_err(write_err(path))
}
