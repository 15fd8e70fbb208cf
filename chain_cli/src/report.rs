//! `report.html`: one self-contained page per run, read back from the run's output folder
//! (summary.json, the CSV files, the seed's figures) and rendered from the tinytemplate
//! templates in `chain_cli/templates/`; and `index.html` for a batch, one row per case.
//!
//! The page has no network references: its style, its script (plain JavaScript, for the
//! animation; for a run in space also the 3D viewer's, `report_space.js`) and its figures
//! are inline. The animation's frames (at most
//! [`MAX_FRAMES`], evenly chosen from nodes.csv) are JSON in the page, with the numbers as
//! the files have them; the tables round to six significant digits for reading (every
//! number is in the files).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::cases::{CaseRow, RESULT_COLUMNS};
use crate::summary::{
    ContactEvents, Effects, End, EndForces, Model, Range, RunOutcome, Solver, Status, StepControl,
    Summary,
};

/// Most frames of the animation.
pub const MAX_FRAMES: usize = 2000;
/// Most rows of the events table (every event is in events.csv).
const MAX_EVENT_ROWS: usize = 1000;
/// Most points per curve in the end-force plot: each of as many buckets of rows gives its
/// smallest and largest value, so peaks survive the thinning.
const FORCE_BUCKETS: usize = 2000;

const REPORT_TEMPLATE: &str = include_str!("../templates/report.html");
const INDEX_TEMPLATE: &str = include_str!("../templates/index.html");
const STYLE: &str = include_str!("../templates/report.css");
const SCRIPT: &str = include_str!("../templates/report.js");
/// The 3D viewer of a run in space, in the page only for such a run.
const SPACE_SCRIPT: &str = include_str!("../templates/report_space.js");

/// The seed's figures, in the order the page shows them.
const FIGURES: &[(&str, &str)] = &[
    ("initial_shape.svg", "Initial shape (Fig. 3)"),
    ("right_end_trajectory.svg", "Right end's path (Fig. 4)"),
    ("snapshots.svg", "Snapshots (Figs. 5, 6)"),
    ("plan_view.svg", "Snapshots in plan (x, y)"),
    ("end_forces.svg", "End pin forces (Fig. 8)"),
    (
        "node_displacement.svg",
        "Displacements of the plotted node (Fig. 7)",
    ),
];

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{path}: {message}")]
    Read { path: String, message: String },
    #[error("the template: {0}")]
    Template(String),
    #[error("{path}: cannot write: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

fn read_err(path: &Path, message: impl ToString) -> ReportError {
    ReportError::Read {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

/// A number for a table: six significant digits, plain or in exponent form.
fn sig(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.5e}")
    }
}

/// A number of the summary for a table: [`sig`], or "-" when it is not finite (null in
/// summary.json).
fn num(v: f64) -> String {
    if v.is_finite() { sig(v) } else { "-".into() }
}

/// [`num`] of a number the summary may not have ("-" when it has none).
fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), num)
}

/// A count of the summary for a table.
fn int(n: u64) -> String {
    sig(n as f64)
}

/// A name of the summary as summary.json spells it (an enum's serde name).
fn label(v: &impl Serialize) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => "-".into(),
    }
}

/// A CSV file of the run read line by line into one reused buffer: the report's memory
/// does not grow with the run's length, and no line is allocated on its own.
struct CsvLines {
    reader: std::io::BufReader<std::fs::File>,
    line: String,
    path: PathBuf,
}

impl CsvLines {
    /// The file at `path`, or none when it is absent.
    fn open(path: &Path) -> Result<Option<Self>, ReportError> {
        match std::fs::File::open(path) {
            Ok(f) => Ok(Some(Self {
                reader: std::io::BufReader::with_capacity(1 << 16, f),
                line: String::new(),
                path: path.to_path_buf(),
            })),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(read_err(path, e)),
        }
    }

    /// The next line without its line break, or none at the end.
    fn next_line(&mut self) -> Result<Option<&str>, ReportError> {
        use std::io::BufRead;
        self.line.clear();
        let n = self
            .reader
            .read_line(&mut self.line)
            .map_err(|e| read_err(&self.path, e))?;
        Ok((n > 0).then(|| self.line.trim_end_matches(['\n', '\r'])))
    }
}

/// The fields of a CSV line of the run's (plain commas: the files are the command's own),
/// the commas found by memchr.
fn fields(line: &str) -> impl Iterator<Item = &str> {
    let ends = memchr::memchr_iter(b',', line.as_bytes()).chain(std::iter::once(line.len()));
    let mut start = 0;
    ends.map(move |end| {
        // Cut at ASCII commas: always on a character boundary.
        let f = line.get(start..end).unwrap_or("");
        start = end + 1;
        f
    })
}

/// The number of rows (lines after the header) of a CSV file of the run (0 when absent).
fn count_rows(path: &Path) -> Result<usize, ReportError> {
    use std::io::Read;
    let mut file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(read_err(path, e)),
    };
    // Line breaks counted in raw chunks: every line of the command's files ends in one.
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0usize;
    loop {
        let got = file.read(&mut buf).map_err(|e| read_err(path, e))?;
        if got == 0 {
            break;
        }
        n += memchr::memchr_iter(b'\n', &buf[..got]).count();
    }
    Ok(n.saturating_sub(1))
}

