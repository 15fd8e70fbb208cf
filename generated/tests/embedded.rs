//! Generated kernels embedded as a controller would use them: a `FixedChain` and a
//! `FixedLine` (with seabed contact) on the stack, ticked with measured end motion. A
//! counting global allocator shows that ticks allocate nothing; the `FixedChain`'s ticks
//! reproduce the runtime stepper driven by the same (constant-acceleration) end motion to
//! 1e-9 relative in the fairlead force, the `FixedLine`'s reproduce a run of the shipped
//! seabed scene (tolerance-driven, with drift projection) to 1e-8 of the largest fairlead
//! force, with the same landings and lift-offs.

use chain_core::fixed::{EndSample, FixedChain, FixedLine, TickError};
use chain_core::kernel::{Kernel, LinkConstants, continue_coordinate};
use generated::KernelN10M5Weight as K;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

use counting_alloc::allocations;

fn fairlead(t: f64) -> EndSample {
    EndSample {
        pos: [30.0 + 5.0 * (0.5 * t).cos(), 20.0 + 3.0 * (1.25 * t).cos()],
        vel: [-2.5 * (0.5 * t).sin(), -3.75 * (1.25 * t).sin()],
        acc: [-1.25 * (0.5 * t).cos(), -4.6875 * (1.25 * t).cos()],
    }
}

#[test]
fn ticks_do_not_allocate_and_match_the_stepper() {
    let chain = chain_core::model::Chain {
        links: 10,
        length: 47.0,
        mass_per_length: 50.0 / 9.81,
        gravity: 9.81,
    };
    let start = chain_core::statics::catenary(&chain, [0.0, 0.0], fairlead(0.0).pos).unwrap();
    let constants = LinkConstants {
        link_length: 4.7,
        mass_per_length: 50.0 / 9.81,
        gravity: 9.81,
    };
    let dt = 0.0125;
    let mut fixed = FixedChain::<K, { K::X_LEN }, { K::H_LEN }>::new(
        K::new(),
        constants,
        dt,
        &start.nodes,
        &[[0.0; 2]; 11],
    )
    .unwrap();
    // The same ticks through the generic kernel on the runtime's buffers.
    let mut generic = chain_core::kernel::GenericKernel::new(10, 5);
    let mut series = chain_core::kernel::Series::new(10, 5, false);
    series.step = dt;
    for k in 0..=10 {
        series.pos[0][k * 8] = start.nodes[k][0];
        series.pos[1][k * 8] = start.nodes[k][1];
    }
    let before = allocations();
    let mut worst: f64 = 0.0;
    for tick in 0..400u32 {
        let t = f64::from(tick) * dt;
        fixed.tick(&EndSample::default(), &fairlead(t)).unwrap();
        // Generic: continuation then the same end coefficients.
        if tick > 0 {
            for k in 1..10 {
                continue_coordinate(&mut series.pos[0][k * 8..(k + 1) * 8]);
                continue_coordinate(&mut series.pos[1][k * 8..(k + 1) * 8]);
            }
        }
        let e = fairlead(t);
        for (i, c) in series.pos.iter_mut().enumerate() {
            let s = &mut c[80..88];
            s.fill(0.0);
            s[0] = e.pos[i];
            s[1] = dt * e.vel[i];
            s[2] = 0.5 * dt * dt * e.acc[i];
        }
        generic.solve(&constants, series.view()).unwrap();
        let scale = 4.7 * 50.0 / 9.81 / (dt * dt);
        let f = fixed.pin_force(10, 0.0);
        let g = [scale * series.force[0][60], scale * series.force[1][60]];
        worst = worst.max((f[0] - g[0]).abs().max((f[1] - g[1]).abs()) / g[1].abs());
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "allocations during 400 ticks (generic path included)"
    );
    assert!(
        worst < 1e-9,
        "fixed-size ticks differ from the generic path by {worst:e}"
    );
}

/// The shipped seabed scene's fairlead: x = 400 m, y = 200 + 2 sin(0.6 t) m.
fn heave(t: f64) -> EndSample {
    EndSample {
        pos: [400.0, 200.0 + 2.0 * (0.6 * t).sin()],
        vel: [0.0, 1.2 * (0.6 * t).cos()],
        acc: [0.0, -0.72 * (0.6 * t).sin()],
    }
}

type Seabed = generated::KernelN50M12WeightSegmentsSeabed;
type SeabedLine = FixedLine<
    Seabed,
    { Seabed::X_LEN },
    { Seabed::H_LEN },
    { Seabed::LINKS + 1 },
    { Seabed::LINKS },
    { Seabed::LINKS * (Seabed::TERMS + 1) },
