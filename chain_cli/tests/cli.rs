//! The `chain` binary end to end: outputs, exit codes, errors, failed runs.

use std::path::{Path, PathBuf};

mod common;
use common::{chain, repo, scratch};

fn read_csv(path: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn example1_writes_every_output() {
    let out = scratch("example1");
    let status = chain()
        .arg("run")
        .arg(repo().join("scenes/example1.toml"))
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let (h, nodes) = read_csv(&out.join("nodes.csv"));
    let expected: Vec<String> = std::iter::once("t".to_string())
        .chain((1..=11).flat_map(|k| [format!("x{k}"), format!("y{k}")]))
        .collect();
    assert_eq!(h, expected.join(","));
    let (h, forces) = read_csv(&out.join("forces.csv"));
    let expected: Vec<String> = std::iter::once("t".to_string())
        .chain((1..=11).flat_map(|k| [format!("H{k}"), format!("V{k}")]))
        .collect();
    assert_eq!(h, expected.join(","));
    assert_eq!(nodes.len(), 101);
    assert_eq!(forces.len(), 101);
    for (i, (n, f)) in nodes.iter().zip(&forces).enumerate() {
        assert_eq!(n.len(), 23);
        assert_eq!(f.len(), 23);
        assert_eq!(
            n[0],
            i as f64 * 0.1,
            "output times are exact multiples of the interval"
        );
        assert_eq!(f[0], n[0]);
    }
    // The right support's force jumps at t = 0+ to about (448.63, 1003.48) N (docs/physics.md).
    assert!((forces[0][21] - 448.63).abs() < 0.01 && (forces[0][22] - 1003.48).abs() < 0.01);
    let s = summary(&out);
    assert_eq!(s["status"], "completed");
    assert_eq!(s["completed"], true);
    // Tolerance-driven steps (the seed's fixed T is scenes/example1_seed.toml, below).
    assert_eq!(s["solver"]["stepping"], "tolerance");
    assert_eq!(s["subintervals"], s["steps"]["accepted"]);
    assert_eq!(s["output_rows"], 101);
    assert_eq!(s["model"]["links"], 10);
    assert_eq!(s["solver"]["terms"], 5);
    assert!(s["max_link_length_error_m"].as_f64().unwrap() < 1e-10);
    assert!(s["solve_wall_time_s"].as_f64().unwrap() > 0.0);
    assert_eq!(s["warnings"].as_array().unwrap().len(), 0);
    for plot in [
        "initial_shape.svg",
        "right_end_trajectory.svg",
        "snapshots.svg",
        "end_forces.svg",
        "node_displacement.svg",
    ] {
        let text = std::fs::read_to_string(out.join(plot)).unwrap();
        assert!(
            text.starts_with("<svg") && text.contains("polyline"),
            "{plot}"
        );
    }
}

/// The seed's own settings (fixed T = 0.0125 s, M = 5: 800 subintervals) and the shipped
/// tolerance-driven example 1 draw the same curves: their end forces agree to 1e-8 of the
/// largest force (the seed's settings are within 1e-10 of the reference integrator in the
/// tests' cross-check, the tolerance run within a few 1e-10).
#[test]
fn seed_settings_agree_with_the_shipped_example() {
    let dir = scratch("seed_settings");
    let mut forces = Vec::new();
    for name in ["example1_seed", "example1"] {
        let out = dir.join(name);
        let status = chain()
            .arg("run")
            .arg(repo().join(format!("scenes/{name}.toml")))
            .arg("--out")
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success());
        let s = summary(&out);
        if name == "example1_seed" {
            assert_eq!(s["solver"]["stepping"], "fixed");
            assert_eq!(s["subintervals"], 800);
        }
        forces.push(read_csv(&out.join("forces.csv")).1);
    }
    let scale = forces[1]
        .iter()
        .flat_map(|r| [r[1], r[2], r[21], r[22]])
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in forces[0].iter().zip(&forces[1]) {
        assert_eq!(a[0], b[0]);
        for c in [1, 2, 21, 22] {
            assert!(
                (a[c] - b[c]).abs() < 1e-8 * scale,
                "t = {}: column {c}: {} vs {}",
                a[0],
                a[c],
                b[c]
            );
        }
    }
}

