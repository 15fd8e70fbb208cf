//! A fixed-rate control loop embedding the generated N = 10, M = 5 kernel: each 12.5 ms
//! tick it feeds the fairlead's position, velocity and acceleration (here from the seed's
//! example-1 motion, as a floating body's sensors would give them) and reads back the
//! fairlead force. The whole solver state is one stack value; nothing is allocated after
//! the initial catenary.
//!
//! `cargo run --release -p generated --example controller`

use chain_core::fixed::{EndSample, FixedChain};
use chain_core::kernel::LinkConstants;
use generated::KernelN10M5Weight as Kernel;

type Chain = FixedChain<Kernel, { Kernel::X_LEN }, { Kernel::H_LEN }>;

/// The floating body's fairlead: x = 30 + 5 cos(0.5 t), y = 20 + 3 cos(1.25 t).
fn fairlead(t: f64) -> EndSample {
    EndSample {
        pos: [30.0 + 5.0 * (0.5 * t).cos(), 20.0 + 3.0 * (1.25 * t).cos()],
        vel: [-2.5 * (0.5 * t).sin(), -3.75 * (1.25 * t).sin()],
        acc: [-1.25 * (0.5 * t).cos(), -4.6875 * (1.25 * t).cos()],
    }
}

fn main() {
    // Set-up (may use std): the static catenary between the anchor and the fairlead.
    let chain = chain_core::model::Chain {
        links: 10,
        length: 47.0,
        mass_per_length: 50.0 / 9.81,
        gravity: 9.81,
    };
    let start =
        chain_core::statics::catenary(&chain, [0.0, 0.0], fairlead(0.0).pos).expect("catenary");
    let constants = LinkConstants {
        link_length: chain.link_length(),
        mass_per_length: chain.mass_per_length,
        gravity: chain.gravity,
    };
    let dt = 0.0125;
    let anchor = EndSample::default();
    let mut solver =
        Chain::new(Kernel::new(), constants, dt, &start.nodes, &[[0.0; 2]; 11]).expect("sizes fit");
    println!(
        "solver state: {} bytes on the stack",
        core::mem::size_of::<Chain>()
    );
    println!("| t (s) | fairlead force H (N) | V (N) |");
    println!("| --- | --- | --- |");
    let mut busy = std::time::Duration::ZERO;
    let ticks = 800u32;
    for tick in 0..=ticks {
        let t = f64::from(tick) * dt;
        let sample = fairlead(t);
        let started = std::time::Instant::now();
        solver.tick(&anchor, &sample).expect("tick");
        busy += started.elapsed();
        if tick % 80 == 0 {
            let [h, v] = solver.pin_force(10, 0.0);
            println!("| {t} | {h:.3} | {v:.3} |");
        }
    }
    println!(
        "time per tick: {:.2} us (mean of {} ticks of {dt} s)",
        1e6 * busy.as_secs_f64() / f64::from(ticks + 1),
        ticks + 1
    );
}
