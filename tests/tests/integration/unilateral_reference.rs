//! The seabed and slack links of the main solver (`chain_core::unilateral`, the effects
//! kernel's unilateral impacts) against the independent event-driven reference
//! `chain_tests::unilateral` (node coordinates, dense KKT, classical RK4 at a fixed step h with
//! projection, events located by bisection to 1e-13 s, the same unilateral impact law: release
//! of the most negative other one-sided impulse, engagement of the released or closed row the
//! jump violates most, plastic snaps below 1e-3 m/s).
//!
//! Each scene is run once by the solver (`[solver] tolerance = 1e-11`, the effects kernel, rows
//! from `chain_core::run::run`) and by the reference from the solver's initial state at two
//! steps, h = 1e-3 s and 5e-4 s, sampled at the rows' times. Compared:
//! * the event sequences, instant by instant: the set of (kind, node or link) of each instant
//!   (events within 1e-8 s of each other: the solver takes an event at a subinterval's start
//!   1e-9 of the step on and orders what one impact released or closed differently) must be
//!   equal, or the test fails; the instants' times and the impacts' own impulses (bed impulse of
//!   a landing, tension impulse of a snap) to a bound;
//! * the node positions at every row;
//! * away from events (rows farther than 1e-6 s from any event of either solver: forces jump
//!   at an event, so a row within the event-time difference of one compares different sides):
//!   the end support forces (the solver's (H_1, V_1) = forces[0] and (H_{N+1}, V_{N+1}) =
//!   forces[N] against the reference's left and right supports, same convention), the mean
//!   tensions T_l, the bed reactions R_k and the active sets (resting nodes, slack links).
//!
//! Bounds: the reference's error is RK4's, O(h^4) (its self-tests: differences shrink 16x per
//! halving, event times are smooth functions of the state located to 1e-13 s); the solver's at
//! tolerance 1e-11 is below 1e-10 m here. The differences measured at h = 1e-3 and 5e-4 fall by
//! 15-16x in each scene (checked: at least 8x unless below the solver's own floor, 1e-10 m and
//! 1e-11 s), so they are the reference's error; each bound is about 5x the difference measured
//! at h = 5e-4 (numbers in each test's doc), margin for round-off in the events' location.
//!
//! Known disagreement (the mooring test fails on it): a node lifted off or a link released by
//! an impact's impulse is marked "fresh" in `chain_core::unilateral`, so the first three
//! coefficients of its event polynomial are clamped to >= 0 for the next subinterval; that
//! drops the curvature (gravity, the tension) that brings it back, and a return inside that
//! subinterval is missed: node 6 lifted off by the snap at 2.2014 s lands again at 2.2214 s in
//! the reference, while the solver lets it sink 2.6e-4 m into the bed until 2.2238 s.

use crate::common;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::run::{Observer, Report, Row, RunOptions, run};
use chain_core::stepper::Stepper;
use chain_core::unilateral::{Event, EventKind as MainKind};
use chain_tests::general::End;
use chain_tests::reference::EndKinematics;
use chain_tests::unilateral::{ContactChain, ContactEvent, ContactSample, EventKind};
use common::scene;

const G: f64 = 9.81;

/// The reference's steps: coarse, fine (s).
const STEPS: [f64; 2] = [1e-3, 5e-4];

/// One output row of the main solver with the one-sided constraints' columns.
#[derive(Clone, Debug)]
struct MainRow {
    t: f64,
    nodes: Vec<[f64; 2]>,
    forces: Vec<[f64; 2]>,
    reactions: Vec<f64>,
    tensions: Vec<f64>,
    contact: Vec<bool>,
    slack: Vec<bool>,
}

#[derive(Default)]
struct Rows(Vec<MainRow>);

impl Observer for Rows {
    fn row(&mut self, row: &Row) -> Result<(), String> {
        self.0.push(MainRow {
            t: row.t,
            nodes: row.nodes.to_vec(),
            forces: row.forces.to_vec(),
            reactions: row.reactions.to_vec(),
            tensions: row.tensions.to_vec(),
            contact: row.contact.to_vec(),
            slack: row.slack.to_vec(),
        });
        Ok(())
    }
}

