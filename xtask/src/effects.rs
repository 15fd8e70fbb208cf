//! `cargo xtask effects`: what each effect costs per subinterval, side by side in one
//! process.
//!
//! Example 1's chain and motion at the seed's fixed T = 0.0125 s and M = 5 (the same number
//! of subintervals for every variant), 10 s: the seed's scene on the hand-written generic
//! kernel and on the generated N = 10, M = 5 kernel (the paths a scene without effects
//! takes), then the effects kernel with no effect and with each effect on its own, and with
//! all of them. Each variant is timed around `Stepper::advance` over repeated runs of at
//! least 0.2 s, the best of three rounds (rounds go through the variants in turn, so a drift
//! of the machine's speed affects all alike); the table gives microseconds per subinterval
//! and the ratio to the seed's generic path.

use std::time::Instant;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::scene::{Scene, parse_scene};
use chain_core::stepper::Stepper;

/// Example 1 with `chain` lines for [chain], `right` lines for [right] and `extra` tables.
fn scene_text(chain: &str, right: &str, extra: &str) -> String {
    format!(
        r#"
[chain]
{chain}
gravity = 9.81
{extra}
[left]
x = "0"
y = "0"
[right]
{right}
[solver]
terms = 5
step = 0.0125
[output]
duration = 10.0
interval = 0.1
"#
    )
}

const UNIFORM: &str =
    "links = 10\nlength = 47.0\nweight = 50.0\ndisplacement = 0.002\ndiameter = 0.05";
const MOVING: &str = "x = \"30 + 5*cos(0.5*t)\"\ny = \"20 + 3*cos(1.25*t)\"";
const WATER: &str = "[water]\nlevel = 100.0";

/// The variants: name, scene text.
fn variants() -> Vec<(&'static str, String)> {
    let segments = "[[segments]]\nlinks = 5\nlength = 23.5\nweight = 60.0\ndisplacement = 0.002\ndiameter = 0.05\n[[segments]]\nlinks = 5\nlength = 23.5\nweight = 40.0\ndisplacement = 0.002\ndiameter = 0.05";
    vec![
        ("no effect", scene_text(UNIFORM, MOVING, "")),
        ("segments", scene_text("", MOVING, segments)),
        (
            "point body with a force",
            scene_text(
                UNIFORM,
                MOVING,
                "[[points]]\nnode = 6\nmass = 20.0\nfx = \"10*sin(t)\"",
            ),
        ),
        ("free end", scene_text(UNIFORM, "free = true", "")),
        ("buoyancy", scene_text(UNIFORM, MOVING, WATER)),
        (
            "buoyancy + added mass",
            scene_text(UNIFORM, MOVING, &format!("{WATER}\n[added_mass]")),
        ),
        (
            "buoyancy + drag",
            scene_text(
                UNIFORM,
                MOVING,
                &format!("{WATER}\n[drag]\ntangential = 0.4"),
            ),
        ),
        (
            "buoyancy + drag + uniform current",
            scene_text(
                UNIFORM,
                MOVING,
                &format!("{WATER}\n[drag]\ntangential = 0.4\n[current]\nx = 0.5"),
            ),
        ),
        (
            "buoyancy + drag + current profile",
            scene_text(
                UNIFORM,
                MOVING,
                &format!("{WATER}\n[drag]\ntangential = 0.4\n[current]\nx = \"0.5 + 0.01*y\""),
            ),
        ),
        (
            "all of them",
            scene_text(
                "",
                "free = true",
                &format!(
                    "{segments}\n{WATER}\n[added_mass]\n[drag]\ntangential = 0.4\n[current]\nx = \"0.5 + 0.01*y\"\n[[points]]\nnode = 11\nmass = 20.0\nfx = \"10*sin(t)\""
                ),
            ),
        ),
    ]
}

/// Seconds per subinterval of one 10 s run of `scene` with `kernel`, timed over repeats
/// of at least 0.2 s.
fn per_step<K: Kernel + Clone>(scene: &Scene, kernel: K) -> Result<f64, String> {
    let init = initial_state(&scene.model, &scene.initial).map_err(|e| e.to_string())?;
    let (mut total, mut steps) = (0.0, 0u64);
    while total < 0.2 {
        let mut stepper =
            Stepper::with_settings(&scene.model, kernel.clone(), &init.state, &scene.solver);
        let started = Instant::now();
        while stepper.next_start() < scene.output.duration {
            stepper.advance().map_err(|e| e.to_string())?;
            steps += 1;
        }
        total += started.elapsed().as_secs_f64();
    }
    Ok(total / steps as f64)
}

pub fn run() -> Result<(), String> {
    let seed = parse_scene(&scene_text(
        "links = 10\nlength = 47.0\nweight = 50.0",
        MOVING,
        "",
    ))
    .map_err(|e| e.to_string())?;
    let generated = generated::kernel_for(10, 5, true, false).ok_or("no generated N10M5 kernel")?;
    let scenes: Vec<(&str, Scene)> = variants()
        .into_iter()
        .map(|(name, text)| {
            parse_scene(&text)
                .map(|s| (name, s))
                .map_err(|e| format!("{name}: {e}"))
        })
        .collect::<Result<_, _>>()?;
    let rows = 2 + scenes.len();
    let mut best = vec![f64::INFINITY; rows];
    for round in 0..3 {
        eprintln!("round {} of 3", round + 1);
        best[0] = best[0].min(per_step(&seed, GenericKernel::new(10, 5))?);
        best[1] = best[1].min(generated.clone().with(Timed { scene: &seed })?);
        for (i, (_, s)) in scenes.iter().enumerate() {
            let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
            best[2 + i] = best[2 + i].min(per_step(s, kernel)?);
        }
    }
    println!("| path | effects | us per subinterval | vs the seed's generic path |");
    println!("| --- | --- | --- | --- |");
    let base = best[0];
    let line = |path: &str, what: &str, t: f64| {
        println!("| {path} | {what} | {:.2} | {:.2} |", t * 1e6, t / base);
    };
    line("generic (seed's kernel)", "none (example 1)", best[0]);
    line("generated N10M5", "none (example 1)", best[1]);
    for (i, (name, _)) in scenes.iter().enumerate() {
        line("effects kernel", name, best[2 + i]);
    }
    Ok(())
}

/// A generated kernel timed by its own type.
struct Timed<'a> {
    scene: &'a Scene,
}

impl generated::WithKernel for Timed<'_> {
    type Output = Result<f64, String>;
    fn call<K: Kernel + Clone>(self, kernel: K) -> Self::Output {
        per_step(self.scene, kernel)
    }
}
