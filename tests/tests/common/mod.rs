//! Helpers shared by the integration tests: run a scene through `chain_core` and keep the
//! rows in memory, and compare with the reference integrator.
#![allow(dead_code)]

use chain_core::effects::EffectKernel;
use chain_core::initial::{Initial, initial_state};
use chain_core::kernel::GenericKernel;
use chain_core::run::{Observer, Report, Row, RunOptions, run};
use chain_core::scene::{Scene, SolverSettings, parse_scene};
use chain_core::stepper::{Stepper, Stepping};

/// One stored output row.
#[derive(Clone, Debug)]
pub struct Stored {
    pub t: f64,
    pub nodes: Vec<[f64; 2]>,
    pub forces: Vec<[f64; 2]>,
}

#[derive(Default)]
pub struct Collect {
    pub rows: Vec<Stored>,
}

impl Observer for Collect {
    fn row(&mut self, row: &Row) -> Result<(), String> {
        self.rows.push(Stored {
            t: row.t,
            nodes: row.nodes.to_vec(),
            forces: row.forces.to_vec(),
        });
        Ok(())
    }
}

/// Parses a scene from TOML text, panicking with the error (tests only).
pub fn scene(text: &str) -> Scene {
    parse_scene(text).unwrap_or_else(|e| panic!("scene does not parse: {e}"))
}

/// Runs a scene with its own settings, or with `terms`/`step` overridden.
pub fn solve(
    scene: &Scene,
    terms: Option<usize>,
    step: Option<f64>,
) -> (Initial, Report, Vec<Stored>) {
    let init = initial_state(&scene.model, &scene.initial)
        .unwrap_or_else(|e| panic!("initial state: {e}"));
    let m = terms.unwrap_or(scene.solver.terms);
    let settings = SolverSettings {
        stepping: step.map_or(scene.solver.stepping, |step| Stepping::Fixed { step }),
        ..scene.solver
    };
    let mut rows = Collect::default();
    let opts = RunOptions {
        duration: scene.output.duration,
        interval: scene.output.interval,
    };
    // Scenes with effects beyond the seed's run the effects kernel, as the CLI does.
    let report = if scene.model.has_extra_effects() {
        let kernel = EffectKernel::for_model(&scene.model, m);
        let mut stepper = Stepper::with_settings(&scene.model, kernel, &init.state, &settings);
        run(&scene.model, &mut stepper, opts, &mut rows)
    } else {
        let kernel = GenericKernel::new(scene.model.chain.links, m);
        let mut stepper = Stepper::with_settings(&scene.model, kernel, &init.state, &settings);
        run(&scene.model, &mut stepper, opts, &mut rows)
    };
    (init, report, rows.rows)
}

/// Largest position difference (m) and largest difference of the support force at the
/// prescribed end node `end` (0 or N) (N) between the solver's rows and the samples of the
/// general reference integrator at the same times.
pub fn against_general(
    rows: &[Stored],
    samples: &[chain_tests::general::GeneralSample],
    end: usize,
) -> (f64, f64) {
    let (mut dp, mut df) = (0.0f64, 0.0f64);
    for (r, sample) in rows.iter().zip(samples) {
        dp = dp.max(max_position_diff(&r.nodes, &sample.nodes));
        let support = if end == 0 {
            sample.left_support
        } else {
            sample.right_support
        }
        .expect("a prescribed end");
        df = df
            .max((r.forces[end][0] - support[0]).abs())
            .max((r.forces[end][1] - support[1]).abs());
    }
    (dp, df)
}

/// Largest coordinate difference between two node lists (m).
pub fn max_position_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
        .fold(0.0, f64::max)
}

/// Largest component difference of the end forces (nodes 1 and N+1) (N).
pub fn max_end_force_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let n = a.len() - 1;
    [0, n]
        .iter()
        .map(|&k| (a[k][0] - b[k][0]).abs().max((a[k][1] - b[k][1]).abs()))
        .fold(0.0, f64::max)
}

/// Largest end-force magnitude over a run (N): the scale for relative force errors.
pub fn end_force_scale(rows: &[Stored]) -> f64 {
    rows.iter()
        .flat_map(|r| {
            let n = r.forces.len() - 1;
            [r.forces[0], r.forces[n]]
        })
        .map(|f| f[0].abs().max(f[1].abs()))
        .fold(0.0, f64::max)
}

/// Example 1 of the seed as TOML, with solver settings and duration substituted.
pub fn example1(terms: usize, step: f64, duration: f64, interval: f64) -> String {
    format!(
        r#"
[chain]
links = 10
length = 47.0
weight = 50.0
gravity = 9.81
[left]
x = "0"
y = "0"
[right]
x = "30 + 5*cos(0.5*t)"
y = "20 + 3*cos(1.25*t)"
[solver]
terms = {terms}
step = {step}
[output]
duration = {duration}
interval = {interval}
"#
    )
}

/// The scene text with its `[solver]` settings replaced by `tolerance` (and `extra` lines,
/// e.g. `terms = 5` or `max_step = 0.01`): drops the `terms` and `step` lines.
pub fn with_tolerance(text: &str, tolerance: f64, extra: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        if key == "terms" || key == "step" {
            continue;
        }
        out.push_str(line);
        out.push('\n');
        if line.trim() == "[solver]" {
            out.push_str(&format!("tolerance = {tolerance:e}\n{extra}\n"));
        }
    }
    out
}

/// Nodes of a V of `n` links (n even) hanging between (0, 0) and (chord, 0): half the
/// links go down to the right, half come back up; every link exactly length / n long.
pub fn v_shape(n: usize, length: f64, chord: f64) -> (Vec<f64>, Vec<f64>) {
    let a = length / n as f64;
    let cos = chord / length;
    let sin = (1.0 - cos * cos).sqrt();
    (0..=n)
        .map(|k| {
            let x = if k <= n / 2 {
                k as f64 * a * cos
            } else {
                chord - (n - k) as f64 * a * cos
            };
            (x, -(k.min(n - k) as f64) * a * sin)
        })
        .unzip()
}

/// A TOML array of numbers, each written to round-trip.
pub fn toml_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Gauss-Legendre nodes and weights on [0, 1], 8 points.
pub fn gauss8() -> [(f64, f64); 8] {
    let x = [
        0.1834346424956498,
        0.525_532_409_916_329,
        0.7966664774136267,
        0.9602898564975363,
    ];
    let w = [
        0.362_683_783_378_362,
        0.3137066458778873,
        0.2223810344533745,
        0.1012285362903763,
    ];
    let mut out = [(0.0, 0.0); 8];
    for i in 0..4 {
        out[2 * i] = (0.5 - 0.5 * x[i], 0.5 * w[i]);
        out[2 * i + 1] = (0.5 + 0.5 * x[i], 0.5 * w[i]);
    }
    out
}
