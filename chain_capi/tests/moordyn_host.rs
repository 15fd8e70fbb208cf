//! A C host runs a MoorDyn v2 input file through the C ABI (`tests/c/moordyn_host.c`), and
//! its forces are checked against `chain run` of the scenes `chain import-moordyn` writes
//! for the same file, each given the host's motion.
//!
//! The file (below): one vessel point (coupled, at (0, 0, -10) m) moored by two chains of
//! lines in water 120 m deep, with drag and added mass. One is chain - wire - chain
//! (lines 1, 2, 3: 100 m of chain, 150 m of wire, 50 m of chain) from an anchor at
//! (-275, 0, -100) m, with a 5 t clump at the chain-wire joint (a free point with mass and
//! volume) and a massless joint between wire and chain; the other (line 4, written from
//! the vessel to its anchor, so its scene's coupled end is its left) runs to an anchor at
//! (150, 150, -100) m, in a vertical plane at 45 degrees to the first. The host heaves the
//! vessel point by 2 sin(0.6 t) m, 200 steps of 0.05 s, with accelerations (the quintic
//! path); `chain run` follows the same motion as an expression.

mod common;

use std::path::Path;

use chain_core::moordyn::read_moordyn;
use chain_core::scene::{ExprText, SceneFile};

const FILE: &str = "\
--------------------- MoorDyn Input File ------------------------------------
Two mooring lines to one vessel point: chain-wire-chain with a clump, and a plain chain
---------------------- LINE TYPES -------------------------------------------
TypeName   Diam    Mass/m     EA     BA/-zeta    EI    Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)    (N-s/-)   (N-m^2) (-)    (-)    (-)     (-)
chain      0.12    142.7      1e9    -1          0     2.4    1.0    0.4     0.5
wire       0.08    20.39      5e8    -1          0     1.2    1.0    0.008   0
---------------------- POINTS -----------------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)   (word/ID)  (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1     Fixed      -275    0     -100   0      0       0      0
2     Vessel     0       0     -10    0      0       0      0
3     Free       -160    0     -90    5000   0.64    0      0
4     Connect    -110    0     -50    0      0       0      0
5     Anchor     150     150   -100   0      0       0      0
---------------------- LINES ------------------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (ID)     (ID)      (m)       (-)      (-)
1     chain       1        3        100        10       -
2     wire        3        4        150        10       -
3     chain       4        2        50         5        p
4     chain       2        5        240        12       -
---------------------- OPTIONS ----------------------------------------------
0.001    dtM          # the time step: ignored here
3e6      kBot
3e5      cBot
120      WtrDpth
1025     rho
9.81     g
1e-9     tolerance
---------------------- OUTPUTS ----------------------------------------------
FairTen1
END
------------------------- need this line ------------------------------------
";

/// The host's steps and their number, and the vessel point's start (m).
const DT: f64 = 0.05;
const STEPS: usize = 200;
const VESSEL: [f64; 3] = [0.0, 0.0, -10.0];

/// `chain run` of an imported scene with its coupled end heaving; the end's pin force at
/// every row (the forces.csv columns of node 1 or N + 1).
fn run_scene(path: &Path, out: &Path, left_coupled: bool) -> Vec<(f64, [f64; 2])> {
    let text = std::fs::read_to_string(path).expect("the imported scene");
    let mut file: SceneFile = toml::from_str(&text).expect("an imported scene is a scene");
    let end = if left_coupled {
        &mut file.left
    } else {
        &mut file.right
    };
    assert_eq!(end.coupled, Some(true));
    assert_eq!(end.y, Some(ExprText::Number(VESSEL[2])));
    end.y = Some(ExprText::Text(format!("{} + 2*sin(0.6*t)", VESSEL[2])));
    file.output.interval = DT;
    file.output.duration = DT * STEPS as f64;
    std::fs::create_dir_all(out).expect("a folder for the run");
    let scene = out.join("heave.toml");
    std::fs::write(&scene, toml::to_string(&file).expect("TOML")).expect("written");
    let outcome = chain_cli::run(&chain_cli::RunArgs {
        scene,
        out: out.to_path_buf(),
        duration: None,
        progress: false,
        engine: chain_cli::Engine::Auto,
        report: false,
    })
    .expect("the scene runs");
    assert!(outcome.completed, "{:?}", outcome.error);
    let csv = std::fs::read_to_string(out.join("forces.csv")).expect("forces.csv");
    csv.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|w| w.parse().expect("a number")).collect();
            let k = if left_coupled { 1 } else { v.len() - 2 };
            (v[0], [v[k], v[k + 1]])
        })
        .collect()
}

