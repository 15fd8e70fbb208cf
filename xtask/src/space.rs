//! `cargo xtask space`: what lines in space cost against the plane's, side by side in one
//! run.
//!
//! * Subintervals: example 1's chain (L = 47 m, 50 N/m) with N = 10, 50, 200 links and
//!   M = 5, 12, at a fixed T = 0.005 s, in the plane and in space (example 1 turned by
//!   0.7 rad about the vertical: the same motion, every coordinate non-zero). Both take
//!   the same subintervals; the time per subinterval is the fastest of five stretches,
//!   the plane and space in alternation.
//! * Whole runs: example 1 (10 s, tolerance 1e-10, M = 5, as shipped) in the plane and
//!   turned into space, the fastest of three runs each, in alternation.
//! * Growth in N: the subinterval in the plane and in space at N = 10, 30, 100, 300, 1000
//!   (M = 5, tolerance-driven at 1e-8: a fixed T that suits 10 links diverges at 1000), per
//!   link against N = 100's (1 is linear).
//!
//! `--only DIMS,LINKS,TERMS,STEPS` steps one case once (for instruction counts under
//! callgrind, `bench/space_cost.sh`, which counts only inside [`stepping`]).

use std::fmt::Write as _;
use std::time::Instant;

use chain_core::initial::{initial_state, initial_state_in_space};
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::scene::parse_scene;
use chain_core::space::SpaceKernel;
use chain_core::stepper::Stepper;

/// The turn about the vertical of the scene in space (rad).
const TURN: f64 = 0.7;

/// Example 1 with N links and the `[solver]` body `solver`, in the plane (`dims` 2) or
/// turned into space (`dims` 3).
pub fn scene_text(dims: usize, links: usize, solver: &str) -> String {
    let (x, up) = ("30 + 5*cos(0.5*t)", "20 + 3*cos(1.25*t)");
    let (s, c) = TURN.sin_cos();
    let ends = if dims == 3 {
        format!(
            "[left]\nx = 0\ny = 0\nz = 0\n[right]\nx = \"{c:?}*({x})\"\ny = \"{s:?}*({x})\"\nz = \"{up}\"\n"
        )
    } else {
        format!("[left]\nx = 0\ny = 0\n[right]\nx = \"{x}\"\ny = \"{up}\"\n")
    };
    format!(
        "[chain]\nlinks = {links}\nlength = 47.0\nweight = 50.0\n{ends}\
         [solver]\n{solver}\n[output]\nduration = 10.0\ninterval = 0.1\n"
    )
}

/// A stepper of either dimension, advanced by the caller.
pub(crate) enum Either {
    Plane(Box<Stepper<GenericKernel>>),
    Space(Box<Stepper<SpaceKernel, 3>>),
}

impl Either {
    fn of(dims: usize, links: usize, solver: &str) -> Result<Self, String> {
        let scene = parse_scene(&scene_text(dims, links, solver)).map_err(|e| e.to_string())?;
        let (model, settings) = (&scene.model, &scene.solver);
        let m = settings.terms;
        Ok(if dims == 3 {
            let init = initial_state_in_space(model, &scene.initial).map_err(|e| e.to_string())?;
            let kernel = SpaceKernel::new(links, m);
            Either::Space(Box::new(Stepper::with_settings(
                model,
                kernel,
                &init.state,
                settings,
            )))
        } else {
            let init = initial_state(model, &scene.initial).map_err(|e| e.to_string())?;
            let kernel = GenericKernel::new(links, m);
            Either::Plane(Box::new(Stepper::with_settings(
                model,
                kernel,
                &init.state,
                settings,
            )))
        })
    }

    fn advance(&mut self) -> Result<(), String> {
        match self {
            Either::Plane(s) => s.advance(),
            Either::Space(s) => s.advance(),
        }
        .map_err(|e| e.to_string())
    }

    fn next_start(&self) -> f64 {
        match self {
            Either::Plane(s) => s.next_start(),
            Either::Space(s) => s.next_start(),
        }
    }

    fn accepted(&self) -> u64 {
        match self {
            Either::Plane(s) => s.stats().accepted,
            Either::Space(s) => s.stats().accepted,
        }
    }

    fn engine(&self) -> String {
        match self {
            Either::Plane(s) => s.kernel().engine().to_string(),
            Either::Space(s) => s.kernel().engine().to_string(),
        }
    }
}

/// Advances `stepper` `steps` times: what the callgrind count is toggled on.
#[inline(never)]
pub(crate) fn stepping(stepper: &mut Either, steps: u64) -> Result<(), String> {
    for _ in 0..steps {
        stepper.advance()?;
    }
    Ok(())
}

/// The fixed-step solver of the subinterval tables.
fn fixed(terms: usize) -> String {
    format!("terms = {terms}\nstep = 0.005")
}

