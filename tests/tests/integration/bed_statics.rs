//! The static start on a flat frictionless seabed for segments, point bodies and ends
//! anywhere on or above the bed (`chain_core::effects::bed_statics`).
//!
//! Every shape is checked by [`check`], independently of the solver: its nodal loads are
//! recomputed here from the scene's per-link table and point bodies, and each interior
//! node's balance is formed from the reported pin forces alone (the bed's reaction is what
//! the vertical balance leaves over): the horizontal balance must vanish, the reaction be
//! non-negative on the bed and zero off it, every link lie along the force at its middle
//! with a positive tension, every link have its length, and every node be on or above the
//! bed. Bounds 1e-9 (relative to the force scale, the link length): the solver converges
//! its residual to about 1e-13; 1e-9 leaves room for the round-off of N terms.

use crate::common;

use chain_core::effects::bed_statics::{BedStatics, bed_equilibrium, bed_equilibrium_from};
use chain_core::initial::initial_state;
use chain_core::model::{LinkTable, Model};
use chain_core::statics::{seabed_catenary, seabed_statics};
use common::scene;

const SEABED: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenes/mooring_seabed.toml"
));
const SEGMENTS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenes/mooring_segments.toml"
));

/// Submerged (or dry) weight W_l of each link and the net point load G_k of each node (N),
/// from the scene's data, every node under water when the scene has water.
fn scene_loads(model: &Model) -> (Vec<f64>, Vec<[f64; 2]>) {
    let g = model.chain.gravity;
    let table = LinkTable::of(model);
    let rho = model.physics.water.map_or(0.0, |w| w.density);
    let w: Vec<f64> = (0..table.length.len())
        .map(|l| g * table.mass[l] - rho * g * table.displacement[l] * table.length[l])
        .collect();
    let mut p = vec![[0.0; 2]; w.len() + 1];
    for b in &model.physics.points {
        let e = |e: &Option<chain_core::expr::Expr>| {
            e.as_ref().map_or(0.0, |e| e.eval(&[0.0]).unwrap())
        };
        p[b.node][0] += e(&b.fx);
        p[b.node][1] += e(&b.fy) - g * b.mass + rho * g * b.volume;
    }
    (w, p)
}

/// The checks of the module's documentation on `nodes` and `pins`; returns the largest
/// scaled balance residual, the largest relative length error, and the reactions.
fn check(model: &Model, bed: f64, nodes: &[[f64; 2]], pins: &[[f64; 2]]) -> (f64, f64, Vec<f64>) {
    let (w, g) = scene_loads(model);
    let a = LinkTable::of(model).length;
    let n = w.len();
    let scale: f64 =
        w.iter().map(|v| v.abs()).sum::<f64>() + g.iter().map(|v| v[0].hypot(v[1])).sum::<f64>();
    let mut worst: f64 = 0.0;
    let mut worst_len: f64 = 0.0;
    let mut reactions = vec![0.0; n + 1];
    for l in 0..n {
        let d = [nodes[l + 1][0] - nodes[l][0], nodes[l + 1][1] - nodes[l][1]];
        let len = d[0].hypot(d[1]);
        worst_len = worst_len.max((len - a[l]).abs() / a[l]);
        // The link lies along the force at its middle, pulling.
        let mid = [pins[l][0], pins[l][1] + 0.5 * w[l]];
        let cross = (mid[0] * d[1] - mid[1] * d[0]) / len;
        worst = worst.max(cross.abs() / scale);
        assert!(
            mid[0] * d[0] + mid[1] * d[1] > 0.0,
            "link {l} is compressed"
        );
    }
    // The last pin force is what link N carries at node N + 1.
    let last = [pins[n - 1][0], pins[n - 1][1] + w[n - 1]];
    worst = worst.max((last[0] - pins[n][0]).hypot(last[1] - pins[n][1]) / scale);
    let tol = 1e-9 * a.iter().sum::<f64>() / n as f64;
    for (k, q) in nodes.iter().enumerate() {
        assert!(
            q[1] >= bed - tol,
            "node {k} at {} below the bed {bed}",
            q[1]
        );
    }
    for k in 1..n {
        // Force link k-1 carries at node k, less node k's loads, is the force on link k.
        let carried = [pins[k - 1][0], pins[k - 1][1] + w[k - 1]];
        let bx = pins[k][0] - carried[0] + g[k][0];
        let r = -(pins[k][1] - carried[1] + g[k][1]);
        worst = worst.max(bx.abs() / scale);
        reactions[k] = r;
        let on = (nodes[k][1] - bed).abs() <= tol;
        if on {
            assert!(r >= -1e-9 * scale, "node {k} on the bed pulled: R = {r}");
        } else {
            worst = worst.max(r.abs() / scale);
        }
    }
    assert!(worst < 1e-9, "balance residual {worst:e}");
    assert!(worst_len < 1e-9, "length residual {worst_len:e}");
    (worst, worst_len, reactions)
}

