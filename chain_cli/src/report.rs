//! `report.html`: one self-contained page per run, read back from the run's output folder
//! (summary.json, the CSV files, the seed's figures) and rendered from the tinytemplate
//! templates in `chain_cli/templates/`; and `index.html` for a batch, one row per case.
//!
//! The page has no network references: its style, its script (plain JavaScript, for the
//! animation) and its figures are inline. The animation's frames (at most
//! [`MAX_FRAMES`], evenly chosen from nodes.csv) are JSON in the page, with the numbers as
//! the files have them; the tables round to six significant digits for reading (every
//! number is in the files).

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use crate::cases::{CaseRow, RESULT_COLUMNS};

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

/// The seed's figures, in the order the page shows them.
const FIGURES: &[(&str, &str)] = &[
    ("initial_shape.svg", "Initial shape (Fig. 3)"),
    ("right_end_trajectory.svg", "Right end's path (Fig. 4)"),
    ("snapshots.svg", "Snapshots (Figs. 5, 6)"),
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

fn num(v: &Value) -> String {
    match v {
        Value::Null => "-".into(),
        Value::Number(n) => n.as_f64().map_or(n.to_string(), sig),
        Value::String(s) => s.clone(),
        other => other.to_string(),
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
/// rows, the points where |(H1, V1)| (left) and |(H{N+1}, V{N+1})| (right) are smallest
/// and largest, so that peaks survive.
fn force_curves(path: &Path) -> Result<[Curve; 2], ReportError> {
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
        // Only t, (H1, V1) and the last pair (H{N+1}, V{N+1}) of the row are parsed.
        let number = |w: Option<&str>| w.and_then(|w| w.parse::<f64>().ok());
        let mut head = line.splitn(4, ',');
        let (Some(t), Some(h1), Some(v1)) = (
            number(head.next()),
            number(head.next()),
            number(head.next()),
        ) else {
            continue;
        };
        let mut tail = line.rsplitn(3, ',');
        let (Some(vn), Some(hn)) = (number(tail.next()), number(tail.next())) else {
            continue;
        };
        let ends = [h1.hypot(v1), hn.hypot(vn)];
        for (b, v) in bucket.iter_mut().zip(ends) {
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

/// The end-force plot as an SVG string (plotters' SVG backend), with the events as
/// vertical marks coloured by kind, the compression intervals shaded and the first time
/// past the conditioning threshold dashed.
fn forces_svg(
    curves: &[Curve; 2],
    events: &[EventLine],
    summary: &Value,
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
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, 0.0..1.08 * fmax)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("support force (N)")
            .draw()?;
        let red = RGBColor(200, 40, 40);
        for c in summary["compression"].as_array().into_iter().flatten() {
            if let (Some(a), Some(b)) = (c["first_t"].as_f64(), c["last_t"].as_f64()) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, 0.0), (b.max(a + (t1 - t0) * 1e-3), 1.08 * fmax)],
                    red.mix(0.12).filled(),
                )))?;
            }
        }
        if let Some(t) = summary["conditioning"]["first_above_threshold_s"].as_f64() {
            chart.draw_series(DashedLineSeries::new(
                [(t, 0.0), (t, 1.08 * fmax)],
                6,
                4,
                RGBColor(230, 140, 0).stroke_width(2),
            ))?;
        }
        let colour = |kind: &str| match kind {
            "snap" => RGBColor(210, 30, 30),
            "landing" => RGBColor(40, 90, 220),
            "lift_off" => RGBColor(20, 170, 190),
            _ => RGBColor(150, 150, 150),
        };
        for e in events.iter().take(MAX_EVENT_ROWS) {
            chart.draw_series(std::iter::once(PathElement::new(
                [(e.t, 0.0), (e.t, 1.08 * fmax)],
                colour(&e.kind).mix(0.6).stroke_width(1),
            )))?;
        }
        let left = RGBColor(30, 60, 160);
        let right = RGBColor(220, 110, 20);
        chart
            .draw_series(LineSeries::new(
                curves[0].iter().copied(),
                left.stroke_width(2),
            ))?
            .label("left end")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], left.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                curves[1].iter().copied(),
                right.stroke_width(2),
            ))?
            .label("right end")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], right.stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// Reads a figure written by the run, without its XML declaration (none when absent).
fn figure(dir: &Path, name: &str) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(name)).ok()?;
    let start = text.find("<svg")?;
    Some(text[start..].to_string())
}

/// What the page's script reads (#data): serialised straight from these fields, not
/// through a JSON value tree (a third of the report's time went there). Non-finite
/// numbers become null.
#[derive(Serialize)]
struct Animation {
    t: Vec<f64>,
    links: usize,
    nodes: Vec<Vec<f64>>,
    tensions: Option<Vec<Vec<f64>>>,
    tension_max: f64,
    slack: Option<Vec<Vec<u8>>>,
    resting: Option<Vec<Vec<u8>>>,
    water: Option<f64>,
    bed: Option<f64>,
    bounds: [f64; 4],
    paths: Vec<Vec<[f64; 2]>>,
}

