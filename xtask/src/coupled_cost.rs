//! `cargo xtask coupled-cost`: what a coupled line's host steps cost, with the orders that
//! fit a forced subinterval and with all M, side by side.
//!
//! Three lines, each with its fairlead coupled and driven by the host with the motion its
//! scene prescribes (positions, velocities and accelerations sampled at each host step):
//! * `seabed`: the shipped seabed line (`scenes/mooring_seabed.toml`, N = 50, tolerance
//!   1e-9), heaving 2 m at 0.6 rad/s;
//! * `drag`: the 170 m line of `cargo xtask drag-cost` in water with drag and added mass
//!   (N = 17, M = 7, tolerance 1e-9), surging 2 m and heaving 1 m at a period of 10 s;
//! * `hanging`: the shipped hanging line (`scenes/hanging_line.toml`: two segments, a clump,
//!   drag in a current, a free end), its top end moving 1.5 m and 0.8 m.
//!
//! For host steps of 5, 25 and 100 ms over `--duration` seconds, each line runs in three
//! ways, in alternation, the best of three wall times kept: with subintervals spanning
//! several host steps and the fitted orders (`span`, the default), with each host step a
//! subinterval of fitted orders (`fit`), and with all M in every subinterval (`all`).
//! Each is compared with a run of the same host steps at a tolerance 1000 times smaller
//! with all M and no spanning (the line's converged answer for that host path): the
//! largest fairlead force difference over the largest force. `--only
//! CASE,DT,span|fit|all` runs one variant once and prints its subintervals, for
//! instruction counts under callgrind (`bench/coupled_cost.sh`, counting inside
//! [`host_steps`]).

use std::time::Instant;

use chain_core::coupling::CoupledLine;
use chain_core::effects::EffectKernel;
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::scene::{Scene, parse_scene};

/// The host steps of the comparison (s).
pub const HOST_STEPS: [f64; 3] = [0.005, 0.025, 0.1];

/// A fairlead motion: position, velocity and acceleration at t.
type Motion = fn(f64) -> ([f64; 2], [f64; 2], [f64; 2]);

fn seabed_motion(t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let w = 0.6;
    (
        [400.0, 200.0 + 2.0 * (w * t).sin()],
        [0.0, 2.0 * w * (w * t).cos()],
        [0.0, -2.0 * w * w * (w * t).sin()],
    )
}

fn drag_motion(t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let w = 0.6283185307179586;
    let (s, c) = (w * t).sin_cos();
    (
        [120.0 + 2.0 * s, 100.0 + s],
        [2.0 * w * c, w * c],
        [-2.0 * w * w * s, -w * w * s],
    )
}

fn hanging_motion(t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let (a, b) = (0.4, 0.9);
    (
        [1.5 * (a * t).sin(), 0.8 * (b * t).sin()],
        [1.5 * a * (a * t).cos(), 0.8 * b * (b * t).cos()],
        [-1.5 * a * a * (a * t).sin(), -0.8 * b * b * (b * t).sin()],
    )
}

/// The scene of `case` with its fairlead coupled (prescribed by its expressions when
/// `free`), at `tolerance`, and its motion.
fn case(name: &str, tolerance: Option<f64>, free: bool) -> Result<(Scene, Motion), String> {
    let root = crate::root();
    let read = |file: &str| {
        std::fs::read_to_string(root.join("scenes").join(file)).map_err(|e| format!("{file}: {e}"))
    };
    let (text, motion): (String, Motion) = match name {
        "seabed" => (
            read("mooring_seabed.toml")?.replace(
                "y = \"200 + 2*sin(0.6*t)\"",
                "y = \"200 + 2*sin(0.6*t)\"\ncoupled = true",
            ),
            seabed_motion,
        ),
        "drag" => {
            let y = "y = \"100 + 1*sin(0.6283185307179586*t)\"";
            let text = crate::drag_cost::scene_text(17, "adaptive", true, 1.0)?
                .replace(y, &format!("{y}\ncoupled = true"));
            (text, drag_motion)
        }
        "hanging" => (
            read("hanging_line.toml")?.replace(
                "y = \"0.8*sin(0.9*t)\"",
                "y = \"0.8*sin(0.9*t)\"\ncoupled = true",
            ),
            hanging_motion,
        ),
        other => return Err(format!("case `{other}`: seabed, drag or hanging")),
    };
    let mut scene = parse_scene(&text).map_err(|e| format!("{name}: {e}"))?;
    if free {
        scene = parse_scene(&text.replace("\ncoupled = true", ""))
            .map_err(|e| format!("{name}: {e}"))?;
    } else if scene.model.coupled.is_none() {
        return Err(format!("{name}: the scene's fairlead is not coupled"));
    }
    if let (Some(tol), chain_core::stepper::Stepping::Adaptive { tolerance, .. }) =
        (tolerance, &mut scene.solver.stepping)
    {
        *tolerance = tol;
    }
    Ok((scene, motion))
}