struct MainRun {
    init_nodes: Vec<[f64; 2]>,
    init_velocities: Vec<[f64; 2]>,
    rows: Vec<MainRow>,
    events: Vec<Event>,
    report: Report,
}

/// Runs a scene through the stepper with the effects kernel, as the CLI does.
fn main_run(text: &str) -> MainRun {
    let s = scene(text);
    let init = initial_state(&s.model, &s.initial).unwrap_or_else(|e| panic!("initial: {e}"));
    let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
    let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let mut rows = Rows::default();
    let opts = RunOptions {
        duration: s.output.duration,
        interval: s.output.interval,
    };
    let report = run(&s.model, &mut stepper, opts, &mut rows);
    assert!(report.error.is_none(), "main solver: {:?}", report.error);
    let events = report.events.as_ref().expect("events").events.clone();
    MainRun {
        init_nodes: init.state.nodes,
        init_velocities: init.state.velocities,
        rows: rows.0,
        events,
        report,
    }
}

fn kind_of(k: MainKind) -> EventKind {
    match k {
        MainKind::Landing => EventKind::Landing,
        MainKind::LiftOff => EventKind::Liftoff,
        MainKind::Slack => EventKind::Slack,
        MainKind::Snap => EventKind::Snap,
    }
}

/// Runs the reference from the main solver's initial state (the moving nodes at the bed to
/// 1e-9 of a link rest on it, as `chain_core::unilateral::Unilateral::start`; every link
/// taut), sampled at the rows' times.
fn reference_run(
    c: &ContactChain,
    main: &MainRun,
    h: f64,
) -> (Vec<ContactSample>, Vec<ContactEvent>) {
    let n = c.links();
    let contact: Vec<bool> = main
        .init_nodes
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let end = (k == 0 && !c.left.is_free()) || (k == n && !c.right.is_free());
            let tol = 1e-9 * c.lengths[k.min(n - 1)];
            !end && c.bed.is_some_and(|b| p[1] <= b + tol)
        })
        .collect();
    let times: Vec<f64> = main.rows.iter().map(|r| r.t).collect();
    c.integrate(
        0.0,
        &main.init_nodes,
        &main.init_velocities,
        contact,
        vec![false; n],
        h,
        &times,
    )
}

/// Events of one instant (times within [`SAME_INSTANT`] of the first): the main solver takes
/// an event at a subinterval's very start 1e-9 of the step on, and orders what one impact
/// released and closed differently from the reference.
const SAME_INSTANT: f64 = 1e-8;

/// (time of the group, sorted (kind, index) of its events, own impulses of its impacts by
/// (kind, index)).
type Group = (f64, Vec<(EventKind, usize)>, Vec<(EventKind, usize, f64)>);

fn kind_rank(k: EventKind) -> u8 {
    match k {
        EventKind::Landing => 0,
        EventKind::Liftoff => 1,
        EventKind::Slack => 2,
        EventKind::Snap => 3,
    }
}

/// Groups (t, kind, index, own impulse of an impact or None) into instants.
fn group(events: &[(f64, EventKind, usize, Option<f64>)]) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    for &(t, kind, index, impulse) in events {
        match out.last_mut() {
            Some(g) if t - g.0 <= SAME_INSTANT => {}
            _ => out.push((t, Vec::new(), Vec::new())),
        }
        let g = out.last_mut().unwrap();
        g.1.push((kind, index));
        if let Some(imp) = impulse {
            g.2.push((kind, index, imp));
        }
    }
    for g in &mut out {
        g.1.sort_by_key(|&(k, i)| (kind_rank(k), i));
        g.2.sort_by_key(|&(k, i, _)| (kind_rank(k), i));
    }
    out
}

fn main_groups(events: &[Event]) -> Vec<Group> {
    let ev: Vec<_> = events
        .iter()
        .map(|e| {
            let kind = kind_of(e.kind);
            // An impact carries its impulse; what it released or closed carries 0.
            let impact = matches!(kind, EventKind::Landing | EventKind::Snap) && e.impulse != 0.0;
            (e.t, kind, e.index - 1, impact.then_some(e.impulse))
        })
        .collect();
    group(&ev)
}