/// The animation's data: frame times, node positions, the links' tensions and slack flags
/// and the resting nodes when the run has them, the water and the bed, the ends' paths.
fn animation_data(dir: &Path, summary: &Value) -> Result<(Animation, usize, usize), ReportError> {
    let nodes_path = dir.join("nodes.csv");
    if !nodes_path.exists() {
        return Err(read_err(&nodes_path, "missing"));
    }
    let total = count_rows(&nodes_path)?;
    let chosen: Vec<usize> = if total <= MAX_FRAMES {
        (0..total).collect()
    } else {
        // Evenly chosen, the first and the last included.
        (0..MAX_FRAMES)
            .map(|i| (i as f64 * (total - 1) as f64 / (MAX_FRAMES - 1) as f64).round() as usize)
            .collect()
    };
    let frames = rows_at(&nodes_path, &chosen, 0)?.unwrap_or_default();
    let links = summary["model"]["links"].as_u64().unwrap_or(0) as usize;
    let t: Vec<f64> = frames.iter().map(|r| r[0]).collect();
    let nodes: Vec<&[f64]> = frames.iter().map(|r| &r[1..]).collect();
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for r in &nodes {
        for p in r.chunks_exact(2) {
            if p[0].is_finite() && p[1].is_finite() {
                xmin = xmin.min(p[0]);
                xmax = xmax.max(p[0]);
                ymin = ymin.min(p[1]);
                ymax = ymax.max(p[1]);
            }
        }
    }
    let scene = &summary["scene"];
    let water = scene["water"]["level"].as_f64();
    let bed = scene["seabed"]["height"].as_f64();
    for y in [water, bed].into_iter().flatten() {
        ymin = ymin.min(y);
        ymax = ymax.max(y);
    }
    if !xmin.is_finite() {
        (xmin, xmax, ymin, ymax) = (0.0, 1.0, 0.0, 1.0);
    }
    let margin = 0.03 * (xmax - xmin).max(ymax - ymin).max(1e-9);
    let bounds = [xmin - margin, xmax + margin, ymin - margin, ymax + margin];
    let per_link = |name: &str, skip: usize| -> Result<Option<Vec<Vec<f64>>>, ReportError> {
        rows_at(&dir.join(name), &chosen, skip)
    };
    let tensions = per_link("tensions.csv", 1)?;
    // Flags read from the text, no number parsed: slack.csv holds 0 or 1; a reaction is
    // positive when it is neither zero ("0"), negative nor NaN (Rust's `{}` forms).
    let slack = rows_with(&dir.join("slack.csv"), &chosen, 2, |w| u8::from(w == "1"))?;
    let link_length = summary["model"]["link_length_m"].as_f64().unwrap_or(1.0);
    let positive =
        |w: &str| u8::from(!(w.starts_with('-') || w == "0" || w == "NaN" || w.is_empty()));
    let resting = rows_with(&dir.join("reactions.csv"), &chosen, 1, positive)?.map(|mut rows| {
        // A prescribed end at the bed rests there without a reaction in the file.
        for (r, p) in rows.iter_mut().zip(&nodes) {
            for (k, flag) in r.iter_mut().enumerate() {
                let on_bed = bed.is_some_and(|b| {
                    p.get(2 * k + 1)
                        .is_some_and(|y| (y - b).abs() <= 1e-9 * link_length)
                });
                *flag |= u8::from(on_bed);
            }
        }
        rows
    });
    // The colour scale's top: the 98th percentile of the links' tensions over the frames,
    // so that the short peaks of snaps do not wash every other frame out to blue.
    let mut all: Vec<f64> = tensions
        .iter()
        .flatten()
        .flatten()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    all.sort_by(f64::total_cmp);
    let tension_max = all
        .get((all.len() as f64 * 0.98) as usize)
        .or(all.last())
        .copied()
        .unwrap_or(0.0)
        .max(1e-12);
    // The prescribed ends' paths (a free end's path is the chain's own).
    let free = summary["model"]["effects"]["free_end"].as_str();
    let mut paths = Vec::new();
    for (side, k) in [("left", 0usize), ("right", links)] {
        if free == Some(side) {
            continue;
        }
        let path: Vec<[f64; 2]> = nodes
            .iter()
            .filter_map(|r| Some([*r.get(2 * k)?, *r.get(2 * k + 1)?]))
            .collect();
        paths.push(path);
    }
    let count = t.len();
    Ok((
        Animation {
            t,
            links,
            nodes: frames.iter().map(|r| r[1..].to_vec()).collect(),
            tensions,
            tension_max,
            slack,
            resting,
            water,
            bed,
            bounds,
            paths,
        },
        count,
        total,
    ))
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
pub fn render(dir: &Path, summary: &Value) -> Result<String, ReportError> {
    let (data, frame_count, total_rows) = animation_data(dir, summary)?;
    let forces_path = dir.join("forces.csv");
    let forces = force_curves(&forces_path)?;
    let events = events_of(dir)?;
    let empty = Vec::new();
    let event_lines = events.as_ref().map_or(&empty, |(_, e)| e);
    let forces_svg = forces_svg(&forces, event_lines, summary)
        .map_err(|e| read_err(&forces_path, format!("the end-force plot: {e}")))?;

    let status = summary["status"].as_str().unwrap_or("unknown").to_string();
    let model = &summary["model"];
    let solver = &summary["solver"];
    let scene_file = summary["scene_file"].as_str().unwrap_or("").to_string();
    let title = format!(
        "chain run: {}",
        Path::new(&scene_file)
            .file_name()
            .map_or(scene_file.clone(), |f| f.to_string_lossy().into_owned())
    );
    let ea = &model["axial_stiffness_n"];
    let ea_text = match ea.as_array() {
        None => "none".to_string(),
        Some(v) => {
            let values: Vec<f64> = v.iter().filter_map(Value::as_f64).collect();
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            if lo == hi {
                sig(lo)
            } else {
                format!("{} to {}", sig(lo), sig(hi))
            }
        }
    };
    let effects = &model["effects"];
    let mut on: Vec<String> = Vec::new();
    if effects["self_weight"].as_bool() == Some(true) {
        on.push("self-weight".into());
    }
    if effects["distributed_loads"].as_bool() == Some(true) {
        on.push("distributed loads".into());
    }
    for o in effects["others"].as_array().into_iter().flatten() {
        on.push(o.as_str().unwrap_or("").to_string());
    }
    let stepping = match solver["stepping"].as_str() {
        Some("tolerance") => format!(
            "tolerance {}, {}",
            num(&solver["tolerance"]),
            match solver["max_step_s"].as_f64() {
                Some(m) => format!("at most {} s", sig(m)),
                None => "no cap on the step".into(),
            }
        ),
        _ => format!("fixed step {} s", num(&solver["step_s"])),
    };
    let nv = |name: &str, value: String| NameValue {
        name: name.into(),
        value,
    };
    let model_rows = vec![
        nv("links N", num(&model["links"])),
        nv("length L (m)", num(&model["length_m"])),
        nv("link length a (m)", num(&model["link_length_m"])),
        nv(
            "mass per length (kg/m)",
            num(&model["mass_per_length_kg_m"]),
        ),
        nv(
            "weight per length (N/m)",
            num(&model["weight_per_length_n_m"]),
        ),
        nv("gravity (m/s²)", num(&model["gravity_m_s2"])),
        nv("axial stiffness EA (N)", ea_text.clone()),
        nv(
            "effects on",
            if on.is_empty() {
                "none".into()
            } else {
                on.join(", ")
            },
        ),
        nv(
            "free end",
            effects["free_end"].as_str().unwrap_or("none").to_string(),
        ),
        nv("engine", num(&solver["engine"])),
        nv("terms M", num(&solver["terms"])),
        nv("steps", stepping),
        nv(
            "output",
            format!(
                "{} s every {} s ({} rows planned)",
                num(&summary["output"]["duration_s"]),
                num(&summary["output"]["interval_s"]),
                num(&summary["output"]["rows_planned"])
            ),
        ),
        nv("initial shape", num(&summary["initial"]["shape"])),
    ];
    let scene_toml =
        serde_json::from_value::<chain_core::scene::SceneFile>(summary["scene"].clone())
            .ok()
            .and_then(|s| toml::to_string(&s).ok())
            .unwrap_or_else(|| summary["scene"].to_string());

    let ends = &summary["end_forces_n"];
    let extremes = [
        ("H1 (left)", "left_h"),
        ("V1 (left)", "left_v"),
        ("H_N+1 (right)", "right_h"),
        ("V_N+1 (right)", "right_v"),
    ]
    .iter()
    .map(|(name, key)| Extreme {
        name: (*name).into(),
        min: num(&ends[*key]["min"]),
        max: num(&ends[*key]["max"]),
    })
    .collect();
    let st = &summary["steps"];
    let steps = vec![
        nv("accepted", num(&st["accepted"])),
        nv("rejected", num(&st["rejected"])),
        nv("shortest (s)", num(&st["min_step_s"])),
        nv("longest (s)", num(&st["max_step_s"])),
        nv("ended at events", num(&st["event_cuts"])),
        nv("ended at drag crossings", num(&st["drag_crossings"])),
        nv(
            "largest link length error (m)",
            num(&summary["max_link_length_error_m"]),
        ),
        nv(
            "largest pivot ratio",
            num(&summary["conditioning"]["max_pivot_ratio"]),
        ),
    ];
    let warnings: Vec<String> = summary["warnings"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|w| w.as_str().map(String::from))
        .collect();

    let (has_events, event_rows, event_count) = match &events {
        None => (false, Vec::new(), 0),
        Some((header, lines)) => {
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
            let rows = lines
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
                .collect();
            (true, rows, lines.len())
        }
    };
    let ce = &summary["contact_events"];
    let snap_peaks = ce["snap_peaks"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| SnapRow {
            t: num(&p["t"]),
            link: num(&p["link"]),
            impulse: num(&p["impulse"]),
            tension_before: num(&p["tension_before_n"]),
            elastic_peak: num(&p["elastic_peak_n"]),
            peak_link_tension: num(&p["peak_link_tension"]),
        })
        .collect();
    let elastic_note = if ea.is_null() {
        "No elastic peaks: the scene gives no axial stiffness ([chain] axial_stiffness = EA, in N). The links are inextensible, so a snap's impulse is exact but a peak tension needs the line's stiffness: with EA, each impact's velocity jump dv gives the peak T_before + dv sqrt(EA mu).".to_string()
    } else {
        match ce["max_elastic_peak_n"].as_f64() {
            Some(p) => format!(
                "Elastic peaks T_before + dv sqrt(EA mu) with EA = {} N. Largest: {} N at t = {} s ({} {}).",
                ea_text,
                sig(p),
                num(&ce["t_of_max_elastic_peak_s"]),
                num(&ce["max_elastic_peak_kind"]),
                num(&ce["max_elastic_peak_index"]),
            ),
            None => format!(
                "Elastic peaks T_before + dv sqrt(EA mu) with EA = {} N: no impact in this run.",
                ea_text
            ),
        }
    };
    let legend = {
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
        parts.join("; ")
    };
    let figures = FIGURES
        .iter()
        .filter_map(|(file, name)| {
            figure(dir, file).map(|svg| Figure {
                name: (*name).into(),
                svg,
            })
        })
        .collect();
    let frame_note = if total_rows > frame_count {
        format!(
            "every {}th of {} rows",
            total_rows.div_ceil(frame_count.max(1)),
            total_rows
        )
    } else {
        "every output row".into()
    };
    let page = Page {
        title,
        style: STYLE,
        script: SCRIPT,
        failed: status == "failed",
        error: summary["error"].as_str().unwrap_or("").to_string(),
        failed_at: summary["failed_at_s"]
            .as_f64()
            .map_or(String::new(), |t| t.to_string()),
        status,
        scene_file,
        rows: num(&summary["output_rows"]),
        last_t: num(&summary["last_output_t_s"]),
        subintervals: num(&summary["subintervals"]),
        solve_time: num(&summary["solve_wall_time_s"]),
        run_time: num(&summary["run_wall_time_s"]),
        frame_count,
        frame_note,
        legend,
        forces_svg,
        warnings,
        extremes,
        steps,
        has_events,
        event_count,
        events_cut: event_count > MAX_EVENT_ROWS,
        events_shown: event_count.min(MAX_EVENT_ROWS),
        events: event_rows,
        snap_peaks,
        elastic_note,
        model: model_rows,
        scene_toml,
        figures,
        // In a <script> element only "</" could end it early.
        data: serde_json::to_string(&data)
            .map_err(|e| ReportError::Template(e.to_string()))?
            .replace("</", "<\\/"),
    };
    let mut tt = tinytemplate::TinyTemplate::new();
    tt.add_template("report", REPORT_TEMPLATE)
        .map_err(|e| ReportError::Template(e.to_string()))?;
    tt.render("report", &page)
        .map_err(|e| ReportError::Template(e.to_string()))
}

/// Writes `dir/report.html` for the run whose outputs are in `dir` and whose summary is
/// `summary`; returns its path.
pub fn write_with(dir: &Path, summary: &Value) -> Result<PathBuf, ReportError> {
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
    let summary: Value = serde_json::from_str(&text)
        .map_err(|e| read_err(&path, format!("not the summary of a run: {e}")))?;
    if !summary["model"].is_object() {
        return Err(read_err(&path, "not the summary of a run: it has no model"));
    }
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
    let mut tt = tinytemplate::TinyTemplate::new();
    tt.add_template("index", INDEX_TEMPLATE)
        .map_err(|e| ReportError::Template(e.to_string()))?;
    let html = tt
        .render("index", &page)
        .map_err(|e| ReportError::Template(e.to_string()))?;
    let path = out.join(name);
    std::fs::write(&path, html).map_err(|source| ReportError::Write {
        path: path.display().to_string(),
        source,
    })?;
    Ok(path)
}