/// The rows of the CSV file at `path` at the indices `chosen` (increasing), as numbers
/// from field `skip` on (none when the file is absent).
fn rows_at(
    path: &Path,
    chosen: &[usize],
    skip: usize,
) -> Result<Option<Vec<Vec<f64>>>, ReportError> {
    rows_with(path, chosen, skip, |w| w.parse::<f64>().unwrap_or(f64::NAN))
}

/// [`rows_at`] with each field turned into a value by `value`.
fn rows_with<T>(
    path: &Path,
    chosen: &[usize],
    skip: usize,
    value: impl Fn(&str) -> T,
) -> Result<Option<Vec<Vec<T>>>, ReportError> {
    let Some(mut lines) = CsvLines::open(path)? else {
        return Ok(None);
    };
    let mut out = Vec::with_capacity(chosen.len());
    let mut next = chosen.iter().peekable();
    lines.next_line()?; // the header
    let mut i = 0usize;
    while let Some(&&want) = next.peek() {
        let Some(line) = lines.next_line()? else {
            break;
        };
        if i == want {
            next.next();
            out.push(fields(line).skip(skip).map(&value).collect());
        }
        i += 1;
    }
    Ok(Some(out))
}

#[derive(Serialize)]
struct NameValue {
    name: String,
    value: String,
}

#[derive(Serialize)]
struct Extreme {
    name: String,
    min: String,
    max: String,
}

#[derive(Serialize)]
struct EventRow {
    t: String,
    kind: String,
    index: String,
    impulse: String,
    energy_loss: String,
    elastic_peak: String,
}

#[derive(Serialize)]
struct SnapRow {
    t: String,
    link: String,
    impulse: String,
    tension_before: String,
    elastic_peak: String,
    peak_link_tension: String,
}

#[derive(Serialize)]
struct Figure {
    name: String,
    svg: String,
}

#[derive(Serialize)]
struct Page {
    title: String,
    style: &'static str,
    script: &'static str,
    space: bool,
    space_script: &'static str,
    status: String,
    failed: bool,
    error: String,
    failed_at: String,
    scene_file: String,
    rows: String,
    last_t: String,
    subintervals: String,
    solve_time: String,
    run_time: String,
    frame_count: usize,
    frame_note: String,
    legend: String,
    forces_svg: String,
    warnings: Vec<String>,
    extremes: Vec<Extreme>,
    steps: Vec<NameValue>,
    has_events: bool,
    event_count: usize,
    events_cut: bool,
    events_shown: usize,
    events: Vec<EventRow>,
    snap_peaks: Vec<SnapRow>,
    elastic_note: String,
    model: Vec<NameValue>,
    scene_toml: String,
    figures: Vec<Figure>,
    data: String,
}

/// One event of events.csv, for the plot's marks and the table.
struct EventLine {
    t: f64,
    kind: String,
    fields: Vec<String>,
}

/// Points of one curve: (t, value).
type Curve = Vec<(f64, f64)>;
/// A bucket's (t, value) at its smallest and its largest value, per curve.
type Bucket = [Option<((f64, f64), (f64, f64))>; 2];

/// Appends each curve's bucket (its smallest and largest point, in time order) and empties
/// it.
fn flush_bucket(curves: &mut [Curve; 2], bucket: &mut Bucket) {
    for (c, b) in curves.iter_mut().zip(bucket.iter_mut()) {
        if let Some((lo, hi)) = b.take() {
            let (first, second) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
            c.push(first);
            if second.0 != first.0 {
                c.push(second);
            }
        }
    }
}

/// The end-force curves of forces.csv, thinned: for each of [`FORCE_BUCKETS`] buckets of
/// rows, the points where the first and the last pin force's magnitudes are smallest and
/// largest, so that peaks survive. Each pin force has `dim` components: |(H1, V1)| and
/// |(H{N+1}, V{N+1})| in the plane, |(Fx1, Fy1, Fz1)| and |(Fx{N+1}, Fy{N+1}, Fz{N+1})| in
/// space.
fn force_curves(path: &Path, dim: usize) -> Result<[Curve; 2], ReportError> {
    let total = count_rows(path)?;
    let mut curves = [Vec::new(), Vec::new()];
    let Some(mut lines) = CsvLines::open(path)? else {
        return Ok(curves);
    };
    let per = total.div_ceil(FORCE_BUCKETS).max(1);
    let mut bucket: Bucket = [None, None];
    lines.next_line()?; // the header
    let mut i = 0usize;
    while let Some(line) = lines.next_line()? {
        i += 1;
        // Only t, the first pin force and the last of the row are parsed.
        let mut head = line.splitn(dim + 2, ',');
        let Some(t) = head.next().and_then(|w| w.parse::<f64>().ok()) else {
            continue;
        };
        let (Some(left), Some(right)) = (
            magnitude(head.take(dim), dim),
            magnitude(line.rsplitn(dim + 1, ',').take(dim), dim),
        ) else {
            continue;
        };
        for (b, v) in bucket.iter_mut().zip([left, right]) {
            let p = (t, v);
            *b = Some(match *b {
                None => (p, p),
                Some((lo, hi)) => (if v < lo.1 { p } else { lo }, if v > hi.1 { p } else { hi }),
            });
        }
        if i.is_multiple_of(per) {
            flush_bucket(&mut curves, &mut bucket);
        }
    }
    flush_bucket(&mut curves, &mut bucket);
    Ok(curves)
}

