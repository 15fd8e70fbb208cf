//! Lines with drag that start at rest in still water and then move (`chain_core::effects::drag`,
//! "Starts from rest"): every relative velocity is zero at t = 0, so the drag's branches come
//! from the first non-zero orders of the series. Each scene is checked against an independent
//! reference integrator (`chain_tests::general`, or `chain_tests::unilateral` with a seabed;
//! RK4 on node coordinates with the drag integrated along each link by quadrature split at the
//! sign changes) and by its energy balance: the work of the supports equals the change of
//! energy plus the work of the drag (and the impacts' losses on the bed).

use crate::common;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::scene::Scene;
use chain_core::stepper::Stepper;
use chain_tests::general::{self, End, GeneralChain};
use chain_tests::reference::EndKinematics;
use chain_tests::unilateral::ContactChain;
use common::{Stored, end_force_scale, gauss8, max_position_diff, scene, solve};

const G: f64 = 9.81;
const RHO: f64 = 1025.0;
/// The scenes' chain: 30 kg/m, displacement 0.002 m^3/m, diameter 0.05 m.
const MASS: f64 = 30.0;
const DISPLACEMENT: f64 = 0.002;
const DIAMETER: f64 = 0.05;
/// The drag coefficients of every scene here.
const CN: f64 = 1.2;
const CT: f64 = 0.2;

/// A scene of this file: the chain (`links` links, `length` m, the constants above), its
/// ends (`ends`: the [left] and [right] tables), water to `level`, the drag, `extra` tables
/// (a current, a seabed), tolerance 1e-9, rows every 0.05 s for `duration` s.
fn scene_text(
    links: usize,
    length: f64,
    ends: &str,
    level: f64,
    extra: &str,
    duration: f64,
) -> String {
    format!(
        r#"
[chain]
links = {links}
length = {length:?}
mass = {MASS}
displacement = {DISPLACEMENT}
diameter = {DIAMETER}
{ends}
[water]
level = {level:?}
[drag]
normal = {CN}
tangential = {CT}
{extra}
[solver]
tolerance = 1e-9
[output]
duration = {duration}
interval = 0.05
"#
    )
}

/// The scene of the report: 8 links, 20 m, hung in still water from a point that starts
/// from rest with x = t^2/2, the lower end free.
fn hanging_scene(current: &str, duration: f64) -> String {
    let ends = "[left]\nx = \"0.5*t*t\"\ny = \"-1\"\n[right]\nfree = true";
    scene_text(8, 20.0, ends, 0.0, current, duration)
}

/// A line between an anchor at (0, -20) and a fairlead at (x(t), 0) that starts from rest
/// with x = 30 + 5 (1 - cos(0.5 t)), 10 links of 5 m, wholly under water.
fn two_ended_scene(current: &str, duration: f64) -> String {
    let ends = "[left]\nx = \"0\"\ny = \"-20\"\n[right]\nx = \"30 + 5*(1-cos(0.5*t))\"\ny = \"0\"";
    scene_text(10, 50.0, ends, 5.0, current, duration)
}

/// A line of 10 links of 4.6 m lying partly on a seabed at y = 0 from an anchor at (0, 0) to
/// a fairlead at (x(t), 20) that starts from rest, x = 30 + 2 (1 - cos(0.5 t)); water to
/// y = 25.
fn seabed_scene(duration: f64) -> String {
    let ends = "[left]\nx = \"0\"\ny = \"0\"\n[right]\nx = \"30 + 2*(1-cos(0.5*t))\"\ny = \"20\"";
    scene_text(10, 46.0, ends, 25.0, "[seabed]\nheight = 0.0", duration)
}

/// A fairlead at height `y` that starts from rest, x = 30 + c (1 - cos(0.5 t)).
fn fairlead(c: f64, y: f64) -> End {
    End::Prescribed(Box::new(move |t: f64| EndKinematics {
        pos: [30.0 + c * (1.0 - (0.5 * t).cos()), y],
        vel: [0.5 * c * (0.5 * t).sin(), 0.0],
        acc: [0.25 * c * (0.5 * t).cos(), 0.0],
    }))
}

