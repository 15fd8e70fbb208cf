//! `cargo xtask crossings`: drag crossings carried inside a subinterval against crossings
//! that end it, at equal tolerance, side by side.
//!
//! Two lines with many crossings: the shipped hanging line (`scenes/hanging_line.toml`: two
//! segments, a clump, drag in a current, a free end) and the 170 m line of `cargo xtask
//! drag-cost` at N = 68 (drag, added mass, the fairlead surging and heaving). Each runs
//! `--duration` seconds at tolerances 1e-5, 1e-7 and 1e-9 (M from the tolerance, as a
//! scene without `terms` has it), with crossings carried where the frozen branch meets the
//! tolerance and with every crossing ending its subinterval, in alternation, the best of
//! three wall times kept. Both are compared with the same line at tolerance 1e-12 with
//! every crossing ending its subinterval (the method that locates each kink, converged):
//! the largest difference of the end forces over the output rows, over the largest end
//! force.

use std::time::Instant;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::run::{Observer, Row, RunOptions, run};
use chain_core::scene::{Scene, parse_scene, terms_for_tolerance};
use chain_core::stepper::{StepStats, Stepper, Stepping};

/// The tolerances of the comparison.
const TOLERANCES: [f64; 3] = [1e-5, 1e-7, 1e-9];

/// The end forces of every output row: the first node's and the last's.
#[derive(Default)]
struct EndForces(Vec<[f64; 4]>);

impl Observer for EndForces {
    fn row(&mut self, row: &Row) -> Result<(), String> {
        let (a, b) = (row.forces[0], row.forces[row.forces.len() - 1]);
        self.0.push([a[0], a[1], b[0], b[1]]);
        Ok(())
    }
}

/// The line `name` at `tolerance` over `duration` seconds.
fn line(name: &str, tolerance: f64, duration: f64) -> Result<Scene, String> {
    let text = match name {
        "hanging" => std::fs::read_to_string(crate::root().join("scenes/hanging_line.toml"))
            .map_err(|e| format!("hanging_line.toml: {e}"))?,
        "drag68" => crate::drag_cost::scene_text(68, "adaptive", true, duration)?,
        other => return Err(format!("line `{other}`: hanging or drag68")),
    };
    let mut scene = parse_scene(&text).map_err(|e| format!("{name}: {e}"))?;
    scene.output.duration = duration;
    scene.solver.terms = terms_for_tolerance(tolerance);
    if let Stepping::Adaptive { tolerance: t, .. } = &mut scene.solver.stepping {
        *t = tolerance;
    }
    Ok(scene)
}

/// One run of `scene`, crossings carried when `carry`: its end forces and statistics.
fn solve(scene: &Scene, carry: bool) -> Result<(Vec<[f64; 4]>, StepStats), String> {
    let init = initial_state(&scene.model, &scene.initial).map_err(|e| e.to_string())?;
    let kernel = EffectKernel::for_model(&scene.model, scene.solver.terms);
    let mut stepper = Stepper::with_settings(&scene.model, kernel, &init.state, &scene.solver)
        .with_carried_crossings(carry);
    let mut rows = EndForces::default();
    let opts = RunOptions {
        duration: scene.output.duration,
        interval: scene.output.interval,
    };
    let report = run(&scene.model, &mut stepper, opts, &mut rows);
    if let Some(e) = report.error {
        return Err(e);
    }
    Ok((rows.0, stepper.stats()))
}

/// The largest difference of `a` from `reference` over the largest reference force.
fn relative_error(a: &[[f64; 4]], reference: &[[f64; 4]]) -> f64 {
    let scale = reference
        .iter()
        .flatten()
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let worst = a
        .iter()
        .zip(reference)
        .flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).abs()))
        .fold(0.0f64, f64::max);
    worst / scale
}

pub fn run_report(duration: f64) -> Result<(), String> {
    println!(
        "| line | tolerance | M | subintervals, carried | cut at every crossing | crossings cut, carried | cut at every crossing | crossings carried | ms per run, carried | cut at every crossing | error carried | error cut at every crossing |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for name in ["hanging", "drag68"] {
        let (reference, _) = solve(&line(name, 1e-12, duration)?, false)?;
        for tolerance in TOLERANCES {
            let scene = line(name, tolerance, duration)?;
            let (mut best_carry, mut best_cut) = (f64::INFINITY, f64::INFINITY);
            let (mut carried, mut cut) = (None, None);
            for _ in 0..3 {
                let started = Instant::now();
                carried = Some(solve(&scene, true)?);
                best_carry = best_carry.min(started.elapsed().as_secs_f64());
                let started = Instant::now();
                cut = Some(solve(&scene, false)?);
                best_cut = best_cut.min(started.elapsed().as_secs_f64());
            }
            let ((fc, sc), (fx, sx)) = (carried.expect("ran"), cut.expect("ran"));
            println!(
                "| {name} | {tolerance:e} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1e} | {:.1e} |",
                scene.solver.terms,
                sc.accepted,
                sx.accepted,
                sc.drag_crossings,
                sx.drag_crossings,
                sc.crossings_carried,
                best_carry * 1e3,
                best_cut * 1e3,
                relative_error(&fc, &reference),
                relative_error(&fx, &reference),
            );
        }
    }
    Ok(())
}
