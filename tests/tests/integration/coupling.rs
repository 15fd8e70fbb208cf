//! The coupling API (`chain_core::coupling`): a host drives one end step by step.
//!
//! A host whose end motion is a cubic in time gives, at each step's end, the cubic's exact
//! position and velocity: the cubic Hermite interpolant between two samples is that cubic,
//! so the coupled line must follow the run with the same motion prescribed as an
//! expression. The two take different subintervals (the coupled one ends one at each host
//! step), so they agree to the tolerance's level, not to the last bit. Repeated steps and
//! checkpoints must give the same numbers to the last bit; bad calls must leave the line as
//! it was.

use crate::common;

use chain_core::coupling::{CoupledLine, CouplingError, StepOutput};
use chain_core::effects::EffectKernel;
use chain_core::kernel::GenericKernel;
use chain_core::scene::Scene;
use common::{scene, solve};

/// Example 1's chain (N = 10, L = 47 m, 50 N/m), the left end fixed, the right end coupled
/// with the cubic motion x = 30 + 0.3 t^2 - 0.05 t^3, y = 20 - 0.2 t^2 (at rest at t = 0),
/// tolerance 1e-10, rows every 0.05 s for 2 s.
fn cubic_scene() -> Scene {
    scene(
        r#"
[chain]
links = 10
length = 47.0
weight = 50.0
gravity = 9.81
[left]
x = "0"
y = "0"
[right]
x = "30 + 0.3*t*t - 0.05*t*t*t"
y = "20 - 0.2*t*t"
coupled = true
[solver]
terms = 5
tolerance = 1e-10
[output]
duration = 2.0
interval = 0.05
"#,
    )
}

/// The shipped seabed scene (`scenes/mooring_seabed.toml`) with its fairlead coupled.
fn coupled_seabed() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/mooring_seabed.toml"
    ))
    .expect("the shipped scene")
    .replace(
        "y = \"200 + 2*sin(0.6*t)\"",
        "y = \"200 + 2*sin(0.6*t)\"\ncoupled = true",
    )
}

/// The seabed scene's fairlead motion (heave 2 m at 0.6 rad/s): position, velocity and
/// acceleration at t.
fn heave(t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    (
        [400.0, 200.0 + 2.0 * (0.6 * t).sin()],
        [0.0, 1.2 * (0.6 * t).cos()],
        [0.0, -0.72 * (0.6 * t).sin()],
    )
}

/// The cubic motion's position and velocity at t.
fn cubic(t: f64) -> ([f64; 2], [f64; 2]) {
    (
        [30.0 + 0.3 * t * t - 0.05 * t * t * t, 20.0 - 0.2 * t * t],
        [0.6 * t - 0.15 * t * t, -0.4 * t],
    )
}

fn line(s: &Scene) -> CoupledLine<GenericKernel> {
    let kernel = GenericKernel::new(s.model.chain.links, s.solver.terms);
    CoupledLine::new(&s.model, &s.solver, kernel).expect("a coupled scene")
}

/// The coupled line against the run with the motion prescribed: the force on the coupled
/// point is minus the right end's pin force of the run at every host step (bound 1e-10 of
/// the force scale: two solutions at tolerance 1e-10 with different subintervals, observed
/// 2e-12 apart; a path off by one sample, dt = 0.05 s, would differ by about 1e-2).
#[test]
fn a_cubic_host_follows_the_prescribed_run() {
    let s = cubic_scene();
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.completed, "{:?}", report.error);
    let mut line = line(&s);
    let (x0, v0) = cubic(0.0);
    let f0 = line.init(x0, v0).expect("init");
    let n = s.model.chain.links;
    let scale = rows
        .iter()
        .map(|r| r.forces[n][0].hypot(r.forces[n][1]))
        .fold(0.0, f64::max);
    // At rest, init's force is the static one (bound 1e-9 of the scale: the statics'
    // Newton tolerance and the solve's round-off).
    let statics = &init.catenary.expect("a catenary start").pin_forces[n];
    assert!(
        (f0[0] + statics[0]).abs().max((f0[1] + statics[1]).abs()) < 1e-9 * scale,
        "force at t = 0: {f0:?} against the statics' {statics:?}"
    );
    let dt = 0.05;
    let mut worst = 0.0f64;
    for (i, row) in rows.iter().enumerate().skip(1) {
        let t = (i - 1) as f64 * dt;
        let (x, xd) = cubic(t + dt);
        let out = line.step(t, dt, x, xd, None).expect("step");
        assert!((row.t - (t + dt)).abs() < 1e-12);
        let f = &row.forces[n];
        worst = worst.max((out.force[0] + f[0]).abs().max((out.force[1] + f[1]).abs()));
    }
    assert!(
        worst < 1e-10 * scale,
        "largest force difference {worst} N (scale {scale} N)"
    );
    // The coupled end is where the host put it.
    let stepper = line.stepper().expect("initialised");
    let mut nodes = vec![[0.0; 2]; n + 1];
    let (t0, _) = stepper.span();
    let tau = ((2.0 - t0) / stepper.step()).clamp(0.0, 1.0);
    stepper.dense().positions(tau, &mut nodes);
    let (x, _) = cubic(2.0);
    assert!((nodes[n][0] - x[0]).abs() < 1e-12 && (nodes[n][1] - x[1]).abs() < 1e-12);
}

