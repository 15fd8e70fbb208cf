//! Cost of the generic path: one subinterval (series of the ends, M + 1 solves), and the
//! whole of the seed's example 1 (10 s, M = 5, T = 0.0125 s: 800 subintervals), side by
//! side with the same run at M = 10, T = 0.05 s (200 subintervals, end forces to about
//! 1e-11 relative).
//!
//! `cargo bench -p chain_core --bench subinterval`

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::scene::parse_scene;
use chain_core::stepper::Stepper;
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

const EXAMPLE1: &str = include_str!("../../scenes/example1_seed.toml");

fn example1_with(terms: usize, step: f64) -> String {
    EXAMPLE1
        .replace("terms = 5", &format!("terms = {terms}"))
        .replace("step = 0.0125", &format!("step = {step}"))
}

fn bench(c: &mut Criterion) {
    for &(links, terms) in &[(10usize, 5usize), (10, 10), (100, 5)] {
        let text = example1_with(terms, 0.0125).replace("links = 10", &format!("links = {links}"));
        let scene = parse_scene(&text).unwrap();
        let init = initial_state(&scene.model, &scene.initial).unwrap();
        c.bench_function(&format!("subinterval N={links} M={terms}"), |b| {
            b.iter_batched_ref(
                || {
                    Stepper::new(
                        &scene.model,
                        GenericKernel::new(links, terms),
                        &init.state,
                        0.0125,
                    )
                },
                |stepper| stepper.advance().unwrap(),
                BatchSize::SmallInput,
            )
        });
    }
    let mut group = c.benchmark_group("example1 10 s");
    for &(terms, step, steps) in &[(5usize, 0.0125, 800u32), (10, 0.05, 200)] {
        let scene = parse_scene(&example1_with(terms, step)).unwrap();
        let init = initial_state(&scene.model, &scene.initial).unwrap();
        group.bench_function(format!("M={terms} T={step}"), |b| {
            b.iter(|| {
                let mut stepper = Stepper::new(
                    &scene.model,
                    GenericKernel::new(10, terms),
                    &init.state,
                    step,
                );
                for _ in 0..steps {
                    stepper.advance().unwrap();
                }
                stepper.series().pos[0][0]
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
