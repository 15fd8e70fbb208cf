//! A fixed-rate control loop on a line in space: example 1's chain in space
//! (`scenes/example1_space.toml`: 10 links, 47 m, the fairlead swaying across the vertical
//! plane the line starts in) on its generated kernel in space (N = 10, M = 5,
//! `SpaceKernelN10M5Weight`), held in a `FixedChain<_, _, _, 3>` on the stack. Each 12.5 ms
//! tick it feeds the fairlead's position, velocity and acceleration in x, y and z (here the
//! scene's motion, as a floating body's sensors would give them) and reads back the
//! fairlead force, a 3-vector; nothing is allocated after the set-up. The same ticks
//! through the hand-written kernel in space (`chain_core::space::SpaceKernel`) on the
//! runtime's series give the same series to the last bit, which the example checks.
//!
//! `cargo run --release -p generated --example controller_space`
//! (`generated/tests/space.rs` runs it too, so that it keeps working.)

use chain_core::fixed::{EndSample, FixedChain};
use chain_core::kernel::{Kernel, LinkConstants, Series, continue_coordinate};
use chain_core::space::SpaceKernel;
use generated::SpaceKernelN10M5Weight as K;

/// The whole solver state of the line: the kernel, the series, the constants.
type Line = FixedChain<K, { K::X_LEN }, { K::H_LEN }, 3>;

/// The tick (s).
pub const TICK: f64 = 0.0125;

/// The scene's fairlead: x = 30 + 5 cos(0.5 t), y = 4 sin(0.35 t), z = 20 + 3 cos(1.25 t) m,
/// and its derivatives.
pub fn fairlead(t: f64) -> EndSample<3> {
    let (a, b, c) = (0.5 * t, 0.35 * t, 1.25 * t);
    EndSample {
        pos: [30.0 + 5.0 * a.cos(), 4.0 * b.sin(), 20.0 + 3.0 * c.cos()],
        vel: [-2.5 * a.sin(), 1.4 * b.cos(), -3.75 * c.sin()],
        acc: [-1.25 * a.cos(), -0.49 * b.sin(), -4.6875 * c.cos()],
    }
}

/// What a run of the loop found.
#[derive(Debug)]
pub struct Outcome {
    /// Ticks run.
    pub ticks: u32,
    /// Series coefficients (positions and pin forces, every coordinate, every tick) whose
    /// bits differ between the generated kernel and `SpaceKernel`.
    pub differing: usize,
    /// The fairlead force at the last tick's end (N), and the largest magnitude over the
    /// ticks.
    pub last_force: [f64; 3],
    pub largest_force: f64,
    /// Mean time per tick of the fixed-size line (s).
    pub per_tick: f64,
}

/// Where the line starts: its nodes (m) and velocities (m/s), and the chain's constants.
struct Start {
    nodes: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    constants: LinkConstants,
}

/// The set-up (which may use std): the scene, its static start in the vertical plane
/// through the ends with the least-energy velocities, the chain's constants.
fn start() -> Result<Start, Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/example1_space.toml");
    let scene = chain_core::scene::parse_scene(&std::fs::read_to_string(path)?)?;
    let init = chain_core::initial::initial_state_in_space(&scene.model, &scene.initial)?;
    let chain = &scene.model.chain;
    let constants = LinkConstants {
        link_length: chain.link_length(),
        mass_per_length: chain.mass_per_length,
        gravity: chain.gravity,
    };
    Ok(Start {
        nodes: init.state.nodes,
        velocities: init.state.velocities,
        constants,
    })
}