/// A step repeated from its start time (a corrector) gives what the first call gave, to
/// the last bit, whatever a call in between did; a restored checkpoint continues to the
/// same numbers as the uninterrupted line.
#[test]
fn repeated_steps_and_checkpoints_are_bitwise() {
    let s = cubic_scene();
    let mut a = line(&s);
    let (x0, v0) = cubic(0.0);
    a.init(x0, v0).expect("init");
    let dt = 0.1;
    let mut forces = Vec::new();
    let mut checkpoint = None;
    for i in 0..10 {
        let t = i as f64 * dt;
        if i == 4 {
            checkpoint = Some(a.checkpoint().expect("a state"));
        }
        let (x, xd) = cubic(t + dt);
        let first = a.step(t, dt, x, xd, None).expect("step");
        // A predictor with another guess, then the corrector with the right one.
        let guess = a.step(t, dt, [x[0] + 0.01, x[1]], xd, None).expect("guess");
        assert_ne!(guess.force, first.force);
        let again = a.step(t, dt, x, xd, None).expect("corrector");
        assert_eq!(again, first, "step {i} repeated");
        forces.push(first.force);
    }
    a.restore(&checkpoint.expect("taken"));
    assert_eq!(a.time(), Some(0.4));
    for (i, force) in forces.iter().enumerate().skip(4) {
        let t = i as f64 * dt;
        let (x, xd) = cubic(t + dt);
        let out = a.step(t, dt, x, xd, None).expect("step after restore");
        assert_eq!(out.force, *force, "step {i} after the restore");
    }
}

/// Bad calls: an error naming what is wrong, and the line unchanged (the next good step
/// gives what it would have given).
#[test]
fn bad_calls_are_refused_and_change_nothing() {
    let s = cubic_scene();
    let mut a = line(&s);
    let (x, xd) = cubic(0.1);
    assert_eq!(
        a.step(0.0, 0.1, x, xd, None),
        Err(CouplingError::NotInitialised)
    );
    let (x0, v0) = cubic(0.0);
    a.init(x0, v0).expect("init");
    let mut b = line(&s);
    b.init(x0, v0).expect("init");
    let nan = [f64::NAN, 1.0];
    let e = a.step(0.0, 0.1, nan, xd, None).unwrap_err();
    assert!(e.to_string().contains("x is not finite"), "{e}");
    let e = a.step(0.0, 0.1, x, [1.0, f64::INFINITY], None).unwrap_err();
    assert!(e.to_string().contains("xd is not finite"), "{e}");
    for dt in [0.0, -0.1, f64::NAN] {
        let e = a.step(0.0, dt, x, xd, None).unwrap_err();
        assert!(e.to_string().contains("dt must be a positive"), "{e}");
    }
    let e = a.step(0.5, 0.1, x, xd, None).unwrap_err();
    assert!(e.to_string().contains("the line is at t = 0 s"), "{e}");
    // Beyond reach: the chain (47 m) cannot span 80 m; the failed step changes nothing.
    let e = a.step(0.0, 0.1, [80.0, 20.0], [0.0; 2], None).unwrap_err();
    assert!(
        e.to_string().contains("beyond the chain's length 47 m"),
        "{e}"
    );
    assert_eq!(a.time(), Some(0.0));
    let good_a = a.step(0.0, 0.1, x, xd, None).expect("good step");
    let good_b = b.step(0.0, 0.1, x, xd, None).expect("good step");
    assert_eq!(good_a, good_b);
    // A scene without a coupled end is refused up front.
    let plain = scene(&common::example1(5, 0.0125, 1.0, 0.1));
    let kernel = GenericKernel::new(10, 5);
    assert!(matches!(
        CoupledLine::new(&plain.model, &plain.solver, kernel.clone()),
        Err(CouplingError::NotCoupled)
    ));
}

