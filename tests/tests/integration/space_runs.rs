//! Whole runs in space (`SpaceKernel` through the one stepper and run loop) against the
//! plane's runs and against the independent 3D reference (`chain_tests::reference3d`).

use chain_core::initial::{initial_state, initial_state_in_space};
use chain_core::kernel::GenericKernel;
use chain_core::run::{Observer, Report, Row, RunOptions, run};
use chain_core::scene::{Scene, parse_scene};
use chain_core::space::SpaceKernel;
use chain_core::stepper::Stepper;
use chain_tests::reference3d::{Chain3, End3, V3};
use chain_tests::scenes::{G, L, N, WEIGHT};

/// Every row of a run: t, nodes, pin forces.
pub(crate) struct Rows<const D: usize>(pub(crate) Vec<(f64, Vec<[f64; D]>, Vec<[f64; D]>)>);

impl<const D: usize> Observer<D> for Rows<D> {
    fn row(&mut self, r: &Row<'_, D>) -> Result<(), String> {
        self.0.push((r.t, r.nodes.to_vec(), r.forces.to_vec()));
        Ok(())
    }
}

pub(crate) fn scene(text: &str) -> Scene {
    parse_scene(text).unwrap_or_else(|e| panic!("{e}"))
}

/// A run of the scene in space `text` with the kernel in space.
pub(crate) fn run_in_space(text: &str) -> (Report<3>, Rows<3>) {
    let s = scene(text);
    let init = initial_state_in_space(&s.model, &s.initial).unwrap_or_else(|e| panic!("{e}"));
    let kernel = SpaceKernel::new(s.model.chain.links, s.solver.terms);
    let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let mut rows = Rows(Vec::new());
    let opts = RunOptions {
        duration: s.output.duration,
        interval: s.output.interval,
    };
    let report = run(&s.model, &mut stepper, opts, &mut rows);
    assert!(report.completed, "{:?}", report.error);
    (report, rows)
}

/// A run of the planar scene `text` with the plane's kernel.
fn run_in_plane(text: &str) -> Rows<2> {
    let s = scene(text);
    let init = initial_state(&s.model, &s.initial).unwrap_or_else(|e| panic!("{e}"));
    let kernel = GenericKernel::new(s.model.chain.links, s.solver.terms);
    let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let mut rows = Rows(Vec::new());
    let opts = RunOptions {
        duration: s.output.duration,
        interval: s.output.interval,
    };
    let report = run(&s.model, &mut stepper, opts, &mut rows);
    assert!(report.completed, "{:?}", report.error);
    rows
}

/// Example 1 with its ends' expressions `ends` (the `[left]` and `[right]` tables'
/// bodies) and the `[solver]` table's body `solver`.
fn example1(ends: [&str; 2], solver: &str, duration: f64) -> String {
    format!(
        "[chain]\nlinks = {N}\nlength = {L}\nweight = {WEIGHT}\ngravity = {G}\n\
         [left]\n{}\n[right]\n{}\n\
         [solver]\n{solver}\n\
         [output]\nduration = {duration}\ninterval = 0.1\n",
        ends[0], ends[1]
    )
}

/// Tolerance-driven, as example 1 ships.
const ADAPTIVE: &str = "terms = 12\ntolerance = 1e-10";
/// A fixed step: the same subintervals whatever the round-off (a step rule's accept or
/// reject is a discrete decision that round-off may tip).
const FIXED: &str = "terms = 12\nstep = 0.02";

const RIGHT_X: &str = "30 + 5*cos(0.5*t)";
const RIGHT_UP: &str = "20 + 3*cos(1.25*t)";

fn largest_force<const D: usize>(rows: &Rows<D>) -> f64 {
    rows.0
        .iter()
        .flat_map(|r| r.2.iter().flatten())
        .fold(0.0f64, |m, f| m.max(f.abs()))
}