/// The tolerance of `scene`'s steps.
fn tolerance_of(scene: &Scene) -> f64 {
    match scene.solver.stepping {
        chain_core::stepper::Stepping::Adaptive { tolerance, .. } => tolerance,
        chain_core::stepper::Stepping::Fixed { .. } => f64::NAN,
    }
}

/// What a run of host steps gave.
struct Ran {
    forces: Vec<[f64; 2]>,
    subintervals: u64,
    fitted: u64,
    fallbacks: u64,
}

/// How a coupled run's subintervals are taken: spanning host steps (with fitted orders),
/// one per host step with fitted orders, or one per host step with all M.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Variant {
    Span,
    Fit,
    All,
}

impl Variant {
    fn parse(name: &str) -> Option<Self> {
        match name {
            "span" => Some(Self::Span),
            "fit" => Some(Self::Fit),
            "all" => Some(Self::All),
            _ => None,
        }
    }
}

/// Drives `scene`'s coupled line on its hand-written kernel with host steps of `dt` for
/// `duration` seconds, its subintervals taken as `variant` says: the fairlead force after
/// each step. The one function `bench/coupled_cost.sh` counts the instructions of.
#[inline(never)]
pub fn host_steps(
    scene: &Scene,
    motion: Motion,
    dt: f64,
    duration: f64,
    variant: Variant,
) -> Result<(Vec<[f64; 2]>, [u64; 3]), String> {
    let m = scene.solver.terms;
    let ran = if scene.model.has_extra_effects() {
        drive(
            CoupledLine::new(
                &scene.model,
                &scene.solver,
                EffectKernel::for_model(&scene.model, m),
            ),
            motion,
            dt,
            duration,
            variant,
        )
    } else {
        drive(
            CoupledLine::new(
                &scene.model,
                &scene.solver,
                GenericKernel::new(scene.model.chain.links, m),
            ),
            motion,
            dt,
            duration,
            variant,
        )
    }?;
    Ok((ran.forces, [ran.subintervals, ran.fitted, ran.fallbacks]))
}

fn drive<K: Kernel + Clone>(
    line: Result<CoupledLine<K>, chain_core::coupling::CouplingError>,
    motion: Motion,
    dt: f64,
    duration: f64,
    variant: Variant,
) -> Result<Ran, String> {
    let mut line = line
        .map_err(|e| e.to_string())?
        .with_order_fitting(variant != Variant::All)
        .with_spanning(variant == Variant::Span);
    let (x, v, a) = motion(0.0);
    line.init_with_acceleration(x, v, Some(a))
        .map_err(|e| e.to_string())?;
    let steps = (duration / dt).round() as usize;
    let mut forces = Vec::with_capacity(steps);
    let mut subintervals = 0;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (x, v, a) = motion((k + 1) as f64 * dt);
        let out = line
            .step(t, dt, x, v, Some(a))
            .map_err(|e| format!("at t = {t}: {e}"))?;
        subintervals += out.subintervals;
        forces.push(out.force);
    }
    let stats = line.stepper().map(|s| s.stats()).ok_or("no stepper")?;
    Ok(Ran {
        forces,
        subintervals,
        fitted: stats.fitted,
        fallbacks: stats.fit_fallbacks,
    })
}

/// The largest difference of `a` from `reference` over the largest reference force.
fn relative_error(a: &[[f64; 2]], reference: &[[f64; 2]]) -> f64 {
    let scale = reference
        .iter()
        .flatten()
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let worst = a
        .iter()
        .zip(reference)
        .flat_map(|(p, q)| [(p[0] - q[0]).abs(), (p[1] - q[1]).abs()])
        .fold(0.0f64, f64::max);
    worst / scale
}