>;

/// 20 s of `scenes/mooring_seabed.toml` (the 50-link line, 200 m of it on the bed) ticked
/// every 50 ms on its generated kernel, against the runtime stepper on the same kernel
/// (tolerance 1e-9, its own subintervals and drift projection) read at the ticks' ends.
/// Bounds: no allocation in the ticks; the fairlead force within 1e-8 of its largest
/// value (the stepper's tolerance is 1e-9 per subinterval; 1.5e-9 is observed over 60 s,
/// `cargo run --release -p generated --example controller`); the same number of landings
/// and lift-offs (at least 4 of each: the touchdown moves). A tick with a sample that is
/// not finite, or too long for the series to converge, fails and leaves the line as it
/// was.
#[test]
fn seabed_line_ticks_do_not_allocate_and_match_a_run() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/mooring_seabed.toml");
    let scene = chain_core::scene::parse_scene(&std::fs::read_to_string(path).unwrap()).unwrap();
    let start = chain_core::initial::fixed_start(&scene.model, &scene.initial).unwrap();
    let kernel = || {
        let mut k = Seabed::new();
        k.set_params(&start.props.params()).unwrap();
        k
    };
    let dt = 0.05;
    let mut line = SeabedLine::new(
        kernel(),
        start.props.reference_mass,
        start.props.one_sided(),
        dt,
        0.0,
        &start.state.nodes,
        &start.state.velocities,
        &start.resting,
        start.ends,
    )
    .unwrap();
    let ticks = 400u32;
    let mut forces = vec![[0.0; 2]; ticks as usize + 1];
    let before = allocations();
    for tick in 1..=ticks {
        let t = f64::from(tick) * dt;
        line.tick(&start.ends[0], &heave(t)).unwrap();
        forces[tick as usize] = line.pin_force(50);
    }
    assert_eq!(
        allocations() - before,
        0,
        "allocations during {ticks} ticks"
    );
    let [landings, lift_offs, _] = line.counts();
    // The run.
    let init = chain_core::initial::initial_state(&scene.model, &scene.initial).unwrap();
    let mut stepper = chain_core::stepper::Stepper::with_settings(
        &scene.model,
        kernel(),
        &init.state,
        &scene.solver,
    );
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    let (mut run_landings, mut run_lift_offs) = (0u64, 0u64);
    let mut all = [[0.0; 2]; 51];
    for tick in 1..=ticks {
        let t = f64::from(tick) * dt;
        while stepper.next_start() < t - 1e-12 {
            stepper.advance().unwrap();
            for e in stepper.drain_events() {
                match e.kind {
                    chain_core::unilateral::EventKind::Landing => run_landings += 1,
                    chain_core::unilateral::EventKind::LiftOff => run_lift_offs += 1,
                    _ => {}
                }
            }
        }
        let (a, b) = stepper.span();
        stepper.dense().pin_forces((t - a) / (b - a), &mut all);
        let (f, g) = (forces[tick as usize], all[50]);
        worst = worst.max((f[0] - g[0]).hypot(f[1] - g[1]));
        scale = scale.max(g[0].hypot(g[1]));
    }
    println!(
        "fixed line: {landings} landings, {lift_offs} lift-offs; run: {run_landings}, {run_lift_offs}; largest force difference {:e} of {scale} N",
        worst / scale
    );
    assert!(
        worst < 1e-8 * scale,
        "{:e} of the largest force",
        worst / scale
    );
    assert_eq!((landings, lift_offs), (run_landings, run_lift_offs));
    assert!(landings >= 4 && lift_offs >= 4);
    // Failed ticks change nothing.
    let (t, f) = (line.time(), line.pin_force(50));
    let mut bad = heave(t + dt);
    bad.pos[1] = f64::NAN;
    assert_eq!(line.tick(&start.ends[0], &bad), Err(TickError::Sample));
    let mut long = line.clone();
    let far = SeabedLine::new(
        kernel(),
        start.props.reference_mass,
        start.props.one_sided(),
        40.0,
        t,
        &(0..=50).map(|k| long.position(k)).collect::<Vec<_>>(),
        &[[0.0; 2]; 51],
        &(0..=50).map(|k| long.resting(k)).collect::<Vec<_>>(),
        [start.ends[0], heave(t)],
    );
    let mut far = far.unwrap();
    // A tick that is not a positive time is refused at construction, by name.
    let zero_tick = SeabedLine::new(
        kernel(),
        start.props.reference_mass,
        start.props.one_sided(),
        0.0,
        0.0,
        &start.state.nodes,
        &start.state.velocities,
        &start.resting,
        start.ends,
    );
    assert!(matches!(zero_tick, Err(TickError::Tick(0.0))));
    let before_far = (far.time(), far.position(25));
    assert!(
        far.tick(&start.ends[0], &heave(t + 40.0)).is_err(),
        "a 40 s tick"
    );
    assert_eq!((far.time(), far.position(25)), before_far);
    assert_eq!((line.time(), line.pin_force(50)), (t, f));
    long.tick(&start.ends[0], &heave(t + dt)).unwrap();
    assert!(long.time() > t);
}