/// Example 1 written in space in the plane y = 0 is the planar run: nodes within 1e-12 m
/// and pin forces within 1e-12 of the largest over 10 s, and exactly in the plane. The
/// two kernels solve the same equations, the space's with its moment and length rows
/// turned by an orthogonal matrix (docs/physics.md, "Lines in three dimensions"), so
/// round-off alone separates them (measured: printed).
#[test]
fn example1_in_the_plane_y0_is_the_planar_run() {
    let plane = run_in_plane(&example1(
        [
            "x = \"0\"\ny = \"0\"",
            &format!("x = \"{RIGHT_X}\"\ny = \"{RIGHT_UP}\""),
        ],
        ADAPTIVE,
        10.0,
    ));
    let (_, space) = run_in_space(&example1(
        [
            "x = \"0\"\ny = \"0\"\nz = \"0\"",
            &format!("x = \"{RIGHT_X}\"\ny = \"0\"\nz = \"{RIGHT_UP}\""),
        ],
        ADAPTIVE,
        10.0,
    ));
    assert_eq!(plane.0.len(), space.0.len());
    let scale = largest_force(&plane);
    let (mut nodes, mut forces, mut off) = (0.0f64, 0.0f64, 0.0f64);
    for (p, s) in plane.0.iter().zip(&space.0) {
        assert_eq!(p.0, s.0);
        for (a, b) in p.1.iter().zip(&s.1) {
            nodes = nodes.max((a[0] - b[0]).abs()).max((a[1] - b[2]).abs());
            off = off.max(b[1].abs());
        }
        for (a, b) in p.2.iter().zip(&s.2) {
            let d = (a[0] - b[0]).abs().max((a[1] - b[2]).abs());
            forces = forces.max(d / scale);
            off = off.max(b[1].abs());
        }
    }
    eprintln!(
        "plane y = 0: nodes {nodes:.1e} m, forces {forces:.1e} of the largest, out of the plane {off:e}"
    );
    assert!(nodes < 1e-12, "nodes {nodes} m apart");
    assert!(forces < 1e-12, "forces {forces} apart");
    assert_eq!(off, 0.0, "planar data left the plane");
}

fn turned(p: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
}

/// Turned about the vertical by 0.7 rad (both ends' motions), example 1 in space gives
/// the turned answer: nodes within 1e-11 m, pin forces within 1e-11 of the largest over
/// 10 s. The equations are invariant under the turn; only the arithmetic is not. At a
/// fixed step: with a tolerance, round-off may tip one step's acceptance and the two runs
/// then differ by the tolerance's error (5e-11 of the force at 1e-10, measured).
#[test]
fn a_turned_scene_gives_the_turned_answer() {
    let angle: f64 = 0.7;
    let (s, c) = angle.sin_cos();
    let straight = example1(
        [
            "x = \"0\"\ny = \"0\"\nz = \"0\"",
            &format!("x = \"{RIGHT_X}\"\ny = \"0\"\nz = \"{RIGHT_UP}\""),
        ],
        FIXED,
        10.0,
    );
    let turned_scene = example1(
        [
            "x = \"0\"\ny = \"0\"\nz = \"0\"",
            &format!("x = \"{c:e}*({RIGHT_X})\"\ny = \"{s:e}*({RIGHT_X})\"\nz = \"{RIGHT_UP}\""),
        ],
        FIXED,
        10.0,
    );
    let (_, a) = run_in_space(&straight);
    let (_, b) = run_in_space(&turned_scene);
    let scale = largest_force(&a);
    let (mut nodes, mut forces) = (0.0f64, 0.0f64);
    for (ra, rb) in a.0.iter().zip(&b.0) {
        for (p, q) in ra.1.iter().zip(&rb.1) {
            let back = turned(*q, -angle);
            nodes = (0..3).fold(nodes, |m, i| m.max((p[i] - back[i]).abs()));
        }
        for (f, g) in ra.2.iter().zip(&rb.2) {
            let back = turned(*g, -angle);
            forces = (0..3).fold(forces, |m, i| m.max((f[i] - back[i]).abs() / scale));
        }
    }
    eprintln!("turned: nodes {nodes:.1e} m, forces {forces:.1e} of the largest");
    assert!(nodes < 1e-11 && forces < 1e-11, "{nodes} m, {forces}");
}

/// One end's motion c + A sin(w t + phase) per coordinate, with its exact derivatives
/// for the reference and its expressions for the scene.
#[derive(Clone, Copy)]
struct Swing {
    centre: V3,
    amplitude: V3,
    omega: V3,
    phase: V3,
}

impl Swing {
    fn at(&self, t: f64) -> End3 {
        let mut e = End3 {
            pos: [0.0; 3],
            vel: [0.0; 3],
            acc: [0.0; 3],
        };
        for i in 0..3 {
            let (a, w) = (self.amplitude[i], self.omega[i]);
            let th = w * t + self.phase[i];
            e.pos[i] = self.centre[i] + a * th.sin();
            e.vel[i] = a * w * th.cos();
            e.acc[i] = -a * w * w * th.sin();
        }
        e
    }

