//! A two-way coupled host: `chain_capi/tests/c/floating_body.c`, built with the system's C
//! compiler (`cc`) against `include/chain.h` and the library, integrates a floating body
//! (surge and heave: mass, hydrostatic and mooring stiffness, linear damping, a wave force)
//! moored by one line, at its own step, calling the line every step. The same system
//! solved monolithically by the tests' independent reference integrator
//! (`chain_tests::general`: RK4 at a fine fixed step, dense KKT, no `chain_core`), the body
//! a point mass at the line's free end with the springs', dampers' and wave's force, is the
//! answer the co-simulation must approach as the host's step shrinks.
//!
//! The line: example 1's chain, 10 links, 47 m, 50 N/m, g = 9.81 m/s^2, anchored at
//! (0, 0), the fairlead (the coupled right end, on the body) starting at (30, 20) m;
//! tolerance 1e-10, so that the line's own error (about 1e-10 of its force scale) stays far
//! below the host's.
//!
//! The body ([`MASS`], [`STIFFNESS`], [`DAMPING`], [`WAVE`], [`OMEGA`], [`RAMP`]; the C
//! file has the same numbers, prints them, and the test checks them): 5000 kg (21 times the
//! line's 240 kg; the line's effective mass at the fairlead, the largest eigenvalue of
//! -df/dxdd, is about 174 kg); heave stiffness 20 kN/m (a waterplane of about 2 m^2) and
//! damping 4 kN s/m (20 % of critical, natural period 3.1 s); surge stiffness 1 kN/m (a
//! mooring spring besides the line) and damping 1 kN s/m; a wave force of 3 kN in surge
//! and 5 kN in heave at 1.2 rad/s, ramped in as t^2 / (t^2 + 1 s^2). The springs' neutral
//! position is where the body starts at rest in static equilibrium with the line, at
//! (30, 20) m. Over the 10 s run the body moves by 1.3 m in surge and 0.76 m in heave.
//!
//! The host's scheme (see the C file): Heun's (the explicit trapezoidal rule) on the
//! body's position and velocity, each stage's acceleration solving the algebraic loop of
//! the line's added mass with re-run steps of `chain_step_acc`, so that the line follows
//! the body's quintic Hermite path and each stage is a stage of Heun's method on the
//! monolithic system: second order, errors falling as dt^2. A host that gives positions
//! and velocities only (`chain_step`, cubic paths) gets forces with the cubic's
//! accelerations instead of the body's and does not converge (the second test).

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use chain_tests::general::{End, GeneralChain};
use chain_tests::reference::static_catenary;

/// The line: example 1's chain with its right end coupled, the fairlead at (30, 20) m.
fn scene() -> String {
    common::coupled_example1(10, None, 1e-10)
}

const LINKS: usize = 10;
const LENGTH: f64 = 47.0;
const WEIGHT: f64 = 50.0;
const GRAVITY: f64 = 9.81;
const FAIRLEAD: [f64; 2] = [30.0, 20.0];

/// The body, as in floating_body.c: mass (kg), stiffnesses (N/m), dampings (N s/m) and
/// wave force amplitudes (N), surge then heave, the wave's frequency (rad/s) and ramp
/// time (s).
const MASS: f64 = 5000.0;
const STIFFNESS: [f64; 2] = [1000.0, 20000.0];
const DAMPING: [f64; 2] = [1000.0, 4000.0];
const WAVE: [f64; 2] = [3000.0, 5000.0];
const OMEGA: f64 = 1.2;
const RAMP: f64 = 1.0;

/// The run (s) and the host's steps (s).
const DURATION: f64 = 10.0;
const STEPS: [f64; 4] = [0.1, 0.05, 0.025, 0.0125];

/// The body's force other than the line's: springs about `p_eq`, dampers, the wave.
fn body_force(t: f64, p: [f64; 2], v: [f64; 2], p_eq: [f64; 2]) -> [f64; 2] {
    let ramp = t * t / (t * t + RAMP * RAMP);
    let w = (OMEGA * t).sin() * ramp;
    [0, 1].map(|i| -STIFFNESS[i] * (p[i] - p_eq[i]) - DAMPING[i] * v[i] + WAVE[i] * w)
}