/// The shipped seabed line with its fairlead coupled, heaving as in the scene: the host's
/// samples of the scene's own motion, with accelerations (quintic paths; the first step,
/// from init's sample without one, cubic), give the scene's run with the same events
/// (bound 1e-6 of the force scale, observed 9e-8: the first step's cubic path is off the
/// sine's acceleration by about 5e-5 m/s^2, and the landings' times follow the path).
#[test]
fn a_coupled_fairlead_on_the_seabed_follows_the_run() {
    let text = coupled_seabed()
        .replace("duration = 60.0", "duration = 6.0")
        .replace("interval = 0.1", "interval = 0.05");
    let s = scene(&text);
    assert_eq!(s.model.coupled, Some(chain_core::model::Side::Right));
    let (_, report, rows) = solve(&s, None, None);
    assert!(report.completed, "{:?}", report.error);
    let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
    let mut line = CoupledLine::new(&s.model, &s.solver, kernel).expect("coupled");
    let (x0, v0, _) = heave(0.0);
    line.init(x0, v0).expect("init");
    let n = s.model.chain.links;
    let scale = rows
        .iter()
        .map(|r| r.forces[n][0].hypot(r.forces[n][1]))
        .fold(0.0, f64::max);
    let dt = 0.05;
    let mut worst = 0.0f64;
    let mut events = 0;
    for (i, row) in rows.iter().enumerate().skip(1) {
        let t = (i - 1) as f64 * dt;
        let (x, xd, xdd) = heave(t + dt);
        let out = line.step(t, dt, x, xd, Some(xdd)).expect("step");
        events += out.events.len();
        let f = &row.forces[n];
        worst = worst.max((out.force[0] + f[0]).abs().max((out.force[1] + f[1]).abs()));
    }
    let run_events = report.events.as_ref().map_or(0, |e| e.events.len());
    assert!(run_events > 0, "the scene's heave lands nodes");
    assert_eq!(events, run_events, "the same events");
    assert!(
        worst < 1e-6 * scale,
        "largest force difference {worst} N (scale {scale} N)"
    );
}

/// A saved state: a line of the same scene that takes it continues to the same forces, to
/// the last bit, as the line it was saved from (with one-sided constraints, mid-motion,
/// and into a line never initialised); a truncated or corrupt buffer, and another line's
/// state, are refused with the line unchanged.
#[test]
fn saved_states_continue_bitwise_and_bad_ones_are_refused() {
    let s = scene(&coupled_seabed());
    let kernel = || EffectKernel::for_model(&s.model, s.solver.terms);
    let motion = |t: f64| {
        let (x, xd, _) = heave(t);
        (x, xd)
    };
    let mut a = CoupledLine::new(&s.model, &s.solver, kernel()).expect("coupled");
    let (x0, v0) = motion(0.0);
    a.init(x0, v0).expect("init");
    let dt = 0.1;
    let mut saved = Vec::new();
    let mut after = Vec::new();
    for i in 0..60 {
        let t = i as f64 * dt;
        if i == 12 {
            saved = a.to_bytes().expect("a state");
        }
        let (x, xd) = motion(t + dt);
        let out = a.step(t, dt, x, xd, None).expect("step");
        if i >= 12 {
            after.push(out);
        }
    }
    assert!(
        after.iter().any(|o| !o.events.is_empty()),
        "the saved stretch has landings or lift-offs"
    );
    let mut b = CoupledLine::new(&s.model, &s.solver, kernel()).expect("coupled");
    b.from_bytes(&saved).expect("the saved state");
    assert_eq!(b.time(), Some(1.2000000000000002));
    for (k, expected) in after.iter().enumerate() {
        let t = (12 + k) as f64 * dt;
        let (x, xd) = motion(t + dt);
        let out = b.step(t, dt, x, xd, None).expect("step after from_bytes");
        assert_eq!(&out, expected, "step {} after from_bytes", 12 + k);
    }
    // Bad buffers and another line's state: refused, the line unchanged.
    let before = b.to_bytes().expect("b's state");
    for cut in [0, 1, 9, saved.len() / 2, saved.len() - 1] {
        let e = b.from_bytes(&saved[..cut]).unwrap_err();
        assert!(matches!(e, CouplingError::BadState(_)), "cut at {cut}: {e}");
    }
    let mut corrupt = saved.clone();
    corrupt[3] ^= 0x55;
    assert!(b.from_bytes(&corrupt).is_err());
    let other = cubic_scene();
    let mut c = line(&other);
    let (x0, v0) = cubic(0.0);
    c.init(x0, v0).expect("init");
    let e = b.from_bytes(&c.to_bytes().expect("c's state")).unwrap_err();
    assert_eq!(e, CouplingError::OtherLine);
    assert_eq!(b.to_bytes().expect("b's state"), before);
}