#[test]
fn a_c_host_runs_a_moordyn_file_as_chain_run_runs_its_scenes() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("moordyn_host");
    std::fs::create_dir_all(&out).expect("a folder");
    let file = out.join("two_lines.dat");
    std::fs::write(&file, FILE).expect("the MoorDyn file");
    let host = common::build_host("moordyn_host", &out);
    let ran = common::host_command(&host)
        .arg(&file)
        .args(VESSEL.map(|v| v.to_string()))
        .output()
        .expect("the host runs");
    let stdout = String::from_utf8_lossy(&ran.stdout);
    let stderr = String::from_utf8_lossy(&ran.stderr);
    assert!(ran.status.success(), "the host failed:\n{stderr}\n{stdout}");
    // The file's ignored settings are named once, on stderr.
    assert!(stderr.contains("dtm, kbot, cbot"), "{stderr}");
    assert!(stderr.contains("CaAx = 0.5 ignored"), "{stderr}");
    let steps = common::rows(&stdout, "step ");
    let again = common::rows(&stdout, "again ");
    assert_eq!(steps.len(), STEPS);
    // Saved after step 100 and restored at the end: the same forces, to the last bit.
    assert_eq!(&steps[100..], &again[..]);

    // Line 1's end A is the first anchor.
    let node: Vec<f64> = stdout
        .lines()
        .find_map(|l| l.strip_prefix("node 1 0 "))
        .expect("line 1's node 0")
        .split_whitespace()
        .map(|w| w.parse().expect("a number"))
        .collect();
    for (c, want) in node.iter().zip([-275.0, 0.0, -100.0]) {
        assert!((c - want).abs() < 1e-9, "line 1's node 0 at {node:?}");
    }

    // The same file imported, each scene run with the heave as an expression.
    let imported = chain_cli::import_moordyn(&file, &out.join("scenes")).expect("imported");
    let names: Vec<String> = imported
        .scenes
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["line1.toml", "line4.toml"]);
    let system = read_moordyn(FILE).expect("the file reads");
    let mut total = vec![[0.0; 3]; STEPS + 1];
    for (chain, scene) in system.chains.iter().zip(&imported.scenes) {
        let left = chain.end_kinds[0] == chain_core::moordyn::PointKind::Coupled;
        let dir = out.join(scene.file_stem().unwrap());
        let forces = run_scene(scene, &dir, left);
        assert_eq!(forces.len(), STEPS + 1);
        for (k, (t, f)) in forces.iter().enumerate() {
            assert!((t - DT * k as f64).abs() < 1e-12);
            // The line's force on the coupled point: -(H, V) at a right end, (H, V) at a left.
            let s = if left { 1.0 } else { -1.0 };
            let g = chain.plane.vector_to_global([s * f[0], s * f[1]]);
            for i in 0..3 {
                total[k][i] += g[i];
            }
        }
    }
    let scale = total
        .iter()
        .map(|f| f.iter().map(|c| c * c).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for (k, row) in steps.iter().enumerate() {
        assert!((row[0] - DT * (k + 1) as f64).abs() < 1e-12);
        let want = total[k + 1];
        for i in 0..3 {
            worst = worst.max((row[1 + i] - want[i]).abs() / scale);
        }
    }
    // The bound: 1e-6 of the largest force, the agreement asked of a MoorDyn host. Both
    // sides solve the same scenes at tolerance 1e-9; they differ by where the subintervals
    // end (at the host's steps or freely) and by the quintic path's error against the
    // sine (about 1e-12 m over 0.05 s).
    eprintln!("largest difference {worst:e} of the largest force {scale} N");
    assert!(
        worst < 1e-6,
        "the host is {worst:e} of the force scale from chain run"
    );
}
