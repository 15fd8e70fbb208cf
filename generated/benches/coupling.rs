//! Cost of one host step of a coupled line on the generated kernel against the generic
//! one, side by side: example 1's chain (N = 10, M = 5, tolerance 1e-10) with its right
//! end coupled and moving as in the scene, at a host step of 0.0125 s, from the state after
//! 400 host steps (5 s), restored before each timed step: the case of
//! `chain_core/benches/coupling.rs`, here because this crate depends on `chain_core`.
//! Before timing, both lines are stepped to that state and must have given the same
//! forces at every host step, to the last bit.
//!
//! `cargo bench -p generated --bench coupling`

use chain_core::coupling::CoupledLine;
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::scene::parse_scene;
use generated::KernelN10M5Weight;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

const DT: f64 = 0.0125;
const WARM: usize = 400;

fn example1(t: f64) -> ([f64; 2], [f64; 2]) {
    (
        [30.0 + 5.0 * (0.5 * t).cos(), 20.0 + 3.0 * (1.25 * t).cos()],
        [-2.5 * (0.5 * t).sin(), -3.75 * (1.25 * t).sin()],
    )
}

/// `line` initialised and stepped `WARM` host steps; its forces at every step.
fn warm<K: Kernel + Clone>(line: &mut CoupledLine<K>) -> (f64, Vec<[f64; 2]>) {
    let (x0, v0) = example1(0.0);
    let mut forces = vec![line.init(x0, v0).unwrap()];
    let mut t = 0.0;
    for _ in 0..WARM {
        let (x, xd) = example1(t + DT);
        forces.push(line.step(t, DT, x, xd, None).unwrap().force);
        t += DT;
    }
    (t, forces)
}

/// Benchmarks one host step of `line` from time `t` (its state, restored before each
/// timed step, the restore not timed).
fn host_step<K: Kernel + Clone>(c: &mut Criterion, name: &str, line: &mut CoupledLine<K>, t: f64) {
    let checkpoint = line.checkpoint().unwrap();
    let (x, xd) = example1(t + DT);
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                line.restore(&checkpoint);
                let start = Instant::now();
                black_box(line.step(t, DT, x, xd, None).unwrap().force);
                total += start.elapsed();
            }
            total
        })
    });
}

fn bench(c: &mut Criterion) {
    let text =
        include_str!("../../scenes/example1.toml").replace("[right]", "[right]\ncoupled = true");
    let s = parse_scene(&text).unwrap();
    assert_eq!(
        (s.model.chain.links, s.solver.terms),
        (KernelN10M5Weight::LINKS, KernelN10M5Weight::TERMS)
    );
    let mut generic = CoupledLine::new(
        &s.model,
        &s.solver,
        GenericKernel::new(s.model.chain.links, s.solver.terms),
    )
    .unwrap();
    let mut fixed = CoupledLine::new(&s.model, &s.solver, KernelN10M5Weight::new()).unwrap();
    let (t, a) = warm(&mut generic);
    let (t2, b) = warm(&mut fixed);
    assert_eq!(t, t2);
    for (k, (fa, fb)) in a.iter().zip(&b).enumerate() {
        assert!(
            fa[0].to_bits() == fb[0].to_bits() && fa[1].to_bits() == fb[1].to_bits(),
            "host step {k}: generic {fa:?}, generated {fb:?}"
        );
    }
    host_step(
        c,
        "host step example1 N=10 dt=0.0125 generic",
        &mut generic,
        t,
    );
    host_step(
        c,
        "host step example1 N=10 dt=0.0125 generated",
        &mut fixed,
        t,
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