/// Fixed subintervals (the seed's T = 0.0125 s) with the cubic host of the first test: a
/// host stepping 0.05 s with the cubic's samples (its own cubic Hermite interpolant) follows
/// the run with the cubic prescribed, on the same subintervals, to round-off (the path's
/// Taylor coefficients from the Hermite form instead of the expression): bound 1e-11 of the
/// force scale, measured 6.7e-13. A host step that does not end on a subinterval is refused.
#[test]
fn fixed_subintervals_follow_the_run() {
    let mut s = cubic_scene();
    s.solver.stepping = chain_core::stepper::Stepping::Fixed { step: 0.0125 };
    let (_, report, rows) = solve(&s, None, None);
    assert!(report.completed);
    let mut line = CoupledLine::new(&s.model, &s.solver, GenericKernel::new(10, 5))
        .expect("fixed steps couple");
    let motion = |t: f64| {
        (
            [30.0 + 0.3 * t * t - 0.05 * t * t * t, 20.0 - 0.2 * t * t],
            [0.6 * t - 0.15 * t * t, -0.4 * t],
        )
    };
    let (x0, v0) = motion(0.0);
    line.init(x0, v0).expect("init");
    let scale = rows
        .iter()
        .flat_map(|r| r.forces.iter())
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max);
    let dt = 0.05;
    let (bad, _) = motion(0.03);
    let e = line
        .step(0.0, 0.03, bad, v0, None)
        .expect_err("0.03 s is not on a subinterval");
    assert!(matches!(e, CouplingError::NotOnStep { .. }), "{e}");
    assert!(e.to_string().contains("not a multiple of 0.0125 s"), "{e}");
    let mut worst = 0.0f64;
    for (i, row) in rows.iter().enumerate().skip(1) {
        let t = (i - 1) as f64 * dt;
        let (x, xd) = motion(t + dt);
        let f = line.step(t, dt, x, xd, None).expect("step").force;
        let n = row.forces.len() - 1;
        let want = [-row.forces[n][0], -row.forces[n][1]];
        worst = worst.max((f[0] - want[0]).hypot(f[1] - want[1]) / scale);
        assert_eq!(line.stepper().unwrap().stats().accepted as usize, 4 * i);
    }
    eprintln!("fixed subintervals: {worst:e} of the force scale from the run");
    assert!(worst < 1e-11, "{worst:e}");
}

/// A coupled system built with the generated crate's catalogue puts a line on the
/// generated kernel of its size and effects (the seed's chain at N = 10, M = 5; the shipped
/// seabed line at N = 50 with segments and the seabed), and it steps as the hand-written
/// kernels do to the last bit: the generated kernels unroll the same sums in the same order
/// (as the equivalence tests find for whole runs), over 2 s of host steps.
#[test]
fn a_coupled_system_runs_on_generated_kernels() {
    use chain_core::system::CoupledSystem;
    let example1 = "[chain]\nlinks = 10\nlength = 47.0\nweight = 50.0\n\
         [left]\nx = \"0\"\ny = \"0\"\n[right]\nx = \"30\"\ny = \"20\"\ncoupled = true\n\
         [solver]\nterms = 5\ntolerance = 1e-10\n[output]\nduration = 1.0\ninterval = 0.1\n";
    let cases: [(&str, String, fn(f64) -> ([f64; 2], [f64; 2], [f64; 2])); 2] = [
        ("generated n10_m5_weight", example1.to_string(), |t| {
            let (x, v) = cubic(t);
            (x, v, [0.0; 2])
        }),
        (
            "generated n50_m12_weight_segments_seabed",
            coupled_seabed(),
            heave,
        ),
    ];
    for (engine, text, motion) in cases {
        let mut hand = CoupledSystem::from_text("scene.toml", &text).expect("a coupled scene");
        let mut made = CoupledSystem::from_text_in("scene.toml", &text, &generated::Catalogue)
            .expect("a coupled scene");
        assert_eq!(hand.engine(1).expect("line 1"), "generic");
        assert_eq!(made.engine(1).expect("line 1"), engine);
        let space = |p: [f64; 2]| [p[0], 0.0, p[1]];
        let (x, v, _) = motion(0.0);
        hand.init(&space(x), &space(v)).expect("init");
        made.init(&space(x), &space(v)).expect("init");
        let (mut worst, mut largest) = (0.0f64, 0.0f64);
        let dt = 0.05;
        for k in 0..40 {
            let t = k as f64 * dt;
            let (x, v, _) = motion(t + dt);
            let (mut f, mut g) = ([0.0; 3], [0.0; 3]);
            hand.step(t, dt, &space(x), &space(v), None, &mut f)
                .expect("step");
            made.step(t, dt, &space(x), &space(v), None, &mut g)
                .expect("step");
            for i in 0..3 {
                worst = worst.max((f[i] - g[i]).abs());
                largest = largest.max(f[i].abs());
            }
        }
        assert_eq!(worst, 0.0, "{engine}: {worst} N of {largest} N");
        assert!(
            largest > 1e3,
            "{engine}: the line carries its weight ({largest} N)"
        );
    }
}