fn check_solution(model: &Model, bed: f64, s: &BedStatics) -> (f64, f64) {
    let (res, len, r) = check(model, bed, &s.nodes, &s.pin_forces);
    for (k, rk) in r.iter().enumerate().take(s.nodes.len() - 1).skip(1) {
        assert!(
            (rk - s.reactions[k]).abs() <= 1e-9 * s.force_scale,
            "node {k}: reaction {} reported, {} from the balance",
            s.reactions[k],
            rk
        );
    }
    assert!(
        s.residual < 1e-12 && s.length_residual < 1e-12,
        "{} {}",
        s.residual,
        s.length_residual
    );
    (res, len)
}

fn max_diff(p: &[[f64; 2]], q: &[[f64; 2]]) -> f64 {
    p.iter()
        .zip(q)
        .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
        .fold(0.0, f64::max)
}

/// Check 1: the uniform line anchored on the bed at its left end (the shipped seabed scene,
/// and N = 20, 80): the new solver gives the existing `seabed_statics` (both exact for the same
/// discrete problem, whose solution is unique) to 1e-9 relative: positions over the chain
/// length, forces over the largest pin force.
#[test]
fn equals_the_existing_seabed_statics() {
    for links in [50usize, 20, 80] {
        let text = SEABED
            .replacen("links = 50", &format!("links = {links}"), 1)
            .replacen("node = 22", "node = 4", 1);
        let model = scene(&text).model;
        let old = seabed_statics(&model.chain, [0.0, 0.0], [400.0, 200.0]).unwrap();
        let new = bed_equilibrium(&model, 0.0, [0.0, 0.0], [400.0, 200.0]).unwrap();
        check_solution(&model, 0.0, &new);
        let fmax = old
            .pin_forces
            .iter()
            .map(|f| f[0].hypot(f[1]))
            .fold(0.0, f64::max);
        let dx = max_diff(&old.nodes, &new.nodes) / 500.0;
        let df = max_diff(&old.pin_forces, &new.pin_forces) / fmax;
        let dr = old
            .reactions
            .iter()
            .zip(&new.reactions)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / fmax;
        println!(
            "N = {links}: touchdown {} (old) / {} on the bed (new), positions {dx:.1e}, forces {df:.1e}, reactions {dr:.1e}, {} Newton steps, residual {:.1e}",
            old.touchdown,
            new.on_bed.iter().filter(|&&b| b).count() - 1,
            new.iterations,
            new.residual
        );
        assert!(dx < 1e-9 && df < 1e-9 && dr < 1e-9, "{dx} {df} {dr}");
    }
}

/// Check 2: The same line with the anchor on the right (x mirrored): the mirrored shape, the
/// same tensions and reactions in reverse order, the fairlead's force with its vertical
/// part of the other sign (it is the force on link 1, not what the last link carries).
/// Through `initial_state` too (this used to be refused). Bounds 1e-9 as above.
#[test]
fn mirror_symmetry() {
    let model = scene(SEABED).model;
    let n = model.chain.links;
    let s = bed_equilibrium(&model, 0.0, [0.0, 0.0], [400.0, 200.0]).unwrap();
    let text = SEABED
        .replacen("x = \"0\"", "x = \"-400\"", 1)
        .replacen("y = \"0\"", "y = \"200 + 2*sin(0.6*t)\"", 1)
        .replacen("x = \"400\"", "x = \"0\"", 1)
        .replacen(
            "y = \"200 + 2*sin(0.6*t)\"\n\n[seabed]",
            "y = \"0\"\n\n[seabed]",
            1,
        );
    let sc = scene(&text);
    let m = bed_equilibrium(&sc.model, 0.0, [-400.0, 200.0], [0.0, 0.0]).unwrap();
    check_solution(&sc.model, 0.0, &m);
    let mirrored: Vec<[f64; 2]> = (0..=n)
        .map(|k| [-s.nodes[n - k][0], s.nodes[n - k][1]])
        .collect();
    let dx = max_diff(&mirrored, &m.nodes) / 500.0;
    let fmax = s.tensions.iter().fold(0.0f64, |a, b| a.max(*b));
    let dt = (0..n)
        .map(|l| (s.tensions[l] - m.tensions[n - 1 - l]).abs())
        .fold(0.0, f64::max)
        / fmax;
    let dr = (0..=n)
        .map(|k| (s.reactions[k] - m.reactions[n - k]).abs())
        .fold(0.0, f64::max)
        / fmax;
    let f = s.pin_forces[n];
    let df = (m.pin_forces[0][0] - f[0]).hypot(m.pin_forces[0][1] + f[1]) / fmax;
    println!(
        "mirror: positions {dx:.1e}, tensions {dt:.1e}, reactions {dr:.1e}, fairlead force {df:.1e}"
    );
    assert!(dx < 1e-9 && dt < 1e-9 && dr < 1e-9 && df < 1e-9);
    let init = initial_state(&sc.model, &sc.initial).expect("the mirrored line starts");
    let c = init.catenary.unwrap();
    check(&sc.model, 0.0, &c.nodes, &c.pin_forces);
    assert!(max_diff(&c.nodes, &m.nodes) < 1e-12 * 500.0);
}