/// The host, built once, and the line's scene file beside it.
fn host() -> &'static (PathBuf, PathBuf) {
    static HOST: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    HOST.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("floating_body");
        std::fs::create_dir_all(&out).expect("a folder for the host");
        let scene = out.join("line.toml");
        std::fs::write(&scene, self::scene()).expect("the scene");
        let host = common::build_host("floating_body", &out);
        (host, scene)
    })
}

/// One run of the host.
struct HostRun {
    /// The body's numbers as the host has them.
    body: Vec<f64>,
    /// The springs' neutral position and the line's static force it balances.
    eq: [f64; 4],
    /// t, x, z, vx, vz, fx, fz and the step's calls, at t = 0 and after every step.
    rows: Vec<[f64; 8]>,
    /// The line's last node at the end.
    fairlead: [f64; 3],
    calls: u64,
}

/// Runs the host at step `dt`, with accelerations or (`cubic`) without.
fn run_host(dt: f64, cubic: bool) -> HostRun {
    let (host, scene) = host();
    let mut cmd = common::host_command(host);
    cmd.arg(scene)
        .arg(FAIRLEAD[0].to_string())
        .arg(FAIRLEAD[1].to_string())
        .arg(dt.to_string())
        .arg(DURATION.to_string());
    if cubic {
        cmd.arg("cubic");
    }
    let ran = cmd.output().expect("the host runs");
    let stdout = String::from_utf8_lossy(&ran.stdout);
    assert!(
        ran.status.success(),
        "the host failed at dt = {dt}:\n{}\n{stdout}",
        String::from_utf8_lossy(&ran.stderr)
    );
    let numbers = |tag: &str| -> Vec<Vec<f64>> {
        stdout
            .lines()
            .filter_map(|l| l.strip_prefix(tag))
            .map(|l| {
                l.split_whitespace()
                    .map(|w| w.parse().expect("a number"))
                    .collect()
            })
            .collect()
    };
    let one = |tag: &str| {
        numbers(tag)
            .pop()
            .unwrap_or_else(|| panic!("no \"{tag}\" line"))
    };
    let eq = one("eq ");
    let fairlead = one("fairlead ");
    HostRun {
        body: one("body "),
        eq: [eq[0], eq[1], eq[2], eq[3]],
        rows: numbers("row ")
            .into_iter()
            .map(|r| std::array::from_fn(|i| r[i]))
            .collect(),
        fairlead: [fairlead[0], fairlead[1], fairlead[2]],
        calls: one("calls ")[0] as u64,
    }
}

/// The monolithic system sampled every `every` seconds: the body's position and the
/// line's force on it, and the static force at the start.
struct Reference {
    every: f64,
    positions: Vec<[f64; 2]>,
    forces: Vec<[f64; 2]>,
    static_force: [f64; 2],
}