    fn table(&self) -> String {
        ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(i, k)| {
                format!(
                    "{k} = \"{:e} + {:e}*sin({:e}*t + {:e})\"\n",
                    self.centre[i], self.amplitude[i], self.omega[i], self.phase[i]
                )
            })
            .collect()
    }
}

/// The run of the scene in space with both ends' swings `ends`, the `[[loads]]` table
/// `loads` (its body, or empty) and its load per length `load` for the reference, at
/// tolerance 1e-12 over 10 s, against the independent 3D reference (node coordinates,
/// dense KKT, RK4 at 2.5e-4 s) from the same start: the largest node distance (m), the
/// largest end-force difference over the largest end force, and how far the line leaves
/// the vertical plane it started in (m).
fn against_reference(ends: [Swing; 2], loads: &str, load: fn(f64) -> V3) -> (f64, f64, f64) {
    let [left, right] = ends;
    let text = format!(
        "[chain]\nlinks = {N}\nlength = {L}\nweight = {WEIGHT}\ngravity = {G}\n\
         [left]\n{}[right]\n{}\
         [solver]\ntolerance = 1e-12\n\
         [output]\nduration = 10.0\ninterval = 0.5\n{loads}",
        left.table(),
        right.table()
    );
    let (report, rows) = run_in_space(&text);
    let s = scene(&text);
    let init = initial_state_in_space(&s.model, &s.initial).unwrap();
    let chain = Chain3 {
        links: N,
        length: L,
        mass_per_length: WEIGHT / G,
        gravity: G,
        load: Box::new(load),
        left: Box::new(move |t| left.at(t)),
        right: Box::new(move |t| right.at(t)),
    };
    let v0 = chain.min_kinetic_energy_velocities(0.0, &init.state.nodes);
    let times: Vec<f64> = rows.0.iter().map(|r| r.0).collect();
    let reference = chain.integrate(0.0, &init.state.nodes, &v0, 2.5e-4, &times);
    let scale = reference
        .iter()
        .flat_map(|r| r.left_force.iter().chain(&r.right_force))
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let (mut nodes, mut forces, mut reach) = (0.0f64, 0.0f64, 0.0f64);
    let start = init.state.nodes[N];
    let (dx, dy) = (
        start[0] - init.state.nodes[0][0],
        start[1] - init.state.nodes[0][1],
    );
    let len = dx.hypot(dy);
    for (row, r) in rows.0.iter().zip(&reference) {
        for (p, q) in row.1.iter().zip(&r.nodes) {
            nodes = (0..3).fold(nodes, |m, i| m.max((p[i] - q[i]).abs()));
        }
        for (f, g) in [(row.2[0], r.left_force), (row.2[N], r.right_force)] {
            forces = (0..3).fold(forces, |m, i| m.max((f[i] - g[i]).abs() / scale));
        }
        let o = init.state.nodes[0];
        for p in &row.1 {
            reach = reach.max((((p[1] - o[1]) * dx - (p[0] - o[0]) * dy) / len).abs());
        }
    }
    eprintln!(
        "nodes {nodes:.1e} m, end forces {forces:.1e} of the largest ({scale:.0} N), {} subintervals, {reach:.2} m out of the starting plane",
        report.subintervals
    );
    (nodes, forces, reach)
}

const LEFT_SWING: Swing = Swing {
    centre: [0.0, 0.0, 0.0],
    amplitude: [0.6, 1.2, 0.8],
    omega: [0.9, 0.6, 1.1],
    phase: [0.0, 0.3, 1.0],
};

const RIGHT_SWING: Swing = Swing {
    centre: [30.0, 2.0, 20.0],
    amplitude: [5.0, 4.0, 3.0],
    omega: [0.5, 0.7, 1.25],
    phase: [1.2, 0.0, 0.4],
};

/// Both ends moving in all three axes, from the catenary in the vertical plane through
/// the ends with the least-energy velocities, 10 s at tolerance 1e-12: the run agrees
/// with the independent 3D reference to 1e-9 m in every node and 1e-9 of the largest end
/// force at every 0.5 s, the bound the issue sets (measured 2.3e-12 m and 1.5e-12), and
/// the line leaves its starting plane by metres.
#[test]
fn ends_moving_in_all_three_axes_match_the_reference() {
    let (nodes, forces, reach) = against_reference([LEFT_SWING, RIGHT_SWING], "", |_| [0.0; 3]);
    assert!(reach > 1.0, "the line stays near its plane ({reach} m)");
    assert!(nodes < 1e-9, "nodes {nodes} m from the reference");
    assert!(forces < 1e-9, "end forces {forces} from the reference");
}