/// The CSV numbers are the solver's f64 values exactly (shortest round-trip formatting).
#[test]
fn csv_values_round_trip() {
    let out = scratch("round_trip");
    let scene = repo().join("scenes/example2.toml");
    let status = chain()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .arg("--duration")
        .arg("0.5")
        .status()
        .unwrap();
    assert!(status.success());
    let (_, forces) = read_csv(&out.join("forces.csv"));
    assert_eq!(forces.len(), 51);
    // The same run in-process.
    let s = chain_cli::load_scene(&scene).unwrap();
    let init = chain_core::initial::initial_state(&s.model, &s.initial).unwrap();
    let kernel = chain_core::kernel::GenericKernel::new(10, 5);
    let mut stepper =
        chain_core::stepper::Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    struct Keep(Vec<Vec<[f64; 2]>>);
    impl chain_core::run::Observer for Keep {
        fn row(&mut self, row: &chain_core::run::Row) -> Result<(), String> {
            self.0.push(row.forces.to_vec());
            Ok(())
        }
    }
    let mut keep = Keep(Vec::new());
    chain_core::run::run(
        &s.model,
        &mut stepper,
        chain_core::run::RunOptions {
            duration: 0.5,
            interval: 0.01,
        },
        &mut keep,
    );
    for (file_row, mem_row) in forces.iter().zip(&keep.0) {
        for k in 0..11 {
            assert_eq!(file_row[1 + 2 * k].to_bits(), mem_row[k][0].to_bits());
            assert_eq!(file_row[2 + 2 * k].to_bits(), mem_row[k][1].to_bits());
        }
    }
    // Example 2's compression is reported as warnings with times.
    let s = summary(&out);
    let warnings = s["warnings"].as_array().unwrap();
    assert!(
        !warnings.is_empty()
            && warnings[0]
                .as_str()
                .unwrap()
                .starts_with("compression: 9 links")
    );
    assert_eq!(s["compression"][0]["first_t"], 0.0);
}

fn write_scene(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The seed's settings (fixed T): the variants below replace its `step = 0.0125`.
const EXAMPLE1: &str = include_str!("../../scenes/example1_seed.toml");

#[test]
fn bad_scene_is_one_line_and_exit_2() {
    let dir = scratch("bad_scene");
    let scene = write_scene(&dir, &EXAMPLE1.replace("links = 10", "links = 1"));
    let out = chain()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("scene.toml: chain.links: must be at least 2"),
        "{err}"
    );
    assert!(
        !dir.join("out").exists(),
        "nothing is written for an invalid scene"
    );

    let missing = chain()
        .arg("run")
        .arg(dir.join("nope.toml"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(
        String::from_utf8(missing.stderr)
            .unwrap()
            .contains("cannot read the scene")
    );

    let scene = write_scene(&dir, EXAMPLE1);
    let bad_duration = chain()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--duration")
        .arg("-3")
        .output()
        .unwrap();
    assert_eq!(bad_duration.status.code(), Some(2));
    assert!(
        String::from_utf8(bad_duration.stderr)
            .unwrap()
            .contains("--duration: must be a positive")
    );
}

/// Example 1's scene `base` with the right end moving away, x = 35 + 10 t, y = 23, until
/// the ends are 47 m apart at t* = (sqrt(47^2 - 23^2) - 35) / 10 = 0.598780...: runs it
/// in `scratch(name)/out`, checks that it fails (exit 1, summary `failed`) and returns
/// stderr, the summary, the time it failed at, t* and the output directory.
fn pull_ends_apart(name: &str, base: &str) -> (String, serde_json::Value, f64, f64, PathBuf) {
    let dir = scratch(name);
    let text = base
        .replace("\"30 + 5*cos(0.5*t)\"", "\"35 + 10*t\"")
        .replace("\"20 + 3*cos(1.25*t)\"", "23");
    let scene = write_scene(&dir, &text);
    let out = chain()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    let s = summary(&dir.join("out"));
    assert_eq!(s["status"], "failed");
    let failed_at = s["failed_at_s"].as_f64().unwrap();
    assert!(err.contains(&format!("t = {failed_at} s")), "{err}");
    let (_, rows) = read_csv(&dir.join("out/nodes.csv"));
    assert_eq!(rows.len(), 6, "rows at t = 0..0.5 are kept");
    let t_star = ((47.0f64 * 47.0 - 23.0 * 23.0).sqrt() - 35.0) / 10.0;
    (err, s, failed_at, t_star, dir.join("out"))
}

/// With the seed's fixed steps the ends pass beyond reach inside a subinterval: the run
/// stops at t* (to 1e-9 s) with an error naming the time, keeps the rows before it and its
/// plots, and marks the summary as failed.
#[test]
fn ends_beyond_reach_stop_the_run_and_keep_rows() {
    let (err, _, failed_at, t_star, out) = pull_ends_apart("beyond_reach", EXAMPLE1);
    assert!(err.contains("farther apart than the chain length"), "{err}");
    assert!(
        (failed_at - t_star).abs() < 1e-9,
        "failed at {failed_at}, expected {t_star}"
    );
    assert!(out.join("end_forces.svg").exists());
}

/// The same motion with tolerance-driven steps (the shipped example 1's solver): as the
/// chain is pulled taut the steps the tolerance allows shrink without bound (tension and
/// accelerations grow without bound there); the run stops, within a bounded number of
/// subintervals, with an error that names the time (t* to 1e-6 s) and the taut chain,
/// and keeps the rows before it.
#[test]
fn ends_pulled_taut_stop_a_tolerance_driven_run() {
    let shipped = std::fs::read_to_string(repo().join("scenes/example1.toml")).unwrap();
    assert!(shipped.contains("tolerance = 1e-10"));
    let (err, s, failed_at, t_star, _) = pull_ends_apart("pulled_taut", &shipped);
    assert!(err.contains("pulled taut"), "{err}");
    assert!(
        (failed_at - t_star).abs() < 1e-6,
        "failed at {failed_at}, expected {t_star}"
    );
    // Measured 7275 before the step fell below 1e-13 s: a bound, not a hang.
    assert!(s["steps"]["accepted"].as_u64().unwrap() < 100_000);
}

/// A straight, folded explicit shape (all links collinear) makes the matrix singular at
/// t = 0: the run reports it with the time.
#[test]
fn singular_system_is_reported() {
    let dir = scratch("singular");
    let text = "[chain]\nlinks = 3\nlength = 3.0\nweight = 10\n[left]\nx = 0\ny = 0\n[right]\nx = 1\ny = 0\n[initial]\nx = [0, 1, 2, 1]\ny = [0, 0, 0, 0]\n[solver]\nterms = 3\nstep = 0.01\n[output]\nduration = 1\ninterval = 0.1\n";
    let scene = write_scene(&dir, text);
    let out = chain()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("at t = 0 s") && err.contains("singular"),
        "{err}"
    );
    assert_eq!(summary(&dir.join("out"))["status"], "failed");
}

/// Both engines on example 1: the generated kernel repeats the generic arithmetic, so the
/// files agree to 1e-12 relative (in fact to the last bit); summary.json names the engine;
/// forcing a generated kernel where none matches is a clear error.
#[test]
fn engines_agree_and_are_named() {
    let dir = scratch("engines");
    let scene = repo().join("scenes/example1.toml");
    let mut forces = Vec::new();
    for engine in ["generic", "generated"] {
        let out = dir.join(engine);
        let status = chain()
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .arg("--engine")
            .arg(engine)
            .status()
            .unwrap();
        assert!(status.success());
        let name = summary(&out)["solver"]["engine"]
            .as_str()
            .unwrap()
            .to_string();
        assert!(name.starts_with(engine), "{name}");
        forces.push(read_csv(&out.join("forces.csv")).1);
    }
    let scale = forces[0]
        .iter()
        .flat_map(|r| r[1..].iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in forces[0].iter().zip(&forces[1]) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-12 * scale, "{x} vs {y}");
        }
    }
    let auto = dir.join("auto");
    assert!(
        chain()
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&auto)
            .status()
            .unwrap()
            .success()
    );
    assert!(
        summary(&auto)["solver"]["engine"]
            .as_str()
            .unwrap()
            .starts_with("generated")
    );

    let odd = write_scene(&dir, &EXAMPLE1.replace("terms = 5", "terms = 7"));
    let out = chain()
        .arg("run")
        .arg(&odd)
        .arg("--out")
        .arg(dir.join("odd"))
        .arg("--engine")
        .arg("generated")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("no generated kernel for N = 10, M = 7")
            && err.contains("cargo xtask gen --links 10 --terms 7"),
        "{err}"
    );
}

