//! `cargo xtask accuracy SCENE --out DIR`: what accuracy costs in time, for one scene.
//!
//! Runs the scene over a grid of settings, each timed (median of repeats, at least 0.05 s
//! of them, of the whole `chain_core::run::run`: stepping, dense output and statistics, no
//! file output; the rows compared come from one more, untimed run) and compared with a
//! reference run:
//!
//! * fixed steps: M in {2, 3, 5, 8, 12, 16}, T = 0.4 s / 2^k from the largest step that
//!   completes down to the round-off floor (until the error stops falling or reaches
//!   1e-13, or one run takes longer than `--max-run-seconds`);
//! * tolerance-driven steps: tolerances 1e-3 ... 1e-13 with M from the tolerance, and with
//!   the M of every generated kernel for the scene's N;
//! * the generic kernel everywhere, and the generated one where (N, M, effects) match;
//! * the independent Runge-Kutta integrator of the tests (`chain_tests::reference`) at
//!   steps h = 0.02 s / 2^k, for a conventional method on the same scene.
//!
//! The reference is the series solver at tolerance 1e-14 (M = 18), itself compared with the
//! Runge-Kutta integrator at its finest step (reported). Errors: the largest end-force
//! difference over the output rows relative to the largest end force, and the largest node
//! position difference (m).
//!
//! Writes `DIR/runs.csv`, `DIR/work_precision.svg` and `DIR/summary.md`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use chain_core::expr::Expr;
use chain_core::initial::{Initial, end_kinematics, initial_state};
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::model::{EndMotion, Model};
use chain_core::run::{Observer, Row, RunOptions, run};
use chain_core::scene::{Scene, SolverSettings, parse_scene, terms_for_tolerance};
use chain_core::stepper::{Stepper, Stepping};
use chain_tests::reference::{EndKinematics, ReferenceChain};
use plotters::prelude::*;

/// Options of the report.
pub struct Options {
    pub scene: PathBuf,
    pub out: PathBuf,
    pub repeats: usize,
    pub duration: Option<f64>,
    pub max_run_seconds: f64,
}

/// The rows of a run, kept in memory (preallocated by the first run).
#[derive(Default)]
struct Keep {
    t: Vec<f64>,
    nodes: Vec<Vec<[f64; 2]>>,
    forces: Vec<Vec<[f64; 2]>>,
}

impl Observer for Keep {
    fn row(&mut self, row: &Row) -> Result<(), String> {
        self.t.push(row.t);
        self.nodes.push(row.nodes.to_vec());
        self.forces.push(row.forces.to_vec());
        Ok(())
    }
}

/// Discards rows: the timed repeats.
struct Discard;
impl Observer for Discard {
    fn row(&mut self, _: &Row) -> Result<(), String> {
        Ok(())
    }
}

/// One timed run of the grid.
#[derive(Clone, Debug)]
struct Entry {
    method: &'static str,
    kernel: String,
    terms: usize,
    step: f64,
    tolerance: f64,
    steps: u64,
    rejected: u64,
    wall: f64,
    force_err: f64,
    pos_err: f64,
    completed: bool,
}

