//! Cost of one host step of a coupled line (`chain_core::coupling`): the shipped seabed
//! line (N = 50, tolerance 1e-9) with its fairlead coupled and heaving 2 m at 0.6 rad/s, at
//! a host step of 0.05 s, and example 1's chain (N = 10, M = 5, tolerance 1e-10) with its
//! right end coupled and moving as in the scene, at 0.0125 s. Each timed host step runs
//! from the same state, that after 200 host steps of the seabed line (10 s) and 400 of
//! example 1 (5 s): the motion well started, restored before it. Both run the hand-written
//! kernels (the effects kernel and the generic one); example 1 on its generated kernel
//! (N = 10, M = 5) is timed beside the generic one in `generated/benches/coupling.rs`
//! (`cargo bench -p generated --bench coupling`): the `generated` crate depends on this
//! one, and a dev-dependency back would build it for every test of this crate. The seabed
//! line has no generated kernel (N = 50 with seabed contact).
//!
//! `cargo bench -p chain_core --bench coupling`

use chain_core::coupling::CoupledLine;
use chain_core::effects::EffectKernel;
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::scene::parse_scene;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

type Motion = fn(f64) -> ([f64; 2], [f64; 2]);

fn seabed(t: f64) -> ([f64; 2], [f64; 2]) {
    (
        [400.0, 200.0 + 2.0 * (0.6 * t).sin()],
        [0.0, 1.2 * (0.6 * t).cos()],
    )
}

fn example1(t: f64) -> ([f64; 2], [f64; 2]) {
    (
        [30.0 + 5.0 * (0.5 * t).cos(), 20.0 + 3.0 * (1.25 * t).cos()],
        [-2.5 * (0.5 * t).sin(), -3.75 * (1.25 * t).sin()],
    )
}

/// Benchmarks one host step of `dt` on `line` driven by `motion`, from its state after
/// `warm` steps (restored before each timed step, the restore not timed).
fn host_steps<K: Kernel + Clone>(
    c: &mut Criterion,
    name: &str,
    mut line: CoupledLine<K>,
    motion: Motion,
    dt: f64,
    warm: usize,
) {
    let (x0, v0) = motion(0.0);
    line.init(x0, v0).unwrap();
    let mut t = 0.0;
    for _ in 0..warm {
        let (x, xd) = motion(t + dt);
        line.step(t, dt, x, xd, None).unwrap();
        t += dt;
    }
    let checkpoint = line.checkpoint().unwrap();
    let (x, xd) = motion(t + dt);
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                line.restore(&checkpoint);
                let start = Instant::now();
                black_box(line.step(t, dt, x, xd, None).unwrap().force);
                total += start.elapsed();
            }
            total
        })
    });
}

fn bench(c: &mut Criterion) {
    let text = include_str!("../../scenes/mooring_seabed.toml").replace(
        "y = \"200 + 2*sin(0.6*t)\"",
        "y = \"200 + 2*sin(0.6*t)\"\ncoupled = true",
    );
    let s = parse_scene(&text).unwrap();
    let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
    let line = CoupledLine::new(&s.model, &s.solver, kernel).unwrap();
    host_steps(c, "host step seabed N=50 dt=0.05", line, seabed, 0.05, 200);

    let text =
        include_str!("../../scenes/example1.toml").replace("[right]", "[right]\ncoupled = true");
    let s = parse_scene(&text).unwrap();
    let kernel = GenericKernel::new(s.model.chain.links, s.solver.terms);
    let line = CoupledLine::new(&s.model, &s.solver, kernel).unwrap();
    host_steps(
        c,
        "host step example1 N=10 dt=0.0125",
        line,
        example1,
        0.0125,
        400,
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