/// The monolithic system at the reference integrator's step `h`.
fn reference(h: f64, every: f64) -> Reference {
    let n = LINKS;
    // The line's static shape and force with the fairlead at the body's start; the
    // springs' neutral position that holds the body there.
    let cat = static_catenary(n, LENGTH, WEIGHT, [0.0, 0.0], FAIRLEAD);
    let f0 = [-cat.h, -cat.v[n]];
    let p_eq = [0, 1].map(|i| FAIRLEAD[i] - f0[i] / STIFFNESS[i]);
    let mut chain = GeneralChain::uniform(
        n,
        LENGTH,
        WEIGHT / GRAVITY,
        GRAVITY,
        End::fixed([0.0, 0.0]),
        End::Free,
    );
    // The body: a point mass at the free end; its weight (which the integrator applies)
    // is taken back, as the host's heave spring holds weight and buoyancy.
    chain.node_masses[n] = MASS;
    chain.node_force_state = Some(Box::new(move |t, k, z, v| {
        if k == n {
            let f = body_force(t, z, v, p_eq);
            [f[0], f[1] + MASS * GRAVITY]
        } else {
            [0.0; 2]
        }
    }));
    // The whole system is at rest in equilibrium at the start: its own statics (with the
    // springs at the free end) keep the body at the fairlead, to 1e-9 m.
    let st = chain.static_shape(0.0, &cat.nodes);
    let off = (st.nodes[n][0] - FAIRLEAD[0]).hypot(st.nodes[n][1] - FAIRLEAD[1]);
    assert!(off < 1e-9, "the body's static position is {off:e} m off");
    let samples = (DURATION / every).round() as usize;
    let times: Vec<f64> = (0..=samples).map(|i| i as f64 * every).collect();
    let zero = vec![[0.0; 2]; n + 1];
    let run = chain.integrate(0.0, &cat.nodes, &zero, h, &times);
    // Node N's equation balances with the marched pin forces (1e-9 of the line's weight).
    for s in &run {
        let r = chain.free_end_residual(s);
        assert!(
            r[0].hypot(r[1]) < 1e-9 * WEIGHT * LENGTH,
            "at t = {}: {r:?}",
            s.t
        );
    }
    Reference {
        every,
        positions: run.iter().map(|s| s.nodes[n]).collect(),
        // The force of the line on the body: link N's pull at its far end, reversed.
        forces: run
            .iter()
            .map(|s| [-s.pin_forces[n][0], -s.pin_forces[n][1]])
            .collect(),
        static_force: f0,
    }
}

/// The reference at 1/16 of the finest host step, and how far halving its step moves the
/// body's position (m) and the force (N) at most.
fn monolithic() -> &'static (Reference, f64, f64) {
    static REFERENCE: OnceLock<(Reference, f64, f64)> = OnceLock::new();
    REFERENCE.get_or_init(|| {
        let finest = STEPS[STEPS.len() - 1];
        let fine = reference(finest / 16.0, finest);
        let coarse = reference(finest / 8.0, finest);
        let most = |a: &[[f64; 2]], b: &[[f64; 2]]| {
            a.iter()
                .zip(b)
                .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                .fold(0.0, f64::max)
        };
        let dp = most(&fine.positions, &coarse.positions);
        let df = most(&fine.forces, &coarse.forces);
        (fine, dp, df)
    })
}

/// The largest differences of the body's position (m) and of the fairlead force (N)
/// between a host run and the reference, over the host's samples.
fn errors(run: &HostRun, r: &Reference) -> (f64, f64) {
    let (mut ep, mut ef): (f64, f64) = (0.0, 0.0);
    for row in &run.rows {
        let i = (row[0] / r.every).round() as usize;
        assert!((i as f64 * r.every - row[0]).abs() < 1e-9, "t = {}", row[0]);
        let (p, f) = (r.positions[i], r.forces[i]);
        ep = ep.max((row[1] - p[0]).hypot(row[2] - p[1]));
        ef = ef.max((row[5] - f[0]).hypot(row[6] - f[1]));
    }
    (ep, ef)
}

