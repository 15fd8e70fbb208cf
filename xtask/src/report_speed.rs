//! `cargo xtask report-speed`: what writing report.html costs against the run it reports,
//! for every shipped scene at its own duration. Each scene is run once without the report
//! (`chain_cli::run`, `report: false`), then the page is written from that output folder
//! (`chain_cli::report::write`, what `chain report DIR` does); both are timed five times,
//! alternating, and the fastest of each is kept (the shared machine's noise only adds
//! time). The bound it checks: the report takes at most 10 % of the run, or at most 50 ms
//! when the run is shorter than that.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

pub fn report() -> Result<(), String> {
    let root = crate::root();
    let out = root.join("target/report-speed");
    let mut scenes: Vec<_> = std::fs::read_dir(root.join("scenes"))
        .map_err(|e| format!("scenes: {e}"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    let mut table = String::from(
        "| scene | output rows | run (s) | report (s) | report / run | bound met |\n| --- | --- | --- | --- | --- | --- |\n",
    );
    let mut all_met = true;
    for scene in &scenes {
        let name = scene
            .file_stem()
            .map_or(String::new(), |s| s.to_string_lossy().into_owned());
        let dir = out.join(&name);
        let (mut run_best, mut report_best, mut rows) = (f64::INFINITY, f64::INFINITY, 0);
        for _ in 0..5 {
            let args = chain_cli::RunArgs {
                scene: scene.clone(),
                out: dir.clone(),
                duration: None,
                progress: false,
                engine: chain_cli::Engine::Auto,
                report: false,
            };
            let started = Instant::now();
            let outcome = chain_cli::run(&args).map_err(|e| e.to_string())?;
            run_best = run_best.min(started.elapsed().as_secs_f64());
            rows = outcome.report.output_rows();
            let started = Instant::now();
            chain_cli::report::write(Path::new(&dir)).map_err(|e| e.to_string())?;
            report_best = report_best.min(started.elapsed().as_secs_f64());
        }
        let met = report_best <= 0.1 * run_best || (run_best < 0.05 && report_best <= 0.05);
        all_met &= met;
        let _ = writeln!(
            table,
            "| {name} | {rows} | {run_best:.4} | {report_best:.4} | {:.3} | {} |",
            report_best / run_best,
            if met { "yes" } else { "no" }
        );
    }
    print!("{table}");
    if all_met {
        Ok(())
    } else {
        Err("the report costs more than its bound for some scene".into())
    }
}