/// Host steps far shorter than the series' reach are solved with the terms that fit them
/// ("Orders that fit the step"): the seabed line (M = 12, free subintervals of about
/// 0.1 s) at host steps of 5 ms for 2 s, with its landings. Nearly every subinterval is
/// fitted (at least 90 %), and the fairlead forces stay within the tolerance's reach of
/// those with all M in every subinterval: 1e-8 of the largest (the tolerance 1e-9 is
/// local, per subinterval, and 400 of them follow each other; observed 4e-12), with the
/// same events.
#[test]
fn short_host_steps_take_the_terms_that_fit_them() {
    let s = scene(&coupled_seabed());
    let run = |fit: bool| {
        let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
        let mut line = CoupledLine::new(&s.model, &s.solver, kernel)
            .expect("coupled")
            .with_order_fitting(fit)
            .with_spanning(false);
        let (x0, v0, a0) = heave(0.0);
        line.init_with_acceleration(x0, v0, Some(a0)).expect("init");
        let dt = 0.005;
        let mut forces = Vec::new();
        let mut events = 0;
        for k in 0..400 {
            let t = k as f64 * dt;
            let (x, xd, xdd) = heave(t + dt);
            let out = line.step(t, dt, x, xd, Some(xdd)).expect("step");
            events += out.events.len();
            forces.push(out.force);
        }
        let stats = line.stepper().expect("stepped").stats();
        (forces, events, stats)
    };
    let (fitted, fitted_events, stats) = run(true);
    let (all, all_events, all_stats) = run(false);
    assert_eq!(all_stats.fitted, 0, "all M when fitting is off");
    assert!(
        stats.fitted as f64 >= 0.9 * stats.accepted as f64,
        "{} of {} subintervals fitted",
        stats.fitted,
        stats.accepted
    );
    assert!(fitted_events > 0, "the heave lands nodes within 2 s");
    assert_eq!(fitted_events, all_events, "the same events");
    let scale = all.iter().flatten().fold(0.0f64, |m, f| m.max(f.abs()));
    let worst = fitted
        .iter()
        .zip(&all)
        .flat_map(|(p, q)| [(p[0] - q[0]).abs(), (p[1] - q[1]).abs()])
        .fold(0.0f64, f64::max);
    assert!(
        worst <= 1e-8 * scale,
        "largest force difference {worst} N of {scale} N"
    );
}

/// The seabed scene's heave with a jerk at t = 1 s: from then on the fairlead's vertical
/// acceleration is 0.3 m/s^2 higher (a host whose motion suddenly changes).
fn jerked_heave(t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let (mut x, mut v, mut a) = heave(t);
    let s = (t - 1.0).max(0.0);
    x[1] += 0.15 * s * s;
    v[1] += 0.3 * s;
    if t >= 1.0 {
        a[1] += 0.3;
    }
    (x, v, a)
}

