//! Generated against generic kernels, side by side: one subinterval of example 1's chain
//! (kernel solve only, and the whole stepper's advance) for every shipped kernel size.
//!
//! `cargo bench -p generated --bench engines`

use chain_core::initial::initial_state;
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::scene::parse_scene;
use chain_core::stepper::Stepper;
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

const EXAMPLE1: &str = include_str!("../../scenes/example1.toml");

fn bench(c: &mut Criterion) {
    for &(links, terms, weight, loads) in generated::KERNELS {
        if !weight || loads {
            continue;
        }
        let text = EXAMPLE1
            .replace("links = 10", &format!("links = {links}"))
            .replace("terms = 5", &format!("terms = {terms}"));
        let scene = parse_scene(&text).unwrap();
        let init = initial_state(&scene.model, &scene.initial).unwrap();
        let mut group = c.benchmark_group(format!("subinterval N={links} M={terms}"));
        group.bench_function("generic", |b| {
            b.iter_batched_ref(
                || {
                    Stepper::new(
                        &scene.model,
                        GenericKernel::new(links, terms),
                        &init.state,
                        0.0125,
                    )
                },
                |s| s.advance().unwrap(),
                BatchSize::SmallInput,
            )
        });
        group.bench_function("generated", |b| {
            b.iter_batched_ref(
                || {
                    Stepper::new(
                        &scene.model,
                        generated::kernel_for(links, terms, weight, loads).unwrap(),
                        &init.state,
                        0.0125,
                    )
                },
                |s| s.advance().unwrap(),
                BatchSize::SmallInput,
            )
        });
        group.finish();
        // The kernel alone, on the series of the first subinterval: a solve reads only
        // orders 0 and 1 of the interior nodes and the ends, and rewrites the rest, so it
        // can be repeated on the same buffers.
        let mut stepper = Stepper::new(
            &scene.model,
            GenericKernel::new(links, terms),
            &init.state,
            0.0125,
        );
        stepper.advance().unwrap();
        let mut series = stepper.series().clone();
        let consts = *stepper.constants();
        let mut group = c.benchmark_group(format!("kernel only N={links} M={terms}"));
        let mut generic = GenericKernel::new(links, terms);
        let mut gen_kernel = generated::kernel_for(links, terms, weight, loads).unwrap();
        group.bench_function("generic", |b| {
            b.iter(|| generic.solve(&consts, series.view()).unwrap())
        });
        group.bench_function("generated", |b| {
            b.iter(|| gen_kernel.solve(&consts, series.view()).unwrap())
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