impl Entry {
    fn label(&self) -> String {
        match self.method {
            "fixed" => format!("{} M = {}, T = {} s", self.kernel, self.terms, self.step),
            "tolerance" => format!(
                "{} M = {}, tolerance {:e}",
                self.kernel, self.terms, self.tolerance
            ),
            _ => format!("Runge-Kutta 4, h = {} s", self.step),
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Largest end-force difference relative to `scale`, and largest position difference.
fn errors(a: &Keep, reference: &Keep, scale: f64) -> (f64, f64) {
    let mut force: f64 = 0.0;
    let mut pos: f64 = 0.0;
    for i in 0..reference.t.len().min(a.t.len()) {
        let n = a.forces[i].len() - 1;
        for k in [0, n] {
            for c in 0..2 {
                force = force.max((a.forces[i][k][c] - reference.forces[i][k][c]).abs());
            }
        }
        for (p, q) in a.nodes[i].iter().zip(&reference.nodes[i]) {
            pos = pos.max((p[0] - q[0]).abs()).max((p[1] - q[1]).abs());
        }
    }
    if a.t.len() < reference.t.len() {
        return (f64::INFINITY, f64::INFINITY);
    }
    (force / scale, pos)
}

struct Context<'a> {
    scene: &'a Scene,
    init: &'a Initial,
    opts: RunOptions,
    repeats: usize,
}

/// [`Context::series`] with a generated kernel by its own type (so that the stepper is
/// compiled for its fixed sizes, as `chain run` does).
struct SeriesWith<'a, 'b> {
    cx: &'a Context<'b>,
    stepping: Stepping,
}

impl generated::WithKernel for SeriesWith<'_, '_> {
    type Output = (Keep, Entry);
    fn call<K: Kernel + Clone>(self, kernel: K) -> Self::Output {
        self.cx.series(kernel, self.stepping)
    }
}

/// Least total time of the timed repeats of one setting (s).
const MIN_TIMED: f64 = 0.05;

impl Context<'_> {
    /// Runs once keeping rows (untimed), then for the timing `repeats` more times, or as
    /// many more as fill `MIN_TIMED` seconds (at most 10 000): sub-millisecond runs timed
    /// five times are at the mercy of a single interruption.
    fn series<K: Kernel + Clone>(&self, kernel: K, stepping: Stepping) -> (Keep, Entry) {
        let model = &self.scene.model;
        let settings = SolverSettings {
            stepping,
            ..self.scene.solver
        };
        let timed = |observer: &mut dyn Observer| {
            let started = Instant::now();
            let mut stepper =
                Stepper::with_settings(model, kernel.clone(), &self.init.state, &settings);
            let report = run(model, &mut stepper, self.opts, observer);
            (report, started.elapsed().as_secs_f64())
        };
        let mut keep = Keep::default();
        let (report, first) = timed(&mut keep);
        let mut times = Vec::new();
        if report.completed {
            let mut total = 0.0;
            while times.len() < self.repeats || (total < MIN_TIMED && times.len() < 10_000) {
                let t = timed(&mut Discard).1;
                total += t;
                times.push(t);
            }
        } else {
            times.push(first);
        }
        let (method, step, tolerance) = match stepping {
            Stepping::Fixed { step } => ("fixed", step, f64::NAN),
            Stepping::Adaptive { tolerance, .. } => ("tolerance", f64::NAN, tolerance),
        };
        let entry = Entry {
            method,
            kernel: kernel.engine().split(' ').next().unwrap_or("").to_string(),
            terms: kernel.terms(),
            step,
            tolerance,
            steps: report.steps.accepted,
            rejected: report.steps.rejected,
            wall: median(times),
            force_err: f64::NAN,
            pos_err: f64::NAN,
            completed: report.completed,
        };
        (keep, entry)
    }
}

/// End kinematics of a prescribed end, for the reference integrator.
fn kinematics(end: &EndMotion) -> Box<dyn Fn(f64) -> EndKinematics> {
    let end = end.clone();
    Box::new(move |t| {
        let [pos, vel, acc] =
            end_kinematics(&end, t).expect("end expression evaluates (checked by the run)");
        EndKinematics { pos, vel, acc }
    })
}

/// The tests' independent integrator for a scene, when it can represent the scene's loads
/// (uniform on all links).
fn reference_chain(model: &Model) -> Option<ReferenceChain> {
    let n = model.chain.links;
    let mut q: Vec<Expr> = Vec::new();
    let mut p: Vec<Expr> = Vec::new();
    for load in &model.loads {
        if load.links.len() != n {
            return None;
        }
        q.extend(load.q.clone());
        p.extend(load.p.clone());
    }
    let sum = |es: Vec<Expr>| -> Box<dyn Fn(f64) -> f64> {
        Box::new(move |t| {
            es.iter()
                .map(|e| e.eval(&[t]).expect("load evaluates (checked by the run)"))
                .sum()
        })
    };
    let effects = model.effects();
    Some(ReferenceChain {
        links: n,
        length: model.chain.length,
        mass_per_length: model.chain.mass_per_length,
        gravity: if effects.weight {
            model.chain.gravity
        } else {
            0.0
        },
        q: sum(q),
        p: sum(p),
        left: kinematics(&model.left),
        right: kinematics(&model.right),
    })
}

fn rk4(chain: &ReferenceChain, init: &Initial, h: f64, times: &[f64]) -> (Keep, f64) {
    let started = Instant::now();
    let samples = chain.integrate(0.0, &init.state.nodes, &init.state.velocities, h, times);
    let wall = started.elapsed().as_secs_f64();
    let mut keep = Keep::default();
    for s in samples {
        keep.t.push(s.t);
        keep.nodes.push(s.nodes);
        keep.forces.push(s.pin_forces);
    }
    (keep, wall)
}

fn fmt_opt(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        format!("{v}")
    }
}