/// Subintervals that span host steps ("Spanning subintervals", docs/coupling.md): the
/// seabed line (tolerance 1e-9) at host steps of 5 ms for 2 s, its fairlead heaving with a
/// jerk at 1 s, the host giving accelerations and not. The yardstick is the host's true
/// path: the same host steps with accelerations at tolerance 1e-12, each a subinterval.
/// * With accelerations the fairlead force with spanning is within 2e-9 of the largest
///   force (twice the tolerance: the bounds let the end's acceleration differ from the
///   host's by tol g, which moves the force by tol times the weight of the line the end
///   carries; measured 8.6e-10, where each host step a subinterval gives 5e-12).
/// * Without accelerations, before the jerk, no further than 1.3 times each host step a
///   subinterval: both follow cubic Hermite steps whose accelerations are the cubic's
///   (3.1e-8), spanning wherever it returns to the host's samples (measured 3.8e-8). Over
///   the whole run both are 3 % off at the jerk, which a host without accelerations does
///   not show: spanning no further than 1.001 times the steps without.
///
/// Spanning takes under a third of the subintervals (measured 44 and 86 of 401), with the
/// same events step by step.
#[test]
fn subintervals_span_host_steps_and_follow_a_jerk() {
    let s = scene(&coupled_seabed());
    let mut reference_solver = s.solver;
    if let chain_core::stepper::Stepping::Adaptive { tolerance, .. } =
        &mut reference_solver.stepping
    {
        *tolerance = 1e-12;
    }
    let run = |solver: &chain_core::stepper::SolverSettings, span: bool, acc: bool| {
        let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
        let line = CoupledLine::new(&s.model, solver, kernel).expect("coupled");
        drive_jerked(line.with_spanning(span), acc, 400)
    };
    let reference = run(&reference_solver, false, true);
    let scale = reference
        .iter()
        .flat_map(|o| o.force)
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let error = |outputs: &[StepOutput], steps: usize| {
        outputs
            .iter()
            .zip(&reference)
            .take(steps)
            .flat_map(|(p, q)| [0, 1].map(|i| (p.force[i] - q.force[i]).abs()))
            .fold(0.0f64, f64::max)
            / scale
    };
    let count = |o: &[StepOutput]| -> u64 { o.iter().map(|o| o.subintervals).sum() };
    let events = |o: &[StepOutput]| -> Vec<usize> { o.iter().map(|o| o.events.len()).collect() };
    for acc in [true, false] {
        let spanning = run(&s.solver, true, acc);
        let each = run(&s.solver, false, acc);
        // Before the jerk (190 steps: to 0.95 s) without accelerations, all of it with.
        let steps = if acc { 400 } else { 190 };
        let (e_span, e_each) = (error(&spanning, steps), error(&each, steps));
        eprintln!(
            "accelerations {acc}: error spanning {e_span:.1e}, each host step {e_each:.1e}; subintervals {} and {}",
            count(&spanning),
            count(&each)
        );
        let bound = if acc { 2e-9 } else { 1.3 * e_each };
        assert!(
            e_span <= bound,
            "acc {acc}: spanning error {e_span:e} (without spanning {e_each:e})"
        );
        if !acc {
            let (all_span, all_each) = (error(&spanning, 400), error(&each, 400));
            assert!(
                all_span <= 1.001 * all_each,
                "the whole run: spanning {all_span:e}, without {all_each:e}"
            );
        }
        assert!(
            3 * count(&spanning) < count(&each),
            "acc {acc}: {} subintervals spanning, {} without",
            count(&spanning),
            count(&each)
        );
        assert_eq!(
            events(&spanning),
            events(&each),
            "acc {acc}: the same events"
        );
    }
}

/// Drives `line` with [`jerked_heave`] (its accelerations when `acc`) for `steps` host steps
/// of 5 ms from init: each step's output.
fn drive_jerked<K: chain_core::kernel::Kernel + Clone>(
    mut line: CoupledLine<K>,
    acc: bool,
    steps: usize,
) -> Vec<StepOutput> {
    let dt = 0.005;
    let (x0, v0, a0) = jerked_heave(0.0);
    line.init_with_acceleration(x0, v0, acc.then_some(a0))
        .expect("init");
    (0..steps)
        .map(|k| {
            let t = k as f64 * dt;
            let (x, xd, xdd) = jerked_heave(t + dt);
            line.step(t, dt, x, xd, acc.then_some(xdd)).expect("step")
        })
        .collect()
}