/// The drag of every scene here, in the reference's terms.
fn drag(current: general::Current) -> general::Drag {
    general::Drag {
        rho_w: RHO,
        diameter: DIAMETER,
        cn: CN,
        ct: CT,
        current,
    }
}

/// A uniform submerged reference chain of `n` links of length `a` with the scenes' drag.
fn reference_chain(
    n: usize,
    a: f64,
    left: End,
    right: End,
    current: general::Current,
) -> GeneralChain {
    let mut c = GeneralChain::new(vec![a; n], vec![MASS * a; n], G, left, right);
    for l in 0..n {
        c.uplift[l] = RHO * G * DISPLACEMENT * a;
    }
    c.drag = Some(drag(current));
    c
}

/// Runs `s` through the effects kernel as the CLI does, and checks the energy balance over
/// the run with the solver's own dense output: the support power (the prescribed ends' pin
/// forces on the chain times the ends' velocities) and the drag power (the reference's
/// quadrature along each link) integrated over each subinterval by 8-point Gauss-Legendre
/// (the subintervals end where a relative velocity changes sign, so both are smooth inside
/// each), the energy (kinetic with the consistent mass, weight less uplift) from `energy`
/// at each subinterval's end, and the impacts' losses and ends' impulse work from the
/// events. Returns (|balance|, scale): the balance's residual and the largest of the
/// energy change and the works (J).
fn energy_balance(s: &Scene, drag_model: &GeneralChain) -> (f64, f64) {
    let init = initial_state(&s.model, &s.initial).unwrap();
    let n = s.model.chain.links;
    let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
    let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let prescribed: Vec<(usize, f64)> = match s.model.physics.free_end {
        None => vec![(0, -1.0), (n, 1.0)],
        Some(chain_core::effects::Side::Left) => vec![(n, 1.0)],
        Some(chain_core::effects::Side::Right) => vec![(0, -1.0)],
    };
    let e0 = drag_model.energy(&init.state.nodes, &init.state.velocities);
    let (mut support, mut drag_work, mut impacts, mut e1) = (0.0, 0.0, 0.0, e0);
    let mut pos = vec![[0.0; 2]; n + 1];
    let mut vel = vec![[0.0; 2]; n + 1];
    let mut acc = vec![[0.0; 2]; n + 1];
    let mut pins = vec![[0.0; 2]; n + 1];
    while stepper.next_start() < s.output.duration {
        stepper.advance().unwrap();
        let (t0, t1) = stepper.span();
        let dense = stepper.dense();
        for (tau, weight) in gauss8() {
            let t = t0 + tau * (t1 - t0);
            dense.kinematics(tau, &mut pos, &mut vel, &mut acc);
            dense.pin_forces(tau, &mut pins);
            let mut power = 0.0;
            for &(k, sign) in &prescribed {
                power += sign * (pins[k][0] * vel[k][0] + pins[k][1] * vel[k][1]);
            }
            support += weight * (t1 - t0) * power;
            drag_work += weight * (t1 - t0) * drag_model.drag_power(t, &pos, &vel);
        }
        dense.kinematics(1.0, &mut pos, &mut vel, &mut acc);
        e1 = drag_model.energy(&pos, &vel);
        for e in stepper.drain_events() {
            impacts += e.end_work - e.energy_loss;
        }
    }
    let change = e1 - e0;
    let balance = support + drag_work + impacts - change;
    let scale = change
        .abs()
        .max(support.abs())
        .max(drag_work.abs())
        .max(impacts.abs());
    println!(
        "energy: change {change:e} J, supports {support:e} J, drag {drag_work:e} J, impacts {impacts:e} J; balance {balance:e} J ({:e} of the scale)",
        balance.abs() / scale
    );
    (balance.abs(), scale)
}

