//! `cargo xtask scaling`: cost per subinterval against the number of links N.
//!
//! Example 1's geometry and motion (L = 47 m, 50 N/m, right end on the seed's ellipse) with
//! N = 10, 30, 100, 300, 1000 links (a = L/N), generic kernel, tolerance-driven steps at
//! 1e-8 with M = 5 and M = 10. For each: three stretches of subintervals from the start
//! are timed (`Stepper::advance` only, after one untimed step; the fastest stretch is
//! kept), and the table gives time
//! per subinterval, time per simulated second, the mean T, and time per subinterval over
//! N = 100's (the per-step cost grows like N: 10 is linear).

use std::fmt::Write as _;
use std::time::Instant;

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::scene::parse_scene;
use chain_core::stepper::{Stepper, Stepping};

const EXAMPLE1: &str = include_str!("../../scenes/example1.toml");

struct Row {
    links: usize,
    terms: usize,
    steps: u64,
    per_step: f64,
    per_second: f64,
    mean_step: f64,
}

fn measure(links: usize, terms: usize) -> Result<Row, String> {
    let text = EXAMPLE1.replace("links = 10", &format!("links = {links}"));
    let scene = parse_scene(&text).map_err(|e| e.to_string())?;
    let init = initial_state(&scene.model, &scene.initial).map_err(|e| e.to_string())?;
    let stepping = Stepping::Adaptive {
        tolerance: 1e-8,
        max_step: f64::INFINITY,
    };
    let mut stepper = Stepper::with_stepping(
        &scene.model,
        GenericKernel::new(links, terms),
        &init.state,
        stepping,
    );
    stepper.advance().map_err(|e| e.to_string())?;
    // About 2e5 link-steps per timing (at least 50 subintervals), timed three times over
    // successive stretches of the run; the fastest stretch is kept (the shared machine's
    // noise only ever adds time).
    let steps = (200_000 / links).max(50) as u64;
    let mut best = (f64::INFINITY, 0.0);
    for _ in 0..3 {
        let t_start = stepper.next_start();
        let started = Instant::now();
        for _ in 0..steps {
            stepper.advance().map_err(|e| e.to_string())?;
        }
        let wall = started.elapsed().as_secs_f64();
        if wall < best.0 {
            best = (wall, stepper.next_start() - t_start);
        }
    }
    let (wall, simulated) = best;
    Ok(Row {
        links,
        terms,
        steps,
        per_step: wall / steps as f64,
        per_second: wall / simulated,
        mean_step: simulated / steps as f64,
    })
}

pub fn report() -> Result<(), String> {
    if cfg!(debug_assertions) {
        return Err(
            "timings need an optimised build: cargo run --release -p xtask -- scaling".into(),
        );
    }
    let mut out = String::from(
        "| N | M | subintervals timed | mean T (s) | time per subinterval (us) | per simulated second (s) | per subinterval / N = 100's |\n| --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for terms in [5, 10] {
        let rows: Vec<Row> = [10, 30, 100, 300, 1000]
            .iter()
            .map(|&n| measure(n, terms))
            .collect::<Result<_, _>>()?;
        let at100 = rows
            .iter()
            .find(|r| r.links == 100)
            .map_or(1.0, |r| r.per_step);
        for r in &rows {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {:.3e} | {:.2} | {:.3e} | {:.2} |",
                r.links,
                r.terms,
                r.steps,
                r.mean_step,
                r.per_step * 1e6,
                r.per_second,
                r.per_step / at100
            );
        }
    }
    print!("{out}");
    Ok(())
}
