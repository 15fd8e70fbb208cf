//! Example 1 run long: how fast two well-resolved solutions separate (the forced, undamped
//! chain is chaotic), and where the seed's fixed step stops being usable.
//!
//! `cargo run --release -p chain_tests --example chaos`

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::run::{Observer, Report, Row, RunOptions, run};
use chain_core::scene::{Scene, parse_scene};
use chain_core::stepper::Stepper;

struct RightEnd(Vec<(f64, [f64; 2])>);

impl Observer for RightEnd {
    fn row(&mut self, r: &Row) -> Result<(), String> {
        self.0.push((r.t, r.forces[r.forces.len() - 1]));
        Ok(())
    }
}

fn solve(s: &Scene, terms: usize, step: f64, duration: f64) -> (Report, RightEnd) {
    let init = initial_state(&s.model, &s.initial).expect("catenary");
    let mut stepper = Stepper::new(&s.model, GenericKernel::new(10, terms), &init.state, step);
    let mut rows = RightEnd(Vec::new());
    let report = run(
        &s.model,
        &mut stepper,
        RunOptions {
            duration,
            interval: 10.0,
        },
        &mut rows,
    );
    (report, rows)
}

fn main() {
    let s = parse_scene(include_str!("../../scenes/example1.toml")).expect("example 1 parses");
    let (_, fine) = solve(&s, 12, 0.0025, 120.0);
    let (_, coarse) = solve(&s, 12, 0.005, 120.0);
    println!("right-end force of M = 12 with T = 0.0025 s and T = 0.005 s:");
    println!("| t (s) | H{{N+1}} (N) | difference (N) |");
    println!("| --- | --- | --- |");
    for (a, b) in fine.0.iter().zip(&coarse.0) {
        let d = (a.1[0] - b.1[0]).abs().max((a.1[1] - b.1[1]).abs());
        println!("| {} | {:.3} | {d:.1e} |", a.0, a.1[0]);
    }
    let (report, _) = solve(&s, 5, 0.0125, 200.0);
    println!(
        "seed's settings (M = 5, T = 0.0125 s) over 200 s: {}",
        report.error.as_deref().unwrap_or("completed")
    );
    for w in &report.warnings {
        if w.starts_with("accuracy") {
            println!("  {w}");
        }
    }
}
