//! `chain run SCENE.toml --out DIR [--duration SECONDS]`

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "chain",
    version,
    about = "Dynamics of plane chains of inextensible links by power series in time"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene: writes nodes.csv, forces.csv, summary.json, SVG plots and report.html
    /// into DIR.
    Run {
        /// Scene file (TOML).
        scene: std::path::PathBuf,
        /// Output directory (created if missing).
        #[arg(long)]
        out: std::path::PathBuf,
        /// Simulated time in seconds, instead of the scene's output.duration.
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Kernel: a generated one when it matches the scene (auto), or force one.
        #[arg(long, value_enum, default_value_t = EngineArg::Auto)]
        engine: EngineArg,
        /// Do not write report.html.
        #[arg(long)]
        no_report: bool,
    },
    /// Write DIR/report.html from the outputs of a run in DIR (its summary.json and files).
    Report {
        /// Output directory of a `chain run` (or of a batch case).
        dir: std::path::PathBuf,
    },
    /// Run the cases of a manifest (a base scene and overrides), each into DIR/<case id>/,
    /// in parallel; one row per case in DIR/cases.csv. Finished cases are skipped.
    Batch {
        /// Case manifest (TOML).
        manifest: std::path::PathBuf,
        /// Output directory (created if missing).
        #[arg(long)]
        out: std::path::PathBuf,
        /// Cases run at once (default: the machine's cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// I/N: run every N-th case from the I-th (0-based), for job arrays.
        #[arg(long, value_parser = shard)]
        shard: Option<(usize, usize)>,
    },
    /// Read a MoorDyn v2 input file and write the equivalent TOML scene of each of its
    /// lines (chains of lines joined by free points) into DIR.
    ImportMoordyn {
        /// MoorDyn v2 input file.
        file: std::path::PathBuf,
        /// Output directory (created if missing).
        #[arg(long)]
        out: std::path::PathBuf,
    },
}

/// `I/N` of `--shard`.
fn shard(text: &str) -> Result<(usize, usize), String> {
    let (i, n) = text
        .split_once('/')
        .ok_or_else(|| format!("'{text}' is not I/N"))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("'{i}' is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("'{n}' is not a number"))?;
    if n == 0 || i >= n {
        return Err(format!("{i}/{n}: N must be at least 1 and I in 0..N"));
    }
    Ok((i, n))
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum EngineArg {
    Auto,
    Generic,
    Generated,
}

/// Parses the command line and runs the subcommand; the exit code says how it went.
fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Run {
            scene,
            out,
            duration,
            engine,
            no_report,
        } => run(chain_cli::RunArgs {
            scene,
            out,
            duration,
            progress: true,
            engine: match engine {
                EngineArg::Auto => chain_cli::Engine::Auto,
                EngineArg::Generic => chain_cli::Engine::Generic,
                EngineArg::Generated => chain_cli::Engine::Generated,
            },
            report: !no_report,
        }),
        Command::Batch {
            manifest,
            out,
            jobs,
            shard,
        } => batch(chain_cli::batch::BatchArgs {
            manifest,
            out,
            jobs,
            shard,
        }),
        Command::Report { dir } => report(&dir),
        Command::ImportMoordyn { file, out } => import_moordyn(&file, &out),
    }
}

/// `chain run`: 0 when the run completed, 1 when it failed part-way (its error on stderr),
/// 2 when it could not start.
fn run(args: chain_cli::RunArgs) -> ExitCode {
    match chain_cli::run(&args) {
        Ok(outcome) if outcome.completed => {
            warn(&outcome);
            ExitCode::SUCCESS
        }
        Ok(outcome) => {
            warn(&outcome);
            eprintln!(
                "error: {}",
                outcome.error.as_deref().unwrap_or("the run failed")
            );
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// `chain batch`: prints the table's path and the cases that failed; 1 when any did, 2
/// when the batch could not start.
fn batch(args: chain_cli::batch::BatchArgs) -> ExitCode {
    match chain_cli::batch::run_batch(&args) {
        Ok(done) => {
            let failed = done.rows.iter().filter(|r| r.status != "completed").count();
            println!(
                "{}: {} cases, {failed} failed",
                done.table.display(),
                done.rows.len()
            );
            if failed == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// `chain report DIR`: prints the page's path; 2 when it could not be written.
fn report(dir: &std::path::Path) -> ExitCode {
    match chain_cli::report::write(dir) {
        Ok(path) => {
            println!("{}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// `chain import-moordyn`: prints each scene written (the file's warnings on stderr); 2
/// when the file could not be imported.
fn import_moordyn(file: &std::path::Path, out: &std::path::Path) -> ExitCode {
    match chain_cli::import_moordyn(file, out) {
        Ok(imported) => {
            for w in &imported.warnings {
                eprintln!("warning: {w}");
            }
            for s in &imported.scenes {
                println!("{}", s.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Repeats the run's warnings (also in summary.json) on stderr.
fn warn(outcome: &chain_cli::Outcome) {
    for w in outcome.report.warnings() {
        eprintln!("warning: {w}");
    }
}