/// The length of the vector whose `dim` components are the fields `words` (none unless
/// there are that many numbers), by repeated `hypot`: |(a, b)| is `a.hypot(b)` exactly.
fn magnitude<'a>(words: impl Iterator<Item = &'a str>, dim: usize) -> Option<f64> {
    let mut n = 0;
    let mut length = 0.0f64;
    for w in words {
        length = length.hypot(w.parse::<f64>().ok()?);
        n += 1;
    }
    (n == dim).then_some(length)
}

/// The end-force plot's chart: t (s) against the support force (N).
type ForceChart<'a, 'b> = plotters::chart::ChartContext<
    'a,
    plotters::backend::SVGBackend<'b>,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// What drawing on the end-force plot gives.
type Drawn = Result<(), Box<dyn std::error::Error>>;

/// The end-force plot as an SVG string (plotters' SVG backend), with the events as
/// vertical marks coloured by kind, the compression intervals shaded and the first time
/// past the conditioning threshold dashed (from the run's `outcome`, when it has one).
fn forces_svg(
    curves: &[Curve; 2],
    events: &[EventLine],
    outcome: Option<&RunOutcome>,
) -> Result<String, Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 360)).into_drawing_area();
        root.fill(&WHITE)?;
        let t0 = curves[0].first().map_or(0.0, |p| p.0);
        let t1 = curves[0].last().map_or(1.0, |p| p.0).max(t0 + 1e-9);
        let fmax = curves
            .iter()
            .flatten()
            .map(|p| p.1)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
            .max(1e-9);
        let top = 1.08 * fmax;
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("support force (N)")
            .draw()?;
        if let Some(outcome) = outcome {
            mark_run(&mut chart, outcome, (t1 - t0) * 1e-3, top)?;
        }
        mark_events(&mut chart, events, top)?;
        draw_end_curves(&mut chart, curves)?;
        root.present()?;
    }
    Ok(svg)
}

/// The run's compression intervals shaded red (each at least `min_width` s wide) and the
/// first time past the conditioning threshold dashed orange, up to the plot's `top`.
fn mark_run(chart: &mut ForceChart, outcome: &RunOutcome, min_width: f64, top: f64) -> Drawn {
    use plotters::prelude::*;
    let red = RGBColor(200, 40, 40);
    for c in &outcome.compression {
        let (a, b) = (c.first_t, c.last_t);
        if a.is_finite() && b.is_finite() {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(a, 0.0), (b.max(a + min_width), top)],
                red.mix(0.12).filled(),
            )))?;
        }
    }
    if let Some(t) = outcome
        .conditioning
        .first_above_threshold_s
        .filter(|t| t.is_finite())
    {
        chart.draw_series(DashedLineSeries::new(
            [(t, 0.0), (t, top)],
            6,
            4,
            RGBColor(230, 140, 0).stroke_width(2),
        ))?;
    }
    Ok(())
}

/// The first [`MAX_EVENT_ROWS`] events as vertical marks up to `top`, coloured by kind.
fn mark_events(chart: &mut ForceChart, events: &[EventLine], top: f64) -> Drawn {
    use plotters::prelude::*;
    let colour = |kind: &str| match kind {
        "snap" => RGBColor(210, 30, 30),
        "landing" => RGBColor(40, 90, 220),
        "lift_off" => RGBColor(20, 170, 190),
        _ => RGBColor(150, 150, 150),
    };
    for e in events.iter().take(MAX_EVENT_ROWS) {
        chart.draw_series(std::iter::once(PathElement::new(
            [(e.t, 0.0), (e.t, top)],
            colour(&e.kind).mix(0.6).stroke_width(1),
        )))?;
    }
    Ok(())
}

