//! Degenerate starts, systematically: scenes that start at rest, with random combinations of
//! the effects (water, drag, a current that is absent, uniform, turning in time or varying
//! with depth, added mass, point bodies, segments, a free end, a seabed, slack links) and end
//! motions that begin with zero velocity, zero acceleration or both (t^2, t^3, 1 - cos, tanh^2),
//! several of them stopping and reversing inside the run. Every run must complete with
//! every number it reports finite: the motions are gentle (the ends stay well within the
//! chain's length of each other), so a run that stops has met no true obstacle, and its
//! error is the failure this test reports. Scenes the format refuses (slack links with
//! drag, which are not modelled) are not generated.

use crate::common;

use chain_core::effects::EffectKernel;
use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::run::{Observer, Row, RunOptions, run};
use chain_core::stepper::Stepper;
use common::scene;
use proptest::prelude::*;

/// How the moving end starts: its displacement along one axis, s(t).
#[derive(Clone, Copy, Debug)]
enum Start {
    /// A t^2: zero velocity, constant acceleration.
    Square,
    /// A t^3: zero velocity and acceleration.
    Cube,
    /// A (1 - cos(2 t)): zero velocity; stops and reverses at t = pi/2.
    Cosine,
    /// A tanh(t)^2: zero velocity, the acceleration fading.
    Tanh,
    /// A sin(t)^3 (1 - cos t): zero velocity, acceleration and jerk; stops at t = pi.
    Flat,
}

impl Start {
    /// The expression, with A chosen so that |s| stays below `reach` over 3 s.
    fn text(self, reach: f64) -> String {
        match self {
            Start::Square => format!("{:?}*t*t", reach / 9.0),
            Start::Cube => format!("{:?}*t*t*t", reach / 27.0),
            Start::Cosine => format!("{:?}*(1 - cos(2*t))", reach / 2.0),
            Start::Tanh => format!("{:?}*tanh(t)^2", reach),
            Start::Flat => format!("{:?}*sin(t)^3*(1 - cos(t))", reach / 2.0),
        }
    }
}

/// The current, with drag.
#[derive(Clone, Copy, Debug)]
enum Flow {
    Still,
    Uniform,
    /// 0.3 sin(2 t): zero at the start, turning at pi/2 s.
    Turning,
    /// Varying with depth and ramping up from zero.
    Profile,
}

#[derive(Clone, Debug)]
struct Case {
    links: usize,
    water: bool,
    drag: bool,
    flow: Flow,
    added_mass: bool,
    points: bool,
    segments: bool,
    free_end: bool,
    seabed: bool,
    slack: bool,
    start: Start,
    vertical: bool,
    tolerance: f64,
}

fn start() -> impl Strategy<Value = Start> {
    prop_oneof![
        Just(Start::Square),
        Just(Start::Cube),
        Just(Start::Cosine),
        Just(Start::Tanh),
        Just(Start::Flat),
    ]
}

