//! The static start against an independent static solution: MoorPy's (`moorpy` 1.3.0 from
//! PyPI, in the virtual environment `tests/peers/setup` makes under `target/peers`), which
//! reads the same MoorDyn files and solves each line as a continuous elastic catenary with
//! seabed contact, the free points by equilibrium. The files give EA = 1e13 N, so MoorPy's
//! lines stretch by less than 1e-7 of their length (here EA is ignored: links are
//! inextensible). Our N links converge to the continuous line as N grows: the checks are
//! that the difference falls at the discrete chain's order and is small at the finest N.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use chain_core::initial::initial_state;
use chain_core::moordyn::{ImportedChain, read_moordyn};
use chain_core::scene::parse_scene;

/// The peers' Python interpreter (the environment is made on first use).
fn python() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        let setup = Path::new(env!("CARGO_MANIFEST_DIR")).join("peers/setup");
        let out = Command::new(&setup)
            .output()
            .unwrap_or_else(|e| panic!("{}: {e}", setup.display()));
        assert!(
            out.status.success(),
            "{} failed (it installs MoorPy from PyPI):\n{}",
            setup.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        PathBuf::from(String::from_utf8_lossy(&out.stdout).trim())
    })
}

/// MoorPy's equilibrium of the MoorDyn file `text`.
fn moorpy(name: &str, text: &str) -> serde_json::Value {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("moorpy");
    std::fs::create_dir_all(&dir).expect("a folder");
    let file = dir.join(name);
    std::fs::write(&file, text).expect("the file");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("peers/moorpy_statics.py");
    let out = Command::new(python())
        .arg(&script)
        .arg(&file)
        .output()
        .expect("MoorPy runs");
    assert!(
        out.status.success(),
        "MoorPy failed on {name}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json = stdout.lines().last().expect("MoorPy's JSON");
    serde_json::from_str(json).expect("JSON")
}

fn vector(v: &serde_json::Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().expect("a number"))
}

/// Our static start of the file's chains: each chain's nodes (3-D) and its force on the
/// coupled point (3-D), from the scene `chain import-moordyn` writes.
fn ours(text: &str) -> Vec<(ImportedChain, Vec<[f64; 3]>, [f64; 3])> {
    let system = read_moordyn(text).expect("the file reads");
    system
        .chains
        .into_iter()
        .map(|chain| {
            let scene = parse_scene(&chain.toml("test")).expect("the scene");
            let init = initial_state(&scene.model, &scene.initial).expect("a static start");
            let cat = init.catenary.expect("the static solution");
            let n = cat.nodes.len() - 1;
            let nodes = cat
                .nodes
                .iter()
                .map(|&q| chain.plane.to_global(q))
                .collect();
            let right = scene.model.coupled == Some(chain_core::model::Side::Right);
            let f = if right {
                let [h, v] = cat.pin_forces[n];
                [-h, -v]
            } else {
                cat.pin_forces[0]
            };
            let force = chain.plane.vector_to_global(f);
            (chain, nodes, force)
        })
        .collect()
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn norm(a: [f64; 3]) -> f64 {
    distance(a, [0.0; 3])
}

/// The shipped seabed line (`scenes/moordyn/mooring_seabed.dat`) with `segments` links and
/// EA = 1e13 N.
fn seabed_line(segments: usize) -> String {
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/moordyn/mooring_seabed.dat"),
    )
    .expect("the shipped file");
    shipped
        .replace("81.54943   1e9 ", "81.54943   1e13")
        .replace("500        50 ", &format!("500        {segments} "))
}

#[test]
fn the_seabed_start_converges_to_moorpys_catenary() {
    let reference = moorpy("seabed.dat", &seabed_line(50));
    let fairlead = vector(&reference["points"][1]["f"]);
    let lying = reference["lines"][0]["LBot"].as_f64().expect("LBot");
    let mut errors = Vec::new();
    for n in [25, 50, 100, 200] {
        let (_, nodes, force) = ours(&seabed_line(n)).remove(0);
        let e = distance(force, fairlead) / norm(fairlead);
        // The lying length: the nodes on the bed, to within a link.
        let on_bed = nodes.iter().filter(|p| p[2] <= -200.0 + 1e-9).count();
        let a = 500.0 / n as f64;
        let ours_lying = (on_bed - 1) as f64 * a;
        eprintln!(
            "N = {n}: fairlead force {e:e} relative from MoorPy's; lying {ours_lying} m against {lying} m"
        );
        assert!(
            (ours_lying - lying).abs() <= a,
            "N = {n}: lying {ours_lying} m, MoorPy {lying} m"
        );
        errors.push(e);
    }
    // The order: the discrete chain is second order in the link length, but where the
    // touchdown falls between two nodes changes with N, so the difference does not fall
    // smoothly (measured N^2 e = 0.80, 0.16, 1.2, 0.86 for N = 25 ... 200). The bound:
    // e <= 2 / N^2 at every N, which a first-order difference (e ~ 1/N) would break by
    // N = 100.
    for (n, e) in [25.0, 50.0, 100.0, 200.0].iter().zip(&errors) {
        assert!(*e <= 2.0 / (n * n), "N = {n}: {e:e} (all: {errors:?})");
    }
}

