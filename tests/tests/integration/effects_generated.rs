//! Generated kernels for effect sets against the hand-written effects kernel: whole
//! tolerance-driven runs of scenes with those effects, series compared after every
//! subinterval (both kernels call the same effect terms in the same order).

use crate::common;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::kernel::{Kernel, Series};
use chain_core::model::ChainProps;

use chain_core::stepper::Stepper;

chain_macros::chain_solver!(
    links = 6,
    terms = 7,
    effects = [weight, points, free_right, buoyancy, added_mass, drag]
);

/// Largest difference between two steppers' series, relative to each array's largest entry.
fn differ(a: &Series, b: &Series) -> f64 {
    let mut worst = 0.0f64;
    let pairs = [
        (&a.pos[0], &b.pos[0]),
        (&a.pos[1], &b.pos[1]),
        (&a.force[0], &b.force[0]),
        (&a.force[1], &b.force[1]),
        (&a.one_sided.reaction, &b.one_sided.reaction),
        (&a.one_sided.tension, &b.one_sided.tension),
    ];
    for (u, w) in pairs {
        assert_eq!(u.len(), w.len(), "series of one length");
        let scale = u.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        for (p, q) in u.iter().zip(w) {
            worst = worst.max((p - q).abs() / scale);
        }
    }
    worst
}

