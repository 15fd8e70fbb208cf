//! `chain run` and `chain import-moordyn`: a scene in, the kernel chosen, the run driven
//! into the writers of [`crate::output`].

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use chain_core::effects::EffectKernel;
use chain_core::initial::{initial_state, initial_state_in_space};
use chain_core::kernel::{GenericKernel, Kernel};
use chain_core::run::{Report, RunOptions};
use chain_core::scene::{OutputSettings, Scene, parse_scene};
use chain_core::stepper::Stepper;

use crate::error::{CliError, write_err};
use crate::output::{Writers, write_summary};
use crate::summary::{InitialState, Summary};

/// Which kernel computes the subintervals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Engine {
    /// The generated kernel when one matches the scene's (N, M, effects), else the generic.
    #[default]
    Auto,
    /// The hand-written generic kernel.
    Generic,
    /// A generated kernel; an error when none matches.
    Generated,
}

/// A run with a kernel known by its type (see [`generated::WithKernel`]).
struct RunWith<'a> {
    model: &'a chain_core::model::Model,
    state: &'a chain_core::stepper::State,
    solver: &'a chain_core::scene::SolverSettings,
    opts: chain_core::run::RunOptions,
    observer: &'a mut dyn chain_core::run::Observer,
}

impl generated::WithKernel for RunWith<'_> {
    type Output = chain_core::run::Report;
    fn call<K: Kernel + Clone>(self, kernel: K) -> Self::Output {
        let mut stepper = Stepper::with_settings(self.model, kernel, self.state, self.solver);
        chain_core::run::run(self.model, &mut stepper, self.opts, self.observer)
    }
}

/// A kernel chosen at run time: the generic one or a generated one (boxed in `AnyKernel`,
/// and handed by value to the stepper of the run, which it lives in for the whole run).
#[allow(clippy::large_enum_variant)]
enum Chosen {
    Generic(GenericKernel),
    Generated(generated::AnyKernel),
    /// A scene with effects beyond the seed's ([`chain_core::effects`]).
    Effects(EffectKernel),
}

impl Chosen {
    /// The kernel's name, as summary.json gives it.
    fn engine(&self) -> String {
        match self {
            Chosen::Generic(k) => k.engine().to_string(),
            Chosen::Generated(k) => k.engine().to_string(),
            Chosen::Effects(k) => k.engine().to_string(),
        }
    }
}

/// What `chain run` was asked to do.
#[derive(Clone, Debug)]
pub struct RunArgs {
    pub scene: PathBuf,
    pub out: PathBuf,
    /// Overrides the scene's output.duration.
    pub duration: Option<f64>,
    /// Show a progress bar on stderr when it is a terminal and the run is long.
    pub progress: bool,
    /// Which kernel to use.
    pub engine: Engine,
    /// Write report.html ([`report`]) after the run.
    pub report: bool,
}

/// How a run ended.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub completed: bool,
    pub error: Option<String>,
    pub report: RunReport,
    /// What summary.json holds ([`crate::summary::Summary`]), as a JSON value.
    pub summary: serde_json::Value,
}

/// The run loop's report of a planar run or of one in space.
#[derive(Clone, Debug)]
pub enum RunReport {
    Plane(Report),
    Space(Report<3>),
}

impl RunReport {
    /// The run's warnings (also in summary.json).
    pub fn warnings(&self) -> &[String] {
        match self {
            RunReport::Plane(r) => &r.warnings,
            RunReport::Space(r) => &r.warnings,
        }
    }
    /// Output rows written.
    pub fn output_rows(&self) -> u64 {
        match self {
            RunReport::Plane(r) => r.output_rows,
            RunReport::Space(r) => r.output_rows,
        }
    }
    /// Subintervals solved.
    pub fn subintervals(&self) -> u64 {
        match self {
            RunReport::Plane(r) => r.subintervals,
            RunReport::Space(r) => r.subintervals,
        }
    }
}

/// Reads and validates a scene file.
pub fn load_scene(path: &Path) -> Result<Scene, CliError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| CliError::ReadScene {
        path: shown.clone(),
        source,
    })?;
    parse_scene(&text).map_err(|source| CliError::Scene {
        path: shown,
        source,
    })
}

/// What `chain import-moordyn` wrote.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The scene files written, one per chain of lines.
    pub scenes: Vec<PathBuf>,
    pub warnings: Vec<String>,
}

/// Reads a MoorDyn v2 input file and writes the equivalent TOML scene of each chain of its
/// lines into `out` (`line<ID>.toml`, by the chain's first MoorDyn line). Each scene is
/// checked by parsing it back before it is written.
pub fn import_moordyn(path: &Path, out: &Path) -> Result<Imported, CliError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| CliError::ReadScene {
        path: shown.clone(),
        source,
    })?;
    let system = chain_core::moordyn::read_moordyn(&text).map_err(|source| CliError::MoorDyn {
        path: shown.clone(),
        source,
    })?;
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    let mut scenes = Vec::new();
    for chain in &system.chains {
        let toml = chain.toml(&shown);
        let name = format!("line{}.toml", chain.parts[0].id);
        parse_scene(&toml).map_err(|source| CliError::Scene {
            path: format!("{shown} (its {name})"),
            source,
        })?;
        let file = out.join(&name);
        std::fs::write(&file, toml).map_err(write_err(&file))?;
        scenes.push(file);
    }
    Ok(Imported {
        scenes,
        warnings: system.warnings,
    })
}

