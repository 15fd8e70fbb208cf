//! `chain batch MANIFEST --out DIR [--jobs N] [--shard I/N]`: the cases of a manifest
//! ([`chain_core::batch`]), each run as `chain run` runs a scene into `DIR/<case id>/`
//! (its resolved scene beside its outputs, as `scene.toml`), in parallel on a pool of
//! `--jobs` threads (rayon), and one row per case in `DIR/cases.csv`.
//!
//! A case that fails is recorded (status `failed`, its error) and the rest go on. A case
//! whose folder holds its row (`case.json`, written when it ends) is finished: a re-run
//! skips it and reads the row back, so an interrupted batch resumes. `--shard I/N` runs the
//! cases whose index is I modulo N (I in 0..N), for job arrays: the shards together run
//! every case exactly once, each writes `cases-shard-I-of-N.csv`, and a run without
//! `--shard` afterwards finds them all finished and writes the whole `cases.csv`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use chain_core::batch::{Case, Manifest};

use crate::error::CliError;
use crate::run::{Engine, RunArgs, run_scene};

pub use crate::cases::{CaseRow, RESULT_COLUMNS};

/// Mean and standard deviation (population) of `values` (empty: None).
fn mean_std(values: &[f64]) -> (Option<f64>, Option<f64>) {
    if values.is_empty() {
        return (None, None);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (Some(mean), Some(var.sqrt()))
}

fn extreme(values: &[f64], max: bool) -> Option<f64> {
    values
        .iter()
        .copied()
        .reduce(if max { f64::max } else { f64::min })
}

/// The data rows of a CSV file of the case's outputs (none when it is not there or cannot
/// be read: the results it would give are then empty).
fn rows(path: &Path) -> Vec<Vec<String>> {
    crate::output::read_output(path)
        .ok()
        .flatten()
        .map(|(_, rows)| rows)
        .unwrap_or_default()
}

/// The results of the case whose outputs are in `dir` (every row written, also by a
/// failed run).
fn results(dir: &Path) -> Vec<Option<f64>> {
    let number = |w: &String| w.parse::<f64>().unwrap_or(f64::NAN);
    let forces = rows(&dir.join("forces.csv"));
    let tension = |r: &Vec<String>, k: usize| number(&r[k]).hypot(number(&r[k + 1]));
    let fair: Vec<f64> = forces.iter().map(|r| tension(r, r.len() - 2)).collect();
    let anch: Vec<f64> = forces.iter().map(|r| tension(r, 1)).collect();
    let (fm, fs) = mean_std(&fair);
    let (am, asd) = mean_std(&anch);
    let events = rows(&dir.join("events.csv"));
    let count = |kind: &str| Some(events.iter().filter(|r| r[1] == kind).count() as f64);
    let has_events = dir.join("events.csv").exists();
    let snap = events
        .iter()
        .filter(|r| r[1] == "snap")
        .map(|r| number(&r[3]).abs())
        .reduce(f64::max);
    let lying: Vec<f64> = rows(&dir.join("seabed.csv"))
        .iter()
        .filter_map(|r| r.get(4).map(number))
        .filter(|v| v.is_finite())
        .collect();
    let counts = |kind| if has_events { count(kind) } else { None };
    vec![
        extreme(&fair, true),
        extreme(&fair, false),
        fm,
        fs,
        extreme(&anch, true),
        extreme(&anch, false),
        am,
        asd,
        if has_events {
            Some(snap.unwrap_or(0.0))
        } else {
            None
        },
        counts("landing"),
        counts("lift_off"),
        counts("slack"),
        counts("snap"),
        extreme(&lying, false),
        extreme(&lying, true),
        // events.csv's elastic_peak column (N), empty without an axial stiffness.
        events
            .iter()
            .filter_map(|r| r.get(10).and_then(|w| w.parse::<f64>().ok()))
            .reduce(f64::max),
    ]
}

/// Runs one case into `out/<id>/` (or reads its row back when it is finished there) and
/// returns its row. What the Python package's tasks call, one case each.
pub fn run_case(manifest: &Manifest, case: &Case, out: &Path) -> CaseRow {
    let dir = out.join(&case.id);
    let saved = dir.join("case.json");
    if let Some(row) = std::fs::read_to_string(&saved)
        .ok()
        .and_then(|t| serde_json::from_str::<CaseRow>(&t).ok())
    {
        return row;
    }
    let started = Instant::now();
    let overrides = case
        .overrides
        .iter()
        .map(|(k, v)| (k.clone(), chain_core::batch::value_text(v)))
        .collect();
    let fail = |error: String, dir: &Path| CaseRow {
        id: case.id.clone(),
        name: case.name.clone(),
        status: "failed".into(),
        error: Some(error),
        wall_time_s: started.elapsed().as_secs_f64(),
        overrides: case
            .overrides
            .iter()
            .map(|(k, v)| (k.clone(), chain_core::batch::value_text(v)))
            .collect(),
        results: results(dir),
    };
    let row = (|| {
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let scene_path = dir.join("scene.toml");
        std::fs::write(&scene_path, &case.scene)
            .map_err(|e| format!("{}: {e}", scene_path.display()))?;
        let scene = chain_core::scene::parse_scene(&case.scene).map_err(|e| e.to_string())?;
        let args = RunArgs {
            scene: scene_path.clone(),
            out: dir.clone(),
            duration: manifest.duration,
            progress: false,
            engine: Engine::Auto,
            report: true,
        };
        let outcome = run_scene(&scene, &scene_path.display().to_string(), &args, started)
            .map_err(|e: CliError| e.to_string())?;
        Ok::<_, String>(CaseRow {
            id: case.id.clone(),
            name: case.name.clone(),
            status: if outcome.completed {
                "completed"
            } else {
                "failed"
            }
            .into(),
            error: outcome.error,
            wall_time_s: started.elapsed().as_secs_f64(),
            overrides,
            results: results(&dir),
        })
    })()
    .unwrap_or_else(|e| fail(e, &dir));
    // The row marks the case finished (written last, so that an interrupted case runs again).
    if let Ok(text) = serde_json::to_string(&row) {
        let _ = std::fs::write(&saved, text);
    }
    row
}

/// A field of `cases.csv`: quoted when it holds a comma, a quote or a line break (RFC 4180).
fn field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// `cases.csv`'s text: a header and the rows in the manifest's order. Numbers with Rust's
/// shortest round-trip formatting; an empty field where a case has no such result.
pub fn cases_csv(manifest: &Manifest, rows: &[CaseRow]) -> String {
    let mut out = String::from("id,name,status,error,wall_time_s");
    for k in &manifest.keys {
        out.push(',');
        out.push_str(&field(k));
    }
    for c in RESULT_COLUMNS {
        out.push(',');
        out.push_str(c);
    }
    out.push('\n');
    for r in rows {
        let _ = write!(
            out,
            "{},{},{},{},{}",
            r.id,
            field(&r.name),
            r.status,
            field(r.error.as_deref().unwrap_or("")),
            r.wall_time_s
        );
        for k in &manifest.keys {
            let v = r
                .overrides
                .iter()
                .find(|(q, _)| q == k)
                .map_or(String::new(), |(_, v)| v.clone());
            out.push(',');
            out.push_str(&field(&v));
        }
        for v in &r.results {
            out.push(',');
            if let Some(v) = v {
                let _ = write!(out, "{v}");
            }
        }
        out.push('\n');
    }
    out
}

/// What `chain batch` is asked.
pub struct BatchArgs {
    pub manifest: PathBuf,
    pub out: PathBuf,
    /// Threads (default: the machine's cores).
    pub jobs: Option<usize>,
    /// (I, N): run the cases with index I modulo N.
    pub shard: Option<(usize, usize)>,
}

/// What a batch did.
pub struct BatchOutcome {
    pub rows: Vec<CaseRow>,
    /// The table written.
    pub table: PathBuf,
}

/// Runs a batch.
pub fn run_batch(args: &BatchArgs) -> Result<BatchOutcome, CliError> {
    let manifest = chain_core::batch::read_manifest(&args.manifest)
        .map_err(|e| CliError::Batch(e.to_string()))?;
    if let Some((i, n)) = args.shard
        && (n == 0 || i >= n)
    {
        return Err(CliError::Batch(format!(
            "--shard {i}/{n}: give I/N with N >= 1 and I in 0..N"
        )));
    }
    std::fs::create_dir_all(&args.out).map_err(|source| CliError::Write {
        path: args.out.display().to_string(),
        source,
    })?;
    let chosen: Vec<&Case> = manifest
        .cases
        .iter()
        .filter(|c| args.shard.is_none_or(|(i, n)| c.index % n == i))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .map_err(|e| CliError::Batch(format!("--jobs: {e}")))?;
    let rows: Vec<CaseRow> = pool.install(|| {
        use rayon::prelude::*;
        chosen
            .par_iter()
            .map(|c| run_case(&manifest, c, &args.out))
            .collect()
    });
    let table = match args.shard {
        None => args.out.join("cases.csv"),
        Some((i, n)) => args.out.join(format!("cases-shard-{i}-of-{n}.csv")),
    };
    std::fs::write(&table, cases_csv(&manifest, &rows)).map_err(|source| CliError::Write {
        path: table.display().to_string(),
        source,
    })?;
    let index = match args.shard {
        None => "index.html".to_string(),
        Some((i, n)) => format!("index-shard-{i}-of-{n}.html"),
    };
    let title = format!("chain batch: {}", args.manifest.display());
    crate::report::write_index(&args.out, &index, &manifest.keys, &rows, &title)
        .map_err(|e| CliError::Batch(format!("{index}: {e}")))?;
    Ok(BatchOutcome { rows, table })
}
