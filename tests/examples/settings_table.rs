//! Error against the independent reference integrator and solve time for a few (M, T)
//! settings on the seed's example 1 (10 s): what accuracy costs with the generic path.
//!
//! `cargo run --release -p chain_tests --example settings_table`
//!
//! Errors are the largest over the 101 output rows: node positions (m) and end forces
//! relative to the run's largest end force. Times are one run's solve wall time; see
//! `cargo bench -p chain_core --bench subinterval` for statistics.

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::run::{Observer, Row, RunOptions, run};
use chain_core::scene::parse_scene;
use chain_core::stepper::Stepper;

struct Keep(Vec<(Vec<[f64; 2]>, Vec<[f64; 2]>)>);

impl Observer for Keep {
    fn row(&mut self, r: &Row) -> Result<(), String> {
        self.0.push((r.nodes.to_vec(), r.forces.to_vec()));
        Ok(())
    }
}

fn main() {
    let text = include_str!("../../scenes/example1.toml");
    let s = parse_scene(text).expect("example 1 parses");
    let init = initial_state(&s.model, &s.initial).expect("catenary");
    let times: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
    let reference = chain_tests::scenes::moving_chain().integrate(
        0.0,
        &init.state.nodes,
        &init.state.velocities,
        2.5e-4,
        &times,
    );
    println!("| M | T (s) | subintervals | positions (m) | end forces (rel.) | solve (ms) |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for &(m, t) in &[
        (4usize, 0.0125),
        (5, 0.0125),
        (6, 0.025),
        (8, 0.05),
        (10, 0.05),
        (12, 0.1),
        (16, 0.1),
    ] {
        let mut stepper = Stepper::new(&s.model, GenericKernel::new(10, m), &init.state, t);
        let mut rows = Keep(Vec::new());
        let report = run(
            &s.model,
            &mut stepper,
            RunOptions {
                duration: 10.0,
                interval: 0.1,
            },
            &mut rows,
        );
        let (mut pos, mut force, mut scale): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for ((nodes, forces), smp) in rows.0.iter().zip(&reference) {
            for k in 0..=10 {
                pos = pos.max(
                    (nodes[k][0] - smp.nodes[k][0])
                        .abs()
                        .max((nodes[k][1] - smp.nodes[k][1]).abs()),
                );
            }
            for k in [0, 10] {
                force = force.max(
                    (forces[k][0] - smp.pin_forces[k][0])
                        .abs()
                        .max((forces[k][1] - smp.pin_forces[k][1]).abs()),
                );
                scale = scale.max(forces[k][0].abs().max(forces[k][1].abs()));
            }
        }
        println!(
            "| {m} | {t} | {} | {pos:.1e} | {:.1e} | {:.2} |",
            report.subintervals,
            force / scale,
            report.solve_wall_time_s * 1e3
        );
    }
}
