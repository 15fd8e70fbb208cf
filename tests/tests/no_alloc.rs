//! No allocation in a step after set-up: a counting global allocator watches 200
//! subintervals of the generic path (ends, distributed loads, M + 1 solves, continuation,
//! dense output), with fixed and with tolerance-driven steps.

mod common;

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::stepper::{Stepper, Stepping};
use chain_tests::scenes::moving_right;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

use counting_alloc::allocations;

#[test]
fn stepping_does_not_allocate() {
    let text = common::example1(8, 0.0125, 10.0, 0.1)
        + "[[loads]]\nlinks = [2, 3]\nq = \"3*sin(t)\"\np = \"2 + t^2\"\n";
    let s = common::scene(&text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let mut stepper = Stepper::new(&s.model, GenericKernel::new(10, 8), &init.state, 0.0125);
    let (mut p, mut v, mut a, mut f) = (
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
    );
    stepper.advance().unwrap();
    let before = allocations();
    for _ in 0..200 {
        stepper.advance().unwrap();
        let dense = stepper.dense();
        dense.kinematics(0.5, &mut p, &mut v, &mut a);
        dense.pin_forces(0.5, &mut f);
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during 200 subintervals");
    assert!(f[10][1] > 0.0);

    // Tolerance-driven steps too (Jorba-Zou step, rescaling, residual check).
    let stepping = Stepping::Adaptive {
        tolerance: 1e-9,
        max_step: 0.05,
    };
    let mut stepper =
        Stepper::with_stepping(&s.model, GenericKernel::new(10, 8), &init.state, stepping);
    stepper.advance().unwrap();
    let before = allocations();
    for _ in 0..200 {
        stepper.advance().unwrap();
        stepper.dense().pin_forces(0.5, &mut f);
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "allocations during 200 tolerance-driven subintervals"
    );
    assert!(stepper.stats().accepted == 201 && stepper.next_start() > 1.0);
}

/// The effects kernel and its checks allocate nothing per step either: segments, a point
/// body with a time-varying force, a free end, buoyancy, added mass and drag in a current
/// that varies with depth, with tolerance-driven steps (crossing search, residual check).
#[test]
fn stepping_with_every_effect_does_not_allocate() {
    let text = r#"
[chain]
gravity = 9.81
[[segments]]
links = 4
length = 8.0
weight = 300.0
displacement = 0.004
diameter = 0.08
[[segments]]
links = 6
length = 12.0
weight = 40.0
displacement = 0.003
diameter = 0.05
[[points]]
node = 11
mass = 50.0
volume = 0.01
fx = "20*sin(2*t)"
[water]
level = 50.0
[added_mass]
coefficient = 1.0
[drag]
normal = 1.2
tangential = 0.4
[current]
x = "0.5 + 0.02*y"
[left]
x = "1.5*sin(0.9*t)"
y = "0.5*sin(1.3*t)"
[right]
free = true
[solver]
tolerance = 1e-9
[output]
duration = 10.0
interval = 0.1
"#;
    let s = common::scene(text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let kernel = chain_core::effects::EffectKernel::for_model(&s.model, s.solver.terms);
    let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let mut f = vec![[0.0; 2]; 11];
    stepper.advance().unwrap();
    let before = allocations();
    for _ in 0..200 {
        stepper.advance().unwrap();
        stepper.dense().pin_forces(0.5, &mut f);
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "allocations during 200 subintervals with effects"
    );
    assert!(stepper.next_start() > 0.5 && f[0][1] < 0.0);
}

/// A coupled line's host steps allocate nothing after init (which sets up the previous
/// and scratch states): steps without events, the seed's chain with its right end coupled
/// and moving, new steps and repeated ones.
#[test]
fn coupling_steps_do_not_allocate() {
    let text = common::example1(5, 0.0125, 10.0, 0.1)
        .replace("[right]", "[right]\ncoupled = true")
        .replace("step = 0.0125", "tolerance = 1e-9");
    let s = common::scene(&text);
    let kernel = GenericKernel::new(10, 5);
    let mut line = chain_core::coupling::CoupledLine::new(&s.model, &s.solver, kernel)
        .expect("a coupled scene");
    let motion = |t: f64| {
        let end = moving_right(t);
        (end.pos, end.vel)
    };
    let (x0, v0) = motion(0.0);
    line.init(x0, v0).expect("init");
    let dt = 0.05;
    let step = |line: &mut chain_core::coupling::CoupledLine<GenericKernel>, i: usize| {
        let t = i as f64 * dt;
        let (x, xd) = motion(t + dt);
        line.step(t, dt, x, xd, None).expect("step").force
    };
    let before = allocations();
    let mut f = [0.0; 2];
    for i in 0..100 {
        f = step(&mut line, i);
        if i % 10 == 0 {
            // A corrector: the same step again.
            assert_eq!(step(&mut line, i), f);
        }
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during 110 host steps");
    assert!(f[1] < 0.0, "the line pulls the fairlead down: {f:?}");
}

/// Host steps answered from subintervals that span them allocate nothing either: the seed's
/// chain coupled as above at tolerance 1e-6 and host steps of 5 ms, with accelerations and
/// without (the fit, the checks against the path, the truncations, the spans' tries and
/// rewinds), 400 host steps of which most take no subinterval of their own.
#[test]
fn spanning_host_steps_do_not_allocate() {
    let text = common::example1(5, 0.0125, 10.0, 0.1)
        .replace("[right]", "[right]\ncoupled = true")
        .replace("step = 0.0125", "tolerance = 1e-6");
    let s = common::scene(&text);
    let motion = |t: f64| {
        let end = moving_right(t);
        (end.pos, end.vel, end.acc)
    };
    for accelerations in [true, false] {
        let kernel = GenericKernel::new(10, 5);
        let mut line = chain_core::coupling::CoupledLine::new(&s.model, &s.solver, kernel)
            .expect("a coupled scene");
        let (x0, v0, a0) = motion(0.0);
        line.init_with_acceleration(x0, v0, accelerations.then_some(a0))
            .expect("init");
        let dt = 0.005;
        let before = allocations();
        let mut subintervals = 0;
        for i in 0..400 {
            let t = i as f64 * dt;
            let (x, xd, xdd) = motion(t + dt);
            let out = line
                .step(t, dt, x, xd, accelerations.then_some(xdd))
                .expect("step");
            subintervals += out.subintervals;
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "allocations during 400 host steps ({accelerations})"
        );
        assert!(
            subintervals < 200,
            "{subintervals} subintervals for 400 host steps: the spans ({accelerations})"
        );
    }
}

/// The fixed-rate controller's case through the same driver: a generated kernel
/// (`generated::KernelN10M5Weight`) with the seed's fixed subintervals (T = 0.0125 s, four
/// per host step of 0.05 s), drift control on, allocates nothing per host step, and gives
/// the hand-written kernel's forces to the last bit.
#[test]
fn a_generated_kernel_with_fixed_steps_couples_without_allocating() {
    let text = common::example1(5, 0.0125, 10.0, 0.1).replace("[right]", "[right]\ncoupled = true");
    let s = common::scene(&text);
    assert!(matches!(
        s.solver.stepping,
        chain_core::stepper::Stepping::Fixed { .. }
    ));
    let motion = |t: f64| {
        (
            [30.0 + 5.0 * (0.5 * t).cos(), 20.0 + 3.0 * (1.25 * t).cos()],
            [-2.5 * (0.5 * t).sin(), -3.75 * (1.25 * t).sin()],
        )
    };
    let mut generated = chain_core::coupling::CoupledLine::new(
        &s.model,
        &s.solver,
        generated::KernelN10M5Weight::new(),
    )
    .expect("a coupled scene");
    let mut generic =
        chain_core::coupling::CoupledLine::new(&s.model, &s.solver, GenericKernel::new(10, 5))
            .expect("a coupled scene");
    let (x0, v0) = motion(0.0);
    generated.init(x0, v0).expect("init");
    generic.init(x0, v0).expect("init");
    let dt = 0.05;
    let mut forces = vec![[0.0; 2]; 100];
    let before = allocations();
    for (i, f) in forces.iter_mut().enumerate() {
        let t = i as f64 * dt;
        let (x, xd) = motion(t + dt);
        *f = generated.step(t, dt, x, xd, None).expect("step").force;
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during 100 host steps");
    for (i, f) in forces.iter().enumerate() {
        let t = i as f64 * dt;
        let (x, xd) = motion(t + dt);
        let g = generic.step(t, dt, x, xd, None).expect("step").force;
        assert_eq!(*f, g, "host step {i}");
    }
}

// A kernel of a real line's size expanded by the proc-macro in this test crate.
chain_macros::chain_solver!(links = 50, terms = 8, effects = [weight]);

/// The N = 50, M = 8 kernel expanded here by `chain_solver!` allocates nothing per step:
/// 200 tolerance-driven subintervals of example 1's motion with 50 links (kernel,
/// continuation, step control, residual check, drift projection, dense output). Bound:
/// zero allocations, since every buffer is a fixed-size array in the kernel or sized when
/// the stepper is built.
#[test]
fn a_macro_kernel_of_fifty_links_steps_without_allocating() {
    let text = common::example1(8, 0.0125, 10.0, 0.1)
        .replace("links = 10", "links = 50")
        .replace("step = 0.0125", "tolerance = 1e-9");
    let s = common::scene(&text);
    assert_eq!(s.model.chain.links, 50);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let mut stepper =
        Stepper::with_settings(&s.model, KernelN50M8Weight::new(), &init.state, &s.solver);
    let mut f = vec![[0.0; 2]; 51];
    stepper.advance().unwrap();
    let before = allocations();
    for _ in 0..200 {
        stepper.advance().unwrap();
        stepper.dense().pin_forces(0.5, &mut f);
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "allocations during 200 subintervals at N = 50"
    );
    // The run went somewhere: time advanced and the fairlead carries the chain's weight.
    assert!(stepper.next_start() > 0.1 && f[50][1] > 0.0, "{f:?}");
}