fn ref_groups(events: &[ContactEvent]) -> Vec<Group> {
    let ev: Vec<_> = events
        .iter()
        .map(|e| {
            let impact = matches!(e.kind, EventKind::Landing | EventKind::Snap) && !e.follow_up;
            (e.t, e.kind, e.index, impact.then_some(e.impulse))
        })
        .collect();
    group(&ev)
}

/// The instants around #`around`, with 1-based node and link numbers as in the files.
fn show(groups: &[Group], around: usize) -> String {
    let lo = around.saturating_sub(3);
    let hi = (around + 4).min(groups.len());
    (lo..hi)
        .map(|i| {
            let ev: Vec<String> = groups[i]
                .1
                .iter()
                .map(|(k, j)| format!("{k:?} {}", j + 1))
                .collect();
            format!("    #{i} t {:.9}: {}", groups[i].0, ev.join(", "))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The event sequences must agree instant by instant (kinds and indices as sets per
/// instant); returns the largest time difference (s) and the largest difference of the
/// impacts' own impulses (N s), or a description of the first mismatch.
fn compare_events(main: &[Group], reference: &[Group]) -> Result<(f64, f64), String> {
    let (mut dt, mut dimp): (f64, f64) = (0.0, 0.0);
    for i in 0..main.len().max(reference.len()) {
        let (Some(m), Some(r)) = (main.get(i), reference.get(i)) else {
            return Err(format!(
                "{} instants with events in the main solver, {} in the reference; at #{i}:\n  main\n{}\n  reference\n{}",
                main.len(),
                reference.len(),
                show(main, i),
                show(reference, i)
            ));
        };
        if m.1 != r.1 {
            return Err(format!(
                "instant #{i} differs (main at {:.9} s, reference at {:.9} s):\n  main\n{}\n  reference\n{}",
                m.0,
                r.0,
                show(main, i),
                show(reference, i)
            ));
        }
        dt = dt.max((m.0 - r.0).abs());
        for &(k, j, a) in &m.2 {
            if let Some(&(_, _, b)) = r.2.iter().find(|x| (x.0, x.1) == (k, j)) {
                dimp = dimp.max((a - b).abs());
            }
        }
    }
    Ok((dt, dimp))
}

/// Agreement of one reference run with the main solver.
#[derive(Clone, Copy, Debug, Default)]
struct Agreement {
    /// Instants with events.
    instants: usize,
    events: usize,
    /// Largest event-time difference (s).
    event_t: f64,
    /// Largest difference of the impacts' own impulses (N s).
    impulse: f64,
    /// Largest node coordinate difference over the samples (m).
    position: f64,
    /// Largest end support force, tension and bed reaction differences over the samples away
    /// from events (N).
    end_force: f64,
    tension: f64,
    reaction: f64,
    /// Samples compared for forces, of all.
    force_samples: usize,
    samples: usize,
    /// Samples whose active sets (resting nodes, slack links) differ, away from events.
    active_set_mismatches: usize,
}

/// Samples closer than this to an event of either solver are left out of the force and
/// active-set comparison (forces jump there, by O(1) within the event-time difference).
const EVENT_MARGIN: f64 = 1e-6;

fn agreement(main: &MainRun, c: &ContactChain, h: f64) -> Result<Agreement, String> {
    let (samples, events) = reference_run(c, main, h);
    let (mg, rg) = (main_groups(&main.events), ref_groups(&events));
    let (event_t, impulse) = compare_events(&mg, &rg)?;
    let n = c.links();
    let times: Vec<f64> = mg.iter().chain(&rg).map(|g| g.0).collect();
    let near_event = |t: f64| times.iter().any(|&e| (t - e).abs() < EVENT_MARGIN);
    let mut a = Agreement {
        instants: rg.len(),
        events: events.len(),
        event_t,
        impulse,
        samples: samples.len(),
        ..Agreement::default()
    };
    assert_eq!(samples.len(), main.rows.len());
    for (r, x) in main.rows.iter().zip(&samples) {
        assert_eq!(r.t, x.t);
        a.position = a
            .position
            .max(common::max_position_diff(&r.nodes, &x.nodes));
        if near_event(r.t) {
            continue;
        }
        a.force_samples += 1;
        let sides = [(0, x.left_support), (n, x.right_support)];
        for (k, support) in sides {
            let s = support.expect("prescribed ends");
            let f = r.forces[k];
            a.end_force = a
                .end_force
                .max((f[0] - s[0]).abs())
                .max((f[1] - s[1]).abs());
        }
        for (t, u) in r.tensions.iter().zip(&x.tensions) {
            a.tension = a.tension.max((t - u).abs());
        }
        if c.bed.is_some() {
            for k in 0..=n {
                a.reaction = a.reaction.max((r.reactions[k] - x.reactions[k]).abs());
            }
        }
        let slack_differs = c.slack.is_some() && r.slack != x.slack;
        if r.contact != x.contact || slack_differs {
            a.active_set_mismatches += 1;
        }
    }
    Ok(a)
}

/// Bounds of one scene, each with its reason in the test's doc.
struct Bounds {
    event_t: f64,
    impulse: f64,
    position: f64,
    /// Relative to the run's largest end force.
    end_force: f64,
    tension: f64,
    reaction: f64,
}

/// Below these the solver's own error (tolerance 1e-11) dominates: no convergence of the
/// reference towards it is required there (m, s).
const POSITION_FLOOR: f64 = 1e-10;
const EVENT_TIME_FLOOR: f64 = 1e-10;

/// Runs the solver once and the reference at each of [`STEPS`], prints the agreement, checks
/// the fine step's against `bounds` (end forces relative to the run's largest) and that
/// halving the step brings the reference at least 8x closer to the solver in positions and
/// event times (RK4: 16x) unless the fine step's difference is below the solver's own floor.
fn check_scene(
    name: &str,
    text: &str,
    reference: &dyn Fn() -> ContactChain,
    bounds: &Bounds,
) -> [Agreement; 2] {
    let t = std::time::Instant::now();
    let main = main_run(text);
    let main_s = t.elapsed().as_secs_f64();
    let scale = force_scale(&main);
    let mut out = [Agreement::default(); 2];
    for (j, &h) in STEPS.iter().enumerate() {
        let t = std::time::Instant::now();
        let a = agreement(&main, &reference(), h).unwrap_or_else(|e| {
            panic!("{name}, reference at h = {h}: the event sequences differ: {e}")
        });
        eprintln!(
            "{name}: h = {h:e} s ({:.2} s; solver {main_s:.2} s, {} subintervals): {} events at \
             {} instants; event times {:.2e} s, impulses {:.2e} N s, positions {:.2e} m, end \
             forces {:.2e} of {scale:.1} N, tensions {:.2e} N, reactions {:.2e} N ({} of {} rows \
             away from events); active-set mismatches {}",
            t.elapsed().as_secs_f64(),
            main.report.subintervals,
            a.events,
            a.instants,
            a.event_t,
            a.impulse,
            a.position,
            a.end_force / scale,
            a.tension,
            a.reaction,
            a.force_samples,
            a.samples,
            a.active_set_mismatches
        );
        out[j] = a;
    }
    let (c, f) = (&out[0], &out[1]);
    assert_eq!(f.active_set_mismatches, 0, "{name}: active sets differ");
    let checks = [
        ("event times (s)", f.event_t, bounds.event_t),
        ("impulses (N s)", f.impulse, bounds.impulse),
        ("positions (m)", f.position, bounds.position),
        ("end forces (N)", f.end_force, bounds.end_force * scale),
        ("tensions (N)", f.tension, bounds.tension),
        ("reactions (N)", f.reaction, bounds.reaction),
    ];
    for (what, got, bound) in checks {
        assert!(
            got <= bound,
            "{name}: {what} differ by {got:e}, bound {bound:e}"
        );
    }
    for (what, coarse, fine, floor) in [
        ("positions", c.position, f.position, POSITION_FLOOR),
        ("event times", c.event_t, f.event_t, EVENT_TIME_FLOOR),
    ] {
        assert!(
            fine < coarse / 8.0 || fine < floor,
            "{name}: the reference does not approach the solver in {what} as h is halved: {coarse:e} then {fine:e}"
        );
    }
    out
}

/// Largest end-force component over the solver's rows (N).
fn force_scale(main: &MainRun) -> f64 {
    main.rows
        .iter()
        .flat_map(|r| [r.forces[0], r.forces[r.forces.len() - 1]])
        .fold(0.0f64, |m, f| m.max(f[0].abs()).max(f[1].abs()))
}

fn uniform(n: usize, length: f64, weight: f64) -> (Vec<f64>, Vec<f64>) {
    let a = length / n as f64;
    (vec![a; n], vec![weight / G * a; n])
}

/// Scene (a): 8 links of 1 m at 10 N/m between fixed ends (0, 0) and (5, 0.5), released at rest
/// from a folded shape above a bed at y = -2.2.
fn drop_nodes() -> (Vec<f64>, Vec<f64>) {
    // Nodes 0..6 by link angles, node 7 closes on the right end (5, 0.5) (two-link inverse
    // kinematics, elbow down).
    let angles = [90.0f64, 0.0, 0.0, 0.0, -30.0, -90.0];
    let mut p = vec![[0.0f64, 0.0]];
    for a in angles {
        let (s, c) = a.to_radians().sin_cos();
        let q = *p.last().unwrap();
        p.push([q[0] + c, q[1] + s]);
    }
    let (q, r) = (*p.last().unwrap(), [5.0, 0.5]);
    let d = [r[0] - q[0], r[1] - q[1]];
    let dist = d[0].hypot(d[1]);
    assert!(dist < 2.0, "cannot close: {dist}");
    let mid = [q[0] + 0.5 * d[0], q[1] + 0.5 * d[1]];
    let off = (1.0 - 0.25 * dist * dist).sqrt() / dist;
    // The elbow below the chord.
    let e1 = [mid[0] - off * d[1], mid[1] + off * d[0]];
    let e2 = [mid[0] + off * d[1], mid[1] - off * d[0]];
    p.push(if e1[1] < e2[1] { e1 } else { e2 });
    p.push(r);
    p.iter().map(|q| (q[0], q[1])).unzip()
}

fn seabed_scene(duration: f64) -> String {
    let (x, y) = drop_nodes();
    format!(
        r#"
[chain]
links = 8
length = 8.0
weight = 10.0
gravity = 9.81
[left]
x = "0"
y = "0"
[right]
x = "5"
y = "0.5"
[seabed]
height = -2.2
[initial]
shape = "explicit"
x = [{}]
y = [{}]
[solver]
tolerance = 1e-11
[output]
duration = {duration}
interval = 0.01
"#,
        common::toml_list(&x),
        common::toml_list(&y)
    )
}

fn seabed_reference() -> ContactChain {
    let (l, m) = uniform(8, 8.0, 10.0);
    let mut c = ContactChain::new(l, m, G, End::fixed([0.0, 0.0]), End::fixed([5.0, 0.5]));
    c.bed = Some(-2.2);
    c
}

/// (x0 + ax (1 - cos(w t)), y0 - ay (1 - cos(w t))) (m), its velocity and acceleration.
fn moving_end(x0: f64, y0: f64, ax: f64, ay: f64, w: f64) -> impl Fn(f64) -> EndKinematics {
    move |t: f64| {
        let (s, c) = (w * t).sin_cos();
        EndKinematics {
            pos: [x0 + ax * (1.0 - c), y0 - ay * (1.0 - c)],
            vel: [ax * w * s, -ay * w * s],
            acc: [ax * w * w * c, -ay * w * w * c],
        }
    }
}

/// Scene (b): 10 links of 1.2 m at 98.1 N/m (12 kg each) from (0, 0) to a fairlead at (8, 5),
/// hanging at rest in its catenary; the fairlead is lowered by y = 5 - A (1 - cos(w t)) with
/// A = 0.4 m, w = 6 rad/s: it starts down at A w^2 = 14.4 m/s^2 > g.
const SLACK_HEAVE: (f64, f64) = (0.4, 6.0);

fn slack_scene(duration: f64) -> String {
    let (amp, w) = SLACK_HEAVE;
    format!(
        r#"
[chain]
links = 10
length = 12.0
weight = 98.1
gravity = 9.81
[left]
x = "0"
y = "0"
[right]
x = "8"
y = "5 - {amp}*(1 - cos({w}*t))"
[slack]
restitution = 0.0
[solver]
tolerance = 1e-11
[output]
duration = {duration}
interval = 0.01
"#
    )
}

fn slack_reference() -> ContactChain {
    let (amp, w) = SLACK_HEAVE;
    let (l, m) = uniform(10, 12.0, 98.1);
    let right = End::Prescribed(Box::new(moving_end(8.0, 5.0, 0.0, amp, w)));
    let mut c = ContactChain::new(l, m, G, End::fixed([0.0, 0.0]), right);
    c.slack = Some(0.0);
    c
}

/// Scene (c): a mooring line of 12 links of 2 m at 200 N/m, its anchor on the bed y = 0 at
/// (0, 0), the fairlead at (19, 9) raised by y = 9 + A (1 - cos(w t)) with A = 1 m,
/// w = 2 rad/s, starting at rest in its seabed statics (nodes 1-6 resting); slack links with
/// plastic snaps.
const MOORING_HEAVE: (f64, f64) = (1.0, 2.0);

fn mooring_scene(duration: f64) -> String {
    let (amp, w) = MOORING_HEAVE;
    format!(
        r#"
[chain]
links = 12
length = 24.0
weight = 200.0
gravity = 9.81
[left]
x = "0"
y = "0"
[right]
x = "19"
y = "9 + {amp}*(1 - cos({w}*t))"
[seabed]
height = 0.0
[slack]
restitution = 0.0
[solver]
tolerance = 1e-11
[output]
duration = {duration}
interval = 0.002
"#
    )
}

fn mooring_reference() -> ContactChain {
    let (amp, w) = MOORING_HEAVE;
    let (l, m) = uniform(12, 24.0, 200.0);
    let right = End::Prescribed(Box::new(moving_end(19.0, 9.0, 0.0, -amp, w)));
    let mut c = ContactChain::new(l, m, G, End::fixed([0.0, 0.0]), right);
    c.bed = Some(0.0);
    c.slack = Some(0.0);
    c
}

/// (a) Seabed only (rigid links: the bed's impulses alone are one-sided), 3 s: the folded
/// chain falls, nodes 6, 5 and 4 (1-based) land, most lift off at once (the chain pulls them
/// up) and land again, one impact lands a node at the bed besides its own; 30 events at 19
/// instants. Measured (h = 1e-3 -> 5e-4): event times 1.7e-8 -> 1.1e-9 s, impulses 5.3e-7 ->
/// 3.0e-8 N s, positions 1.7e-7 -> 1.0e-8 m, end forces 2.1e-7 -> 1.3e-8 of 567 N, tensions
/// 1.5e-4 -> 9.7e-6 N, reactions 1.9e-5 -> 1.2e-6 N. Bounds about 5x the fine step's.
#[test]
fn seabed_drop_matches_the_reference() {
    let bounds = Bounds {
        event_t: 5e-9,
        impulse: 1.5e-7,
        position: 5e-8,
        end_force: 7e-8,
        tension: 5e-5,
        reaction: 6e-6,
    };
    let a = check_scene(
        "seabed drop",
        &seabed_scene(3.0),
        &seabed_reference,
        &bounds,
    );
    assert!(a[1].events >= 20, "a run with landings and lift-offs");
}

/// (b) Slack links only, 3 s: the fairlead drops faster than free fall, the links next to it go
/// slack and snap in waves down the chain (each plastic snap releasing the next link by its
/// negative tension impulse), three times; 60 events at 36 instants. Measured (h = 1e-3 ->
/// 5e-4): event times 1.9e-9 -> 1.3e-10 s, impulses 2.0e-7 -> 1.2e-8 N s, positions 2.6e-8 ->
/// 1.6e-9 m, end forces 7.0e-8 -> 4.2e-9 of 3894 N, tensions 3.1e-4 -> 1.9e-5 N. Bounds 5x.
#[test]
fn slack_heave_matches_the_reference() {
    let bounds = Bounds {
        event_t: 1e-9,
        impulse: 6e-8,
        position: 1e-8,
        end_force: 2e-8,
        tension: 1e-4,
        reaction: 0.0,
    };
    let a = check_scene("slack heave", &slack_scene(3.0), &slack_reference, &bounds);
    assert!(a[1].events >= 40, "a run with slack links and snaps");
}

/// (c) Both, to 2.222 s: the fairlead rises, nodes 7 and 6 (1-based) lift off (0.089, 0.645 s),
/// and as it comes down node 6 lands (2.1116 s), its two links going slack by the impact; one
/// snaps back (2.2014 s) lifting node 6 off by its impulse and releasing another; node 6 lands
/// again at 2.2214 s. (Past 2.2238 s the unilateral law chatters in the reference: node 6 and
/// links 5, 8 land, snap and release each other 1e-7 to 1e-6 s apart, 2250 events by 3 s.)
/// The reference at h = 5e-4 agrees with itself at h/2 to 2e-12 s, 3e-12 m and 1.1e-8 N over
/// this window; against the solver, measured to 2.22 s before the second landing (h = 1e-3 ->
/// 5e-4): event times 2.5e-11 -> 5.1e-12 s, positions 5.2e-11 -> 4.5e-12 m, end forces 5e-11 ->
/// 5.5e-12 of 3614 N, tensions 2.1e-7 -> 1.9e-8 N, reactions 2.5e-8 -> 2.2e-9 N. Bounds: the
/// solver's own error floor (tolerance 1e-11) dominates, 1e-10 s, 1e-9 m, 1e-9 relative,
/// 1e-5 N.
#[test]
fn mooring_with_seabed_and_slack_links_matches_the_reference() {
    let bounds = Bounds {
        event_t: 1e-10,
        impulse: 1e-8,
        position: 1e-9,
        end_force: 1e-9,
        tension: 1e-5,
        reaction: 1e-5,
    };
    let a = check_scene(
        "mooring",
        &mooring_scene(2.2239),
        &mooring_reference,
        &bounds,
    );
    assert!(
        a[1].events >= 10,
        "a run with landings, lift-offs, slack links and snaps"
    );
}

/// The comparison is sensitive: the reference with bilateral impacts (`unilateral_impacts =
/// false`: no release, no engagement) has a different event sequence from the solver in (a)
/// and (b), and the reference with the bed 1e-6 m higher in (a) misses the event-time bound
/// (its landings come about 1e-6 m / 3 m/s earlier).
#[test]
fn the_comparison_detects_another_impact_law_or_bed() {
    let main = main_run(&seabed_scene(3.0));
    let mut c = seabed_reference();
    c.unilateral_impacts = false;
    let e = agreement(&main, &c, STEPS[0]).expect_err("bilateral impacts in (a)");
    eprintln!("(a), bilateral impacts: {}", e.lines().next().unwrap_or(""));
    let mut c = seabed_reference();
    c.bed = Some(-2.2 + 1e-6);
    let a = agreement(&main, &c, STEPS[1]).expect("the same events with the bed 1e-6 m higher");
    eprintln!("(a), bed 1e-6 m higher: event times {:e} s", a.event_t);
    assert!(a.event_t > 5e-9, "{a:?}");
    let main = main_run(&slack_scene(3.0));
    let mut c = slack_reference();
    c.unilateral_impacts = false;
    let e = agreement(&main, &c, STEPS[0]).expect_err("bilateral impacts in (b)");
    eprintln!("(b), bilateral impacts: {}", e.lines().next().unwrap_or(""));
}