/// Inside a span (a host step answered from a subinterval solved before it, 0 subintervals
/// of its own): a step repeated with another guess and then the right sample gives what
/// the first call gave, to the last bit; a checkpoint and a saved state taken there
/// continue to the same outputs as the uninterrupted line, to the last bit.
#[test]
fn spanning_steps_repeat_and_restore_bitwise() {
    let s = scene(&coupled_seabed());
    let kernel = || EffectKernel::for_model(&s.model, s.solver.terms);
    let new_line = || CoupledLine::new(&s.model, &s.solver, kernel()).expect("coupled");
    let expected = drive_jerked(new_line(), true, 300);
    // A step inside a span, after the jerk.
    let inside = (210..300)
        .find(|&k| expected[k].subintervals == 0 && expected[k + 1].subintervals == 0)
        .expect("a span after the jerk");
    let dt = 0.005;
    let mut a = new_line();
    let (x0, v0, a0) = jerked_heave(0.0);
    a.init_with_acceleration(x0, v0, Some(a0)).expect("init");
    let (mut checkpoint, mut saved) = (None, Vec::new());
    for (k, want) in expected.iter().enumerate() {
        let t = k as f64 * dt;
        if k == inside {
            checkpoint = Some(a.checkpoint().expect("a state"));
            saved = a.to_bytes().expect("a saved state");
        }
        let (x, xd, xdd) = jerked_heave(t + dt);
        let first = a.step(t, dt, x, xd, Some(xdd)).expect("step");
        assert_eq!(&first, want, "step {k}");
        let guess = a
            .step(t, dt, [x[0], x[1] + 0.01], xd, Some(xdd))
            .expect("guess");
        assert_ne!(guess.force, first.force);
        let again = a.step(t, dt, x, xd, Some(xdd)).expect("corrector");
        assert_eq!(again, first, "step {k} repeated");
    }
    a.restore(&checkpoint.expect("taken"));
    let mut b = new_line();
    b.from_bytes(&saved).expect("the saved state");
    for (k, want) in expected.iter().enumerate().skip(inside) {
        let t = k as f64 * dt;
        let (x, xd, xdd) = jerked_heave(t + dt);
        for line in [&mut a, &mut b] {
            let out = line
                .step(t, dt, x, xd, Some(xdd))
                .expect("step after restore");
            assert_eq!(&out, want, "step {k} after the restore");
        }
    }
}

/// A span whose subinterval ends at a one-sided event answers only the host steps before
/// it; the event itself is met on the host's own samples ("Spanning subintervals",
/// docs/coupling.md). The shipped seabed line at tolerance 1e-5 (its touchdown lands and
/// lifts nodes as it heaves), host steps of 5 ms with accelerations for 10 s, against the
/// same host steps each a subinterval at tolerance 1e-9:
/// * the fairlead force within 5e-5 of the largest (5 times the tolerance: the free runs'
///   errors are within 6.3 times theirs, docs/validation.md; measured 2.0e-5). A span that
///   met the event on its own path, off the host's by up to the bounds, was 2e-3 off at a
///   grazing touch;
/// * the same events at the same host steps;
/// * at most 1.3 times the subintervals of the free run with rows every 0.1 s (measured 116
///   against 103; refusing every span that ends at an event took 154).
#[test]
fn spans_end_before_events_and_meet_them_on_the_hosts_samples() {
    let with_tolerance = |text: &str, tol: &str| text.replace("tolerance = 1e-9", tol);
    let coupled = scene(&with_tolerance(&coupled_seabed(), "tolerance = 1e-5"));
    let reference_scene = scene(&with_tolerance(&coupled_seabed(), "tolerance = 1e-9"));
    let steps = 2000;
    let dt = 0.005;
    let run = |s: &Scene, span: bool| {
        let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
        let mut line = CoupledLine::new(&s.model, &s.solver, kernel)
            .expect("coupled")
            .with_spanning(span);
        let (x0, v0, a0) = heave(0.0);
        line.init_with_acceleration(x0, v0, Some(a0)).expect("init");
        (0..steps)
            .map(|k| {
                let (x, xd, xdd) = heave((k + 1) as f64 * dt);
                line.step(k as f64 * dt, dt, x, xd, Some(xdd))
                    .expect("step")
            })
            .collect::<Vec<StepOutput>>()
    };
    let reference = run(&reference_scene, false);
    let spanning = run(&coupled, true);
    let scale = reference
        .iter()
        .flat_map(|o| o.force)
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let error = spanning
        .iter()
        .zip(&reference)
        .flat_map(|(p, q)| [0, 1].map(|i| (p.force[i] - q.force[i]).abs()))
        .fold(0.0f64, f64::max)
        / scale;
    let events = |o: &[StepOutput]| -> Vec<usize> { o.iter().map(|o| o.events.len()).collect() };
    let subintervals: u64 = spanning.iter().map(|o| o.subintervals).sum();
    let mut free = scene(&with_tolerance(
        &coupled_seabed().replace("\ncoupled = true", ""),
        "tolerance = 1e-5",
    ));
    free.output.duration = steps as f64 * dt;
    let (_, report, _) = solve(&free, None, None);
    eprintln!(
        "error {error:.1e}; subintervals {subintervals}, free run {}; events {}",
        report.subintervals,
        events(&spanning).iter().sum::<usize>()
    );
    assert!(error <= 5e-5, "spanning error {error:e}");
    assert_eq!(events(&spanning), events(&reference), "the same events");
    assert!(
        10 * subintervals <= 13 * report.subintervals,
        "{subintervals} subintervals, the free run {}",
        report.subintervals
    );
}