/// The bounds of the report: positions to 1e-8 m and the support force to 1e-7 of its
/// largest value (the scenes' tolerance is 1e-9; the reference's RK4 error at its step is
/// below 1e-10 m here), and the energy balance to 1e-9 of the energy scale (the
/// quadrature's error inside smooth subintervals is far below it; the solver's local
/// error is bounded by the tolerance).
fn check(what: &str, rows: &[Stored], dp: f64, df: f64, energy: (f64, f64)) {
    let scale = end_force_scale(rows);
    println!(
        "{what}: positions {dp:e} m, support force {:e} of {scale} N",
        df / scale
    );
    assert!(dp < 1e-8, "{what}: positions differ by {dp} m");
    assert!(
        df < 1e-7 * scale,
        "{what}: support force differs by {df} N of {scale}"
    );
    assert!(
        energy.0 < 1e-9 * energy.1,
        "{what}: energy balance {} of {} J",
        energy.0,
        energy.1
    );
}

/// The report's scene: a line hung in still water whose top starts from rest (x = t^2/2)
/// with a free lower end, 2 s at tolerance 1e-9, against the reference (RK4, h = 2.5e-4 s).
#[test]
fn hanging_line_starting_from_rest_in_still_water() {
    let s = scene(&hanging_scene("", 2.0));
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.error.is_none(), "{:?}", report.error);
    assert!(
        init.state.velocities.iter().all(|v| *v == [0.0; 2]),
        "the line starts at rest"
    );
    let left = End::Prescribed(Box::new(|t: f64| EndKinematics {
        pos: [0.5 * t * t, -1.0],
        vel: [t, 0.0],
        acc: [1.0, 0.0],
    }));
    let reference = reference_chain(8, 2.5, left, End::Free, general::Current::Uniform(0.0));
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(
        0.0,
        &init.state.nodes,
        &init.state.velocities,
        2.5e-4,
        &times,
    );
    let (dp, df) = common::against_general(&rows, &samples, 0);
    let energy = energy_balance(&s, &reference);
    println!("{} subintervals", report.subintervals);
    check("hanging, from rest", &rows, dp, df, energy);
}

/// A line between an anchor and a fairlead that starts from rest (x = 30 + 5 (1 - cos 0.5 t)),
/// in still water and in a uniform current of 1e-12 m/s (a relative velocity zero to the
/// motion's scale at every node at the start, and zero to round-off at the anchor's node for
/// all time), 8 s at tolerance 1e-9, against the reference (RK4, h = 5e-4 s). Over 8 s the
/// fairlead stops and reverses at 2 pi s, and the link at the anchor reverses its rotation.
#[test]
fn two_ended_line_starting_from_rest_in_still_water() {
    for current in [None, Some(1e-12)] {
        let text = match current {
            None => two_ended_scene("", 8.0),
            Some(u) => two_ended_scene(&format!("[current]\nx = {u:e}"), 8.0),
        };
        let s = scene(&text);
        let (init, report, rows) = solve(&s, None, None);
        assert!(
            report.error.is_none(),
            "current {current:?}: {:?}",
            report.error
        );
        let u = current.unwrap_or(0.0);
        let reference = reference_chain(
            10,
            5.0,
            End::fixed([0.0, -20.0]),
            fairlead(5.0, 0.0),
            general::Current::Uniform(u),
        );
        let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
        let samples =
            reference.integrate(0.0, &init.state.nodes, &init.state.velocities, 5e-4, &times);
        let (dp, df) = common::against_general(&rows, &samples, 10);
        let energy = energy_balance(&s, &reference);
        println!(
            "current {u:e}: {} subintervals, min step {:e} s",
            report.subintervals, report.steps.min_step
        );
        check(&format!("two-ended, current {u:e}"), &rows, dp, df, energy);
    }
}