/// `solver.tolerance`: T chosen per subinterval, reported in summary.json; the generated
/// and generic engines take the same steps (their series agree bit for bit) and write the
/// same numbers.
#[test]
fn tolerance_driven_run_reports_its_steps() {
    let dir = scratch("tolerance");
    let text = EXAMPLE1
        .replace("step = 0.0125", "tolerance = 1e-9\nmax_step = 0.05")
        .replace("duration = 10.0", "duration = 5.0");
    let scene = write_scene(&dir, &text);
    let mut forces = Vec::new();
    for engine in ["generic", "generated"] {
        let out = dir.join(engine);
        let status = chain()
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .arg("--engine")
            .arg(engine)
            .status()
            .unwrap();
        assert!(status.success());
        let s = summary(&out);
        assert_eq!(s["solver"]["stepping"], "tolerance");
        assert_eq!(s["solver"]["tolerance"], 1e-9);
        assert_eq!(s["solver"]["max_step_s"], 0.05);
        assert!(s["solver"]["step_s"].is_null());
        let steps = &s["steps"];
        assert_eq!(steps["terms"], 5);
        assert_eq!(steps["accepted"], s["subintervals"]);
        assert!(steps["rejected"].as_u64().is_some());
        let (lo, hi) = (
            steps["min_step_s"].as_f64().unwrap(),
            steps["max_step_s"].as_f64().unwrap(),
        );
        assert!(0.0 < lo && lo <= hi && hi <= 0.05, "{steps}");
        // At least duration / max_step subintervals (about 400 measured at M = 5).
        let n = steps["accepted"].as_u64().unwrap();
        assert!((100..2000).contains(&n), "{n} subintervals");
        forces.push(read_csv(&out.join("forces.csv")).1);
    }
    assert_eq!(forces[0], forces[1]);
    // A fixed step reports its stepping too, and the step counts.
    let out = dir.join("fixed");
    assert!(
        chain()
            .args(["run", "--out"])
            .arg(&out)
            .arg(repo().join("scenes/example2.toml"))
            .status()
            .unwrap()
            .success()
    );
    let s = summary(&out);
    assert_eq!(s["solver"]["stepping"], "fixed");
    assert_eq!(s["steps"]["accepted"], 400);
    assert_eq!(s["steps"]["rejected"], 0);
    assert_eq!(s["steps"]["min_step_s"], 0.005);
}