/// MoorDyn's 600 m water-depth chain (1700 m of 0.252 m chain at 390 kg/m in 21 links, the
/// anchor 1500 m away on the bed, added mass and drag), its fairlead heaved 2 m at a 10 s
/// period from rest, tolerance 1e-3, host steps of 25 ms without accelerations, 10 s. At
/// this tolerance a span's path may leave the host's samples by centimetres; a span that
/// ended there sent the end back to the samples within one host step, and a taut rigid
/// line answers an end's acceleration with its whole mass: 37.6 MN at 5.1 s where the
/// tension is 5 MN, with a cascade of landings and lift-offs. The bounds now keep the
/// acceleration of that return within 8 tol g ("Spanning subintervals", docs/coupling.md).
/// Against the free run at the same tolerance, every 0.1 s: the fairlead force within 1 %
/// of the largest (the two runs' own errors against a converged one are 0.64 % and 0.84 %,
/// bench/moordyn_equal.py's settings; measured here 0.51 %).
#[test]
fn a_span_returns_to_the_hosts_samples_without_a_jolt() {
    let heave = |t: f64| {
        let w = 2.0 * std::f64::consts::PI / 10.0;
        let e = (-(t / 5.0f64).powi(2)).exp();
        let (r, r1) = (1.0 - e, e * 2.0 * t / 25.0);
        let (s, c) = ((w * t).sin(), (w * t).cos());
        ([0.0, 2.0 * r * s], [0.0, 2.0 * (r1 * s + w * r * c)])
    };
    let text = |end: &str| {
        format!(
            r#"[chain]
links = 21
length = 1700.0
mass = 390.0
displacement = 0.049875924968391556
diameter = 0.252
gravity = 9.81
[left]
x = "1500.0"
y = "-600.0"
[right]
x = "0"
y = "2.0*(1 - exp(-(t/5.0)^2))*sin(0.6283185307179586*t)"
{end}
[water]
level = 0.0
density = 1025.0
[added_mass]
coefficient = 1.0
[drag]
normal = 1.37
tangential = 0.64
[seabed]
height = -600.0
[solver]
tolerance = 1e-3
[output]
duration = 10.0
interval = 0.1
"#
        )
    };
    let free = scene(&text(""));
    let (_, report, rows) = solve(&free, None, None);
    assert!(report.completed, "{:?}", report.error);
    let coupled = scene(&text("coupled = true"));
    let kernel = EffectKernel::for_model(&coupled.model, coupled.solver.terms);
    let mut line = CoupledLine::new(&coupled.model, &coupled.solver, kernel).expect("coupled");
    let (x0, v0) = heave(0.0);
    line.init(x0, v0).expect("init");
    let n = free.model.chain.links;
    let scale = rows
        .iter()
        .map(|r| r.forces[n][0].hypot(r.forces[n][1]))
        .fold(0.0, f64::max);
    let dt = 0.025;
    let mut worst = (0.0f64, 0.0);
    for k in 0..400 {
        let (x, xd) = heave((k + 1) as f64 * dt);
        let out = line.step(k as f64 * dt, dt, x, xd, None).expect("step");
        if (k + 1) % 4 == 0 {
            let f = &rows[(k + 1) / 4].forces[n];
            let d = (out.force[0] + f[0]).hypot(out.force[1] + f[1]) / scale;
            if d > worst.0 {
                worst = (d, (k + 1) as f64 * dt);
            }
        }
    }
    eprintln!("largest difference {:.2e} at t = {} s", worst.0, worst.1);
    assert!(
        worst.0 < 1e-2,
        "fairlead force {:e} of the largest off the free run at t = {} s",
        worst.0,
        worst.1
    );
}