pub fn report(o: &Options) -> Result<(), String> {
    if cfg!(debug_assertions) {
        return Err(format!(
            "timings need an optimised build: cargo run --release -p xtask -- accuracy {} --out {}",
            o.scene.display(),
            o.out.display()
        ));
    }
    let text =
        std::fs::read_to_string(&o.scene).map_err(|e| format!("{}: {e}", o.scene.display()))?;
    let scene = parse_scene(&text).map_err(|e| format!("{}: {e}", o.scene.display()))?;
    let init = initial_state(&scene.model, &scene.initial)
        .map_err(|e| format!("{}: {e}", o.scene.display()))?;
    std::fs::create_dir_all(&o.out).map_err(|e| format!("{}: {e}", o.out.display()))?;
    let opts = RunOptions {
        duration: o.duration.unwrap_or(scene.output.duration),
        interval: scene.output.interval,
    };
    let cx = Context {
        scene: &scene,
        init: &init,
        opts,
        repeats: o.repeats.max(1),
    };
    let model = &scene.model;
    let n = model.chain.links;
    let effects = model.effects();
    let generated_for = |m: usize| generated::kernel_for(n, m, effects.weight, effects.loads);

    eprintln!("reference: tolerance 1e-14");
    let ref_tol = 1e-14;
    let (reference, ref_entry) = cx.series(
        GenericKernel::new(n, terms_for_tolerance(ref_tol)),
        Stepping::Adaptive {
            tolerance: ref_tol,
            max_step: f64::INFINITY,
        },
    );
    if !ref_entry.completed {
        return Err("the reference run (tolerance 1e-14) did not complete".into());
    }
    let scale = reference
        .forces
        .iter()
        .flat_map(|f| [f[0], f[f.len() - 1]])
        .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));

    let mut entries: Vec<Entry> = Vec::new();
    let push = |keep: &Keep, mut e: Entry, entries: &mut Vec<Entry>| -> f64 {
        if e.completed {
            let (f, p) = errors(keep, &reference, scale);
            e.force_err = f;
            e.pos_err = p;
        }
        eprintln!(
            "{}: {} steps, {:.3e} s, end forces {:.2e}, positions {:.2e} m{}",
            e.label(),
            e.steps,
            e.wall,
            e.force_err,
            e.pos_err,
            if e.completed { "" } else { " (failed)" }
        );
        let f = e.force_err;
        entries.push(e);
        f
    };

    // Fixed steps.
    for m in [2usize, 3, 5, 8, 12, 16] {
        let mut best = f64::INFINITY;
        for k in 0..40 {
            let step = 0.4 / 2f64.powi(k);
            if step < 1e-5 {
                break;
            }
            let (keep, e) = cx.series(GenericKernel::new(n, m), Stepping::Fixed { step });
            let wall = e.wall;
            let done = e.completed;
            let err = push(&keep, e, &mut entries);
            if let Some(g) = generated_for(m)
                && done
            {
                let (keep, e) = g.with(SeriesWith {
                    cx: &cx,
                    stepping: Stepping::Fixed { step },
                });
                push(&keep, e, &mut entries);
            }
            if !done || !err.is_finite() {
                continue;
            }
            let past_floor = err > best && best < 1e-9;
            best = best.min(err);
            if err < 1e-13 || past_floor || wall > o.max_run_seconds {
                break;
            }
        }
    }
    // Tolerance-driven steps.
    let mut kernel_terms: Vec<usize> = generated::KERNELS
        .iter()
        .filter(|k| k.0 == n)
        .map(|k| k.1)
        .collect();
    kernel_terms.dedup();
    for e10 in 3..=13 {
        let tolerance = 10f64.powi(-e10);
        let stepping = Stepping::Adaptive {
            tolerance,
            max_step: f64::INFINITY,
        };
        let default_m = terms_for_tolerance(tolerance);
        let (keep, e) = cx.series(GenericKernel::new(n, default_m), stepping);
        push(&keep, e, &mut entries);
        if let Some(g) = generated_for(default_m) {
            let (keep, e) = g.with(SeriesWith { cx: &cx, stepping });
            push(&keep, e, &mut entries);
        }
        for &m in kernel_terms.iter().filter(|&&m| m != default_m) {
            let (keep, e) = cx.series(GenericKernel::new(n, m), stepping);
            let slow = e.wall > o.max_run_seconds;
            push(&keep, e, &mut entries);
            if let Some(g) = generated_for(m) {
                let (keep, e) = g.with(SeriesWith { cx: &cx, stepping });
                push(&keep, e, &mut entries);
            }
            if slow {
                break;
            }
        }
    }
    // The independent Runge-Kutta integrator.
    let mut rk_note = String::from("not run (the scene's loads act on some links only)");
    if let Some(chain) = reference_chain(model) {
        let times = &reference.t;
        let mut finest = None;
        for k in 0..8 {
            let h = 0.02 / 2f64.powi(k);
            let (keep, wall) = rk4(&chain, &init, h, times);
            let (f, p) = errors(&keep, &reference, scale);
            let e = Entry {
                method: "rk4",
                kernel: "reference".into(),
                terms: 4,
                step: h,
                tolerance: f64::NAN,
                steps: (opts.duration / h).ceil() as u64,
                rejected: 0,
                wall,
                force_err: f,
                pos_err: p,
                completed: f.is_finite(),
            };
            eprintln!(
                "{}: {wall:.3e} s, end forces {f:.2e}, positions {p:.2e} m",
                e.label()
            );
            entries.push(e);
            finest = Some((h, f, p));
            if wall > 4.0 * o.max_run_seconds {
                break;
            }
        }
        if let Some((h, f, p)) = finest {
            rk_note = format!(
                "the reference agrees with the Runge-Kutta integrator at h = {h} s to {f:.1e} in end forces and {p:.1e} m in positions"
            );
        }
    }

    write_csv(&o.out.join("runs.csv"), &entries)?;
    plot(&o.out.join("work_precision.svg"), &entries, &o.scene)
        .map_err(|e| format!("work_precision.svg: {e}"))?;
    let md = summary(
        &o.scene, &scene, &entries, &ref_entry, &rk_note, opts, cx.repeats,
    );
    std::fs::write(o.out.join("summary.md"), &md)
        .map_err(|e| format!("{}: {e}", o.out.join("summary.md").display()))?;
    println!("{md}");
    Ok(())
}

