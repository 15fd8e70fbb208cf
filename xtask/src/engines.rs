//! `cargo xtask engines SCENE`: the generic and the generated kernel on the same run, side
//! by side in one process. A scene in space (its ends have z) runs the hand-written kernel
//! in space (`chain_core::space::SpaceKernel`) against the generated one in space
//! (`generated::kernel_in_space_for`), the same way.
//!
//! Both steppers start from the scene's initial state and are advanced in alternation,
//! `--chunk` seconds of simulated time at a time (which one goes first alternates too), so
//! that a drift of the machine's speed over minutes affects both alike. Each is timed
//! around `Stepper::advance` only (the series, the kernel, step control, residual check
//! and drift projection: what differs between the engines plus the shared stepper); the
//! CLI's outputs and per-step checks are left out. After every chunk the two steppers'
//! series must be bitwise equal (the engines take the same steps), or the command fails.

use std::time::Instant;

use chain_core::block::Dim;
use chain_core::effects::EffectKernel;
use chain_core::equations::EquationsOf;
use chain_core::initial::{initial_state, initial_state_in_space};
use chain_core::kernel::{GenericKernel, Kernel};

use chain_core::scene::parse_scene;
use chain_core::space::SpaceKernel;
use chain_core::stepper::{State, Stepper};

pub struct Options {
    pub scene: std::path::PathBuf,
    pub duration: Option<f64>,
    pub chunk: f64,
    /// Overrides of the scene's chain.links, solver.terms and solver.tolerance.
    pub links: Option<usize>,
    pub terms: Option<usize>,
    pub tolerance: Option<f64>,
    /// Rounds of the kernels' solves timed alone after the run (0: none).
    pub kernel_rounds: usize,
}

/// Time spent advancing `stepper` until its next subinterval starts at or after `until`.
fn advance_to<K: Kernel<D>, const D: usize>(
    stepper: &mut Stepper<K, D>,
    until: f64,
) -> Result<(f64, u64), String> {
    let started = Instant::now();
    let mut steps = 0;
    while stepper.next_start() < until {
        stepper.advance().map_err(|e| e.to_string())?;
        steps += 1;
    }
    Ok((started.elapsed().as_secs_f64(), steps))
}

struct Lockstep<'a> {
    opts: &'a Options,
    text: String,
    /// The scene has effects beyond the seed's: the hand-written side is the effects kernel.
    effects: bool,
}

impl generated::WithKernel for Lockstep<'_> {
    type Output = Result<(), String>;
    fn call<K: Kernel + Clone>(self, kernel: K) -> Self::Output {
        let scene = parse_scene(&self.text).map_err(|e| e.to_string())?;
        let (n, m) = (kernel.links(), kernel.terms());
        let init = initial_state(&scene.model, &scene.initial).map_err(|e| e.to_string())?;
        if self.effects {
            let hand_written = EffectKernel::for_model(&scene.model, m);
            lockstep(self.opts, &scene, &init.state, hand_written, kernel)
        } else {
            let hand_written = GenericKernel::new(n, m);
            lockstep(self.opts, &scene, &init.state, hand_written, kernel)
        }
    }
}

impl generated::WithKernel3 for Lockstep<'_> {
    type Output = Result<(), String>;
    fn call<K: Kernel<3> + Clone>(self, kernel: K) -> Self::Output {
        let scene = parse_scene(&self.text).map_err(|e| e.to_string())?;
        let (n, m) = (kernel.links(), kernel.terms());
        let init =
            initial_state_in_space(&scene.model, &scene.initial).map_err(|e| e.to_string())?;
        let hand_written = SpaceKernel::new(n, m);
        lockstep(self.opts, &scene, &init.state, hand_written, kernel)
    }
}

/// The hand-written kernel `hand_written` and the generated `kernel` advanced in
/// alternation on `scene` from `state`, timed, their series compared after every chunk.
fn lockstep<H: Kernel<D> + Clone, K: Kernel<D> + Clone, const D: usize>(
    opts: &Options,
    scene: &chain_core::scene::Scene,
    state: &State<D>,
    hand_written: H,
    kernel: K,
) -> Result<(), String>
where
    Dim<D>: EquationsOf<D>,
{
    let name = kernel.engine().to_string();
    let (n, m) = (kernel.links(), kernel.terms());
    let mut generated = Stepper::with_settings(&scene.model, kernel, state, &scene.solver);
    let mut generic = Stepper::with_settings(&scene.model, hand_written, state, &scene.solver);
    let duration = opts.duration.unwrap_or(scene.output.duration);
    let (mut t_generic, mut t_generated, mut steps) = (0.0, 0.0, 0u64);
    let mut until = 0.0;
    let mut chunk = 0u64;
    while until < duration {
        until = (until + opts.chunk).min(duration);
        let (a, b) = if chunk.is_multiple_of(2) {
            let a = advance_to(&mut generic, until)?;
            (a, advance_to(&mut generated, until)?)
        } else {
            let b = advance_to(&mut generated, until)?;
            (advance_to(&mut generic, until)?, b)
        };
        t_generic += a.0;
        t_generated += b.0;
        steps += a.1;
        let (s, g) = (generic.series(), generated.series());
        if a.1 != b.1 || s.pos != g.pos || s.force != g.force {
            return Err(format!(
                "the engines' series differ by t = {until} s: not the same steps"
            ));
        }
        chunk += 1;
    }
    let space = if D == 3 { ", in space" } else { "" };
    println!(
        "{} s of simulation, {steps} subintervals each (N = {n}, M = {m}{space})",
        generic.next_start()
    );
    println!(
        "generic:   {t_generic:.3} s ({:.3} us per subinterval)",
        1e6 * t_generic / steps as f64
    );
    println!(
        "generated: {t_generated:.3} s ({:.3} us per subinterval), {name}",
        1e6 * t_generated / steps as f64
    );
    println!("generic / generated: {:.2}", t_generic / t_generated);
    if opts.kernel_rounds == 0 {
        return Ok(());
    }
    let (a, b) = kernel_only(&generic, &generated, opts.kernel_rounds)?;
    println!(
        "kernel only (Kernel::solve of the last subinterval, repeated): hand-written {:.3} us, generated {:.3} us, ratio {:.2}",
        1e6 * a,
        1e6 * b,
        a / b
    );
    Ok(())
}