/// The same with a distributed load on every link in all three directions, one of them
/// varying in time (fx = 30 sin(0.8 t), fy = -20, fz = 15 N/m, against the weight's
/// 50 N/m): the same bounds (measured 7.8e-11 m and 6.2e-12; the loads enter the force
/// rows and the moment's Cauchy products, the reference applies them by virtual work).
#[test]
fn loads_in_all_three_directions_match_the_reference() {
    let loads = "[[loads]]\nfx = \"30*sin(0.8*t)\"\nfy = \"-20\"\nfz = \"15\"\n";
    let load = |t: f64| [30.0 * (0.8 * t).sin(), -20.0, 15.0];
    let (nodes, forces, reach) = against_reference([LEFT_SWING, RIGHT_SWING], loads, load);
    assert!(reach > 1.0, "the line stays near its plane ({reach} m)");
    assert!(nodes < 1e-9, "nodes {nodes} m from the reference");
    assert!(forces < 1e-9, "end forces {forces} from the reference");
}

/// Parses a scene and builds its start (in space or in the plane, as the scene is);
/// returns the error's text.
fn error_of(text: &str) -> String {
    let s = match parse_scene(text) {
        Err(e) => return e.to_string(),
        Ok(s) => s,
    };
    let start = if s.model.dimension() == 3 {
        initial_state_in_space(&s.model, &s.initial).map(|_| ())
    } else {
        initial_state(&s.model, &s.initial).map(|_| ())
    };
    match start {
        Err(e) => e.to_string(),
        Ok(()) => panic!("scene was accepted:\n{text}"),
    }
}

/// A two-link chain in space between (0, 0, 0) and `right`, with `extra` appended.
fn short_scene(right: &str, extra: &str) -> String {
    format!(
        "[chain]\nlinks = 2\nlength = 2.0\nweight = 10\n[left]\nx = 0\ny = 0\nz = 0\n\
         [right]\n{right}\n[solver]\nterms = 4\nstep = 0.01\n\
         [output]\nduration = 0.1\ninterval = 0.05\n{extra}"
    )
}

/// Bad input in space ends in a one-line error that starts with the key at fault and
/// says why: one end with z and the other without, keys of the plane in space and of
/// space in the plane, the effects not yet solved in space, explicit data that miss a
/// coordinate or break Eq. (15), ends on one vertical (only folded equilibria) and ends
/// too far apart.
#[test]
fn bad_scenes_in_space_name_their_key() {
    let at = "x = 1.2\ny = 0.3\nz = 0.1";
    let cases: &[(&str, String, &str, &str)] = &[
        (
            "z on one end only",
            short_scene("x = 1.2\ny = 0.3", ""),
            "right.z",
            "left.z makes the scene one in space",
        ),
        (
            "a free end in space",
            format!(
                "[chain]\nlinks = 2\nlength = 2.0\nweight = 10\n[left]\nfree = true\n\
                 [right]\n{at}\n[solver]\nterms = 4\nstep = 0.01\n\
                 [output]\nduration = 0.1\ninterval = 0.05\n"
            ),
            "left.free",
            "a free end is not available yet",
        ),
        (
            "the plane's load keys in space",
            short_scene(at, "[[loads]]\nq = 1\n"),
            "loads[0].q",
            "give fx, fy and fz",
        ),
        (
            "a seabed in space",
            short_scene(at, "[seabed]\nheight = -1\n"),
            "seabed",
            "not available in a scene in space yet",
        ),
        (
            "explicit positions without z",
            short_scene(at, "[initial]\nx = [0, 0.6, 1.2]\ny = [0, 0, 0.3]\n"),
            "initial.z",
            "missing: explicit shape needs x, y, z",
        ),
        (
            "velocities without vz",
            short_scene(
                at,
                "[initial]\nx = [0, 0.6, 1.2]\ny = [0, 0, 0.3]\nz = [0, -0.8, 0.1]\nvx = [0, 0, 0]\nvy = [0, 0, 0]\n",
            ),
            "initial.vz",
            "give all of vx, vy, vz, or none",
        ),
        (
            "a link of the wrong length",
            short_scene(
                at,
                "[initial]\nx = [0, 0.6, 1.2]\ny = [0, 0, 0.3]\nz = [0, -0.9, 0.1]\n",
            ),
            "initial.x/y/z",
            "link 1 is",
        ),
        (
            "ends on one vertical",
            short_scene("x = 0\ny = 0\nz = -1.5", ""),
            "initial.shape",
            "the ends lie on one vertical",
        ),
        (
            "ends too far apart",
            short_scene("x = 1.5\ny = 1.5\nz = 0.5", ""),
            "initial.shape",
            "not less than the chain length",
        ),
    ];
    for (what, text, key, fragment) in cases {
        let msg = error_of(text);
        assert!(!msg.contains('\n'), "{what}: error is not one line: {msg}");
        assert!(
            msg.starts_with(key),
            "{what}: {msg:?} does not start with {key:?}"
        );
        assert!(msg.contains(fragment), "{what}: {msg:?} lacks {fragment:?}");
    }
    let planar = "[chain]\nlinks = 2\nlength = 2.0\nweight = 10\n[left]\nx = 0\ny = 0\n\
                  [right]\nx = 1.2\ny = 0\n[solver]\nterms = 4\nstep = 0.01\n\
                  [output]\nduration = 0.1\ninterval = 0.05\n";
    for (extra, key, fragment) in [
        ("[[loads]]\nfz = 1\n", "loads[0].fz", "for scenes in space"),
        (
            "[initial]\nx = [0, 0.6, 1.2]\ny = [0, -0.8, 0]\nz = [0, 0, 0]\n",
            "initial.z",
            "only in a scene in space",
        ),
    ] {
        let msg = error_of(&format!("{planar}{extra}"));
        assert!(msg.starts_with(key) && msg.contains(fragment), "{msg:?}");
    }
}