/// A chain - wire - chain line in water 300 m deep, hanging clear of the bed, with a 5 t
/// clump at the chain-wire joint and a massless joint between wire and chain, `k` times
/// (10, 10, 5) links; EA = 1e13 N.
fn hanging_line(k: usize) -> String {
    format!(
        "\
---------------------- LINE TYPES -------------------------------------------
TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx
(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)
chain 0.12 142.7 1e13 -1 0 2.4 1.0 0.4 0
wire 0.08 20.39 1e13 -1 0 1.2 1.0 0.008 0
---------------------- POINTS -----------------------------------------------
ID Attachment X Y Z Mass Volume CdA Ca
(#) (word/ID) (m) (m) (m) (kg) (m^3) (m^2) (-)
1 Fixed -275 0 -100 0 0 0 0
2 Coupled 0 0 -10 0 0 0 0
3 Free -170 0 -90 5000 0.64 0 0
4 Free -30 0 -30 0 0 0 0
---------------------- LINES ------------------------------------------------
ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs
(#) (name) (ID) (ID) (m) (-) (-)
1 chain 1 3 100 {} -
2 wire 3 4 150 {} -
3 chain 4 2 50 {} -
---------------------- OPTIONS ----------------------------------------------
300 WtrDpth
1025 rho
9.81 g
-----------------------------------------------------------------------------
",
        10 * k,
        10 * k,
        5 * k
    )
}

#[test]
fn a_hanging_line_with_a_clump_converges_to_moorpys() {
    let reference = moorpy("hanging.dat", &hanging_line(1));
    let fairlead = vector(&reference["points"][1]["f"]);
    let clump = vector(&reference["points"][2]["r"]);
    let mut errors = Vec::new();
    for k in [1, 2, 4, 8] {
        let (chain, nodes, force) = ours(&hanging_line(k)).remove(0);
        let e = distance(force, fairlead) / norm(fairlead);
        // The clump is at the first joint: the node after line 1's links.
        let at = nodes[chain.parts[1].first_node];
        let d = distance(at, clump);
        eprintln!(
            "{} links: fairlead force {e:e} relative from MoorPy's, clump {d:e} m from MoorPy's",
            25 * k
        );
        errors.push((e, d));
    }
    // Second order in the link length: each doubling of the links divides both differences
    // by about 4; the bound asks for more than 3.
    for w in errors.windows(2) {
        assert!(
            w[0].0 / w[1].0 > 3.0 && w[0].1 / w[1].1 > 3.0,
            "differences {errors:?}"
        );
    }
    assert!(errors[3].0 < 1e-4, "{errors:?}");
}

/// A chain - wire line partly on the bed in water 100 m deep: 200 m of chain from the
/// anchor, a 2 t clump at the joint, 150 m of wire to the fairlead, `k` times (20, 15)
/// links. At rest the chain and the clump lie on the bed and so does part of the wire.
fn line_on_the_bed(k: usize) -> String {
    format!(
        "\
---------------------- LINE TYPES -------------------------------------------
TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx
(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)
chain 0.12 142.7 1e13 -1 0 2.4 1.0 0.4 0
wire 0.08 20.39 1e13 -1 0 1.2 1.0 0.008 0
---------------------- POINTS -----------------------------------------------
ID Attachment X Y Z Mass Volume CdA Ca
(#) (word/ID) (m) (m) (m) (kg) (m^3) (m^2) (-)
1 Fixed -300 0 -100 0 0 0 0
2 Coupled 0 0 -10 0 0 0 0
3 Free -120 0 -90 2000 0.3 0 0
---------------------- LINES ------------------------------------------------
ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs
(#) (name) (ID) (ID) (m) (-) (-)
1 chain 1 3 200 {} -
2 wire 3 2 150 {} -
---------------------- OPTIONS ----------------------------------------------
100 WtrDpth
1025 rho
9.81 g
-----------------------------------------------------------------------------
",
        20 * k,
        15 * k
    )
}

#[test]
fn segments_and_a_clump_on_the_bed_converge_to_moorpys() {
    let reference = moorpy("on_the_bed.dat", &line_on_the_bed(1));
    let fairlead = vector(&reference["points"][1]["f"]);
    let clump = vector(&reference["points"][2]["r"]);
    let wire_lying = reference["lines"][1]["LBot"].as_f64().expect("LBot");
    let mut errors = Vec::new();
    for k in [1, 2, 4, 8] {
        let (chain, nodes, force) = ours(&line_on_the_bed(k)).remove(0);
        let e = distance(force, fairlead) / norm(fairlead);
        let joint = chain.parts[1].first_node;
        let d = distance(nodes[joint], clump);
        // Every node of the chain and the clump on the bed; the wire's lying length to
        // within a link.
        assert!(nodes[..=joint].iter().all(|p| (p[2] + 100.0).abs() < 1e-9));
        let a = 10.0 / k as f64;
        let lying = nodes[joint..]
            .iter()
            .filter(|p| p[2] <= -100.0 + 1e-9)
            .count()
            - 1;
        let lying = lying as f64 * a;
        eprintln!(
            "{} links: fairlead force {e:e} relative from MoorPy's, clump {d:e} m; wire lying {lying} m against {wire_lying} m",
            35 * k
        );
        assert!(
            (lying - wire_lying).abs() <= a,
            "wire lying {lying} m, MoorPy {wire_lying} m"
        );
        errors.push(e);
    }
    // Second order in the link length, as on the uniform line, with the touchdown's place
    // between nodes changing with N: e <= 2 / N^2 at every N (N = 35 k).
    for (k, e) in [1.0, 2.0, 4.0, 8.0].iter().zip(&errors) {
        let n = 35.0 * k;
        assert!(*e <= 2.0 / (n * n), "{n} links: {e:e} (all: {errors:?})");
    }
}
