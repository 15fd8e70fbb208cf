//! Drift control (`solver.projection`, on by default): the link lengths stay on the
//! constraints over long runs, and energy is conserved with fixed ends.

use crate::common;

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::stepper::Stepper;
use chain_tests::scenes;
use common::*;

/// Largest | |d_k| - a | / a over every output row.
fn worst_length_error(rows: &[Stored], a: f64) -> f64 {
    rows.iter()
        .flat_map(|r| r.nodes.windows(2))
        .map(|w| ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) - a).abs() / a)
        .fold(0.0, f64::max)
}

/// Example 1's motion for 120 s with tolerance 1e-10 and M = 5 (past the onset of its
/// violent, compression-driven phase near 45 s, where steps shrink to 1e-5 s): with the
/// projection the link lengths stay within 1e-13 a; without it they drift to more than
/// 1e-10 a (measured 5.5e-10 a at 120 s, 1.7e-9 a at 300 s), so the bound tests the
/// projection.
#[test]
fn projection_holds_the_link_lengths() {
    let base = with_tolerance(&example1(5, 0.0125, 120.0, 0.5), 1e-10, "terms = 5");
    let a = 4.7;
    let mut errors = Vec::new();
    for projection in [true, false] {
        let text = base.replace(
            "tolerance = 1e-10",
            &format!("tolerance = 1e-10\nprojection = {projection}"),
        );
        let (_, report, rows) = solve(&scene(&text), None, None);
        assert!(report.completed, "{:?}", report.error);
        let e = worst_length_error(&rows, a);
        eprintln!(
            "projection {projection}: {} steps, link-length error {e:e} a, corrections {:?}",
            report.steps.accepted, report.projection
        );
        errors.push(e);
    }
    assert!(errors[0] < 1e-13, "with projection: {}", errors[0]);
    assert!(errors[1] > 1e-10, "without projection: {}", errors[1]);
}

/// A chain of 6 links released from rest in a V between fixed ends swings for 10 000 s:
/// the mechanical energy (computed by the independent reference's formula: consistent
/// link masses, weight at the link centres) stays within 1e-8 of the swing's energy
/// (the energy above the static catenary's), tolerance 1e-12.
#[test]
fn energy_is_conserved_over_10000_s() {
    let (n, length, chord) = (6usize, 12.0, 7.2);
    let (xs, ys) = v_shape(n, length, chord);
    let text = format!(
        r#"
[chain]
links = {n}
length = {length}
weight = 30.0
[left]
x = "0"
y = "0"
[right]
x = "{chord:?}"
y = "0"
[initial]
shape = "explicit"
x = [{}]
y = [{}]
[solver]
tolerance = 1e-12
[output]
duration = 10000.0
interval = 1.0
"#,
        toml_list(&xs),
        toml_list(&ys)
    );
    let s = scene(&text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let reference = scenes::chain(scenes::fixed([0.0, 0.0]), scenes::fixed([chord, 0.0]));
    let reference = chain_tests::reference::ReferenceChain {
        links: n,
        length,
        mass_per_length: 30.0 / 9.81,
        gravity: 9.81,
        ..reference
    };
    let stat = chain_tests::reference::static_catenary(n, length, 30.0, [0.0, 0.0], [chord, 0.0]);
    let e_static = reference.energy(&stat.nodes, &vec![[0.0; 2]; n + 1]);
    let e0 = reference.energy(&init.state.nodes, &init.state.velocities);
    let swing = e0 - e_static;
    assert!(swing > 10.0, "the V holds {swing} J above the catenary");

    let mut stepper = Stepper::with_stepping(
        &s.model,
        GenericKernel::new(n, s.solver.terms),
        &init.state,
        s.solver.stepping,
    )
    .with_projection(true);
    let (mut p, mut v, mut acc) = (
        vec![[0.0; 2]; n + 1],
        vec![[0.0; 2]; n + 1],
        vec![[0.0; 2]; n + 1],
    );
    let mut worst: f64 = 0.0;
    let mut next_check = 0.0;
    while stepper.next_start() < 10_000.0 {
        stepper.advance().unwrap();
        let (_, t1) = stepper.span();
        if t1 >= next_check {
            stepper.dense().kinematics(1.0, &mut p, &mut v, &mut acc);
            let e = reference.energy(&p, &v);
            worst = worst.max((e - e0).abs() / swing);
            next_check += 1.0;
        }
    }
    let st = stepper.stats();
    eprintln!(
        "{} steps (T {}..{}), energy drift {worst:e} of the swing energy {swing} J",
        st.accepted, st.min_step, st.max_step
    );
    assert!(worst < 1e-8, "energy drift {worst}");
}

/// Drift control with one-sided constraints: `scenes/mooring_seabed.toml` (a seabed, plastic
/// landings, the touchdown moving) for 600 s, with and without the projection, which holds
/// the taut links' lengths and rates and leaves the resting nodes on the bed. Bounds: with
/// it the link lengths within 1e-12 a over every output row, and no node below the bed by
/// more than 1e-9 m; without it they drift past that (measured 1.1e-9 a at 600 s), so the
/// bound tests the projection.
#[test]
fn projection_with_a_seabed_holds_the_link_lengths() {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/mooring_seabed.toml"
    ))
    .unwrap()
    .replace("duration = 60.0", "duration = 600.0")
    .replace("interval = 0.1", "interval = 1.0");
    let a = 10.0;
    let mut errors = Vec::new();
    for projection in [true, false] {
        let text = base.replace(
            "tolerance = 1e-9",
            &format!("tolerance = 1e-9\nprojection = {projection}"),
        );
        let (_, report, rows) = solve(&scene(&text), None, None);
        assert!(report.completed, "{:?}", report.error);
        let e = worst_length_error(&rows, a);
        let lowest = rows
            .iter()
            .flat_map(|r| r.nodes.iter())
            .map(|p| p[1])
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "seabed, projection {projection}: {} steps, {} events, link-length error {e:e} a, lowest node {lowest:e} m, corrections {:?}",
            report.steps.accepted,
            report.events.as_ref().map_or(0, |e| e.events.len()),
            report.projection
        );
        if projection {
            assert!(lowest >= -1e-9, "a node {lowest} m below the bed");
        }
        errors.push(e);
    }
    assert!(errors[0] < 1e-12, "with projection: {}", errors[0]);
    assert!(errors[1] > 1e-12, "without projection: {}", errors[1]);
}