/// Seconds per `Kernel::solve` of each engine's kernel alone, on the series of the
/// steppers' last subinterval (a solve reads its orders 0 and 1, the ends' and the loads'
/// series and rewrites the rest, so it can be repeated on the same buffers): the fastest
/// of `rounds` rounds, each timing a block of solves of one kernel, then the other's, which
/// goes first alternating.
fn kernel_only<H: Kernel<D> + Clone, K: Kernel<D> + Clone, const D: usize>(
    hand: &Stepper<H, D>,
    generated: &Stepper<K, D>,
    rounds: usize,
) -> Result<(f64, f64), String> {
    let (mut kh, mut kg) = (hand.kernel().clone(), generated.kernel().clone());
    let (mut sh, mut sg) = (hand.series().clone(), generated.series().clone());
    let (ch, cg) = (*hand.constants(), *generated.constants());
    let err = |e: chain_core::kernel::KernelError| e.to_string();
    // Block size: about 20 ms of the hand-written kernel.
    let started = Instant::now();
    kh.solve(&ch, sh.view()).map_err(err)?;
    let once = started.elapsed().as_secs_f64().max(1e-7);
    let block = ((0.02 / once) as usize).clamp(10, 100_000);
    let (mut best_h, mut best_g) = (f64::INFINITY, f64::INFINITY);
    for round in 0..rounds {
        let (h, g) = if round % 2 == 0 {
            let h = per_solve(&mut kh, &ch, &mut sh, block)?;
            (h, per_solve(&mut kg, &cg, &mut sg, block)?)
        } else {
            let g = per_solve(&mut kg, &cg, &mut sg, block)?;
            (per_solve(&mut kh, &ch, &mut sh, block)?, g)
        };
        best_h = best_h.min(h);
        best_g = best_g.min(g);
    }
    if sh.force != sg.force || sh.pos != sg.pos {
        return Err("the kernels' repeated solves differ".into());
    }
    Ok((best_h, best_g))
}

/// Seconds per solve of `kernel` on `series`, over a block of `block` solves.
fn per_solve<K: Kernel<D>, const D: usize>(
    kernel: &mut K,
    constants: &chain_core::kernel::LinkConstants,
    series: &mut chain_core::kernel::Series<D>,
    block: usize,
) -> Result<f64, String> {
    let t = Instant::now();
    for _ in 0..block {
        kernel
            .solve(constants, series.view())
            .map_err(|e| e.to_string())?;
    }
    Ok(t.elapsed().as_secs_f64() / block as f64)
}

pub fn report(opts: &Options) -> Result<(), String> {
    if cfg!(debug_assertions) {
        return Err(
            "timings need an optimised build: cargo run --release -p xtask -- engines SCENE".into(),
        );
    }
    if opts.chunk.is_nan() || opts.chunk <= 0.0 {
        return Err(format!("--chunk must be positive, got {}", opts.chunk));
    }
    let text = std::fs::read_to_string(&opts.scene)
        .map_err(|e| format!("{}: {e}", opts.scene.display()))?;
    let mut overrides = Vec::new();
    if let Some(n) = opts.links {
        overrides.push(("chain.links".to_string(), toml::Value::Integer(n as i64)));
    }
    if let Some(m) = opts.terms {
        overrides.push(("solver.terms".to_string(), toml::Value::Integer(m as i64)));
    }
    if let Some(tol) = opts.tolerance {
        overrides.push(("solver.tolerance".to_string(), toml::Value::Float(tol)));
    }
    let text = if overrides.is_empty() {
        text
    } else {
        chain_core::scene::with_overrides(&text, &overrides)
            .map_err(|e| format!("{}: {e}", opts.scene.display()))?
    };
    let scene = parse_scene(&text).map_err(|e| format!("{}: {e}", opts.scene.display()))?;
    let model = &scene.model;
    let (n, m) = (model.chain.links, scene.solver.terms);
    let missing = || {
        format!(
            "no generated kernel for N = {n}, M = {m} and this scene's effects (see generated/kernels.txt)"
        )
    };
    if model.dimension() == 3 {
        let effects = model.effects();
        let kernel = generated::kernel_in_space_for(n, m, effects.weight, effects.loads)
            .ok_or_else(missing)?;
        return kernel.with(Lockstep {
            opts,
            text,
            effects: false,
        });
    }
    if model.has_extra_effects() {
        let props = chain_core::model::ChainProps::of(model);
        let mut kernel = model
            .effect_set()
            .and_then(|set| generated::kernel_for_set(n, m, set))
            .ok_or_else(missing)?;
        kernel
            .set_params(&props.params())
            .map_err(|e| e.to_string())?;
        return kernel.with(Lockstep {
            opts,
            text,
            effects: true,
        });
    }
    let effects = model.effects();
    let kernel = generated::kernel_for(n, m, effects.weight, effects.loads).ok_or_else(missing)?;
    kernel.with(Lockstep {
        opts,
        text,
        effects: false,
    })
}