/// A chain folded straight along the vertical between ends on one vertical has no
/// equilibrium but folded ones, where the equations are singular: started there
/// explicitly, the run stops at once with an error naming the singular matrix, and
/// writes no number that is not finite.
#[test]
fn a_chain_folded_along_a_vertical_stops_with_an_error() {
    let text = short_scene(
        "x = 0\ny = 0\nz = \"0.1*sin(t)\"",
        "[initial]\nx = [0, 0, 0]\ny = [0, 0, 0]\nz = [0, -1, 0]\n",
    );
    let s = scene(&text.replace("z = \"0.1*sin(t)\"", "z = 0"));
    let init = initial_state_in_space(&s.model, &s.initial).expect("a folded start is consistent");
    let kernel = SpaceKernel::new(2, s.solver.terms);
    let mut stepper = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let mut rows = Rows(Vec::new());
    let opts = RunOptions {
        duration: 0.1,
        interval: 0.05,
    };
    let report = run(&s.model, &mut stepper, opts, &mut rows);
    let error = report.error.unwrap_or_default();
    assert!(!report.completed && error.contains("singular"), "{error:?}");
    assert!(
        rows.0
            .iter()
            .all(|r| r.1.iter().chain(&r.2).flatten().all(|v| v.is_finite()))
    );
    // With the end moving, the least-energy start meets the same singular matrix.
    let moving = error_of(&text);
    assert!(
        moving.starts_with("initial") && moving.contains("singular"),
        "{moving:?}"
    );
}

/// An explicit start in space equal to the catenary start (its nodes written out with
/// Rust's shortest round-trip formatting), without velocities and then with the
/// least-energy velocities written out too, runs to the same rows to the last bit: the
/// explicit path checks Eqs. (15) and (16) and takes the same least-energy velocities.
#[test]
fn an_explicit_start_in_space_is_the_catenary_start() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/example1_space.toml"
    ))
    .unwrap()
    .replace("duration = 20.0", "duration = 3.0");
    let s = scene(&text);
    let init = initial_state_in_space(&s.model, &s.initial).unwrap();
    let list = |f: &dyn Fn(&[f64; 3]) -> f64, of: &[[f64; 3]]| {
        let v: Vec<String> = of.iter().map(|p| format!("{}", f(p))).collect();
        format!("[{}]", v.join(", "))
    };
    let nodes = &init.state.nodes;
    let explicit = format!(
        "x = {}\ny = {}\nz = {}\n",
        list(&|p| p[0], nodes),
        list(&|p| p[1], nodes),
        list(&|p| p[2], nodes)
    );
    let v = &init.state.velocities;
    let with_velocities = format!(
        "{explicit}vx = {}\nvy = {}\nvz = {}\n",
        list(&|p| p[0], v),
        list(&|p| p[1], v),
        list(&|p| p[2], v)
    );
    let (_, catenary) = run_in_space(&text);
    for body in [explicit, with_velocities] {
        let t = text.replace(
            "shape = \"catenary\"\n",
            &format!("shape = \"explicit\"\n{body}"),
        );
        let (_, rows) = run_in_space(&t);
        assert_eq!(rows.0, catenary.0, "explicit start:\n{body}");
    }
}
