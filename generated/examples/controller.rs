//! A fixed-rate control loop embedding a real mooring line: the 50-link line of
//! `scenes/mooring_seabed.toml` (500 m of chain, about 200 m of it on the seabed), on its
//! generated kernel (N = 50, M = 12, segments and a seabed). Each 50 ms tick it feeds the
//! fairlead's position, velocity and acceleration (here the scene's heave, as a floating
//! body's sensors would give them) and reads back the fairlead force; nodes land on the
//! bed and lift off inside the ticks. The whole solver state is one value on the stack;
//! nothing is allocated after the set-up. `TICK=0.1` before the command sets another tick
//! (s). At the end the same scene runs as `chain run`
//! runs it (tolerance-driven steps, drift projection) and the two fairlead forces are
//! compared at the output times.
//!
//! `cargo run --release -p generated --example controller`

use chain_core::fixed::{EndSample, FixedLine};
use generated::KernelN50M12WeightSegmentsSeabed as Kernel;

type Line = FixedLine<
    Kernel,
    { Kernel::X_LEN },
    { Kernel::H_LEN },
    { Kernel::LINKS + 1 },
    { Kernel::LINKS },
    { Kernel::LINKS * (Kernel::TERMS + 1) },
>;

/// The floating body's fairlead: x = 400 m, y = 200 + 2 sin(0.6 t) m (the scene's).
fn fairlead(t: f64) -> EndSample {
    EndSample {
        pos: [400.0, 200.0 + 2.0 * (0.6 * t).sin()],
        vel: [0.0, 1.2 * (0.6 * t).cos()],
        acc: [0.0, -0.72 * (0.6 * t).sin()],
    }
}

/// Collects the right end's pin force of each output row of a run.
struct RightForce(Vec<(f64, [f64; 2])>);

impl chain_core::run::Observer for RightForce {
    fn row(&mut self, row: &chain_core::run::Row) -> Result<(), String> {
        self.0.push((row.t, *row.forces.last().expect("nodes")));
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Set-up (may use std): the scene, its static start on the bed, the kernel's constants.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/mooring_seabed.toml");
    let scene = chain_core::scene::parse_scene(&std::fs::read_to_string(path)?)?;
    let start = chain_core::initial::fixed_start(&scene.model, &scene.initial)?;
    let mut kernel = Kernel::new();
    kernel.set_params(&start.props.params())?;
    let dt: f64 = std::env::var("TICK")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.05);
    let mut line = Line::new(
        kernel,
        start.props.reference_mass,
        start.props.one_sided(),
        dt,
        0.0,
        &start.state.nodes,
        &start.state.velocities,
        &start.resting,
        start.ends,
    )?;
    println!(
        "solver state: {} bytes on the stack ({} links, M = {})",
        core::mem::size_of::<Line>(),
        Kernel::LINKS,
        Kernel::TERMS
    );
    println!("| t (s) | fairlead force H (N) | V (N) | resting nodes |");
    println!("| --- | --- | --- | --- |");
    let anchor = start.ends[0];
    let ticks = (60.0 / dt).round() as u32;
    let mut forces = Vec::with_capacity(ticks as usize + 1);
    forces.push([f64::NAN; 2]);
    let mut busy = std::time::Duration::ZERO;
    for tick in 1..=ticks {
        let t = f64::from(tick) * dt;
        let sample = fairlead(t);
        let started = std::time::Instant::now();
        line.tick(&anchor, &sample)?;
        busy += started.elapsed();
        let f = line.pin_force(Kernel::LINKS);
        forces.push(f);
        if tick % 200 == 0 {
            let resting = (0..=Kernel::LINKS).filter(|&k| line.resting(k)).count();
            println!("| {t} | {:.1} | {:.1} | {resting} |", f[0], f[1]);
        }
    }
    let [landings, lift_offs, subintervals] = line.counts();
    println!(
        "time per tick: {:.1} us (mean of {ticks} ticks of {dt} s; {subintervals} subintervals, {landings} landings, {lift_offs} lift-offs)",
        1e6 * busy.as_secs_f64() / f64::from(ticks),
    );
    // The same scene as `chain run` runs it, on the same kernel.
    let mut kernel = Kernel::new();
    kernel.set_params(&start.props.params())?;
    let init = chain_core::initial::initial_state(&scene.model, &scene.initial)?;
    let mut stepper = chain_core::stepper::Stepper::with_settings(
        &scene.model,
        kernel,
        &init.state,
        &scene.solver,
    );
    let mut rows = RightForce(Vec::new());
    let opts = chain_core::run::RunOptions {
        duration: f64::from(ticks) * dt,
        interval: scene.output.interval,
    };
    let report = chain_core::run::run(&scene.model, &mut stepper, opts, &mut rows);
    if let Some(e) = report.error {
        return Err(e.into());
    }
    let scale = rows
        .0
        .iter()
        .fold(0.0f64, |m, (_, f)| m.max(f[0].hypot(f[1])));
    let mut worst = 0.0f64;
    for (t, f) in &rows.0 {
        let tick = (t / dt).round() as usize;
        // The line's force is known from its first tick on.
        if tick > 0 && ((tick as f64) * dt - t).abs() < 1e-9 {
            let g = forces[tick];
            worst = worst.max((f[0] - g[0]).hypot(f[1] - g[1]));
        }
    }
    println!(
        "against `chain run` of the scene ({} output rows, t > 0): largest difference of the fairlead force {worst:.3e} N, {:.2e} of its largest ({scale:.1} N)",
        rows.0.len(),
        worst / scale
    );
    Ok(())
}