/// A line lying partly on a seabed, its fairlead starting from rest sideways, 10 s at
/// tolerance 1e-9 (node 7 lifts off as the fairlead moves away, and lands, lifts off and
/// lands again as it comes back), against the seabed reference (RK4, h = 5e-4 s, events
/// by bisection, the same plastic landings). The same events at times within 1e-7 s.
#[test]
fn line_on_the_seabed_starting_from_rest_in_still_water() {
    let s = scene(&seabed_scene(10.0));
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.error.is_none(), "{:?}", report.error);
    let n = 10;
    let a = 4.6;
    let drag_model = reference_chain(
        n,
        a,
        End::fixed([0.0, 0.0]),
        fairlead(2.0, 20.0),
        general::Current::Uniform(0.0),
    );
    let mut reference = ContactChain::new(
        vec![a; n],
        vec![MASS * a; n],
        G,
        End::fixed([0.0, 0.0]),
        fairlead(2.0, 20.0),
    );
    reference.bed = Some(0.0);
    reference.uplift = vec![RHO * G * DISPLACEMENT * a; n];
    reference.drag = Some(reference_chain(
        n,
        a,
        End::Free,
        End::Free,
        general::Current::Uniform(0.0),
    ));
    let contact: Vec<bool> = init.state.nodes.iter().map(|p| p[1] <= 1e-9).collect();
    let contact: Vec<bool> = contact
        .iter()
        .enumerate()
        .map(|(k, &c)| c && k != 0 && k != n)
        .collect();
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let (samples, events) = reference.integrate(
        0.0,
        &init.state.nodes,
        &init.state.velocities,
        contact,
        vec![false; n],
        5e-4,
        &times,
    );
    let (mut dp, mut df) = (0.0f64, 0.0f64);
    for (r, sample) in rows.iter().zip(&samples) {
        dp = dp.max(max_position_diff(&r.nodes, &sample.nodes));
        let support = sample.right_support.expect("a prescribed fairlead");
        df = df
            .max((r.forces[n][0] - support[0]).abs())
            .max((r.forces[n][1] - support[1]).abs());
    }
    let main_events: Vec<(f64, &str, usize)> = report
        .events
        .as_ref()
        .expect("events with a seabed")
        .events
        .iter()
        .map(|e| {
            let kind = match e.kind {
                chain_core::unilateral::EventKind::Landing => "landing",
                chain_core::unilateral::EventKind::LiftOff => "lift_off",
                other => panic!("no {other:?} without slack links"),
            };
            (e.t, kind, e.index)
        })
        .collect();
    let reference_events: Vec<(f64, &str, usize)> = events
        .iter()
        .map(|e| {
            let kind = match e.kind {
                chain_tests::unilateral::EventKind::Landing => "landing",
                chain_tests::unilateral::EventKind::Liftoff => "lift_off",
                other => panic!("no {other:?} without slack links"),
            };
            (e.t, kind, e.index + 1)
        })
        .collect();
    println!(
        "{} subintervals; events {main_events:?}, reference {reference_events:?}",
        report.subintervals
    );
    assert!(
        main_events.len() >= 3,
        "the line lands again: {main_events:?}"
    );
    assert_eq!(main_events.len(), reference_events.len());
    for (m, r) in main_events.iter().zip(&reference_events) {
        assert!(
            m.1 == r.1 && m.2 == r.2 && (m.0 - r.0).abs() < 1e-7,
            "{m:?} {r:?}"
        );
    }
    let energy = energy_balance(&s, &drag_model);
    check("seabed, from rest", &rows, dp, df, energy);
}

/// A line hung from a fixed point at rest in still water, released into a current that
/// starts at t = 0, U = 0.5 tanh(t) (a current in time: its relative velocity is zero at the
/// start and grows), 4 s at tolerance 1e-9, against the reference (RK4, h = 5e-4 s).
#[test]
fn line_released_into_a_current_that_starts() {
    let text = hanging_scene("[current]\nx = \"0.5*tanh(t)\"", 4.0)
        .replace("x = \"0.5*t*t\"", "x = \"0\"");
    let s = scene(&text);
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.error.is_none(), "{:?}", report.error);
    let reference = reference_chain(
        8,
        2.5,
        End::fixed([0.0, -1.0]),
        End::Free,
        general::Current::Varying(Box::new(|_y, t: f64| 0.5 * t.tanh())),
    );
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(0.0, &init.state.nodes, &init.state.velocities, 5e-4, &times);
    let (dp, df) = common::against_general(&rows, &samples, 0);
    let energy = energy_balance(&s, &reference);
    println!("{} subintervals", report.subintervals);
    check("current from rest", &rows, dp, df, energy);
}
