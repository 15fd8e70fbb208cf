//! `cargo xtask drag-cost`: what Morison drag adds to a step, at N = 17, 68 and 200 links.
//!
//! The line: 170 m of chain in water (buoyancy and added mass), from an anchor at the
//! origin to a fairlead 120 m out and 100 m up that surges and heaves (amplitudes 2 m and
//! 1 m, period 10 s), from its static shape. Each size runs two variants that differ only
//! by `[drag]` (C_n = 1.2, C_t = 0.4), in two ways of stepping:
//! * fixed steps (T = 0.01 s, M = 7): both variants take the same steps, so the ratio is
//!   what the drag's terms cost in the solve;
//! * tolerance-driven steps (1e-9, M = 7): each variant takes its own, and the drag's also
//!   pays for its crossing search and its cuts.
//!
//! Prints a Markdown table of subintervals and wall time per subinterval (the best of
//! three runs, the variants in alternation). `--only LINKS,STEPPING,VARIANT` runs one
//! variant once and prints its subintervals, for instruction counts under callgrind
//! (`bench/drag_cost.sh`, which counts only inside [`stepping`]).

use std::time::Instant;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::scene::{Scene, parse_scene};
use chain_core::stepper::Stepper;

/// The sizes of the comparison.
pub const SIZES: [usize; 3] = [17, 68, 200];

/// The line of N links with or without drag, stepped `stepping` ("fixed" or "adaptive").
pub fn scene(links: usize, stepping: &str, drag: bool, duration: f64) -> Result<Scene, String> {
    parse_scene(&scene_text(links, stepping, drag, duration)?).map_err(|e| e.to_string())
}

/// The scene file of [`scene`].
pub fn scene_text(
    links: usize,
    stepping: &str,
    drag: bool,
    duration: f64,
) -> Result<String, String> {
    let solver = match stepping {
        "fixed" => "terms = 7\nstep = 0.01",
        "adaptive" => "terms = 7\ntolerance = 1e-9",
        other => return Err(format!("stepping `{other}`: fixed or adaptive")),
    };
    let drag = if drag {
        "[drag]\nnormal = 1.2\ntangential = 0.4\n"
    } else {
        ""
    };
    let text = format!(
        r#"
[chain]
links = {links}
length = 170.0
weight = 1100.0
displacement = 0.0196
diameter = 0.158
gravity = 9.81
[water]
level = 200.0
density = 1025.0
[added_mass]
coefficient = 1.0
{drag}
[left]
x = "0"
y = "0"
[right]
x = "120 + 2*sin(0.6283185307179586*t)"
y = "100 + 1*sin(0.6283185307179586*t)"
[solver]
{solver}
[output]
duration = {duration}
interval = 0.1
"#
    );
    Ok(text)
}

/// Steps `scene` over its duration on the effects kernel: the subintervals taken. The one
/// function `bench/drag_cost.sh` counts the instructions of.
#[inline(never)]
pub fn stepping(scene: &Scene) -> Result<u64, String> {
    let init = initial_state(&scene.model, &scene.initial).map_err(|e| e.to_string())?;
    let kernel = EffectKernel::for_model(&scene.model, scene.solver.terms);
    let mut stepper = Stepper::with_settings(&scene.model, kernel, &init.state, &scene.solver);
    let mut steps = 0;
    while stepper.next_start() < scene.output.duration {
        stepper.advance().map_err(|e| e.to_string())?;
        steps += 1;
    }
    Ok(steps)
}

/// Subintervals and seconds per subinterval of one run.
fn timed(scene: &Scene) -> Result<(u64, f64), String> {
    let started = Instant::now();
    let steps = stepping(scene)?;
    Ok((steps, started.elapsed().as_secs_f64() / steps as f64))
}

/// `--only LINKS,STEPPING,VARIANT` (VARIANT: drag or none): one run, its subintervals.
fn only(spec: &str, duration: f64) -> Result<(), String> {
    let parts: Vec<&str> = spec.split(',').collect();
    let [links, stepping_kind, variant] = parts[..] else {
        return Err(format!("--only {spec}: LINKS,STEPPING,VARIANT"));
    };
    let links: usize = links
        .parse()
        .map_err(|_| format!("--only {spec}: LINKS is a number"))?;
    let drag = match variant {
        "drag" => true,
        "none" => false,
        other => return Err(format!("--only {spec}: variant `{other}`: drag or none")),
    };
    let steps = stepping(&scene(links, stepping_kind, drag, duration)?)?;
    println!("subintervals {steps}");
    Ok(())
}

pub fn run(only_spec: Option<&str>, duration: f64) -> Result<(), String> {
    if let Some(spec) = only_spec {
        return only(spec, duration);
    }
    println!(
        "| N | stepping | subintervals without drag | with drag | us per subinterval without | with | with / without |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for links in SIZES {
        for kind in ["fixed", "adaptive"] {
            let plain = scene(links, kind, false, duration)?;
            let drag = scene(links, kind, true, duration)?;
            let (mut best_plain, mut best_drag) = ((0, f64::INFINITY), (0, f64::INFINITY));
            for _ in 0..3 {
                let p = timed(&plain)?;
                let d = timed(&drag)?;
                best_plain = (p.0, best_plain.1.min(p.1));
                best_drag = (d.0, best_drag.1.min(d.1));
            }
            println!(
                "| {links} | {kind} | {} | {} | {:.1} | {:.1} | {:.2} |",
                best_plain.0,
                best_drag.0,
                best_plain.1 * 1e6,
                best_drag.1 * 1e6,
                best_drag.1 / best_plain.1
            );
        }
    }
    Ok(())
}