fn write_csv(path: &Path, entries: &[Entry]) -> Result<(), String> {
    let mut s = String::from(
        "method,kernel,terms,step_s,tolerance,steps,rejected,wall_s,end_force_error,position_error_m,completed\n",
    );
    for e in entries {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            e.method,
            e.kernel,
            e.terms,
            fmt_opt(e.step),
            fmt_opt(e.tolerance),
            e.steps,
            e.rejected,
            e.wall,
            e.force_err,
            e.pos_err,
            e.completed
        );
    }
    std::fs::write(path, s).map_err(|e| format!("{}: {e}", path.display()))
}

/// Error floor drawn for errors at or below it (log axes cannot show 0).
const FLOOR: f64 = 1e-15;

fn plot(path: &Path, entries: &[Entry], scene: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let ok: Vec<&Entry> = entries
        .iter()
        .filter(|e| e.completed && e.force_err.is_finite())
        .collect();
    let (mut t0, mut t1) = (f64::INFINITY, 0.0f64);
    let (mut e0, mut e1) = (f64::INFINITY, 0.0f64);
    for e in &ok {
        t0 = t0.min(e.wall);
        t1 = t1.max(e.wall);
        e0 = e0.min(e.force_err.max(FLOOR));
        e1 = e1.max(e.force_err);
    }
    if ok.is_empty() {
        (t0, t1, e0, e1) = (1e-4, 1.0, FLOOR, 1.0);
    }
    let e1 = e1.min(10.0).max(e0 * 10.0);
    let root = SVGBackend::new(path, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let name = scene
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or("scene");
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Work-precision, {name}: end-force error against wall time"),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (t0 / 1.5..t1 * 1.5).log_scale(),
            (e0 / 3.0..e1 * 3.0).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("wall time of the run (s, median)")
        .y_desc("largest end-force error / largest end force")
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut add = |name: String, e: &Entry| {
        let pt = (e.wall, e.force_err.max(FLOOR));
        match curves.iter_mut().find(|c| c.0 == name) {
            Some(c) => c.1.push(pt),
            None => curves.push((name, vec![pt])),
        }
    };
    for e in &ok {
        let name = match e.method {
            "fixed" => format!("fixed T, M = {} ({})", e.terms, e.kernel),
            "tolerance" => format!("tolerance, M = {} ({})", e.terms, e.kernel),
            _ => "Runge-Kutta 4 (independent integrator)".to_string(),
        };
        // One adaptive curve per kernel and M choice: the default-M runs have M varying.
        let name = if e.method == "tolerance"
            && !entries.iter().any(|o| {
                o.method == "tolerance" && o.terms == e.terms && o.tolerance != e.tolerance
            }) {
            format!("tolerance, M from tolerance ({})", e.kernel)
        } else {
            name
        };
        add(name, e);
    }
    for (i, (name, pts)) in curves.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let mut pts = pts.clone();
        if !name.starts_with("tolerance") {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let dashed = name.contains("generated");
        let style = ShapeStyle {
            color,
            filled: true,
            stroke_width: if dashed { 1 } else { 2 },
        };
        chart
            .draw_series(LineSeries::new(pts.clone(), style))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 2, style)))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}