/// The left and the right end's force curves, with their legend.
fn draw_end_curves<'a, 'b: 'a>(chart: &mut ForceChart<'a, 'b>, curves: &[Curve; 2]) -> Drawn {
    use plotters::prelude::*;
    let ends = [
        ("left end", RGBColor(30, 60, 160)),
        ("right end", RGBColor(220, 110, 20)),
    ];
    for (curve, (name, colour)) in curves.iter().zip(ends) {
        chart
            .draw_series(LineSeries::new(
                curve.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Reads a figure written by the run, without its XML declaration (none when absent).
fn figure(dir: &Path, name: &str) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(name)).ok()?;
    let start = text.find("<svg")?;
    Some(text[start..].to_string())
}

/// What the page's script reads (#data): serialised straight from these fields, not
/// through a JSON value tree (a third of the report's time went there). Non-finite
/// numbers become null. The nodes of a frame are `x1,y1,...` in the plane and
/// `x1,y1,z1,...` in space (`dimensions` 3, absent in the plane); `bounds` are each axis's
/// smallest and largest value in turn.
#[derive(Serialize)]
struct Animation {
    #[serde(skip_serializing_if = "Option::is_none")]
    dimensions: Option<usize>,
    t: Vec<f64>,
    links: usize,
    nodes: Vec<Vec<f64>>,
    tensions: Option<Vec<Vec<f64>>>,
    tension_max: f64,
    slack: Option<Vec<Vec<u8>>>,
    resting: Option<Vec<Vec<u8>>>,
    water: Option<f64>,
    bed: Option<f64>,
    bounds: Vec<f64>,
    paths: Paths,
    #[serde(skip_serializing_if = "Option::is_none")]
    grid: Option<Grid>,
}

/// The prescribed ends' paths over the frames: (x, y) points in the plane, (x, y, z) in
/// space.
#[derive(Serialize)]
#[serde(untagged)]
enum Paths {
    Plane(Vec<Vec<[f64; 2]>>),
    Space(Vec<Vec<[f64; 3]>>),
}

/// The 3D view's reference frame in space: a horizontal grid of square cells of side
/// `step` (m) over `x` and `y` (each from the first value to the second) at the height
/// `z[0]`, below every frame's nodes, and the vertical axis up from it to `z[1]`, with
/// ticks on the multiples of `z_step` (m).
#[derive(Serialize)]
struct Grid {
    step: f64,
    x: [f64; 2],
    y: [f64; 2],
    z: [f64; 2],
    z_step: f64,
}

/// The animation's data: frame times, node positions, the links' tensions and slack flags
/// and the resting nodes when the run has them, the water and the bed, the ends' paths
/// (and the grid of the 3D view, in space); with the number of frames and of the rows they
/// are chosen from.
fn animation_data(dir: &Path, summary: &Summary) -> Result<(Animation, usize, usize), ReportError> {
    let nodes_path = dir.join("nodes.csv");
    if !nodes_path.exists() {
        return Err(read_err(&nodes_path, "missing"));
    }
    let total = count_rows(&nodes_path)?;
    let chosen = frame_rows(total);
    let frames = rows_at(&nodes_path, &chosen, 0)?.unwrap_or_default();
    let model = &summary.model;
    let dim = dimensions(summary);
    let t: Vec<f64> = frames.iter().map(|r| r[0]).collect();
    let nodes: Vec<&[f64]> = frames.iter().map(|r| &r[1..]).collect();
    let scene = &summary.scene;
    let finite = |y: &f64| y.is_finite();
    let water = scene.water.as_ref().and_then(|w| w.level).filter(finite);
    let bed = scene.seabed.as_ref().map(|b| b.height).filter(finite);
    let tensions = rows_at(&dir.join("tensions.csv"), &chosen, 1)?;
    // Flags read from the text, no number parsed: slack.csv holds 0 or 1.
    let slack = rows_with(&dir.join("slack.csv"), &chosen, 2, |w| u8::from(w == "1"))?;
    let resting = resting_flags(dir, &chosen, &nodes, bed, model.link_length_m, dim)?;
    let bounds = view_bounds(&nodes, dim, water, bed);
    let free = model.effects.free_end;
    let count = t.len();
    Ok((
        Animation {
            dimensions: summary.dimensions,
            t,
            links: model.links,
            grid: (dim == 3).then(|| grid(&bounds)),
            bounds,
            paths: match dim {
                3 => Paths::Space(end_paths(&nodes, model.links, free)),
                _ => Paths::Plane(end_paths(&nodes, model.links, free)),
            },
            nodes: frames.iter().map(|r| r[1..].to_vec()).collect(),
            tension_max: tension_scale(tensions.as_ref()),
            tensions,
            slack,
            resting,
            water,
            bed,
        },
        count,
        total,
    ))
}

/// The number of coordinates of a node of the run: 3 in space, 2 in the plane.
fn dimensions(summary: &Summary) -> usize {
    if summary.dimensions == Some(3) { 3 } else { 2 }
}

/// The rows of the `total` output rows shown as frames: every row, or [`MAX_FRAMES`]
/// evenly chosen, the first and the last included.
fn frame_rows(total: usize) -> Vec<usize> {
    if total <= MAX_FRAMES {
        (0..total).collect()
    } else {
        (0..MAX_FRAMES)
            .map(|i| (i as f64 * (total - 1) as f64 / (MAX_FRAMES - 1) as f64).round() as usize)
            .collect()
    }
}

/// The animation's view: each axis's smallest and largest value over the frames' nodes
/// (`dim` coordinates per node, the last one vertical), the vertical one over the water
/// and the bed too, with a margin of 3% of the largest extent (the unit square or cube
/// when nothing is finite).
fn view_bounds(nodes: &[&[f64]], dim: usize, water: Option<f64>, bed: Option<f64>) -> Vec<f64> {
    let mut lo = vec![f64::INFINITY; dim];
    let mut hi = vec![f64::NEG_INFINITY; dim];
    for r in nodes {
        for p in r.chunks_exact(dim) {
            if p.iter().all(|v| v.is_finite()) {
                for (a, &v) in p.iter().enumerate() {
                    lo[a] = lo[a].min(v);
                    hi[a] = hi[a].max(v);
                }
            }
        }
    }
    for y in [water, bed].into_iter().flatten() {
        lo[dim - 1] = lo[dim - 1].min(y);
        hi[dim - 1] = hi[dim - 1].max(y);
    }
    if !lo[0].is_finite() {
        lo.fill(0.0);
        hi.fill(1.0);
    }
    let extent = lo.iter().zip(&hi).map(|(a, b)| b - a).fold(0.0, f64::max);
    let margin = 0.03 * extent.max(1e-9);
    lo.iter()
        .zip(&hi)
        .flat_map(|(a, b)| [a - margin, b + margin])
        .collect()
}

/// A round length near `v` (> 0): 1, 2 or 5 times a power of ten.
fn round_step(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    let m = v / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

/// The 3D view's grid for the view `bounds` (x, y, z in turn): about eight cells across
/// the larger horizontal extent, the grid's edges on multiples of the step; the vertical
/// axis with about five ticks, from the grid's height (the lowest z rounded down to a
/// round quarter of the ticks' step) to a multiple of that step.
fn grid(bounds: &[f64]) -> Grid {
    let horizontal = (bounds[1] - bounds[0]).max(bounds[3] - bounds[2]);
    let step = round_step((horizontal / 8.0).max(1e-9));
    let z_step = round_step(((bounds[5] - bounds[4]) / 5.0).max(1e-9));
    let fine = round_step(z_step / 4.0);
    let out = |lo: f64, hi: f64, s: f64| [(lo / s).floor() * s, (hi / s).ceil() * s];
    Grid {
        step,
        x: out(bounds[0], bounds[1], step),
        y: out(bounds[2], bounds[3], step),
        z: [
            (bounds[4] / fine).floor() * fine,
            (bounds[5] / z_step).ceil() * z_step,
        ],
        z_step,
    }
}

/// Which nodes rest on the bed in the frames `chosen` (none without reactions.csv): a
/// positive reaction, read from the text (neither zero, "0", negative nor NaN in Rust's
/// `{}` forms), or a prescribed end at the bed `bed`, which rests there without a reaction
/// in the file (to 1e-9 of the link length `link_length`); a node's last of its `dim`
/// coordinates is its height.
fn resting_flags(
    dir: &Path,
    chosen: &[usize],
    nodes: &[&[f64]],
    bed: Option<f64>,
    link_length: f64,
    dim: usize,
) -> Result<Option<Vec<Vec<u8>>>, ReportError> {
    let positive =
        |w: &str| u8::from(!(w.starts_with('-') || w == "0" || w == "NaN" || w.is_empty()));
    let rows = rows_with(&dir.join("reactions.csv"), chosen, 1, positive)?;
    Ok(rows.map(|mut rows| {
        for (r, p) in rows.iter_mut().zip(nodes) {
            for (k, flag) in r.iter_mut().enumerate() {
                let on_bed = bed.is_some_and(|b| {
                    p.get(dim * k + dim - 1)
                        .is_some_and(|y| (y - b).abs() <= 1e-9 * link_length)
                });
                *flag |= u8::from(on_bed);
            }
        }
        rows
    }))
}

/// The colour scale's top: the 98th percentile of the links' positive tensions over the
/// frames, so that the short peaks of snaps do not wash every other frame out to blue.
fn tension_scale(tensions: Option<&Vec<Vec<f64>>>) -> f64 {
    let mut all: Vec<f64> = tensions
        .into_iter()
        .flatten()
        .flatten()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    all.sort_by(f64::total_cmp);
    all.get((all.len() as f64 * 0.98) as usize)
        .or(all.last())
        .copied()
        .unwrap_or(0.0)
        .max(1e-12)
}

/// The prescribed ends' paths over the frames (a free end's path is the chain's own), for
/// a chain of `links` links whose nodes have `D` coordinates.
fn end_paths<const D: usize>(
    nodes: &[&[f64]],
    links: usize,
    free: Option<End>,
) -> Vec<Vec<[f64; D]>> {
    [(End::Left, 0usize), (End::Right, links)]
        .into_iter()
        .filter(|&(side, _)| free != Some(side))
        .map(|(_, k)| {
            nodes
                .iter()
                .filter_map(|r| r.get(D * k..D * k + D)?.try_into().ok())
                .collect()
        })
        .collect()
}

/// events.csv: its header and its events.
type Events = (Vec<String>, Vec<EventLine>);

fn events_of(dir: &Path) -> Result<Option<Events>, ReportError> {
    let path = dir.join("events.csv");
    let Some((header, rows)) = crate::output::read_output(&path).map_err(|e| read_err(&path, e))?
    else {
        return Ok(None);
    };
    let events = rows
        .into_iter()
        .map(|fields| EventLine {
            t: fields
                .first()
                .and_then(|w| w.parse().ok())
                .unwrap_or(f64::NAN),
            kind: fields.get(1).cloned().unwrap_or_default(),
            fields,
        })
        .collect();
    Ok(Some((header, events)))
}

/// The page of the run whose outputs are in `dir`, its summary `summary` (what
/// summary.json holds).
pub fn render(dir: &Path, summary: &Summary) -> Result<String, ReportError> {
    let (data, frame_count, total_rows) = animation_data(dir, summary)?;
    let outcome = summary.outcome.as_ref();
    let events = events_of(dir)?;
    let event_lines = events.as_ref().map_or(&[][..], |(_, e)| e.as_slice());
    let forces_path = dir.join("forces.csv");
    let dim = dimensions(summary);
    let forces_svg = forces_svg(&force_curves(&forces_path, dim)?, event_lines, outcome)
        .map_err(|e| read_err(&forces_path, format!("the end-force plot: {e}")))?;
    let ea = axial_stiffness_text(&summary.model);
    let contact = outcome.and_then(|o| o.contact_events.as_ref());
    let event_count = event_lines.len();
    let page = Page {
        title: title_of(&summary.scene_file),
        style: STYLE,
        script: SCRIPT,
        space: dim == 3,
        space_script: if dim == 3 { SPACE_SCRIPT } else { "" },
        status: label(&summary.status),
        failed: summary.status == Status::Failed,
        error: outcome.and_then(|o| o.error.clone()).unwrap_or_default(),
        failed_at: outcome
            .and_then(|o| o.failed_at_s)
            .filter(|t| t.is_finite())
            .map_or(String::new(), |t| t.to_string()),
        scene_file: summary.scene_file.clone(),
        rows: outcome.map_or("-".into(), |o| int(o.output_rows)),
        last_t: opt(outcome.and_then(|o| o.last_output_t_s)),
        subintervals: outcome.map_or("-".into(), |o| int(o.subintervals)),
        solve_time: opt(outcome.map(|o| o.solve_wall_time_s)),
        run_time: opt(outcome.map(|o| o.run_wall_time_s)),
        frame_count,
        frame_note: frame_note(total_rows, frame_count),
        legend: legend(&data),
        forces_svg,
        warnings: outcome.map_or_else(Vec::new, |o| o.warnings.clone()),
        extremes: extremes(outcome.map(|o| &o.end_forces_n), dim),
        steps: step_rows(outcome),
        has_events: events.is_some(),
        event_count,
        events_cut: event_count > MAX_EVENT_ROWS,
        events_shown: event_count.min(MAX_EVENT_ROWS),
        events: event_rows(events.as_ref()),
        snap_peaks: snap_rows(contact),
        elastic_note: elastic_note(&summary.model, contact, &ea),
        model: model_rows(summary, ea),
        scene_toml: scene_toml(&summary.scene),
        figures: figures(dir),
        // In a <script> element only "</" could end it early.
        data: serde_json::to_string(&data)
            .map_err(|e| ReportError::Template(e.to_string()))?
            .replace("</", "<\\/"),
    };
    fill("report", REPORT_TEMPLATE, &page)
}

/// The page's title: `chain run:` and the scene file's name.
fn title_of(scene_file: &str) -> String {
    let name = Path::new(scene_file)
        .file_name()
        .map_or(scene_file.to_string(), |f| f.to_string_lossy().into_owned());
    format!("chain run: {name}")
}

/// A row of a name-value table.
fn nv(name: &str, value: String) -> NameValue {
    NameValue {
        name: name.into(),
        value,
    }
}

/// The chain's EA (N): one value, the range over the links, or `none`.
fn axial_stiffness_text(model: &Model) -> String {
    let Some(ea) = &model.axial_stiffness_n else {
        return "none".into();
    };
    let (lo, hi) = ea
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if lo == hi {
        sig(lo)
    } else {
        format!("{} to {}", sig(lo), sig(hi))
    }
}

/// The effects on the chain, by name (`none` without any).
fn effects_on(effects: &Effects) -> String {
    let mut on: Vec<String> = Vec::new();
    if effects.self_weight {
        on.push("self-weight".into());
    }
    if effects.distributed_loads {
        on.push("distributed loads".into());
    }
    on.extend(effects.others.iter().cloned());
    if on.is_empty() {
        "none".into()
    } else {
        on.join(", ")
    }
}

/// How T was chosen: the fixed step, or the tolerance and the cap on the step.
fn stepping_text(solver: &Solver) -> String {
    match solver.stepping {
        StepControl::Tolerance {
            tolerance,
            max_step_s,
        } => format!(
            "tolerance {}, {}",
            num(tolerance),
            match max_step_s.filter(|m| m.is_finite()) {
                Some(m) => format!("at most {} s", sig(m)),
                None => "no cap on the step".into(),
            }
        ),
        StepControl::Fixed => format!("fixed step {} s", opt(solver.step_s)),
    }
}

/// The table of the model, the solver, the output and the initial shape, with the EA as
/// `ea` tells it.
fn model_rows(summary: &Summary, ea: String) -> Vec<NameValue> {
    let (model, solver, output) = (&summary.model, &summary.solver, &summary.output);
    vec![
        nv("links N", int(model.links as u64)),
        nv("length L (m)", num(model.length_m)),
        nv("link length a (m)", num(model.link_length_m)),
        nv("mass per length (kg/m)", num(model.mass_per_length_kg_m)),
        nv("weight per length (N/m)", num(model.weight_per_length_n_m)),
        nv("gravity (m/s²)", num(model.gravity_m_s2)),
        nv("axial stiffness EA (N)", ea),
        nv("effects on", effects_on(&model.effects)),
        nv(
            "free end",
            model.effects.free_end.map_or("none".into(), |e| label(&e)),
        ),
        nv("engine", solver.engine.clone()),
        nv("terms M", int(solver.terms as u64)),
        nv("steps", stepping_text(solver)),
        nv(
            "output",
            format!(
                "{} s every {} s ({} rows planned)",
                num(output.duration_s),
                num(output.interval_s),
                int(output.rows_planned)
            ),
        ),
        nv("initial shape", label(&summary.initial.shape)),
    ]
}

/// The scene as TOML (as JSON when it has no TOML form).
fn scene_toml(scene: &chain_core::scene::SceneFile) -> String {
    toml::to_string(scene)
        .unwrap_or_else(|_| serde_json::to_value(scene).map_or(String::new(), |v| v.to_string()))
}

/// The extremes of the end forces, `-` before the run ended: H and V of each end in the
/// plane (`dim` 2), the x, y and z components in space (`left_h`, `left_y`, `left_v` and
/// the right end's).
fn extremes(forces: Option<&EndForces>, dim: usize) -> Vec<Extreme> {
    let rows: Vec<(&str, Option<Range>)> = if dim == 3 {
        vec![
            ("Fx1 (left)", forces.map(|f| f.left_h)),
            ("Fy1 (left)", forces.and_then(|f| f.left_y)),
            ("Fz1 (left)", forces.map(|f| f.left_v)),
            ("Fx_N+1 (right)", forces.map(|f| f.right_h)),
            ("Fy_N+1 (right)", forces.and_then(|f| f.right_y)),
            ("Fz_N+1 (right)", forces.map(|f| f.right_v)),
        ]
    } else {
        vec![
            ("H1 (left)", forces.map(|f| f.left_h)),
            ("V1 (left)", forces.map(|f| f.left_v)),
            ("H_N+1 (right)", forces.map(|f| f.right_h)),
            ("V_N+1 (right)", forces.map(|f| f.right_v)),
        ]
    };
    rows.into_iter()
        .map(|(name, range)| Extreme {
            name: name.into(),
            min: opt(range.map(|r| r.min)),
            max: opt(range.map(|r| r.max)),
        })
        .collect()
}

/// The table of the steps, the link length error and the conditioning, `-` before the run
/// ended.
fn step_rows(outcome: Option<&RunOutcome>) -> Vec<NameValue> {
    let names = [
        "accepted",
        "rejected",
        "shortest (s)",
        "longest (s)",
        "ended at events",
        "ended at drag crossings",
        "largest link length error (m)",
        "largest pivot ratio",
    ];
    let values: [String; 8] = match outcome {
        Some(o) => [
            int(o.steps.accepted),
            int(o.steps.rejected),
            opt(o.steps.min_step_s),
            opt(o.steps.max_step_s),
            int(o.steps.event_cuts),
            int(o.steps.drag_crossings),
            num(o.max_link_length_error_m),
            num(o.conditioning.max_pivot_ratio),
        ],
        None => std::array::from_fn(|_| "-".into()),
    };
    names.iter().zip(values).map(|(n, v)| nv(n, v)).collect()
}

/// The first [`MAX_EVENT_ROWS`] rows of events.csv for the events table.
fn event_rows(events: Option<&Events>) -> Vec<EventRow> {
    let Some((header, lines)) = events else {
        return Vec::new();
    };
    let col = |name: &str| header.iter().position(|h| h == name);
    let (ci, cimp, closs, cpeak) = (
        col("index"),
        col("impulse"),
        col("energy_loss"),
        col("elastic_peak"),
    );
    let field = |e: &EventLine, c: Option<usize>| -> String {
        match c.and_then(|c| e.fields.get(c)) {
            Some(w) if w.is_empty() => "-".into(),
            Some(w) => w.parse::<f64>().map_or(w.clone(), sig),
            None => "-".into(),
        }
    };
    lines
        .iter()
        .take(MAX_EVENT_ROWS)
        .map(|e| EventRow {
            t: sig(e.t),
            kind: e.kind.clone(),
            index: field(e, ci),
            impulse: field(e, cimp),
            energy_loss: field(e, closs),
            elastic_peak: field(e, cpeak),
        })
        .collect()
}

/// The table of the snaps' peaks.
fn snap_rows(contact: Option<&ContactEvents>) -> Vec<SnapRow> {
    contact
        .map_or(&[][..], |c| c.snap_peaks.as_slice())
        .iter()
        .map(|p| SnapRow {
            t: num(p.t),
            link: int(p.link as u64),
            impulse: num(p.impulse),
            tension_before: num(p.tension_before_n),
            elastic_peak: opt(p.elastic_peak_n),
            peak_link_tension: num(p.peak_link_tension),
        })
        .collect()
}

/// What the page says of the impacts' elastic peaks: why there are none without an EA
/// (`ea` as the page tells it), else the largest and where it was.
fn elastic_note(model: &Model, contact: Option<&ContactEvents>, ea: &str) -> String {
    if model.axial_stiffness_n.is_none() {
        return "No elastic peaks: the scene gives no axial stiffness ([chain] axial_stiffness = EA, in N). The links are inextensible, so a snap's impulse is exact but a peak tension needs the line's stiffness: with EA, each impact's velocity jump dv gives the peak T_before + dv sqrt(EA mu).".to_string();
    }
    let largest = contact.and_then(|c| Some((c, c.max_elastic_peak_n.filter(|p| p.is_finite())?)));
    match largest {
        Some((c, p)) => format!(
            "Elastic peaks T_before + dv sqrt(EA mu) with EA = {} N. Largest: {} N at t = {} s ({} {}).",
            ea,
            sig(p),
            opt(c.t_of_max_elastic_peak_s),
            label(&c.max_elastic_peak_kind),
            c.max_elastic_peak_index
                .map_or("-".into(), |i| int(i as u64)),
        ),
        None => format!(
            "Elastic peaks T_before + dv sqrt(EA mu) with EA = {} N: no impact in this run.",
            ea
        ),
    }
}

/// What the animation's colours and lines mean, for the data it shows.
fn legend(data: &Animation) -> String {
    let mut parts = vec!["dashed grey: the prescribed ends' paths".to_string()];
    if data.tensions.is_some() {
        parts.push(format!(
            "links coloured by mean tension, blue 0 through orange to red {} N and above (the 98th percentile of the frames' tensions)",
            sig(data.tension_max)
        ));
    }
    if data.slack.is_some() {
        parts.push("slack links dashed light grey".into());
    }
    if data.resting.is_some() {
        parts.push("nodes resting on the bed larger and brown".into());
    }
    if data.water.is_some() {
        parts.push("blue line: the water level".into());
    }
    if data.bed.is_some() {
        parts.push("brown line: the seabed".into());
    }
    if let Some(g) = &data.grid {
        parts.push(format!(
            "grey grid: the horizontal plane z = {} m below the chain, lines every {} m, with the x and y axes along two of its edges and the z axis up from their corner (ticks every {} m); light grey: the chain's shadow straight down on it; top right: the directions of x, y and z (the ones pointing away from the viewer dashed)",
            sig(g.z[0]),
            sig(g.step),
            sig(g.z_step)
        ));
    }
    parts.join("; ")
}

/// The seed's figures that the run wrote into `dir`, in the page's order.
fn figures(dir: &Path) -> Vec<Figure> {
    FIGURES
        .iter()
        .filter_map(|(file, name)| {
            figure(dir, file).map(|svg| Figure {
                name: (*name).into(),
                svg,
            })
        })
        .collect()
}

/// Which of the `total_rows` output rows the `frame_count` frames are.
fn frame_note(total_rows: usize, frame_count: usize) -> String {
    if total_rows > frame_count {
        format!(
            "every {}th of {} rows",
            total_rows.div_ceil(frame_count.max(1)),
            total_rows
        )
    } else {
        "every output row".into()
    }
}

/// The template `template` (named `name`) filled from `page`.
fn fill(name: &str, template: &str, page: &impl Serialize) -> Result<String, ReportError> {
    let mut tt = tinytemplate::TinyTemplate::new();
    tt.add_template(name, template)
        .map_err(|e| ReportError::Template(e.to_string()))?;
    tt.render(name, page)
        .map_err(|e| ReportError::Template(e.to_string()))
}

/// Writes `dir/report.html` for the run whose outputs are in `dir` and whose summary is
/// `summary`; returns its path.
pub fn write_with(dir: &Path, summary: &Summary) -> Result<PathBuf, ReportError> {
    let html = render(dir, summary)?;
    let path = dir.join("report.html");
    std::fs::write(&path, html).map_err(|source| ReportError::Write {
        path: path.display().to_string(),
        source,
    })?;
    Ok(path)
}

/// `chain report DIR`: writes `DIR/report.html` from an existing output folder (its
/// summary.json and files).
pub fn write(dir: &Path) -> Result<PathBuf, ReportError> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| read_err(&path, e))?;
    let summary = Summary::from_json(&text)
        .map_err(|e| read_err(&path, format!("not the summary of a run: {e}")))?;
    write_with(dir, &summary)
}