/// `ticks` ticks of the loop, the fairlead force printed every `print_every` ticks (never
/// with 0), each tick repeated on `SpaceKernel`'s series to compare.
pub fn run(ticks: u32, print_every: u32) -> Result<Outcome, Box<dyn std::error::Error>> {
    let Start {
        nodes,
        velocities,
        constants,
    } = start()?;
    let (n, m) = (K::LINKS, K::TERMS);
    let mut line = Line::new(K::new(), constants, TICK, &nodes, &velocities)?;
    // The same ticks on the runtime's series with the hand-written kernel in space.
    let mut hand = SpaceKernel::new(n, m);
    let mut series = Series::<3>::new(n, m, false);
    series.step = TICK;
    let pl = m + 3;
    for k in 0..=n {
        for i in 0..3 {
            series.pos[i][k * pl] = nodes[k][i];
            series.pos[i][k * pl + 1] = TICK * velocities[k][i];
        }
    }
    let anchor = EndSample::<3>::default();
    let mut outcome = Outcome {
        ticks,
        differing: 0,
        last_force: [0.0; 3],
        largest_force: 0.0,
        per_tick: 0.0,
    };
    let mut busy = std::time::Duration::ZERO;
    if print_every > 0 {
        println!("| t (s) | fairlead force Fx (N) | Fy (N) | Fz (N) |");
        println!("| --- | --- | --- | --- |");
    }
    for tick in 0..ticks {
        let t = f64::from(tick) * TICK;
        let sample = fairlead(t);
        let started = std::time::Instant::now();
        line.tick(&anchor, &sample)?;
        busy += started.elapsed();
        hand_tick(&mut hand, &mut series, &constants, tick > 0, &sample)?;
        outcome.differing += differing(&line, &series);
        let f = line.pin_force(n, 1.0);
        outcome.last_force = f;
        let magnitude = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        outcome.largest_force = outcome.largest_force.max(magnitude);
        if print_every > 0 && (tick + 1) % print_every == 0 {
            let at = t + TICK;
            println!("| {at:.3} | {:.1} | {:.1} | {:.1} |", f[0], f[1], f[2]);
        }
    }
    outcome.per_tick = busy.as_secs_f64() / f64::from(ticks.max(1));
    Ok(outcome)
}

/// One tick on the runtime's series with `SpaceKernel`: the interior nodes' series
/// continued (after the first tick), the fairlead's from its sample (the anchor's stay
/// zero), the solve.
fn hand_tick(
    kernel: &mut SpaceKernel,
    series: &mut Series<3>,
    constants: &LinkConstants,
    continued: bool,
    sample: &EndSample<3>,
) -> Result<(), chain_core::kernel::KernelError> {
    let (n, pl) = (series.links, series.position_len());
    if continued {
        for k in 1..n {
            for c in series.pos.iter_mut() {
                continue_coordinate(&mut c[k * pl..(k + 1) * pl]);
            }
        }
    }
    for (i, c) in series.pos.iter_mut().enumerate() {
        let s = &mut c[n * pl..(n + 1) * pl];
        s.fill(0.0);
        s[0] = sample.pos[i];
        s[1] = TICK * sample.vel[i];
        s[2] = 0.5 * TICK * TICK * sample.acc[i];
    }
    kernel.solve(constants, series.view())
}

/// Series coefficients whose bits differ between the line and the runtime's series: every
/// coordinate's positions and pin forces of every node and order.
fn differing(line: &Line, series: &Series<3>) -> usize {
    let (pos, force) = line.coefficients();
    let mut count = 0;
    for i in 0..3 {
        let pairs = pos[i].iter().zip(&series.pos[i]);
        let pairs = pairs.chain(force[i].iter().zip(&series.force[i]));
        count += pairs.filter(|(a, b)| a.to_bits() != b.to_bits()).count();
    }
    count
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "solver state: {} bytes on the stack ({} links, M = {})",
        core::mem::size_of::<Line>(),
        K::LINKS,
        K::TERMS
    );
    let outcome = run(1600, 160)?;
    println!(
        "time per tick: {:.2} us (mean of {} ticks of {TICK} s); largest fairlead force {:.1} N",
        1e6 * outcome.per_tick,
        outcome.ticks,
        outcome.largest_force
    );
    println!(
        "against SpaceKernel on the same ticks: {} values differ in their bits",
        outcome.differing
    );
    if outcome.differing > 0 {
        return Err("the generated kernel in space left SpaceKernel's numbers".into());
    }
    Ok(())
}