/// Steps `scene` (its fairlead prescribed) over `duration` seconds, as `chain run` does
/// without its writers: the subintervals taken. Counted by `bench/coupled_cost.sh` beside
/// [`host_steps`].
#[inline(never)]
pub fn free_run(scene: &Scene, duration: f64) -> Result<u64, String> {
    let init = chain_core::initial::initial_state(&scene.model, &scene.initial)
        .map_err(|e| e.to_string())?;
    let m = scene.solver.terms;
    if scene.model.has_extra_effects() {
        let kernel = EffectKernel::for_model(&scene.model, m);
        free_steps(scene, kernel, &init.state, duration)
    } else {
        let kernel = GenericKernel::new(scene.model.chain.links, m);
        free_steps(scene, kernel, &init.state, duration)
    }
}

fn free_steps<K: Kernel>(
    scene: &Scene,
    kernel: K,
    state: &chain_core::stepper::State,
    duration: f64,
) -> Result<u64, String> {
    let mut stepper =
        chain_core::stepper::Stepper::with_settings(&scene.model, kernel, state, &scene.solver);
    let mut steps = 0;
    while stepper.next_start() < duration {
        stepper.advance().map_err(|e| e.to_string())?;
        steps += 1;
    }
    Ok(steps)
}

/// `--only CASE,DT,span|fit|all` (or `CASE,free,-`: the free run): one run, its
/// subintervals.
fn only(spec: &str, duration: f64, tolerance: Option<f64>) -> Result<(), String> {
    let parts: Vec<&str> = spec.split(',').collect();
    let [name, dt, variant] = parts[..] else {
        return Err(format!("--only {spec}: CASE,DT,VARIANT"));
    };
    if dt == "free" {
        let (scene, _) = case(name, tolerance, true)?;
        let steps = free_run(&scene, duration)?;
        println!("subintervals {steps} fitted 0 fallbacks 0");
        return Ok(());
    }
    let dt: f64 = dt
        .parse()
        .map_err(|_| format!("--only {spec}: DT is a number (s)"))?;
    let variant = Variant::parse(variant)
        .ok_or_else(|| format!("--only {spec}: variant `{variant}`: span, fit or all"))?;
    let (scene, motion) = case(name, tolerance, false)?;
    let (_, counts) = host_steps(&scene, motion, dt, duration, variant)?;
    println!(
        "subintervals {} fitted {} fallbacks {}",
        counts[0], counts[1], counts[2]
    );
    Ok(())
}

pub fn run(only_spec: Option<&str>, duration: f64, tolerance: Option<f64>) -> Result<(), String> {
    if let Some(spec) = only_spec {
        return only(spec, duration, tolerance);
    }
    println!(
        "| line | host step (s) | subintervals, spanning | one per host step, fitted | all M | us per host step, spanning | fitted | all M | spanning / fitted | error spanning | error fitted | error all M |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let variants = [Variant::Span, Variant::Fit, Variant::All];
    for name in ["seabed", "drag", "hanging"] {
        let (scene, motion) = case(name, tolerance, false)?;
        let (reference_scene, _) = case(name, Some(1e-3 * tolerance_of(&scene)), false)?;
        for dt in HOST_STEPS {
            let steps = (duration / dt).round();
            let (reference, _) = host_steps(&reference_scene, motion, dt, duration, Variant::All)?;
            let mut best = [f64::INFINITY; 3];
            let mut ran: [Option<(Vec<[f64; 2]>, [u64; 3])>; 3] = [None, None, None];
            for _ in 0..3 {
                for (i, variant) in variants.into_iter().enumerate() {
                    let started = Instant::now();
                    let r = host_steps(&scene, motion, dt, duration, variant)?;
                    best[i] = best[i].min(started.elapsed().as_secs_f64() / steps);
                    ran[i] = Some(r);
                }
            }
            let [span, fit, all] = ran.map(|r| r.expect("ran"));
            println!(
                "| {name} | {dt} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.1e} | {:.1e} | {:.1e} |",
                span.1[0],
                fit.1[0],
                all.1[0],
                best[0] * 1e6,
                best[1] * 1e6,
                best[2] * 1e6,
                best[0] / best[1],
                relative_error(&span.0, &reference),
                relative_error(&fit.0, &reference),
                relative_error(&all.0, &reference),
            );
        }
    }
    Ok(())
}