/// The generated kernels on offer, for error messages.
fn available() -> String {
    let list: Vec<String> = generated::KERNELS
        .iter()
        .map(|(n, m, w, l)| format!("N = {n}, M = {m} (weight {w}, loads {l})"))
        .collect();
    list.join("; ")
}

/// The kernel for `model` with M = `terms`, as `engine` asks: a generated kernel when one
/// matches the model's effect set (and `engine` allows it), else the hand-written kernel
/// of the model's equations (the seed's, or the kernel for effects). Kernels for effects
/// take their chain's constants.
fn choose_kernel(
    model: &chain_core::model::Model,
    engine: Engine,
    terms: usize,
) -> Result<Chosen, CliError> {
    let n = model.chain.links;
    let found = model.kernel_from(&generated::Catalogue, terms);
    match (engine, found) {
        (Engine::Generic, _) | (Engine::Auto, None) => Ok(if model.has_extra_effects() {
            Chosen::Effects(EffectKernel::for_model(model, terms))
        } else {
            Chosen::Generic(GenericKernel::new(n, terms))
        }),
        (Engine::Generated | Engine::Auto, Some(k)) => Ok(Chosen::Generated(k)),
        (Engine::Generated, None) => Err(CliError::NoGeneratedKernel(no_generated_kernel(
            model, terms,
        ))),
    }
}

/// Why no generated kernel serves `model` with M = `terms`, and what to do.
fn no_generated_kernel(model: &chain_core::model::Model, terms: usize) -> String {
    let n = model.chain.links;
    if !model.has_extra_effects() {
        // The seed's set: weight and loads only.
        let names = model.effects().list();
        return format!(
            "no generated kernel for N = {n}, M = {terms}, effects {names}; available: {}; generate one with `cargo xtask gen --links {n} --terms {terms} --effects {names}` and rebuild",
            available()
        );
    }
    let names = model.physics.names().join(", ");
    let hint = match model.effect_set() {
        None if model.physics.slack.is_some() => {
            "slack links (their stretch balances and snaps) are for the generic kernel only"
                .to_string()
        }
        None => "a current given as a profile U(y) is for the generic kernel only".to_string(),
        // The generator's names of the set (`segments` included: every kernel for effects
        // takes each link's constants).
        Some(set) => format!(
            "generate one with `cargo xtask gen --links {n} --terms {terms} --effects {}` and rebuild",
            set.list()
        ),
    };
    format!("no generated kernel for N = {n}, M = {terms} and the effects {names}; {hint}")
}

/// Runs a scene and writes every output; returns how the run ended. Errors before the run
/// (scene, output directory) are `Err`; a run that fails part-way is `Ok` with
/// `completed == false`, and everything written up to the failure is kept.
pub fn run(args: &RunArgs) -> Result<Outcome, CliError> {
    let started = Instant::now();
    let scene = load_scene(&args.scene)?;
    run_scene(&scene, &args.scene.display().to_string(), args, started)
}

/// [`run`] of a scene already read (from a file named `scene_file`, as `summary.json` and
/// errors name it; `args.scene` is not read), the clock started at `started`: what the
/// Python package runs, so that its numbers are the command's.
pub fn run_scene(
    scene: &Scene,
    scene_file: &str,
    args: &RunArgs,
    started: Instant,
) -> Result<Outcome, CliError> {
    let output = output_settings(scene, args.duration)?;
    if scene.model.dimension() == 3 {
        return run_scene_in_space(scene, scene_file, args, &output, started);
    }
    let init = initial_state(&scene.model, &scene.initial).map_err(|source| CliError::Scene {
        path: scene_file.to_string(),
        source,
    })?;
    let chosen = choose_kernel(&scene.model, args.engine, scene.solver.terms)?;

    std::fs::create_dir_all(&args.out).map_err(write_err(&args.out))?;
    let progress = args.progress && std::io::stderr().is_terminal();
    let mut writers = Writers::open(
        &args.out,
        &scene.model,
        &output,
        &init.state.nodes,
        progress,
        started,
    )?;
    let initial = InitialState::of(&scene.initial, &init);
    let mut summary = Summary::start(scene, scene_file, chosen.engine(), &output, initial);
    let summary_path = args.out.join("summary.json");
    write_summary(&summary_path, &summary)?;

    let opts = RunOptions {
        duration: output.duration,
        interval: output.interval,
    };
    let report = step(chosen, scene, &init.state, opts, &mut writers);
    let mut error = report.error.clone();
    writers.finish(&args.out, &mut error);
    summary.record(writers.outcome(&report, &scene.solver, &error, started));
    if args.report
        && let Err(e) = crate::report::write_with(&args.out, &summary)
    {
        error.get_or_insert(format!("report.html: {e}"));
        summary.record(writers.outcome(&report, &scene.solver, &error, started));
    }
    write_summary(&summary_path, &summary)?;
    Ok(Outcome {
        completed: error.is_none(),
        error,
        report: RunReport::Plane(report),
        summary: summary.to_value(),
    })
}