/// The fixed-size line with slack links, on the active-set engine a run uses: the seed's
/// second example with slack links (scenes/example2_slack.toml: N = 10, M = 13 from its
/// tolerance 1e-10, plastic snaps; the right end pulled down faster than g, so links near
/// it go slack and snap taut again), on the effects kernel, ticked every 5 ms with the
/// right end's exact samples, against a run of the scene. Bounds: the same number of
/// slack and snap events (35 and 34); the fairlead force within 1e-8 of its largest value
/// over 10 s (observed: 3e-10; the line follows the ends' quintic Hermite paths between
/// samples, O(dt^6) from the scene's cosines, without the run's drift projection and step
/// control, and a snap's jump in the force turns any difference in its time into a force
/// difference at once); no allocation in a tick.
#[test]
fn slack_line_ticks_match_a_run() {
    use chain_core::effects::EffectKernel;
    use chain_core::fixed::FixedLine;
    use chain_core::unilateral::EventKind;
    type SlackLine = FixedLine<EffectKernel, 176, 154, 11, 10, 140>;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/example2_slack.toml");
    let scene = chain_core::scene::parse_scene(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(scene.solver.terms, 13);
    let start = chain_core::initial::fixed_start(&scene.model, &scene.initial).unwrap();
    let kernel = || EffectKernel::new(start.props.clone(), scene.solver.terms);
    let right = |t: f64| EndSample {
        pos: [30.0 + 5.0 * (0.25 * t).cos(), 20.0 + 3.0 * (2.25 * t).cos()],
        vel: [-1.25 * (0.25 * t).sin(), -6.75 * (2.25 * t).sin()],
        acc: [-0.3125 * (0.25 * t).cos(), -15.1875 * (2.25 * t).cos()],
    };
    assert_eq!(right(0.0).pos, start.ends[1].pos);
    let dt = 0.005;
    let mut line = SlackLine::new(
        kernel(),
        start.props.reference_mass,
        start.props.one_sided(),
        dt,
        0.0,
        &start.state.nodes,
        &start.state.velocities,
        &start.resting,
        start.ends,
    )
    .unwrap();
    let ticks = 2000u32;
    let mut forces = vec![[0.0; 2]; ticks as usize + 1];
    let before = allocations();
    for tick in 1..=ticks {
        line.tick(&start.ends[0], &right(f64::from(tick) * dt))
            .unwrap();
        forces[tick as usize] = line.pin_force(10);
    }
    assert_eq!(
        allocations() - before,
        0,
        "allocations during {ticks} ticks"
    );
    let events = line.events();
    let init = chain_core::initial::initial_state(&scene.model, &scene.initial).unwrap();
    let mut stepper = chain_core::stepper::Stepper::with_settings(
        &scene.model,
        kernel(),
        &init.state,
        &scene.solver,
    );
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    let (mut slacks, mut snaps) = (0u64, 0u64);
    let mut all = [[0.0; 2]; 11];
    for tick in 1..=ticks {
        let t = f64::from(tick) * dt;
        while stepper.next_start() < t - 1e-12 {
            stepper.advance().unwrap();
            for e in stepper.drain_events() {
                match e.kind {
                    EventKind::Slack => slacks += 1,
                    EventKind::Snap => snaps += 1,
                    _ => {}
                }
            }
        }
        let (a, b) = stepper.span();
        stepper.dense().pin_forces((t - a) / (b - a), &mut all);
        let (f, g) = (forces[tick as usize], all[10]);
        worst = worst.max((f[0] - g[0]).hypot(f[1] - g[1]));
        scale = scale.max(g[0].hypot(g[1]));
    }
    println!(
        "fixed line: {} slack, {} snaps; run: {slacks}, {snaps}; largest force difference {:e} of {scale} N",
        events.slacks,
        events.snaps,
        worst / scale
    );
    assert!(
        slacks >= 2 && snaps >= 2,
        "the scene's links go slack and snap"
    );
    assert_eq!((events.slacks, events.snaps), (slacks, snaps));
    assert!(
        worst < 1e-8 * scale,
        "{:e} of the largest force",
        worst / scale
    );
}
