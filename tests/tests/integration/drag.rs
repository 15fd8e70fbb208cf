//! Morison drag in a current (`chain_core::effects::drag`) against analytic limits, the
//! energy balance and the independent reference integrator of `chain_tests::general`.

use crate::common;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::stepper::Stepper;
use chain_tests::general::{self, End, GeneralChain};
use chain_tests::reference::EndKinematics;
use common::{end_force_scale, gauss8, scene, solve, toml_list};

const G: f64 = 9.81;
const RHO: f64 = 1025.0;

/// A chain of 10 links, 10 m, 50 N/m in air, displacement 0.002 m^3/m, diameter 0.05 m,
/// under water, hung from `left`, its lower end free, with `extra` TOML (drag, current,
/// initial shape, solver) appended.
fn water_chain(left: (&str, &str), extra: &str) -> String {
    format!(
        r#"
[chain]
links = 10
length = 10.0
weight = 50.0
displacement = 0.002
diameter = 0.05
[water]
level = 100.0
density = {RHO}
[left]
x = "{}"
y = "{}"
[right]
free = true
{extra}
"#,
        left.0, left.1
    )
}

/// Submerged weight per unit length of [`water_chain`] (N/m).
fn submerged() -> f64 {
    50.0 - RHO * G * 0.002
}

/// The steady shape of a chain with a free end in a uniform current U: straight, at the
/// angle phi to the flow where the normal drag c_n (U sin phi)^2 balances the normal part of
/// the submerged weight w' cos phi (the tangential drag acts along the line and only adds
/// tension), for any N. Started hanging vertically at rest, the run settles on it (the drag
/// damps the swing). Bounds: the free end within 1e-9 m of the analytic position and the
/// support force within 1e-9 of its size (measured 4e-14 m), with C_t = 0 and C_t = 0.4.
#[test]
fn chain_in_a_steady_current_settles_on_the_analytic_straight_line() {
    let (u, cn_coef) = (1.0, 1.2);
    let cn = 0.5 * RHO * 0.05 * cn_coef;
    let w = submerged();
    // c_n U^2 sin^2 phi = w cos phi.
    let (mut lo, mut hi) = (0.0f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if cn * u * u * m.sin().powi(2) > w * m.cos() {
            hi = m;
        } else {
            lo = m;
        }
    }
    let phi = lo;
    for ct_coef in [0.0, 0.4] {
        let ct = 0.5 * RHO * std::f64::consts::PI * 0.05 * ct_coef;
        let text = water_chain(
            ("0", "0"),
            &format!(
                "[drag]\nnormal = {cn_coef}\ntangential = {ct_coef}\n[current]\nx = {u}\n[solver]\ntolerance = 1e-10\n[output]\nduration = 200.0\ninterval = 10.0"
            ),
        );
        let (_, report, rows) = solve(&scene(&text), None, None);
        assert!(report.error.is_none(), "{:?}", report.error);
        let last = rows.last().unwrap();
        let end = last.nodes[10];
        let expected = [10.0 * phi.cos(), -10.0 * phi.sin()];
        let dp = (end[0] - expected[0]).hypot(end[1] - expected[1]);
        // (H_1, V_1) = weight + drag: the support pushes with -(H_1, V_1).
        let (n, e) = ([phi.sin(), phi.cos()], [phi.cos(), -phi.sin()]);
        let (un, ut) = (u * n[0], u * e[0]);
        let drag = [
            10.0 * (cn * un.abs() * un * n[0] + ct * ut.abs() * ut * e[0]),
            10.0 * (cn * un.abs() * un * n[1] + ct * ut.abs() * ut * e[1]),
        ];
        let expected_force = [drag[0], drag[1] - w * 10.0];
        let f = last.forces[0];
        let df = (f[0] - expected_force[0]).hypot(f[1] - expected_force[1]);
        let size = expected_force[0].hypot(expected_force[1]);
        println!(
            "C_t = {ct_coef}: phi = {phi:.12} rad; free end {dp:e} m from the line, support force {:e} of {size:.3} N after {} subintervals",
            df / size,
            report.subintervals
        );
        assert!(dp < 1e-9, "{dp}");
        assert!(df < 1e-9 * size, "{df}");
    }
}