fn flow() -> impl Strategy<Value = Flow> {
    prop_oneof![
        Just(Flow::Still),
        Just(Flow::Uniform),
        Just(Flow::Turning),
        Just(Flow::Profile),
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (
        4usize..=8,
        proptest::collection::vec(any::<bool>(), 9),
        flow(),
        start(),
        prop_oneof![Just(1e-6), Just(1e-9)],
    )
        .prop_map(|(links, f, flow, start, tolerance)| {
            let water = f[0];
            let drag = water && f[1];
            // Slack links with drag are refused by the format (not modelled).
            let slack = f[8] && !drag;
            Case {
                links,
                water,
                drag,
                flow: if drag { flow } else { Flow::Still },
                added_mass: water && f[2],
                points: f[3],
                segments: f[4],
                free_end: f[5],
                seabed: f[6],
                slack,
                start,
                vertical: f[7],
                tolerance,
            }
        })
}

/// The chain: 20 m (one run of links, or two segments of different weight), an anchor at
/// (0, 0); with both ends prescribed the fairlead is at (15, 10), 18.0 m away (where every
/// N here has a static shape on a seabed through the anchor with whole links lying); a free
/// end hangs from the moving anchor. The moving end moves by at most 1 m, so the ends stay
/// more than 1 m short of the chain's length apart.
fn text(c: &Case, bed: Option<f64>) -> String {
    let n = c.links;
    let motion = c.start.text(1.0);
    let (mx, my) = if c.vertical {
        ("0".to_string(), motion)
    } else {
        (motion, "0".to_string())
    };
    let mut s = String::new();
    if c.segments {
        let first = n / 2;
        s += &format!(
            "[chain]\n[[segments]]\nlinks = {first}\nlength = {:?}\nmass = 45.0\ndisplacement = 0.003\ndiameter = 0.06\n[[segments]]\nlinks = {}\nlength = {:?}\nmass = 15.0\ndisplacement = 0.001\ndiameter = 0.03\n",
            20.0 * first as f64 / n as f64,
            n - first,
            20.0 * (n - first) as f64 / n as f64
        );
    } else {
        s += &format!(
            "[chain]\nlinks = {n}\nlength = 20.0\nmass = 30.0\ndisplacement = 0.002\ndiameter = 0.05\n"
        );
    }
    if c.free_end {
        s += &format!("[left]\nx = \"{mx}\"\ny = \"{my}\"\n[right]\nfree = true\n");
    } else {
        s += &format!(
            "[left]\nx = \"0\"\ny = \"0\"\n[right]\nx = \"15 + {mx}\"\ny = \"10 + {my}\"\n"
        );
    }
    if c.points {
        s += &format!(
            "[[points]]\nnode = {}\nmass = 40.0\nvolume = 0.01\n",
            n / 2 + 1
        );
    }
    if c.water {
        s += "[water]\nlevel = 30.0\n";
    }
    if c.added_mass {
        s += "[added_mass]\ncoefficient = 1.0\n";
    }
    if c.drag {
        s += "[drag]\nnormal = 1.2\ntangential = 0.2\n";
        match c.flow {
            Flow::Still => {}
            Flow::Uniform => s += "[current]\nx = 0.3\n",
            Flow::Turning => s += "[current]\nx = \"0.3*sin(2*t)\"\n",
            Flow::Profile => s += "[current]\nx = \"(0.2 + 0.01*y)*tanh(t)\"\n",
        }
    }
    if let Some(b) = bed {
        s += &format!("[seabed]\nheight = {b:?}\n");
    }
    if c.slack {
        s += "[slack]\nrestitution = 0.0\n";
    }
    s += &format!(
        "[solver]\ntolerance = {:e}\n[output]\nduration = 3.0\ninterval = 0.05\n",
        c.tolerance
    );
    s
}

/// Whether every number a run reports is finite.
#[derive(Default)]
struct Finite {
    rows: usize,
    bad: Option<String>,
}

impl Observer for Finite {
    fn row(&mut self, row: &Row) -> Result<(), String> {
        self.rows += 1;
        let finite = row
            .nodes
            .iter()
            .chain(row.forces)
            .flatten()
            .all(|v| v.is_finite())
            && row
                .reactions
                .iter()
                .chain(row.tensions)
                .all(|v| v.is_finite());
        if !finite && self.bad.is_none() {
            self.bad = Some(format!("a non-finite value at t = {}", row.t));
        }
        Ok(())
    }
}

/// Runs one case: parses it, places the seabed (the anchor on the bed for a uniform line
/// with both ends prescribed, where the static shape lies on it; else 0.5 m below the
/// static shape's lowest node, which the motion may bring down onto it), and runs it
/// with the kernel the CLI's default picks. Returns an error message for a failure.
fn run_case(c: &Case) -> Result<(usize, u64), String> {
    let bed = if !c.seabed {
        None
    } else if !c.segments && !c.points && !c.free_end {
        Some(0.0)
    } else {
        let s = scene(&text(c, None));
        let init = initial_state(&s.model, &s.initial).map_err(|e| format!("initial: {e}"))?;
        let low = init
            .state
            .nodes
            .iter()
            .map(|p| p[1])
            .fold(f64::INFINITY, f64::min);
        Some(low - 0.5)
    };
    let src = text(c, bed);
    let s =
        chain_core::scene::parse_scene(&src).map_err(|e| format!("scene refused: {e}\n{src}"))?;
    let init = initial_state(&s.model, &s.initial).map_err(|e| format!("initial: {e}\n{src}"))?;
    if !init.state.velocities.iter().all(|v| *v == [0.0; 2]) {
        return Err(format!("the scene does not start at rest\n{src}"));
    }
    let mut obs = Finite::default();
    let opts = RunOptions {
        duration: s.output.duration,
        interval: s.output.interval,
    };
    // The kernel the CLI's default picks for a scene with (or without) effects.
    let report = if s.model.has_extra_effects() {
        let kernel = EffectKernel::for_model(&s.model, s.solver.terms);
        let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
        run(&s.model, &mut stepper, opts, &mut obs)
    } else {
        let kernel = GenericKernel::new(s.model.chain.links, s.solver.terms);
        let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
        run(&s.model, &mut stepper, opts, &mut obs)
    };
    if let Some(e) = report.error {
        return Err(format!("the run stopped: {e}\n{src}"));
    }
    if let Some(b) = obs.bad {
        return Err(format!("{b}\n{src}"));
    }
    if obs.rows != 61 {
        return Err(format!("{} rows instead of 61\n{src}", obs.rows));
    }
    Ok((obs.rows, report.subintervals))
}

proptest! {
    // 128 cases over the 2^9 effect combinations (less those refused), 5 starts, 2 axes
    // and 2 tolerances; a fixed seed, so CI runs the same cases each time.
    #![proptest_config(ProptestConfig {
        cases: 128,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261217),
        ..ProptestConfig::default()
    })]

    #[test]
    fn runs_from_rest_complete_with_finite_numbers(c in case()) {
        if let Err(e) = run_case(&c) {
            prop_assert!(false, "{:?}: {}", c, e);
        }
    }
}