/// Two runs of the same scene write byte-identical CSV files and plots (summary.json
/// differs only in its wall times), with fixed and with tolerance-driven steps; and the
/// values at a time do not depend on the output interval (dense output of the same
/// subintervals: equal to 1e-14 relative, observed equal).
#[test]
fn runs_are_reproducible_and_independent_of_the_interval() {
    let dir = scratch("reproducible");
    let tolerance = EXAMPLE1.replace("step = 0.0125", "tolerance = 1e-9");
    for (name, text) in [("fixed", EXAMPLE1.to_string()), ("tolerance", tolerance)] {
        let scene = write_scene(&dir, &text.replace("duration = 10.0", "duration = 4.0"));
        let mut outs = Vec::new();
        for run in ["a", "b"] {
            let out = dir.join(format!("{name}_{run}"));
            assert!(
                chain()
                    .arg("run")
                    .arg(&scene)
                    .arg("--out")
                    .arg(&out)
                    .status()
                    .unwrap()
                    .success()
            );
            outs.push(out);
        }
        for file in [
            "nodes.csv",
            "forces.csv",
            "initial_shape.svg",
            "right_end_trajectory.svg",
            "snapshots.svg",
            "end_forces.svg",
            "node_displacement.svg",
        ] {
            let a = std::fs::read(outs[0].join(file)).unwrap();
            let b = std::fs::read(outs[1].join(file)).unwrap();
            assert!(a == b, "{name}: {file} differs between two runs");
        }
        // Rows every 0.1 s against rows every 0.025 s: the common times agree.
        let fine = write_scene(
            &dir,
            &text
                .replace("duration = 10.0", "duration = 4.0")
                .replace("interval = 0.1", "interval = 0.025"),
        );
        let out = dir.join(format!("{name}_fine"));
        assert!(
            chain()
                .arg("run")
                .arg(&fine)
                .arg("--out")
                .arg(&out)
                .status()
                .unwrap()
                .success()
        );
        for file in ["nodes.csv", "forces.csv"] {
            let (_, coarse) = read_csv(&outs[0].join(file));
            let (_, fine) = read_csv(&out.join(file));
            assert_eq!(coarse.len(), 41);
            for (i, row) in coarse.iter().enumerate() {
                let other = &fine[4 * i];
                assert!(
                    (row[0] - other[0]).abs() < 1e-12,
                    "{} vs {}",
                    row[0],
                    other[0]
                );
                for (p, q) in row[1..].iter().zip(&other[1..]) {
                    assert!(
                        (p - q).abs() <= 1e-14 * p.abs().max(1.0),
                        "{name} {file} t = {}: {p} vs {q}",
                        row[0]
                    );
                }
            }
        }
    }
}