/// Terminal velocity: a vertical chain whose top descends at speed V through still water
/// feels tangential drag c_t V^2 per unit length upwards, so the top carries
/// (w' - c_t V^2) L; at the terminal velocity V_t = sqrt(w'/c_t) the chain falls freely and
/// the top carries nothing. Started at rest with the top moving (the impulsive start
/// gives every node the top's velocity), it is in that steady state at once.
/// Bound: the top force within 1e-9 of the chain's submerged weight w' L.
#[test]
fn chain_falling_at_its_terminal_velocity_hangs_from_nothing() {
    let ct_coef = 0.5;
    let ct = 0.5 * RHO * std::f64::consts::PI * 0.05 * ct_coef;
    let w = submerged();
    let vt = (w / ct).sqrt();
    for fraction in [0.5, 1.0] {
        let v = fraction * vt;
        let text = water_chain(
            ("0", &format!("-{v}*t")),
            &format!(
                "[drag]\nnormal = 1.2\ntangential = {ct_coef}\n[solver]\ntolerance = 1e-10\n[output]\nduration = 5.0\ninterval = 0.5"
            ),
        );
        let (_, report, rows) = solve(&scene(&text), None, None);
        assert!(report.error.is_none(), "{:?}", report.error);
        let expected = -(w - ct * v * v) * 10.0;
        let mut worst = 0.0f64;
        for r in &rows[1..] {
            worst = worst
                .max((r.forces[0][1] - expected).abs())
                .max(r.forces[0][0].abs());
        }
        println!(
            "V = {fraction} V_t (V_t = {vt:.6} m/s): top force within {:e} of (0, {expected:.6}) N",
            worst
        );
        assert!(worst < 1e-9 * w * 10.0, "{worst}");
    }
}

/// The reference chain of [`water_chain`] with drag coefficients and current.
fn reference_chain(left: End, cn: f64, ct: f64, current: general::Current) -> GeneralChain {
    let a = 1.0;
    let mass = 50.0 / G * a;
    let mut c = GeneralChain::new(vec![a; 10], vec![mass; 10], G, left, End::Free);
    for l in 0..10 {
        c.uplift[l] = RHO * G * 0.002 * a;
    }
    c.drag = Some(general::Drag {
        rho_w: RHO,
        diameter: 0.05,
        cn,
        ct,
        current,
    });
    c
}