fn summary(
    path: &Path,
    scene: &Scene,
    entries: &[Entry],
    reference: &Entry,
    rk_note: &str,
    opts: RunOptions,
    repeats: usize,
) -> String {
    /// One accuracy level of the table.
    #[derive(serde::Serialize)]
    struct Level {
        level: String,
        series: String,
        series_time: String,
        tolerance: String,
        tolerance_time: String,
        rk: String,
        rk_time: String,
    }
    /// The worst ratio of tolerance-driven steps to the cheapest fixed ones.
    #[derive(serde::Serialize)]
    struct Worst {
        what: &'static str,
        against: &'static str,
        ratio: String,
        run: String,
        run_time: String,
        run_error: String,
        fixed: String,
        fixed_time: String,
        fixed_error: String,
    }
    #[derive(serde::Serialize)]
    struct Summary<'a> {
        scene: String,
        links: usize,
        duration: String,
        interval: String,
        reference_terms: usize,
        reference_steps: u64,
        rk_note: &'a str,
        repeats: usize,
        levels: Vec<Level>,
        worst: Vec<Worst>,
    }
    let ok = |e: &&Entry| e.completed && e.force_err.is_finite();
    let mut levels = Vec::new();
    for level in (2..=12).map(|k| 10f64.powi(-k)) {
        let cheapest = |pred: &dyn Fn(&Entry) -> bool| {
            entries
                .iter()
                .filter(ok)
                .filter(|e| e.force_err <= level && pred(e))
                .min_by(|a, b| a.wall.total_cmp(&b.wall))
        };
        let cell = |e: Option<&Entry>| match e {
            Some(e) => (e.label(), format!("{:.2e}", e.wall)),
            None => ("none in the grid".into(), String::new()),
        };
        let (series, series_time) = cell(cheapest(&|e| e.method != "rk4"));
        let (tolerance, tolerance_time) = cell(cheapest(&|e| e.method == "tolerance"));
        let (rk, rk_time) = cell(cheapest(&|e| e.method == "rk4"));
        levels.push(Level {
            level: format!("{level:.0e}"),
            series,
            series_time,
            tolerance,
            tolerance_time,
            rk,
            rk_time,
        });
    }
    // The tolerance-driven runs against the cheapest fixed settings reaching the same
    // error, with the same kernel: with M from the tolerance against any fixed (T, M); with
    // a given M against fixed T at that M.
    let mut worst_lines = Vec::new();
    for (what, same_m) in [("M from the tolerance", false), ("M given", true)] {
        let mut worst: Option<(f64, &Entry, &Entry)> = None;
        for e in entries.iter().filter(ok).filter(|e| {
            e.method == "tolerance" && (terms_for_tolerance(e.tolerance) != e.terms) == same_m
        }) {
            if let Some(f) = entries
                .iter()
                .filter(ok)
                .filter(|f| f.method == "fixed" && f.force_err <= e.force_err)
                .filter(|f| f.kernel == e.kernel && (!same_m || f.terms == e.terms))
                .min_by(|a, b| a.wall.total_cmp(&b.wall))
            {
                let ratio = e.wall / f.wall;
                if worst.is_none_or(|w| ratio > w.0) {
                    worst = Some((ratio, e, f));
                }
            }
        }
        if let Some((ratio, e, f)) = worst {
            worst_lines.push(Worst {
                what,
                against: if same_m {
                    "T with the same M"
                } else {
                    "(T, M)"
                },
                ratio: format!("{ratio:.2}"),
                run: e.label(),
                run_time: format!("{:.2e}", e.wall),
                run_error: format!("{:.1e}", e.force_err),
                fixed: f.label(),
                fixed_time: format!("{:.2e}", f.wall),
                fixed_error: format!("{:.1e}", f.force_err),
            });
        }
    }
    let context = Summary {
        scene: path.display().to_string(),
        links: scene.model.chain.links,
        duration: opts.duration.to_string(),
        interval: opts.interval.to_string(),
        reference_terms: reference.terms,
        reference_steps: reference.steps,
        rk_note,
        repeats,
        levels,
        worst: worst_lines,
    };
    chain_codegen::render_text("summary.md", SUMMARY_TEMPLATE, &context)
}