#[derive(Serialize)]
struct IndexCase {
    id: String,
    name: String,
    status: String,
    link: String,
    values: Vec<String>,
}

#[derive(Serialize)]
struct IndexPage {
    title: String,
    style: &'static str,
    count: usize,
    failed: usize,
    header: Vec<String>,
    cases: Vec<IndexCase>,
}

/// The results shown in a batch's index, by their `cases.csv` column.
const INDEX_COLUMNS: &[&str] = &[
    "fairlead_tension_max",
    "anchor_tension_max",
    "snaps",
    "largest_snap_impulse",
    "largest_elastic_peak",
    "lying_length_min",
];

/// Writes `out/<name>` (`index.html`) for a batch: one row per case with its status, its
/// overrides and its key results, linking each case's report.
pub fn write_index(
    out: &Path,
    name: &str,
    keys: &[String],
    rows: &[CaseRow],
    title: &str,
) -> Result<PathBuf, ReportError> {
    let mut header: Vec<String> = vec!["case".into(), "name".into(), "status".into()];
    header.extend(keys.iter().cloned());
    header.extend(INDEX_COLUMNS.iter().map(|c| c.to_string()));
    header.push("wall time (s)".into());
    let cases = rows
        .iter()
        .map(|r| {
            let mut values: Vec<String> = keys
                .iter()
                .map(|k| {
                    r.overrides
                        .iter()
                        .find(|(q, _)| q == k)
                        .map_or(String::new(), |(_, v)| v.clone())
                })
                .collect();
            for c in INDEX_COLUMNS {
                let v = RESULT_COLUMNS
                    .iter()
                    .position(|k| k == c)
                    .and_then(|i| r.results.get(i).copied().flatten());
                values.push(v.map_or("-".into(), sig));
            }
            values.push(sig(r.wall_time_s));
            IndexCase {
                id: r.id.clone(),
                name: r.name.clone(),
                status: r.status.clone(),
                link: format!("{}/report.html", r.id),
                values,
            }
        })
        .collect();
    let page = IndexPage {
        title: title.to_string(),
        style: STYLE,
        count: rows.len(),
        failed: rows.iter().filter(|r| r.status != "completed").count(),
        header,
        cases,
    };
    let html = fill("index", INDEX_TEMPLATE, &page)?;
    let path = out.join(name);
    std::fs::write(&path, html).map_err(|source| ReportError::Write {
        path: path.display().to_string(),
        source,
    })?;
    Ok(path)
}