/// The shipped chain - wire - chain line with its bottom chain 40 % longer (14 links,
/// 140 m; the clump at the joint, node 15) and the bed at the anchor's depth (340 m of line
/// for a span of 260 m and a rise of 90 m: taut on a frictionless bed, partly lying).
fn long_segments() -> String {
    SEGMENTS
        .replacen(
            "links = 10\nlength = 100.0",
            "links = 14\nlength = 140.0",
            1,
        )
        .replacen("node = 11", "node = 15", 1)
        .replacen("[left]", "[seabed]\nheight = -100.0\n\n[left]", 1)
}

/// 3a. The chain - wire - chain line with a clump weight, partly on the bed: the checks,
/// part of the bottom chain lying, and the same result (1e-9 of the length, of the force
/// scale) from three different starts (the default ones, a polyline along the bed then
/// straight up to the fairlead, and the chord sagging 30 m, cut at the bed). A start arched
/// above the chord may reach the inverted, compressed equilibrium, which is refused.
#[test]
fn segments_and_clump_on_the_bed() {
    let model = scene(&long_segments()).model;
    let (left, right) = ([0.0, -100.0], [260.0, -10.0]);
    let s = bed_equilibrium(&model, -100.0, left, right).unwrap();
    let (res, len) = check_solution(&model, -100.0, &s);
    let lying: Vec<usize> = (0..s.nodes.len()).filter(|&k| s.on_bed[k]).collect();
    println!(
        "segments: nodes on the bed {lying:?}, clump at y = {:.3}, {} steps, residual {res:.1e} (solver {:.1e}), lengths {len:.1e}",
        s.nodes[14][1], s.iterations, s.residual
    );
    assert!(lying.len() > 3, "part of the line lies on the bed");
    let a = LinkTable::of(&model).length;
    // A polyline: along the bed as far as the lengths allow, then straight to the fairlead.
    let mut poly = vec![left];
    for l in 0..a.len() {
        let p = *poly.last().unwrap();
        let to = [right[0] - p[0], right[1] - p[1]];
        let rest: f64 = a[l..].iter().sum();
        let dist = to[0].hypot(to[1]);
        let q = if rest - a[l] > (right[0] - p[0] - a[l]).hypot(right[1] - p[1]) + 1e-6 {
            [p[0] + a[l], p[1]]
        } else {
            [p[0] + a[l] * to[0] / dist, p[1] + a[l] * to[1] / dist]
        };
        poly.push(q);
    }
    let straight: Vec<[f64; 2]> = (0..=a.len())
        .map(|k| {
            let f = k as f64 / a.len() as f64;
            [
                left[0] + f * (right[0] - left[0]),
                left[1] + f * (right[1] - left[1]) - 30.0 * (std::f64::consts::PI * f).sin(),
            ]
        })
        .collect();
    for (what, guess) in [("polyline", poly), ("sagging chord", straight)] {
        let t = bed_equilibrium_from(&model, -100.0, left, right, Some(&guess)).unwrap();
        check_solution(&model, -100.0, &t);
        let dx = max_diff(&s.nodes, &t.nodes) / 400.0;
        let df = max_diff(&s.pin_forces, &t.pin_forces) / s.force_scale;
        println!(
            "  from the {what}: positions {dx:.1e}, forces {df:.1e}, {} steps",
            t.iterations
        );
        assert!(dx < 1e-9 && df < 1e-9, "{what}: {dx} {df}");
    }
}