/// The report's `summary.md` (`xtask/templates/work_precision_summary.md`).
const SUMMARY_TEMPLATE: &str = include_str!("../templates/work_precision_summary.md");

#[cfg(test)]
mod tests {
    use super::*;

    /// The summary's text from its template, on three made-up runs: the table's cells, the
    /// empty ones, the Runge-Kutta column and the worst-ratio line, word for word as the
    /// report has always written them (the checked-in `docs/accuracy/*/summary.md`).
    #[test]
    fn summary_renders_the_report_text() {
        let path = Path::new("scenes/example1.toml");
        let text = std::fs::read_to_string(root_file(path)).unwrap();
        let scene = parse_scene(&text).unwrap();
        let entry = |method, terms, step, tolerance, wall, force_err| Entry {
            method,
            kernel: if method == "rk4" {
                "reference"
            } else {
                "generic"
            }
            .into(),
            terms,
            step,
            tolerance,
            steps: 100,
            rejected: 0,
            wall,
            force_err,
            pos_err: 0.0,
            completed: true,
        };
        let entries = vec![
            entry("fixed", 5, 0.1, f64::NAN, 1e-3, 5e-3),
            entry("tolerance", 5, 0.0, 1e-3, 5e-4, 5e-3),
            entry("rk4", 4, 0.01, f64::NAN, 1e-2, 1e-5),
        ];
        let opts = RunOptions {
            duration: 10.0,
            interval: 0.1,
        };
        let md = summary(path, &scene, &entries, &entries[1], "a note", opts, 5);
        let tol = "generic M = 5, tolerance 1e-3 | 5.00e-4";
        let rk = "Runge-Kutta 4, h = 0.01 s | 1.00e-2";
        let none = "none in the grid | ";
        let mut want = String::from(
            "# Work-precision: scenes/example1.toml (N = 10, 10 s, rows every 0.1 s)\n\n\
             Reference: tolerance 1e-14, M = 5 (100 subintervals); a note. Times: median of at least 5 runs of the whole run loop, and of as many as fill 0.05 s (no rows kept, no files); the Runge-Kutta times are single runs.\n\n\
             | end-force error at most | cheapest series run | its time (s) | cheapest tolerance run | its time (s) | Runge-Kutta 4 | its time (s) |\n\
             | --- | --- | --- | --- | --- | --- | --- |\n",
        );
        want += &format!("| 1e-2 | {tol} | {tol} | {rk} |\n");
        for level in ["1e-3", "1e-4", "1e-5"] {
            want += &format!("| {level} | {none} | {none} | {rk} |\n");
        }
        for k in 6..=12 {
            want += &format!("| 1e-{k} | {none} | {none} | {none} |\n");
        }
        want += "\nTolerance-driven steps (M from the tolerance) against the cheapest fixed (T, M), same kernel, reaching the same end-force error: at worst 0.50x (generic M = 5, tolerance 1e-3: 5.00e-4 s, error 5.0e-3; generic M = 5, T = 0.1 s: 1.00e-3 s, error 5.0e-3).\n";
        assert_eq!(md, want);
    }

    /// A path relative to the workspace root.
    fn root_file(path: &Path) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
    }
}