/// Seconds per subinterval of the plane and of space at N links and M terms: the fastest
/// of five stretches of `steps` subintervals each, in alternation.
fn per_subinterval(links: usize, terms: usize, steps: u64) -> Result<[f64; 2], String> {
    let mut steppers = [
        Either::of(2, links, &fixed(terms))?,
        Either::of(3, links, &fixed(terms))?,
    ];
    let mut best = [f64::INFINITY; 2];
    for s in &mut steppers {
        s.advance()?;
    }
    for _ in 0..5 {
        for (i, s) in steppers.iter_mut().enumerate() {
            let started = Instant::now();
            stepping(s, steps)?;
            best[i] = best[i].min(started.elapsed().as_secs_f64() / steps as f64);
        }
    }
    Ok(best)
}

/// A whole run of example 1 (10 s) in `dims`: its wall time and subintervals.
fn whole_run(dims: usize) -> Result<(f64, u64), String> {
    let mut s = Either::of(dims, 10, "terms = 5\ntolerance = 1e-10")?;
    let started = Instant::now();
    while s.next_start() < 10.0 {
        s.advance()?;
    }
    Ok((started.elapsed().as_secs_f64(), s.accepted()))
}

/// The report's tables, or with `only` one case stepped once.
pub fn run(only: Option<&str>) -> Result<(), String> {
    if let Some(case) = only {
        return run_one(case);
    }
    let mut out = String::new();
    subinterval_table(&mut out)?;
    whole_run_table(&mut out)?;
    growth_table(&mut out)?;
    print!("{out}");
    Ok(())
}

/// `DIMS,LINKS,TERMS,STEPS`: that many fixed-step subintervals, once.
fn run_one(case: &str) -> Result<(), String> {
    let parts: Vec<usize> = case
        .split(',')
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--only {case}: {e}"))?;
    let [dims, links, terms, steps] = parts[..] else {
        return Err(format!("--only {case}: give DIMS,LINKS,TERMS,STEPS"));
    };
    let mut s = Either::of(dims, links, &fixed(terms))?;
    stepping(&mut s, steps as u64)?;
    println!("subintervals {steps} engine {}", s.engine());
    Ok(())
}

fn subinterval_table(out: &mut String) -> Result<(), String> {
    writeln!(
        out,
        "| N | M | plane (us per subinterval) | space | space / plane |"
    )
    .unwrap();
    writeln!(out, "| --- | --- | --- | --- | --- |").unwrap();
    for links in [10usize, 50, 200] {
        for terms in [5usize, 12] {
            let steps = (4_000 / links).max(40) as u64;
            let [p, s] = per_subinterval(links, terms, steps)?;
            writeln!(
                out,
                "| {links} | {terms} | {:.2} | {:.2} | {:.2} |",
                p * 1e6,
                s * 1e6,
                s / p
            )
            .unwrap();
        }
    }
    writeln!(out).unwrap();
    Ok(())
}

fn whole_run_table(out: &mut String) -> Result<(), String> {
    let mut best = [(f64::INFINITY, 0u64); 2];
    for _ in 0..3 {
        for (i, dims) in [2usize, 3].into_iter().enumerate() {
            let r = whole_run(dims)?;
            if r.0 < best[i].0 {
                best[i] = r;
            }
        }
    }
    writeln!(
        out,
        "| example 1, 10 s, tolerance 1e-10, M = 5 | subintervals | wall (ms) |"
    )
    .unwrap();
    writeln!(out, "| --- | --- | --- |").unwrap();
    for (name, (wall, steps)) in ["in the plane", "turned into space"].iter().zip(best) {
        writeln!(out, "| {name} | {steps} | {:.2} |", wall * 1e3).unwrap();
    }
    writeln!(out, "| space / plane | | {:.2} |", best[1].0 / best[0].0).unwrap();
    writeln!(out).unwrap();
    Ok(())
}

fn growth_table(out: &mut String) -> Result<(), String> {
    writeln!(
        out,
        "| N (M = 5, tolerance 1e-8) | plane (us per subinterval) | space | space / plane | space, ns per link | per link / N = 100's |"
    )
    .unwrap();
    writeln!(out, "| --- | --- | --- | --- | --- | --- |").unwrap();
    let sizes = [10usize, 30, 100, 300, 1000];
    let mut rows = Vec::new();
    for &links in &sizes {
        let steps = (4_000 / links).max(30) as u64;
        let solver = "terms = 5\ntolerance = 1e-8";
        let mut steppers = [Either::of(2, links, solver)?, Either::of(3, links, solver)?];
        let mut best = [f64::INFINITY; 2];
        for s in &mut steppers {
            s.advance()?;
        }
        for _ in 0..3 {
            for (i, s) in steppers.iter_mut().enumerate() {
                let started = Instant::now();
                stepping(s, steps)?;
                best[i] = best[i].min(started.elapsed().as_secs_f64() / steps as f64);
            }
        }
        rows.push((links, best));
    }
    let reference = rows[2].1[1] / 100.0;
    for (links, [p, s]) in rows {
        let each = s / links as f64;
        writeln!(
            out,
            "| {links} | {:.2} | {:.2} | {:.2} | {:.1} | {:.2} |",
            p * 1e6,
            s * 1e6,
            s / p,
            each * 1e9,
            each / reference
        )
        .unwrap();
    }
    Ok(())
}