/// Runs `text` with the effects kernel and with `generated` side by side and returns the
/// largest difference of their series over the run and the number of subintervals.
fn compare<K: Kernel>(
    text: &str,
    mut generated: K,
    set: impl FnOnce(&mut K, &ChainProps),
) -> (f64, u64) {
    let s = common::scene(text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let props = ChainProps::of(&s.model);
    set(&mut generated, &props);
    let m = generated.terms();
    let mut a = Stepper::with_settings(
        &s.model,
        EffectKernel::for_model(&s.model, m),
        &init.state,
        &s.solver,
    );
    let mut b = Stepper::with_settings(&s.model, generated, &init.state, &s.solver);
    let (mut worst, mut steps, mut events) = (0.0f64, 0u64, 0usize);
    while a.next_start() < s.output.duration {
        a.advance().unwrap();
        b.advance().unwrap();
        worst = worst.max(differ(a.series(), b.series()));
        // The same resting nodes, and the same events with the same impulses.
        assert_eq!(
            a.series().one_sided.contact,
            b.series().one_sided.contact,
            "at t = {}",
            a.next_start()
        );
        let (ea, eb) = (a.drain_events(), b.drain_events());
        assert_eq!(ea.len(), eb.len());
        for (p, q) in ea.iter().zip(&eb) {
            assert_eq!((p.t, p.kind, p.index), (q.t, q.kind, q.index));
            assert_eq!(p.impulse, q.impulse);
            assert_eq!(p.right_impulse, q.right_impulse);
            assert_eq!(p.energy_loss, q.energy_loss);
        }
        events += ea.len();
        steps += 1;
    }
    println!(
        "{} over {steps} subintervals, {events} events: largest difference {worst:e}",
        b.kernel().engine()
    );
    LAST_EVENTS.set(events);
    (worst, steps)
}

thread_local! {
    /// The number of events of the last [`compare`] on this thread.
    static LAST_EVENTS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Every effect but loads, a free right end: segments, a point body with a force and a
/// volume, buoyancy, added mass, drag in a uniform current, tolerance-driven steps (with
/// the drag's crossings). Bound: bitwise equal (compared with ==, which does not tell the
/// sign of a zero apart).
#[test]
fn generated_kernel_with_drag_and_a_free_end_matches() {
    let text = r#"
[chain]
gravity = 9.81
[[segments]]
links = 3
length = 6.0
weight = 300.0
displacement = 0.004
diameter = 0.08
[[segments]]
links = 3
length = 9.0
weight = 40.0
displacement = 0.003
diameter = 0.05
[[points]]
node = 7
mass = 50.0
volume = 0.01
fx = "20*sin(2*t)"
[[points]]
node = 3
mass = 10.0
[water]
level = 50.0
[added_mass]
[drag]
tangential = 0.4
[current]
x = 0.4
[left]
x = "1.5*sin(0.9*t)"
y = "0.5*sin(1.3*t)"
[right]
free = true
[solver]
tolerance = 1e-9
terms = 7
[output]
duration = 3.0
interval = 0.1
"#;
    let (worst, steps) = compare(
        text,
        KernelN6M7WeightSegmentsPointsFreeRightBuoyancyAddedMassDrag::new(),
        |k, p| k.set_params(&p.params()).unwrap(),
    );
    assert!(steps > 50);
    assert_eq!(worst, 0.0);
}

/// The same kernel on the same line at rest in still water, its top starting from rest
/// (zero velocity; zero velocity and acceleration vertically): the drag's branches from the
/// first non-zero orders and the opposite-sign forms on the reduced series, in both
/// kernels. Bound: bitwise equal.
#[test]
fn generated_kernel_with_drag_from_rest_in_still_water_matches() {
    let text = r#"
[chain]
gravity = 9.81
[[segments]]
links = 3
length = 6.0
weight = 300.0
displacement = 0.004
diameter = 0.08
[[segments]]
links = 3
length = 9.0
weight = 40.0
displacement = 0.003
diameter = 0.05
[[points]]
node = 7
mass = 50.0
volume = 0.01
[[points]]
node = 3
mass = 10.0
[water]
level = 50.0
[added_mass]
[drag]
tangential = 0.4
[left]
x = "1.5*(1 - cos(0.9*t))"
y = "0.5*t*t*t"
[right]
free = true
[solver]
tolerance = 1e-9
terms = 7
[output]
duration = 3.0
interval = 0.1
"#;
    let (worst, steps) = compare(
        text,
        KernelN6M7WeightSegmentsPointsFreeRightBuoyancyAddedMassDrag::new(),
        |k, p| k.set_params(&p.params()).unwrap(),
    );
    assert!(steps > 50);
    assert_eq!(worst, 0.0);
}

chain_macros::chain_solver!(
    links = 5,
    terms = 4,
    effects = [weight, points, free_left, buoyancy]
);

/// A free left end carrying a body, a chain hung from its moving right end, partly out of
/// the water (links crossing the surface), a body inside the chain.
#[test]
fn generated_kernel_with_a_free_left_end_matches() {
    let text = r#"
[chain]
links = 5
length = 10.0
weight = 50.0
displacement = 0.002
[[points]]
node = 1
mass = 30.0
volume = 0.005
[[points]]
node = 4
fy = "5*cos(t)"
[water]
level = -4.0
[left]
free = true
[right]
x = "2*sin(0.7*t)"
y = "0.3*cos(1.1*t)"
[solver]
tolerance = 1e-9
terms = 4
[output]
duration = 3.0
interval = 0.1
"#;
    let (worst, steps) = compare(
        text,
        KernelN5M4WeightSegmentsPointsFreeLeftBuoyancy::new(),
        |k, p| k.set_params(&p.params()).unwrap(),
    );
    assert!(steps > 20);
    assert_eq!(worst, 0.0);
}

chain_macros::chain_solver!(links = 4, terms = 5, effects = [weight, loads, segments]);

/// Both ends prescribed, segments and distributed loads.
#[test]
fn generated_kernel_with_segments_and_loads_matches() {
    let text = r#"
[chain]
gravity = 9.81
[[segments]]
links = 2
length = 20.0
weight = 80.0
[[segments]]
links = 2
length = 27.0
weight = 30.0
[[loads]]
links = [2, 3]
q = "3*sin(t)"
p = "2 + t"
[left]
x = "0"
y = "0"
[right]
x = "30 + 5*cos(0.5*t)"
y = "20 + 3*cos(1.25*t)"
[solver]
tolerance = 1e-10
terms = 5
[output]
duration = 4.0
interval = 0.1
"#;
    let (worst, steps) = compare(text, KernelN4M5WeightLoadsSegments::new(), |k, p| {
        k.set_params(&p.params()).unwrap()
    });
    assert!(steps > 20);
    assert_eq!(worst, 0.0);
}

/// The shipped kernel for a real line's size and effect set (N = 50, M = 8: segments, a
/// point body, a free end, buoyancy, drag in a current; `scenes/hanging_line.toml`, whose
/// kernel it is) over 4 s of that scene, tolerance-driven. Bound: bitwise equal after every
/// subinterval, as the smaller kernels above.
#[test]
fn shipped_kernel_of_fifty_links_with_effects_matches() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/hanging_line.toml"
    ))
    .unwrap()
    .replace("duration = 30.0", "duration = 4.0");
    let s = common::scene(&text);
    let set = s
        .model
        .effect_set()
        .expect("an effect set a kernel can have");
    let kernel = generated::kernel_for_set(50, 8, set).expect("the shipped N = 50 kernel");
    let (worst, steps) = compare(&text, kernel, |k, p| k.set_params(&p.params()).unwrap());
    // Guard against a vacuous run: 4 s of the swinging line take well over 100 steps.
    assert!(steps > 100, "{steps} subintervals");
    assert_eq!(worst, 0.0);
}

