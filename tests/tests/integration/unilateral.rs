//! One-sided constraints: slack links and seabed contact, checked against things the
//! solver does not produce: the energy balance (impacts are the only losses), the sign of
//! every multiplier, the convergence in N of example 2's end force with slack links, and
//! the motion of the touchdown point under heave. The comparison with the independent
//! reference integrator is in `unilateral_reference.rs`.

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::scene::{Scene, parse_scene};
use chain_core::stepper::Stepper;
use chain_core::unilateral::{Event, EventKind};

fn scene_file(name: &str) -> String {
    let path = format!("{}/../scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn parse(text: &str) -> Scene {
    parse_scene(text).unwrap_or_else(|e| panic!("scene: {e}"))
}

/// Example 2 with slack links and N links, or the rigid-link model when `slack` is off.
fn example2(links: usize, slack: bool) -> Scene {
    let text = scene_file("example2_slack.toml").replace("links = 10", &format!("links = {links}"));
    let text = if slack {
        text
    } else {
        text.replace("[slack]\nrestitution = 0.0\n", "")
    };
    parse(&text)
}

fn stepper(scene: &Scene) -> Stepper<EffectKernel> {
    let model = &scene.model;
    let init = initial_state(model, &scene.initial).unwrap_or_else(|e| panic!("initial: {e}"));
    let kernel = EffectKernel::for_model(model, scene.solver.terms);
    Stepper::with_settings(model, kernel, &init.state, &scene.solver)
}

/// Kinetic plus potential energy (J) of a uniform chain (consistent link mass, weight at
/// each link's middle): written here from the positions and velocities alone.
fn energy(scene: &Scene, nodes: &[[f64; 2]], vel: &[[f64; 2]]) -> f64 {
    let c = &scene.model.chain;
    let (r, g) = (c.link_mass(), c.gravity);
    let mut e = 0.0;
    for l in 0..c.links {
        let (v0, v1) = (vel[l], vel[l + 1]);
        let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
        e += r / 6.0 * (dot(v0, v0) + dot(v0, v1) + dot(v1, v1));
        e += r * g * 0.5 * (nodes[l][1] + nodes[l + 1][1]);
    }
    e
}

// The Gauss-Legendre constants are written to 17 digits.
#[allow(clippy::excessive_precision)]
/// Runs `scene` for `duration` s and returns (energy change, work of the supports' forces
/// between events, work of their impulses at impacts, impact losses, events): the support
/// power integrated per subinterval by 8-point Gauss-Legendre on the dense output.
fn energy_bookkeeping(scene: &Scene, duration: f64) -> (f64, f64, f64, f64, Vec<Event>) {
    let mut st = stepper(scene);
    let n = scene.model.chain.links;
    let (mut pos, mut vel, mut acc) = (
        vec![[0.0; 2]; n + 1],
        vec![[0.0; 2]; n + 1],
        vec![[0.0; 2]; n + 1],
    );
    let mut forces = vec![[0.0; 2]; n + 1];
    // Gauss-Legendre nodes and weights on [0, 1].
    let gl = [
        (0.019855071751231856, 0.05061426814518813),
        (0.10166676129318664, 0.11119051722668724),
        (0.2372337950418355, 0.15685332293894363),
        (0.4082826787521751, 0.18134189168918100),
        (0.5917173212478249, 0.18134189168918100),
        (0.7627662049581645, 0.15685332293894363),
        (0.8983332387068134, 0.11119051722668724),
        (0.9801449282487681, 0.05061426814518813),
    ];
    let (mut work, mut impulse_work, mut losses) = (0.0, 0.0, 0.0);
    let mut events = Vec::new();
    let mut e0 = None;
    let mut last = 0.0;
    while st.next_start() < duration {
        st.advance().unwrap_or_else(|e| panic!("{e}"));
        for e in st.drain_events() {
            impulse_work += e.end_work;
            losses += e.energy_loss;
            events.push(e);
        }
        let (t0, t1) = st.span();
        let d = st.dense();
        if e0.is_none() {
            // The energy after the events at t = 0 (none has an impact there).
            d.kinematics(0.0, &mut pos, &mut vel, &mut acc);
            e0 = Some(energy(scene, &pos, &vel));
            assert!(events.iter().all(|e| e.energy_loss == 0.0));
        }
        for (tau, w) in gl {
            d.kinematics(tau, &mut pos, &mut vel, &mut acc);
            d.pin_forces(tau, &mut forces);
            // The supports push the chain with -(H_1, V_1) and (H_{N+1}, V_{N+1}).
            let p = forces[n][0] * vel[n][0] + forces[n][1] * vel[n][1]
                - forces[0][0] * vel[0][0]
                - forces[0][1] * vel[0][1];
            work += w * (t1 - t0) * p;
        }
        d.kinematics(1.0, &mut pos, &mut vel, &mut acc);
        last = energy(scene, &pos, &vel);
    }
    (
        last - e0.expect("a step"),
        work,
        impulse_work,
        losses,
        events,
    )
}

#[test]
fn energy_lost_is_the_sum_of_the_impacts_losses() {
    // The bed reaction does no work (a resting node does not move vertically), a slack
    // link carries no tension and nothing else dissipates: the energy's change equals the
    // supports' work (forces between events, impulses at impacts) less the impacts'
    // losses. The bound is set by the local tolerance accumulated over the run: 1e-6 of the
    // larger of the energy's swing and the losses, far below the losses themselves.
    for (name, duration) in [("example2_slack.toml", 10.0), ("mooring_seabed.toml", 30.0)] {
        let scene = parse(&scene_file(name));
        let (de, work, impulse_work, losses, events) = energy_bookkeeping(&scene, duration);
        let impacts = events
            .iter()
            .filter(|e| matches!(e.kind, EventKind::Landing | EventKind::Snap))
            .count();
        let balance = de - (work + impulse_work - losses);
        let scale = work.abs().max(de.abs()).max(losses);
        println!(
            "{name}: {impacts} impacts, energy change {de:e} J, supports' work {work:e} J + {impulse_work:e} J, losses {losses:e} J, balance {balance:e} J ({:e} of the scale)",
            balance.abs() / scale
        );
        assert!(impacts > 5, "{name}: the scene must have impacts");
        assert!(losses > 0.0, "{name}: impacts dissipate");
        for e in &events {
            assert!(
                e.energy_loss >= -1e-9 * losses,
                "{name}: an impact gained energy: {e:?}"
            );
        }
        assert!(
            balance.abs() <= 1e-6 * scale,
            "{name}: energy balance off by {balance} J (scale {scale} J)"
        );
        assert!(
            balance.abs() <= 1e-3 * losses,
            "{name}: the balance error {balance} J is not small against the losses {losses} J"
        );
    }
}

#[test]
fn slack_links_carry_no_compression() {
    // Every taut link's mean tension stays >= 0 to round-off (1e-9 of the chain's weight)
    // inside every subinterval (9 points each), a slack link's is zero and its length at
    // most a; the rigid-link model carries compression where the slack model goes slack.
    for links in [10, 40] {
        let scene = example2(links, true);
        let weight = scene.model.chain.weight_per_length() * scene.model.chain.length;
        let a = scene.model.chain.link_length();
        let mut st = stepper(&scene);
        let mut tensions = vec![0.0; links];
        let mut pos = vec![[0.0; 2]; links + 1];
        let (mut most_negative, mut slack_seen) = (0.0f64, 0usize);
        let mut first_slack = None;
        while st.next_start() < 3.0 {
            st.advance().unwrap_or_else(|e| panic!("{e}"));
            for e in st.drain_events() {
                if e.kind == EventKind::Slack && first_slack.is_none() {
                    first_slack = Some(e);
                }
            }
            let slack = st.series().one_sided.slack.clone();
            slack_seen += slack.iter().filter(|&&s| s).count();
            for i in 0..=8 {
                let tau = i as f64 / 8.0;
                st.dense().tensions(tau, &mut tensions);
                st.dense().positions(tau, &mut pos);
                for l in 0..links {
                    if slack[l] {
                        assert!(
                            tensions[l].abs() <= 1e-9 * weight,
                            "slack link {l}: {}",
                            tensions[l]
                        );
                        let len = (pos[l + 1][0] - pos[l][0]).hypot(pos[l + 1][1] - pos[l][1]);
                        assert!(len <= a * (1.0 + 1e-9), "slack link {l} is {len} m long");
                    } else {
                        most_negative = most_negative.min(tensions[l]);
                    }
                }
            }
        }
        println!(
            "N = {links}: most negative taut tension {most_negative:e} N ({:e} of the weight), slack link-subintervals {slack_seen}",
            most_negative / weight
        );
        assert!(slack_seen > 0);
        assert!(
            most_negative >= -1e-9 * weight,
            "compression {most_negative} N"
        );
        // The rigid-link model: the last link in compression at the start.
        let rigid = example2(links, false);
        let mut st = stepper(&rigid);
        st.advance().unwrap_or_else(|e| panic!("{e}"));
        let mut f = vec![[0.0; 2]; links + 1];
        st.dense().pin_forces(0.0, &mut f);
        let first = first_slack.expect("a link goes slack");
        println!(
            "N = {links}: rigid right support force at t = 0: ({}, {}) N; slack model: link {} slack at t = {} s",
            f[links][0], f[links][1], first.index, first.t
        );
        assert!(f[links][1] < -100.0, "the rigid model pushes the end link");
        assert_eq!((first.index, first.t), (links, 0.0));
    }
}

#[test]
fn example2_end_force_converges_in_n_with_slack_links() {
    // Before the first snap the fairlead outruns the chain: the end link is slack and the
    // support carries only that link's inertia and weight share, which vanish like 1/N.
    // With slack links the right support's vertical force converges at first order (each
    // doubling of N halves the change: the ratio of successive differences is 2); the
    // rigid-link model, pushing the chain, gives hundreds of newtons of compression
    // instead, varying erratically with N.
    let times = [0.1, 0.3, 0.5, 0.7];
    let ns = [10usize, 20, 40, 80, 160];
    let sample = |links: usize, slack: bool| -> Vec<f64> {
        let scene = example2(links, slack);
        let mut st = stepper(&scene);
        let mut f = vec![[0.0; 2]; links + 1];
        let mut out = Vec::new();
        for &t in &times {
            while st.next_start() <= t {
                st.advance().unwrap_or_else(|e| panic!("{e}"));
            }
            let (t0, t1) = st.span();
            assert!(t0 <= t && t <= t1);
            st.dense().pin_forces((t - t0) / (t1 - t0), &mut f);
            out.push(f[links][1]);
        }
        out
    };
    let slack: Vec<Vec<f64>> = ns.iter().map(|&n| sample(n, true)).collect();
    let rigid: Vec<Vec<f64>> = ns.iter().map(|&n| sample(n, false)).collect();
    println!("right support V (N) at t = {times:?} s");
    println!("| N | slack links | rigid links |");
    println!("| --- | --- | --- |");
    for (i, n) in ns.iter().enumerate() {
        let f = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!("| {n} | {} | {} |", f(&slack[i]), f(&rigid[i]));
    }
    for (j, t) in times.iter().enumerate() {
        for i in 0..ns.len() - 2 {
            let d1 = slack[i][j] - slack[i + 1][j];
            let d2 = slack[i + 1][j] - slack[i + 2][j];
            let ratio = d1 / d2;
            println!("t = {t}: N = {} -> {}: ratio {ratio}", ns[i + 1], ns[i + 2]);
            assert!((1.8..2.2).contains(&ratio), "t = {t}: ratio {ratio}");
        }
        // Converging to the slack end link's vanishing share: the first-order Richardson
        // extrapolation 2 V(160) - V(80) is zero to 0.1 N (V(10) is tens of newtons).
        let last = ns.len() - 1;
        let limit = 2.0 * slack[last][j] - slack[last - 1][j];
        println!("t = {t}: extrapolated limit {limit} N");
        assert!(limit.abs() < 0.1, "t = {t}: limit {limit}");
    }
    assert!(
        rigid[0][0] < -500.0,
        "the rigid model compresses: {}",
        rigid[0][0]
    );
}

#[test]
fn heave_moves_the_touchdown_without_chatter() {
    // A heaving fairlead moves the touchdown point back and forth along the bed: nodes
    // land and lift off every heave period (10.47 s), the lying length changes by whole
    // links within a band around the static 200 m, and the events do not pile up: at most
    // a landing, an immediate release and one re-landing per node crossing (a plastic
    // landing stops the node, and the chain may pull it straight up again).
    let scene = parse(&scene_file("mooring_seabed.toml"));
    let mut st = stepper(&scene);
    let mut events = Vec::new();
    let mut lying = (f64::INFINITY, 0.0f64);
    let n = scene.model.chain.links;
    let a = scene.model.chain.link_length();
    let mut pos = vec![[0.0; 2]; n + 1];
    while st.next_start() < 60.0 {
        st.advance().unwrap_or_else(|e| panic!("{e}"));
        events.extend(st.drain_events());
        let contact = st.series().one_sided.contact.clone();
        st.dense().positions(0.5, &mut pos);
        // Node 0 is the anchor on the bed: the lying run from it.
        let run = 1 + contact[1..].iter().take_while(|&&c| c).count();
        let len = (run - 1) as f64 * a;
        lying = (lying.0.min(len), lying.1.max(len));
        for (k, p) in pos.iter().enumerate() {
            assert!(
                p[1] >= -1e-9,
                "node {} below the bed at y = {}",
                k + 1,
                p[1]
            );
        }
    }
    let landings = events
        .iter()
        .filter(|e| e.kind == EventKind::Landing)
        .count();
    let periods = 60.0 / (2.0 * std::f64::consts::PI / 0.6);
    println!(
        "{} events, {landings} landings in {periods:.2} heave periods; lying length {} .. {} m",
        events.len(),
        lying.0,
        lying.1
    );
    assert!(landings >= 5, "the touchdown must move");
    assert!(lying.0 >= 150.0 && lying.1 <= 250.0 && lying.1 > lying.0);
    // No pile-up: events of one node at least 1e-6 s apart, apart from a release at the
    // landing's own instant.
    for w in events.windows(2) {
        let same = w[0].index == w[1].index;
        let dt = w[1].t - w[0].t;
        let release_at_landing =
            w[0].kind == EventKind::Landing && w[1].kind == EventKind::LiftOff && dt == 0.0;
        assert!(
            !same || dt > 1e-6 || release_at_landing,
            "chatter: {:?} then {:?}",
            w[0],
            w[1]
        );
    }
    // Per node crossing (the touchdown moving by one node): at most three landings.
    let crossings = (lying.1 - lying.0) / a;
    assert!(
        landings as f64 <= 3.0 * 2.0 * crossings * periods.ceil(),
        "{landings} landings for {crossings} nodes crossed back and forth in {periods} periods"
    );
}

#[test]
fn example2_support_impulses_converge_in_n_after_the_snaps() {
    // After the snaps the support force is a sequence of impulses (N s) and forces between
    // them: what converges as N grows is the impulse the support gives over a window, the
    // forces integrated (4-point Gauss-Legendre per subinterval piece) plus the impulses of
    // the impacts. Below N of about 160 the slack part of the chain (about 0.3 m) is shorter
    // than a link and the snaps differ; from there the windows' impulses settle: the change
    // from N = 320 to 640 is below 0.5 % and at most a third of the change from 160 to 320.
    let gl: [(f64, f64); 4] = [
        (0.069_431_844_202_973_7, 0.173_927_422_568_726_9),
        (0.330_009_478_207_571_9, 0.326_072_577_431_273_1),
        (0.669_990_521_792_428_1, 0.326_072_577_431_273_1),
        (0.930_568_155_797_026_3, 0.173_927_422_568_726_9),
    ];
    let edges = [0.8, 1.2, 1.6, 2.0, 3.0];
    let windows = |links: usize| -> Vec<f64> {
        let scene = example2(links, true);
        let mut st = stepper(&scene);
        let mut f = vec![[0.0; 2]; links + 1];
        let mut win = vec![0.0; edges.len() - 1];
        while st.next_start() < edges[edges.len() - 1] {
            st.advance().unwrap_or_else(|e| panic!("{e}"));
            for e in st.drain_events() {
                if let Some(w) = (0..win.len()).find(|&w| edges[w] <= e.t && e.t < edges[w + 1]) {
                    win[w] += e.right_impulse[1];
                }
            }
            let (t0, t1) = st.span();
            for w in 0..win.len() {
                let (a, b) = (t0.max(edges[w]), t1.min(edges[w + 1]));
                if b <= a {
                    continue;
                }
                for (x, wt) in gl {
                    let t = a + x * (b - a);
                    st.dense().pin_forces((t - t0) / (t1 - t0), &mut f);
                    win[w] += wt * (b - a) * f[links][1];
                }
            }
        }
        win
    };
    let ns = [160usize, 320, 640];
    let runs: Vec<Vec<f64>> = ns.iter().map(|&n| windows(n)).collect();
    println!("right support's vertical impulse (N s) over {edges:?} s");
    for (n, w) in ns.iter().zip(&runs) {
        println!("N = {n}: {w:?}");
    }
    for (w, ((&a, &b), &c)) in runs[0].iter().zip(&runs[1]).zip(&runs[2]).enumerate() {
        let (d1, d2) = ((b - a).abs(), (c - b).abs());
        println!("window {w}: changes {d1} then {d2} N s");
        assert!(d2 <= 5e-3 * c.abs(), "window {w}: {d2} of {c}");
        assert!(d2 <= d1 / 3.0, "window {w}: {d1} then {d2}");
    }
}