/// Energy: a chain swinging from a fixed point in still water loses exactly the work of
/// the drag on it. The energy (kinetic, weight and uplift; the reference's formula) is
/// taken at every subinterval's end from the dense output, the drag's power (the
/// reference's quadrature along each link) integrated over each subinterval by 8-point
/// Gauss-Legendre: the subintervals end where a relative velocity changes sign, so the
/// power is smooth inside each. Bound: the balance within 1e-8 of the energy lost.
#[test]
fn energy_lost_equals_the_work_of_the_drag() {
    let n = 10;
    let theta: Vec<f64> = (0..n).map(|l| 0.6 + 0.05 * l as f64).collect();
    let (mut x, mut y) = (vec![0.0], vec![0.0]);
    for th in &theta {
        x.push(x.last().unwrap() + th.sin());
        y.push(y.last().unwrap() - th.cos());
    }
    let text = water_chain(
        ("0", "0"),
        &format!(
            "[drag]\nnormal = 1.2\ntangential = 0.4\n[initial]\nshape = \"explicit\"\nx = [{}]\ny = [{}]\n[solver]\ntolerance = 1e-11\n[output]\nduration = 6.0\ninterval = 0.1",
            toml_list(&x),
            toml_list(&y)
        ),
    );
    let s = scene(&text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let reference = reference_chain(
        End::fixed([0.0, 0.0]),
        1.2,
        0.4,
        general::Current::Uniform(0.0),
    );
    let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
    let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let e0 = reference.energy(&init.state.nodes, &init.state.velocities);
    let (mut work, mut e1) = (0.0, e0);
    let (mut pos, mut vel, mut acc) = (
        vec![[0.0; 2]; n + 1],
        vec![[0.0; 2]; n + 1],
        vec![[0.0; 2]; n + 1],
    );
    let mut steps = 0;
    while stepper.next_start() < 6.0 {
        stepper.advance().unwrap();
        steps += 1;
        let (t0, t1) = stepper.span();
        let dense = stepper.dense();
        for (tau, weight) in gauss8() {
            dense.kinematics(tau, &mut pos, &mut vel, &mut acc);
            work += weight * (t1 - t0) * reference.drag_power(t0 + tau * (t1 - t0), &pos, &vel);
        }
        dense.kinematics(1.0, &mut pos, &mut vel, &mut acc);
        e1 = reference.energy(&pos, &vel);
    }
    let lost = e0 - e1;
    let balance = (lost + work).abs();
    println!(
        "over {steps} subintervals: energy lost {lost:.9} J, drag work {work:.9} J, balance {:e} of the loss",
        balance / lost
    );
    assert!(lost > 0.0 && balance < 1e-8 * lost, "{lost} {work}");
}

/// A free end in a current that varies with depth, hung from a point moving on an ellipse,
/// normal and tangential drag, uplift: 8 s against the reference integrator (RK4 at
/// h = 5e-4 s with drag quadrature along the links). Bounds: positions 1e-9 m and the
/// support force 1e-9 of its largest (measured 1.4e-11 m and 3e-11; the solver takes the
/// current linear along each link, exact for this linear profile).
#[test]
fn free_end_in_a_sheared_current_matches_the_reference_integrator() {
    let text = water_chain(
        ("1.5*sin(0.9*t)", "0.5*sin(1.3*t)"),
        "[drag]\nnormal = 1.2\ntangential = 0.4\n[current]\nx = \"0.6 + 0.05*y\"\n[solver]\ntolerance = 1e-11\n[output]\nduration = 8.0\ninterval = 0.1",
    );
    let s = scene(&text);
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.error.is_none(), "{:?}", report.error);
    let left = End::Prescribed(Box::new(|t: f64| EndKinematics {
        pos: [1.5 * (0.9 * t).sin(), 0.5 * (1.3 * t).sin()],
        vel: [1.35 * (0.9 * t).cos(), 0.65 * (1.3 * t).cos()],
        acc: [-1.215 * (0.9 * t).sin(), -0.845 * (1.3 * t).sin()],
    }));
    let reference = reference_chain(
        left,
        1.2,
        0.4,
        general::Current::Profile(Box::new(|y: f64| 0.6 + 0.05 * y)),
    );
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(0.0, &init.state.nodes, &init.state.velocities, 5e-4, &times);
    let scale = end_force_scale(&rows);
    let (dp, df) = common::against_general(&rows, &samples, 0);
    println!(
        "over 8 s ({} subintervals): positions {dp:e} m, support force {:e} of {scale} N",
        report.subintervals,
        df / scale
    );
    assert!(dp < 1e-9, "{dp}");
    assert!(df < 1e-9 * scale, "{df}");
}

/// The shipped `scenes/mooring_segments.toml` (chain - wire - chain, a clump weight with its
/// buoyancy, added mass and drag, both ends prescribed, the fairlead heaving and surging)
/// for 4 s against the reference integrator (RK4 at h = 1e-3 s). Bounds: positions 1e-6 m
/// and the fairlead force 1e-7 of its largest (the scene's tolerance is 1e-8; measured
/// 2e-9 m and 1e-9 over 10 s).
#[test]
fn shipped_mooring_scene_matches_the_reference_integrator() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/mooring_segments.toml"
    ))
    .unwrap()
    .replace("duration = 60.0", "duration = 4.0");
    let s = scene(&text);
    let (init, report, rows) = solve(&s, None, None);
    assert!(report.error.is_none(), "{:?}", report.error);
    let mut lengths = Vec::new();
    let mut masses = Vec::new();
    let mut disp = Vec::new();
    let mut dia = Vec::new();
    for &(n, len, w, v, d) in &[
        (10, 100.0, 1400.0, 0.0182, 0.12),
        (10, 150.0, 200.0, 0.005, 0.08),
        (5, 50.0, 1400.0, 0.0182, 0.12),
    ] {
        let a = len / n as f64;
        for _ in 0..n {
            lengths.push(a);
            masses.push(w / G * a);
            disp.push(v);
            dia.push(d);
        }
    }
    let right = End::Prescribed(Box::new(|t: f64| EndKinematics {
        pos: [260.0 + 3.0 * (0.1 * t).sin(), -10.0 + 2.0 * (0.6 * t).sin()],
        vel: [0.3 * (0.1 * t).cos(), 1.2 * (0.6 * t).cos()],
        acc: [-0.03 * (0.1 * t).sin(), -0.72 * (0.6 * t).sin()],
    }));
    let mut reference =
        GeneralChain::new(lengths.clone(), masses, G, End::fixed([0.0, -100.0]), right);
    for l in 0..25 {
        reference.uplift[l] = RHO * G * disp[l] * lengths[l];
        reference.added_masses[l] = RHO * disp[l] * lengths[l];
    }
    reference.node_masses[10] = 5000.0;
    reference.node_force = Box::new(|_, k| {
        if k == 10 {
            [0.0, RHO * G * 0.64]
        } else {
            [0.0; 2]
        }
    });
    reference.drag = Some(general::Drag {
        rho_w: RHO,
        diameter: 0.0,
        cn: 1.2,
        ct: 0.4,
        current: general::Current::Uniform(0.0),
    });
    reference.drag_diameters = Some(dia);
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let samples = reference.integrate(0.0, &init.state.nodes, &init.state.velocities, 1e-3, &times);
    let scale = end_force_scale(&rows);
    let (dp, df) = common::against_general(&rows, &samples, 25);
    println!(
        "over 4 s ({} subintervals): positions {dp:e} m, fairlead force {:e} of {scale} N",
        report.subintervals,
        df / scale
    );
    assert!(dp < 1e-6, "{dp}");
    assert!(df < 1e-7 * scale, "{df}");
}