/// The shipped seabed kernel (N = 50, M = 12: segments, a seabed; `scenes/mooring_seabed.toml`,
/// whose kernel it is) over 20 s of that scene: nodes resting on the bed, landings with
/// their impacts (the rounds of `chain_core::jump`, on the generated matrix) and
/// lift-offs. Bound: bitwise equal after every subinterval, the bed reactions and the
/// link tensions too, and the same events with the same impulses.
#[test]
fn shipped_seabed_kernel_matches() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/mooring_seabed.toml"
    ))
    .unwrap()
    .replace("duration = 60.0", "duration = 20.0");
    let s = common::scene(&text);
    let set = s.model.effect_set().expect("a seabed kernel's effect set");
    let kernel = generated::kernel_for_set(50, 12, set).expect("the shipped seabed kernel");
    let (worst, steps) = compare(&text, kernel, |k, p| k.set_params(&p.params()).unwrap());
    let events = LAST_EVENTS.get();
    // Guard against a vacuous run: 20 s of the heaving line take about 300 subintervals,
    // with landings and lift-offs of the touchdown's nodes.
    assert!(steps > 200, "{steps} subintervals");
    assert!(events >= 4, "{events} events");
    assert_eq!(worst, 0.0);
}

chain_macros::chain_solver!(
    links = 8,
    terms = 6,
    effects = [weight, points, buoyancy, added_mass, drag, seabed]
);

/// A seabed kernel with every effect it can have: a short line in water on the bed with a
/// clump weight, added mass and drag, its fairlead moving from rest so that nodes lift off
/// and land again (impacts with the added mass's inertia and the point mass in the jump's
/// energy). Bound: bitwise equal, events too.
#[test]
fn generated_seabed_kernel_with_water_and_a_clump_matches() {
    let text = r#"
[chain]
links = 8
length = 16.0
weight = 300.0
displacement = 0.004
diameter = 0.08
[[points]]
node = 3
mass = 40.0
volume = 0.002
[water]
level = 20.0
[added_mass]
[drag]
[seabed]
height = 0.0
[left]
x = "0"
y = "0"
[right]
x = "13.5 + 0.3*(1 - cos(1.2*t))"
y = "4 + (1 - cos(0.9*t))"
[solver]
tolerance = 1e-9
terms = 6
[output]
duration = 8.0
interval = 0.1
"#;
    let (worst, steps) = compare(
        text,
        KernelN8M6WeightSegmentsPointsBuoyancyAddedMassDragSeabed::new(),
        |k, p| k.set_params(&p.params()).unwrap(),
    );
    let events = LAST_EVENTS.get();
    // Guard against a vacuous run: about 700 subintervals and a dozen landings and
    // lift-offs (`chain run` of the same scene).
    assert!(steps > 300, "{steps} subintervals");
    assert!(events >= 6, "{events} events");
    assert_eq!(worst, 0.0);
}