/// 3b. The continuous limit: 200 uniform links against the closed-form seabed catenary
/// (H, V at the fairlead, the lying length), by the new solver alone. Bound: the discrete
/// chain's error is O(1/N) (the touchdown is at a node: within one link of the limit); the
/// observed force errors are far below 1/N = 5e-3, bounded at 1e-3.
#[test]
fn many_links_approach_the_closed_form() {
    let exact = seabed_catenary(500.0, 800.0, 400.0, 200.0).unwrap();
    let text = SEABED.replacen("links = 50", "links = 200", 1);
    let model = scene(&text).model;
    let s = bed_equilibrium(&model, 0.0, [0.0, 0.0], [400.0, 200.0]).unwrap();
    check_solution(&model, 0.0, &s);
    let f = s.pin_forces[200];
    let touchdown = (0..=200).rev().find(|&k| s.on_bed[k]).unwrap();
    let lying = s.nodes[touchdown][0];
    let eh = (f[0] - exact.horizontal).abs() / exact.horizontal;
    let ev = (f[1] - exact.vertical).abs() / exact.vertical;
    let el = (lying - exact.lying).abs();
    println!(
        "N = 200: H {eh:.2e}, V {ev:.2e} relative, lying {lying:.3} m vs {:.3} m ({el:.3} m), {} steps",
        exact.lying, s.iterations
    );
    assert!(eh < 1e-3 && ev < 1e-3, "{eh} {ev}");
    assert!(el <= 2.5, "within one link (2.5 m): {el}");
}

/// A lazy arch: 300 m of chain (30 links, 900 N/m submerged) between two anchors on the bed
/// 250 m apart, 100 m deep, with a buoy at the middle node (node 16, zero-based 15) lifting part of it.
const ARCH: &str = r#"
[chain]
links = 30
length = 300.0
weight = 1000.0
displacement = 0.00994580
gravity = 9.81

[[points]]
node = 16
mass = 2000.0
volume = 12.7

[water]
level = 0.0

[seabed]
height = -100.0

[left]
x = "0"
y = "-100"

[right]
x = "250"
y = "-100"

[solver]
tolerance = 1e-9

[output]
duration = 1.0
interval = 0.1
"#;

/// Check 4: Both ends on the bed with a buoy lifting the middle: the checks, both sides lying
/// on the bed, the buoy off it, and the mirror symmetry of the symmetric line (1e-9).
#[test]
fn lazy_arch_between_two_anchors() {
    let model = scene(ARCH).model;
    let s = bed_equilibrium(&model, -100.0, [0.0, -100.0], [250.0, -100.0]).unwrap();
    let (res, len) = check_solution(&model, -100.0, &s);
    let lying: Vec<usize> = (0..=30).filter(|&k| s.on_bed[k]).collect();
    println!(
        "arch: buoy at ({:.3}, {:.3}), on the bed {lying:?}, H {:.1} N, {} steps, residual {res:.1e}, lengths {len:.1e}",
        s.nodes[15][0], s.nodes[15][1], s.pin_forces[0][0], s.iterations
    );
    assert!(s.nodes[15][1] > -100.0 + 10.0, "the buoy lifts the middle");
    assert!(s.on_bed[1] && s.on_bed[29], "both sides lie");
    let mirrored: Vec<[f64; 2]> = (0..=30)
        .map(|k| [250.0 - s.nodes[30 - k][0], s.nodes[30 - k][1]])
        .collect();
    let dx = max_diff(&mirrored, &s.nodes) / 300.0;
    println!("  symmetry {dx:.1e}");
    assert!(dx < 1e-9);
}

/// Check 5: Through the scene parser and `initial_state`: the segments line with its clump and
/// the lazy arch are no longer refused, and their initial nodes pass the checks.
#[test]
fn initial_state_of_segments_and_points_on_the_bed() {
    for (what, text, bed) in [
        ("segments", long_segments(), -100.0),
        ("arch", ARCH.to_string(), -100.0),
    ] {
        let sc = chain_core::scene::parse_scene(&text).unwrap();
        let init = initial_state(&sc.model, &sc.initial).unwrap_or_else(|e| panic!("{what}: {e}"));
        let c = init.catenary.expect("a static start");
        assert_eq!(init.state.nodes, c.nodes);
        let (res, len, _) = check(&sc.model, bed, &c.nodes, &c.pin_forces);
        println!("{what}: initial state residual {res:.1e}, lengths {len:.1e}");
    }
}