/// The host with accelerations at dt = 0.1, 0.05, 0.025 and 0.0125 s against the
/// reference: the largest errors of the body's position and of the fairlead force over
/// the run fall as dt^2, the observed order between successive steps in [1.8, 2.2] (the
/// scheme is second order and in its asymptotic range: dt times the fastest body
/// frequency, 2 rad/s in heave, is at most 0.2; the measured orders are 1.99 to 2.00); at
/// 0.0125 s the errors are below 1e-4 m and 0.1 N (6.8e-5 m and 0.042 N measured, of a
/// 1.8 kN static force). The reference's own error (what halving its step, 1/16 of the
/// finest host step, changes: 5e-13 m and 1e-9 N measured) is below 1e-3 of them. The
/// host starts from the line's static force (the reference's to 1e-9 of the line's
/// weight), and the line's fairlead ends where the body does (1e-9 m).
#[test]
fn a_floating_body_host_converges_at_second_order() {
    let started = std::time::Instant::now();
    let (r, ref_p, ref_f) = monolithic();
    eprintln!(
        "reference: halving its step moves the body by {ref_p:e} m and the force by {ref_f:e} N"
    );
    let mut errs = Vec::new();
    for &dt in &STEPS {
        let run = run_host(dt, false);
        assert_eq!(
            run.body,
            [
                MASS,
                STIFFNESS[0],
                STIFFNESS[1],
                DAMPING[0],
                DAMPING[1],
                WAVE[0],
                WAVE[1],
                OMEGA,
                RAMP
            ],
            "the host's body is the test's"
        );
        let [_, _, f0x, f0z] = run.eq;
        let d0 = (f0x - r.static_force[0]).hypot(f0z - r.static_force[1]);
        assert!(
            d0 < 1e-9 * WEIGHT * LENGTH,
            "static forces differ by {d0:e} N"
        );
        assert_eq!(run.rows.len(), (DURATION / dt).round() as usize + 1);
        let last = run.rows[run.rows.len() - 1];
        let gap = (run.fairlead[0] - last[1]).hypot(run.fairlead[2] - last[2]);
        assert!(
            gap < 1e-9 && run.fairlead[1] == 0.0,
            "the fairlead is {gap:e} m from the body"
        );
        let (ep, ef) = errors(&run, r);
        eprintln!(
            "dt {dt} s: position {ep:.3e} m, force {ef:.3e} N; {:.2} calls a step",
            run.calls as f64 / (run.rows.len() - 1) as f64
        );
        errs.push((dt, ep, ef));
    }
    for w in errs.windows(2) {
        let ((dt0, p0, f0), (dt1, p1, f1)) = (w[0], w[1]);
        let scale = (dt0 / dt1).ln();
        let (op, of) = ((p0 / p1).ln() / scale, (f0 / f1).ln() / scale);
        eprintln!("dt {dt0} -> {dt1}: observed orders {op:.3} (position), {of:.3} (force)");
        assert!(
            (1.8..=2.2).contains(&op),
            "position order {op} from {dt0} to {dt1}"
        );
        assert!(
            (1.8..=2.2).contains(&of),
            "force order {of} from {dt0} to {dt1}"
        );
    }
    let (_, ep, ef) = errs[errs.len() - 1];
    assert!(ep < 1e-4 && ef < 0.1, "finest errors {ep:e} m, {ef:e} N");
    assert!(
        *ref_p < 1e-3 * ep && *ref_f < 1e-3 * ef,
        "the reference's own error {ref_p:e} m, {ref_f:e} N"
    );
    eprintln!("{:.1} s", started.elapsed().as_secs_f64());
}

/// The same Heun steps with `chain_step` only (positions and velocities; the line's path
/// is then the cubic Hermite interpolant, whose acceleration at the step's end is set by
/// the two samples, not by the body): the cubic through the predictor's (p, v) and
/// (p + dt v, v + dt a) ends with acceleration 4 a, so the predicted force is off by the
/// line's added mass (up to 174 kg) times 3 a however small dt is, and the errors stall
/// (1.3e-2 to 1.7e-2 m measured at every step): between successive steps they change by
/// less than a factor 2^0.5, and at the finest step the position's is above 5e-3 m, 50
/// times the bound the host with accelerations meets.
#[test]
fn a_host_without_accelerations_misses_the_lines_added_mass() {
    let (r, _, _) = monolithic();
    let errs: Vec<(f64, f64)> = STEPS
        .iter()
        .map(|&dt| {
            let run = run_host(dt, true);
            let (ep, ef) = errors(&run, r);
            eprintln!("dt {dt} s without accelerations: position {ep:.3e} m, force {ef:.3e} N");
            (ep, ef)
        })
        .collect();
    for w in errs.windows(2) {
        let order = (w[0].0 / w[1].0).log2();
        assert!(order < 0.5, "the position's error falls at order {order}");
    }
    let (ep, _) = errs[errs.len() - 1];
    assert!(ep > 5e-3, "the finest error {ep:e} m");
}