/// Crossings carried inside a subinterval (docs/physics.md, "Crossings inside a step"):
/// the shipped hanging line (drag in a current, a free end, a clump), whose relative
/// velocities cross zero some 25 times a second, for 10 s at tolerance 1e-5, against the
/// same line at 1e-10 with every crossing ending its subinterval. The end forces of the
/// carried run stay within 1e-4 of the largest (10 times the tolerance, which is local:
/// the run with every crossing cut is held to the same bound; observed over 20 s 2.5e-5
/// and 1.3e-5, `cargo xtask crossings`), with at most 0.6 of the subintervals (observed
/// 0.38) and a fifth of the crossings that end one (observed 1/28).
#[test]
fn carried_crossings_follow_the_tolerance_in_fewer_steps() {
    use chain_core::run::{RunOptions, run};
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/hanging_line.toml"
    ))
    .expect("the shipped scene")
    .replace("tolerance = 1e-9", "tolerance = TOL");
    let go = |tolerance: &str, carry: bool| {
        let mut s = scene(&text.replace("TOL", tolerance));
        s.output.duration = 10.0;
        let init = initial_state(&s.model, &s.initial).expect("initial state");
        let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
        let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver)
            .with_carried_crossings(carry);
        let mut rows = common::Collect::default();
        let opts = RunOptions {
            duration: s.output.duration,
            interval: s.output.interval,
        };
        let report = run(&s.model, &mut stepper, opts, &mut rows);
        assert!(report.error.is_none(), "{:?}", report.error);
        (rows.rows, stepper.stats())
    };
    let (reference, _) = go("1e-10", false);
    let (carried, with) = go("1e-5", true);
    let (cut, without) = go("1e-5", false);
    let scale = reference
        .iter()
        .flat_map(|r| [r.forces[0], r.forces[r.forces.len() - 1]])
        .flatten()
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let error = |rows: &[common::Stored]| {
        rows.iter()
            .zip(&reference)
            .flat_map(|(a, b)| {
                let n = a.forces.len() - 1;
                [0, 1].map(|i| {
                    (a.forces[0][i] - b.forces[0][i])
                        .abs()
                        .max((a.forces[n][i] - b.forces[n][i]).abs())
                })
            })
            .fold(0.0f64, f64::max)
            / scale
    };
    let (e_carried, e_cut) = (error(&carried), error(&cut));
    assert!(e_carried <= 1e-4, "carried: {e_carried}");
    assert!(e_cut <= 1e-4, "cut: {e_cut}");
    assert!(with.crossings_carried > 0);
    assert!(
        (with.accepted as f64) <= 0.6 * without.accepted as f64,
        "{} subintervals carried, {} cut",
        with.accepted,
        without.accepted
    );
    assert!(
        5 * with.drag_crossings <= without.drag_crossings,
        "{} crossings cut when carried, {} when not",
        with.drag_crossings,
        without.drag_crossings
    );
}