/// [`run_scene`] of a scene in space ([`chain_core::space`]): the generated kernel in space
/// when one matches the scene's N, M and effects (`generated::kernel_in_space_for`; unless
/// `--engine generic`), else the hand-written one, the same writers with three
/// coordinates per node.
fn run_scene_in_space(
    scene: &Scene,
    scene_file: &str,
    args: &RunArgs,
    output: &OutputSettings,
    started: Instant,
) -> Result<Outcome, CliError> {
    let model = &scene.model;
    let init = initial_state_in_space(model, &scene.initial).map_err(|source| CliError::Scene {
        path: scene_file.to_string(),
        source,
    })?;
    let (n, terms, effects) = (model.chain.links, scene.solver.terms, model.effects());
    let found = match args.engine {
        Engine::Generic => None,
        _ => generated::kernel_in_space_for(n, terms, effects.weight, effects.loads),
    };
    if args.engine == Engine::Generated && found.is_none() {
        let names = effects.list();
        let available: Vec<String> = (generated::KERNELS_IN_SPACE.iter())
            .map(|(n, m, w, l)| format!("N = {n}, M = {m} (weight {w}, loads {l})"))
            .collect();
        return Err(CliError::NoGeneratedKernel(format!(
            "no generated kernel in space for N = {n}, M = {terms}, effects {names}; available: {}; generate one with `cargo xtask gen --links {n} --terms {terms} --effects {names} --dims 3` and rebuild",
            available.join("; ")
        )));
    }
    let kernel = chain_core::space::SpaceKernel::new(n, terms);
    std::fs::create_dir_all(&args.out).map_err(write_err(&args.out))?;
    let progress = args.progress && std::io::stderr().is_terminal();
    let mut writers = Writers::open_in_space(
        &args.out,
        model,
        output,
        &init.state.nodes,
        progress,
        started,
    )?;
    let initial = InitialState::in_space(&scene.initial, &init);
    let engine = match &found {
        Some(k) => k.engine().to_string(),
        None => kernel.engine().to_string(),
    };
    let mut summary = Summary::start(scene, scene_file, engine, output, initial);
    let summary_path = args.out.join("summary.json");
    write_summary(&summary_path, &summary)?;
    let opts = RunOptions {
        duration: output.duration,
        interval: output.interval,
    };
    let (state, solver, w) = (&init.state, &scene.solver, &mut writers);
    let report = match found {
        Some(k) => {
            let mut stepper = Stepper::with_settings(model, k, state, solver);
            chain_core::run::run(model, &mut stepper, opts, w)
        }
        None => {
            let mut stepper = Stepper::with_settings(model, kernel, state, solver);
            chain_core::run::run(model, &mut stepper, opts, w)
        }
    };
    let mut error = report.error.clone();
    writers.finish(&args.out, &mut error);
    summary.record(writers.outcome_in_space(&report, &scene.solver, &error, started));
    if args.report
        && let Err(e) = crate::report::write_with(&args.out, &summary)
    {
        error.get_or_insert(format!("report.html: {e}"));
        summary.record(writers.outcome_in_space(&report, &scene.solver, &error, started));
    }
    write_summary(&summary_path, &summary)?;
    Ok(Outcome {
        completed: error.is_none(),
        error,
        report: RunReport::Space(report),
        summary: summary.to_value(),
    })
}

/// The scene's output settings, with `duration` (`--duration`) in place of its own when
/// given: a positive number of seconds that gives no more rows than a run may write.
fn output_settings(scene: &Scene, duration: Option<f64>) -> Result<OutputSettings, CliError> {
    let mut output = scene.output;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::Duration(format!(
                "must be a positive number of seconds, got {d}"
            )));
        }
        chain_core::scene::check_rows(d, output.interval).map_err(CliError::Duration)?;
        output.duration = d;
    }
    Ok(output)
}

/// Steps the scene's model from `state` with the chosen kernel over the rows of `opts`,
/// each row handed to `writers`.
fn step(
    chosen: Chosen,
    scene: &Scene,
    state: &chain_core::stepper::State,
    opts: RunOptions,
    writers: &mut Writers,
) -> Report {
    let model = &scene.model;
    match chosen {
        Chosen::Generic(k) => chain_core::run::run(
            model,
            &mut Stepper::with_settings(model, k, state, &scene.solver),
            opts,
            writers,
        ),
        Chosen::Effects(k) => chain_core::run::run(
            model,
            &mut Stepper::with_settings(model, k, state, &scene.solver),
            opts,
            writers,
        ),
        // By the kernel's own type, so the stepper is compiled for its fixed sizes.
        Chosen::Generated(k) => k.with(RunWith {
            model,
            state,
            solver: &scene.solver,
            opts,
            observer: writers,
        }),
    }
}