/// The shipped scenes with effects run from the CLI: every output file, the effects named
/// in summary.json, the free end's pin force zero (no body there); with `--engine
/// generated`, the shipped kernel for `hanging_current` writes the same files to the last
/// bit, and `mooring_segments` (no kernel shipped for it) is refused with a message naming
/// the effects and the command that generates one.
#[test]
fn scenes_with_effects_run_from_the_cli() {
    for (name, effects, free) in [
        (
            "hanging_current",
            vec!["free_end", "buoyancy", "drag", "current"],
            true,
        ),
        (
            "mooring_segments",
            vec!["segments", "points", "buoyancy", "added_mass", "drag"],
            false,
        ),
    ] {
        let out = scratch(&format!("effects_{name}"));
        let scene = repo().join(format!("scenes/{name}.toml"));
        let status = chain()
            .args([
                "run",
                scene.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--duration", "5"])
            .status()
            .unwrap();
        assert!(status.success(), "{name}");
        for f in [
            "nodes.csv",
            "forces.csv",
            "summary.json",
            "initial_shape.svg",
            "snapshots.svg",
            "end_forces.svg",
        ] {
            assert!(out.join(f).exists(), "{name}: {f}");
        }
        let s = summary(&out);
        assert_eq!(s["status"], "completed", "{name}");
        let listed: Vec<&str> = s["model"]["effects"]["others"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(listed, effects, "{name}");
        let (header, rows) = read_csv(&out.join("forces.csv"));
        assert!(header.starts_with("t,H1,V1"), "{name}");
        if free {
            // Node N+1 is free and carries no body: its pin force is zero at every row.
            for r in &rows {
                let n = r.len();
                assert!(
                    r[n - 2].abs() < 1e-9 && r[n - 1].abs() < 1e-9,
                    "{name}: {r:?}"
                );
            }
        }
        let out_g = scratch(&format!("effects_{name}_generated"));
        let generated = chain()
            .args([
                "run",
                scene.to_str().unwrap(),
                "--out",
                out_g.to_str().unwrap(),
            ])
            .args(["--duration", "5", "--engine", "generated"])
            .output()
            .unwrap();
        if free {
            assert!(generated.status.success(), "{name}");
            let engine = summary(&out_g)["solver"]["engine"].clone();
            assert!(
                engine.as_str().unwrap().starts_with("generated n10_m13"),
                "{engine}"
            );
            for f in ["nodes.csv", "forces.csv"] {
                assert_eq!(
                    std::fs::read(out.join(f)).unwrap(),
                    std::fs::read(out_g.join(f)).unwrap(),
                    "{name}: {f}"
                );
            }
        } else {
            assert_eq!(generated.status.code(), Some(2), "{name}");
            let err = String::from_utf8_lossy(&generated.stderr);
            assert!(
                err.contains("no generated kernel for N = 25, M = 11 and the effects")
                    && err.contains("cargo xtask gen --links 25 --terms 11 --effects"),
                "{name}: {err}"
            );
        }
    }
}

/// Scenes with a seabed and with slack links write the touchdown, reaction, tension, slack
/// and event files, with their headers, and list every event in summary.json; the seabed
/// scene runs on its generated kernel with the hand-written kernel's numbers, a scene with
/// slack links cannot (its snaps are the effects kernel's).
#[test]
fn seabed_and_slack_scenes_write_their_files() {
    for (name, files, headers) in [
        (
            "mooring_seabed",
            vec!["seabed.csv", "reactions.csv", "events.csv"],
            vec![
                "t,touchdown_node,touchdown_x,touchdown_y,lying_length,resting_nodes",
                "t,R1,R2,",
                "t,kind,index,impulse,energy_loss,end_work",
            ],
        ),
        (
            "example2_slack",
            vec!["tensions.csv", "slack.csv", "events.csv"],
            vec![
                "t,T1,T2,",
                "t,slack_links,s1,s2,",
                "t,kind,index,impulse,energy_loss,end_work",
            ],
        ),
    ] {
        let out = scratch(&format!("unilateral_{name}"));
        let scene = repo().join(format!("scenes/{name}.toml"));
        let status = chain()
            .args([
                "run",
                scene.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--duration", "12"])
            .status()
            .unwrap();
        assert!(status.success(), "{name}");
        let s = summary(&out);
        assert_eq!(s["status"], "completed", "{name}");
        let ev = &s["contact_events"];
        let listed = ev["events"].as_array().unwrap();
        assert!(!listed.is_empty(), "{name}: events");
        for (f, h) in files.iter().zip(&headers) {
            let text = std::fs::read_to_string(out.join(f)).unwrap();
            let header = text.lines().next().unwrap();
            assert!(header.starts_with(h), "{name}: {f} header {header}");
            if *f == "events.csv" {
                // One line per event in summary.json, the same times to the last bit.
                let times: Vec<f64> = text
                    .lines()
                    .skip(1)
                    .map(|l| l.split(',').next().unwrap().parse().unwrap())
                    .collect();
                assert_eq!(times.len(), listed.len(), "{name}");
                for (t, e) in times.iter().zip(listed) {
                    assert_eq!(*t, e["t"].as_f64().unwrap(), "{name}");
                }
            }
        }
        if name == "mooring_seabed" {
            let (_, rows) = read_csv(&out.join("seabed.csv"));
            // The anchor's run of lying nodes: about 200 m lie on the bed.
            for r in &rows {
                assert!((150.0..250.0).contains(&r[4]), "lying length {}", r[4]);
            }
            let (_, reactions) = read_csv(&out.join("reactions.csv"));
            for r in &reactions {
                assert!(
                    r[1..].iter().all(|&v| v >= -1e-6),
                    "a bed that pulls: {r:?}"
                );
            }
            assert!(ev["landings"].as_u64().unwrap() > 0);
            // The run took the shipped seabed kernel; the hand-written one writes the same
            // files to the last bit.
            assert_eq!(
                s["solver"]["engine"],
                "generated n50_m12_weight_segments_seabed"
            );
            let generic = scratch("unilateral_mooring_seabed_generic");
            let status = chain()
                .args(["run", scene.to_str().unwrap(), "--out"])
                .arg(&generic)
                .args(["--duration", "12", "--engine", "generic", "--no-report"])
                .status()
                .unwrap();
            assert!(status.success());
            for f in [
                "forces.csv",
                "nodes.csv",
                "reactions.csv",
                "seabed.csv",
                "events.csv",
            ] {
                let a = std::fs::read(out.join(f)).unwrap();
                let b = std::fs::read(generic.join(f)).unwrap();
                assert!(a == b, "{f}: generated and generic kernels differ");
            }
        } else {
            let generated = chain()
                .args([
                    "run",
                    scene.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                ])
                .args(["--duration", "1", "--engine", "generated"])
                .output()
                .unwrap();
            assert!(!generated.status.success());
            let msg = String::from_utf8_lossy(&generated.stderr);
            assert!(msg.contains("generic kernel only"), "{msg}");
            let (header, rows) = read_csv(&out.join("slack.csv"));
            assert!(header.ends_with(",s10"));
            assert!(rows.iter().any(|r| r[1] > 0.0), "a slack link");
            assert!(ev["snaps"].as_u64().unwrap() > 0);
            assert!(!ev["slack_intervals"].as_array().unwrap().is_empty());
            // The snap's peak forces come after it and exceed its neighbourhood's start.
            let peak = &ev["snap_peaks"][0];
            assert!(peak["peak_support_force"].as_f64().unwrap() > 0.0);
            assert!(peak["peak_link_tension"].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
fn import_moordyn_writes_a_scene_that_runs_and_names_a_bad_line() {
    let out = scratch("import_moordyn");
    let file = repo().join("scenes/moordyn/mooring_seabed.dat");
    let done = chain()
        .arg("import-moordyn")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let scene = out.join("line1.toml");
    assert_eq!(
        String::from_utf8_lossy(&done.stdout).trim(),
        scene.display().to_string()
    );
    // The ignored settings are named on stderr.
    assert!(String::from_utf8_lossy(&done.stderr).contains("the options dtm"));
    // The scene holds the coupled end where the file puts it and runs.
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(text.contains("coupled = true"), "{text}");
    let status = chain()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(out.join("run"))
        .arg("--duration")
        .arg("1")
        .status()
        .unwrap();
    assert!(status.success());
    let s = summary(&out.join("run"));
    assert_eq!(s["status"], "completed");

    // A bad line: exit code 2 and the file's line number.
    let bad = out.join("bad.dat");
    let text = std::fs::read_to_string(&file).unwrap().replace(
        "chain      0.1     81.54943   1e9    -1          0 ",
        "chain      0.1     81.54943   1e9    -1          7e4 ",
    );
    std::fs::write(&bad, text).unwrap();
    let refused = chain()
        .arg("import-moordyn")
        .arg(&bad)
        .arg("--out")
        .arg(out.join("bad"))
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("line 8: line type chain: EI = 7e4"), "{err}");
}

/// A product manifest on the seabed line: four cases (two heave amplitudes by two link
/// counts), a fifth that fails (the fairlead pulled out of reach) recorded while the rest
/// go on; each case's numbers are `chain run`'s of its resolved scene; a re-run skips what
/// is finished; two shards together are the whole batch, each case once.
#[test]
fn batch_runs_resumes_and_shards() {
    let out = scratch("batch");
    let manifest = out.join("manifest.toml");
    std::fs::write(
        &manifest,
        format!(
            "base = {:?}\nduration = 4.0\n\
             [[cases]]\nname = \"heave 2 m\"\n\"right.y\" = \"200 + 2*sin(0.6*t)\"\n\
             [[cases]]\nname = \"heave 4 m, 60 links\"\n\"right.y\" = \"200 + 4*sin(0.6*t)\"\n\"chain.links\" = 60\n\
             [[cases]]\nname = \"out of reach\"\n\"right.x\" = \"400 + 100*t\"\n",
            repo().join("scenes/mooring_seabed.toml").display().to_string()
        ),
    )
    .unwrap();
    let batch = |extra: &[&str]| {
        let mut c = chain();
        c.arg("batch")
            .arg(&manifest)
            .arg("--out")
            .arg(out.join("run"));
        c.args(extra);
        c.output().unwrap()
    };
    let first = batch(&["--jobs", "2"]);
    // One case failed: exit code 1, the table written.
    assert_eq!(
        first.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let table = std::fs::read_to_string(out.join("run/cases.csv")).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 4, "{table}");
    assert!(lines[0].starts_with(
        "id,name,status,error,wall_time_s,right.y,chain.links,right.x,fairlead_tension_max"
    ));
    assert!(lines[1].contains(",heave 2 m,completed,,"), "{}", lines[1]);
    assert!(
        lines[2].contains(",\"heave 4 m, 60 links\",completed,,"),
        "{}",
        lines[2]
    );
    assert!(lines[3].contains(",out of reach,failed,"), "{}", lines[3]);
    assert!(
        lines[3].contains("beyond") || lines[3].contains("reach") || lines[3].contains("apart"),
        "{}",
        lines[3]
    );
    // Case 2's fairlead tension maximum is that of `chain run` of its resolved scene.
    let id = lines[2].split(',').next().unwrap();
    let scene = out.join("run").join(id).join("scene.toml");
    let status = chain()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(out.join("alone"))
        .arg("--duration")
        .arg("4")
        .status()
        .unwrap();
    assert!(status.success());
    let (_, forces) = read_csv(&out.join("alone/forces.csv"));
    let max = forces
        .iter()
        .map(|r| r[r.len() - 2].hypot(r[r.len() - 1]))
        .fold(f64::NEG_INFINITY, f64::max);
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "fairlead_tension_max")
        .unwrap();
    // Fields up to the tension columns hold no quoted commas but the name: split the row
    // after its quoted name.
    let after_name = lines[2].split_once("\",").unwrap().1;
    let fields: Vec<&str> = after_name.split(',').collect();
    let value: f64 = fields[col - 2].parse().unwrap();
    assert_eq!(value, max, "the table's maximum is the run's, bitwise");
    // A re-run skips every finished case (failed ones too) and writes the same table.
    let forces_before = std::fs::metadata(out.join("run").join(id).join("forces.csv"))
        .unwrap()
        .modified()
        .unwrap();
    let again = batch(&[]);
    assert_eq!(again.status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(out.join("run/cases.csv")).unwrap(),
        table
    );
    let forces_after = std::fs::metadata(out.join("run").join(id).join("forces.csv"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(
        forces_before, forces_after,
        "a finished case is not run again"
    );
    // Shards into a fresh folder: together every case exactly once.
    let mut ids = Vec::new();
    for shard in ["0/2", "1/2"] {
        let mut c = chain();
        let done = c
            .arg("batch")
            .arg(&manifest)
            .arg("--out")
            .arg(out.join("shards"))
            .arg("--shard")
            .arg(shard)
            .output()
            .unwrap();
        assert!(done.status.code().is_some());
        let name = format!("cases-shard-{}-of-2.csv", &shard[..1]);
        let t = std::fs::read_to_string(out.join("shards").join(name)).unwrap();
        ids.extend(
            t.lines()
                .skip(1)
                .map(|l| l.split(',').next().unwrap().to_string()),
        );
    }
    ids.sort();
    let mut all: Vec<String> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    all.sort();
    assert_eq!(ids, all);
}

#[test]
fn bad_manifests_are_refused_with_their_key() {
    let out = scratch("bad_manifest");
    let base = repo().join("scenes/example1.toml").display().to_string();
    for (text, fragment) in [
        (
            format!("base = {base:?}\n[[cases]]\n\"chain.links\" = 1\n"),
            "case 1 (chain.links=1): chain.links: must be at least 2, got 1",
        ),
        (
            format!("base = {base:?}\n[product]\n\"chain.links\" = []\n"),
            "product.chain.links: must be a non-empty list of values",
        ),
        (
            format!(
                "base = {base:?}\n[[cases]]\n\"chain.links\" = 20\n[product]\n\"chain.links\" = [5]\n"
            ),
            "give [[cases]] or [product], not both",
        ),
        (
            format!("base = {base:?}\ncolour = 1\n[[cases]]\n\"chain.links\" = 20\n"),
            "colour: unknown key",
        ),
        (
            "[[cases]]\n\"chain.links\" = 20\n".to_string(),
            "base: missing",
        ),
        (
            format!(
                "base = {base:?}\n[[cases]]\n\"chain.links\" = 20\n[[cases]]\n\"chain.links\" = 20\n"
            ),
            "case 2 (chain.links=20) runs the same scene as case 1",
        ),
        (
            format!("base = {base:?}\nduration = -1\n[[cases]]\n\"chain.links\" = 20\n"),
            "duration: must be positive",
        ),
    ] {
        let manifest = out.join("m.toml");
        std::fs::write(&manifest, &text).unwrap();
        let done = chain()
            .arg("batch")
            .arg(&manifest)
            .arg("--out")
            .arg(out.join("run"))
            .output()
            .unwrap();
        assert_eq!(done.status.code(), Some(2), "{text}");
        let err = String::from_utf8_lossy(&done.stderr);
        assert!(err.contains(fragment), "{text}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

/// Snap loads in newtons: with `chain.axial_stiffness` (example 2 with slack links ships
/// one), each snap's events.csv row carries its elastic peak T_before + dv sqrt(EA mu),
/// recomputed here from the event's own numbers in summary.json (to 1e-12 relative: one
/// product and a sum), the same peaks as summary.json's snap_peaks, and the largest
/// reported; without it the column is empty and summary.json has no peaks.
#[test]
fn snap_peaks_in_newtons_with_an_axial_stiffness() {
    let scene = repo().join("scenes/example2_slack.toml");
    let text = std::fs::read_to_string(&scene).unwrap();
    let ea: f64 = 2.0e8;
    assert!(
        text.contains("axial_stiffness = 2.0e8"),
        "the shipped scene's EA"
    );
    let without = scratch("snap_peaks_without");
    let no_ea = without.join("scene.toml");
    std::fs::write(&no_ea, text.replace("axial_stiffness = 2.0e8  # N\n", "")).unwrap();
    for (scene, out, with_ea) in [
        (scene.clone(), scratch("snap_peaks_with"), true),
        (no_ea, without.clone(), false),
    ] {
        let status = chain()
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success());
        let s = summary(&out);
        let ev = &s["contact_events"];
        let events = ev["events"].as_array().unwrap();
        let csv = std::fs::read_to_string(out.join("events.csv")).unwrap();
        let mut lines = csv.lines();
        assert!(
            lines
                .next()
                .unwrap()
                .ends_with(",right_impulse_v,elastic_peak")
        );
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), events.len());
        let mu = 50.0 / 9.81;
        let mut snaps = 0;
        let mut largest: f64 = 0.0;
        for (row, e) in rows.iter().zip(events) {
            let impact = e["impulse"].as_f64().unwrap() > 0.0;
            let field = row[10];
            if !(with_ea && impact) {
                assert_eq!(field, "", "{row:?}");
                continue;
            }
            let peak: f64 = field.parse().unwrap();
            let expected = e["tension_before"].as_f64().unwrap()
                + e["axial_velocity_jump"].as_f64().unwrap() * (ea * mu).sqrt();
            assert!(
                (peak - expected).abs() <= 1e-12 * expected,
                "{row:?}: {peak} N, recomputed {expected} N"
            );
            assert!(peak > 0.0);
            largest = largest.max(peak);
            if row[1] == "snap" {
                snaps += 1;
            }
        }
        let peaks = ev["snap_peaks"].as_array().unwrap();
        if with_ea {
            assert!(snaps > 0, "example 2 snaps");
            assert_eq!(peaks.len(), snaps);
            for p in peaks {
                let row = rows
                    .iter()
                    .find(|r| {
                        r[1] == "snap" && r[0].parse::<f64>().unwrap() == p["t"].as_f64().unwrap()
                    })
                    .expect("the snap's row");
                assert_eq!(
                    p["elastic_peak_n"].as_f64().unwrap(),
                    row[10].parse::<f64>().unwrap()
                );
                assert!(p["tension_before_n"].as_f64().unwrap() >= 0.0);
            }
            assert_eq!(ev["max_elastic_peak_n"].as_f64().unwrap(), largest);
        } else {
            assert!(peaks.iter().all(|p| p["elastic_peak_n"].is_null()));
            assert!(ev["max_elastic_peak_n"].is_null());
        }
    }
}

/// Reads any JSON and checks, as it goes, that every object's keys come in increasing
/// order (a `serde_json::Value` would sort them and hide it).
struct SortedKeys;

impl<'de> serde::Deserialize<'de> for SortedKeys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(SortedKeys)
    }
}

impl<'de> serde::de::Visitor<'de> for SortedKeys {
    type Value = SortedKeys;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("JSON")
    }
    fn visit_bool<E>(self, _: bool) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_str<E>(self, _: &str) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_unit<E>(self) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self, A::Error> {
        while seq.next_element::<SortedKeys>()?.is_some() {}
        Ok(self)
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self, A::Error> {
        let mut last: Option<String> = None;
        while let Some(key) = map.next_key::<String>()? {
            if let Some(before) = last.as_ref().filter(|before| **before >= key) {
                return Err(serde::de::Error::custom(format!("{key} after {before}")));
            }
            map.next_value::<SortedKeys>()?;
            last = Some(key);
        }
        Ok(self)
    }
}

/// summary.json lists every object's keys in alphabetical order, reads back into
/// `chain_cli::Summary` and writes the very same text (with seabed contact, slack links
/// and snaps, and a failed run); the summary of a run that has not ended (status
/// `running`, none of the outcome's keys) reads too, and an ended run's summary without
/// its outcome is an error that names a missing key.
#[test]
fn summary_reads_back_as_written() {
    let failed = scratch("summary_failed").join("pull.toml");
    let example1 = std::fs::read_to_string(repo().join("scenes/example1.toml")).unwrap();
    std::fs::write(
        &failed,
        example1
            .replace("\"30 + 5*cos(0.5*t)\"", "\"35 + 10*t\"")
            .replace("\"20 + 3*cos(1.25*t)\"", "23"),
    )
    .unwrap();
    let runs = [
        ("slack", repo().join("scenes/example2_slack.toml")),
        ("seabed", repo().join("scenes/mooring_seabed.toml")),
        ("failed", failed),
    ];
    for (name, scene) in runs {
        let out = scratch(&format!("summary_{name}_out"));
        chain()
            .arg("run")
            .arg(&scene)
            .args(["--duration", "2", "--no-report", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
        serde_json::from_str::<SortedKeys>(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let read = chain_cli::Summary::from_json(&text).unwrap();
        assert_eq!(read.to_json(), text, "{name}");
        assert_eq!(read.completed, name != "failed");

        let mut started: serde_json::Value = serde_json::from_str(&text).unwrap();
        let keys = [
            "status",
            "completed",
            "scene_file",
            "scene",
            "model",
            "solver",
            "output",
            "initial",
        ];
        let fields = started.as_object_mut().unwrap();
        fields.retain(|k, _| keys.contains(&k.as_str()));
        fields.insert("status".into(), "running".into());
        fields.insert("completed".into(), false.into());
        let running = chain_cli::Summary::from_json(&started.to_string()).unwrap();
        assert!(running.outcome.is_none());
        started["status"] = "completed".into();
        let err = chain_cli::Summary::from_json(&started.to_string()).unwrap_err();
        assert!(err.to_string().contains("missing field"), "{err}");
    }
}
