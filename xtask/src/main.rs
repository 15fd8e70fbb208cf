//! Project chores. `cargo xtask gen --links 10 --terms 5 [--effects weight,loads] [--dims 3]`
//! generates a fixed-size kernel (in the plane, or with `--dims 3` in space) into
//! `generated/` and registers it; `cargo xtask gen` regenerates
//! every registered kernel; `cargo xtask gen --check` fails, naming the command to run,
//! when a checked-in file differs from what the generator makes now.
//! `cargo xtask accuracy SCENE --out DIR` writes a work-precision report (see
//! [`accuracy`]); `cargo xtask scaling` the cost per subinterval against N (see
//! [`scaling`]); `cargo xtask engines SCENE` times the generic and generated kernels side by
//! side on one run (see [`engines`]).

mod accuracy;
mod coupled_cost;
mod crossings;
mod drag_cost;
mod effects;
mod engines;
mod layers;
mod report_speed;
mod scaling;
mod space;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use chain_codegen::{EffectSet, Spec, kernel_file};
use clap::{Parser, Subcommand};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

#[derive(Parser)]
#[command(name = "xtask")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate kernels into generated/.
    Gen {
        /// Number of links N of a kernel to add (with --terms).
        #[arg(long, requires = "terms")]
        links: Option<usize>,
        /// Number of orders M of a kernel to add (with --links).
        #[arg(long, requires = "links")]
        terms: Option<usize>,
        /// Effects of the kernel to add: comma-separated from weight, loads; or none.
        #[arg(long, default_value = "weight")]
        effects: String,
        /// Coordinates per node of the kernel to add: 2 (the plane, `Kernel<2>`) or 3
        /// (space, `Kernel<3>`: the seed's effects only).
        #[arg(long, default_value_t = 2)]
        dims: usize,
        /// Only check that the checked-in files are up to date.
        #[arg(long, conflicts_with_all = ["links", "terms"])]
        check: bool,
    },
    /// Work-precision report of a scene: runs.csv, work_precision.svg, summary.md.
    Accuracy {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Timed runs per setting (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Simulated time (s), instead of the scene's output.duration.
        #[arg(long)]
        duration: Option<f64>,
        /// Stop refining a grid line once one run takes longer than this (s).
        #[arg(long, default_value_t = 1.0)]
        max_run_seconds: f64,
    },
    /// Cost per subinterval for N = 10 ... 1000 links (example 1's geometry).
    Scaling,
    /// What lines in space cost against the plane's: subintervals at N = 10, 50, 200 and
    /// M = 5, 12, example 1's whole run, growth in N up to 1000.
    Space {
        /// One case, DIMS,LINKS,TERMS,STEPS, stepped once (for callgrind:
        /// bench/space_cost.sh).
        #[arg(long)]
        only: Option<String>,
    },
    /// Cost per subinterval of each effect, against the seed's paths (example 1's chain).
    Effects,
    /// What drag adds to a step: a 170 m line in water at N = 17, 68, 200, with and
    /// without drag, fixed and tolerance-driven steps.
    DragCost {
        /// One variant, LINKS,STEPPING,VARIANT (fixed or adaptive; drag or none), run once
        /// (for callgrind: bench/drag_cost.sh).
        #[arg(long)]
        only: Option<String>,
        /// Simulated time (s).
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
    },
    /// What a coupled line's host steps cost with the orders that fit them and with all M:
    /// three lines at host steps of 5, 25 and 100 ms.
    CoupledCost {
        /// One variant, CASE,DT,VARIANT (seabed, drag or hanging; host step in s; span,
        /// fit or all), run once (for callgrind: bench/coupled_cost.sh).
        #[arg(long)]
        only: Option<String>,
        /// Simulated time (s).
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
        /// Every line's tolerance instead of its scene's.
        #[arg(long)]
        tolerance: Option<f64>,
    },
    /// Drag crossings carried inside a subinterval against crossings that end it: two
    /// lines at tolerances 1e-5, 1e-7, 1e-9, subintervals and errors side by side.
    Crossings {
        /// Simulated time (s).
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
    },
    /// Every test, Rust and Python: `cargo test --workspace`, then the Python package built
    /// into a virtual environment and its pytest tests (python/run-tests).
    Test,
    /// What writing report.html costs against the run, for every shipped scene.
    ReportSpeed,
    /// Check that chain_core's and chain_cli's files import only from their own layer or
    /// the ones below, without cycles (the table in xtask/src/layers.rs).
    Layers,
    /// Generic and generated kernel on the same run, advanced in alternation.
    Engines {
        /// Scene file (TOML), in the plane or in space; a generated kernel must match its N,
        /// M and effects.
        scene: PathBuf,
        /// Simulated time (s), instead of the scene's output.duration.
        #[arg(long)]
        duration: Option<f64>,
        /// Simulated seconds per turn of each engine.
        #[arg(long, default_value_t = 1.0)]
        chunk: f64,
        /// Number of links, instead of the scene's chain.links (the chain's length, weight
        /// and ends kept).
        #[arg(long)]
        links: Option<usize>,
        /// Number of orders M, instead of the scene's solver.terms.
        #[arg(long)]
        terms: Option<usize>,
        /// Local error tolerance, instead of the scene's solver.tolerance.
        #[arg(long)]
        tolerance: Option<f64>,
        /// Rounds of each kernel's solve timed alone after the run, side by side (0: none,
        /// e.g. under callgrind, where they would count with the run).
        #[arg(long, default_value_t = 7)]
        kernel_rounds: usize,
    },
}

/// The workspace root (xtask lives one level below it).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask is inside the workspace")
        .to_path_buf()
}

fn parse_effects(text: &str) -> Result<EffectSet, String> {
    let mut e = EffectSet::default();
    if text.trim() == "none" || text.trim().is_empty() {
        return Ok(e);
    }
    for name in text.split(',').map(str::trim) {
        if !e.set(name) {
            return Err(format!(
                "unknown effect `{name}`: expected one of {} or none",
                EffectSet::NAMES.join(", ")
            ));
        }
    }
    Ok(e)
}

fn effects_text(e: &EffectSet) -> String {
    e.list()
}

/// The command that generates one kernel.
fn command_for(spec: &Spec) -> String {
    let dims = if spec.is_in_space() { " --dims 3" } else { "" };
    format!(
        "cargo xtask gen --links {} --terms {} --effects {}{dims}",
        spec.links,
        spec.terms,
        effects_text(&spec.effects)
    )
}

/// A registry line's optional fourth field, the coordinates per node: `dims=2` (the
/// default, also when absent) or `dims=3`.
fn parse_dims(field: Option<&str>) -> Option<usize> {
    match field {
        None | Some("dims=2") => Some(2),
        Some("dims=3") => Some(3),
        Some(_) => None,
    }
}

const REGISTRY: &str = "generated/kernels.txt";
/// The registry's text (`xtask/templates/kernels.txt`).
const REGISTRY_TEMPLATE: &str = include_str!("../templates/kernels.txt");

fn read_registry(root: &Path) -> Result<Vec<Spec>, String> {
    let text =
        std::fs::read_to_string(root.join(REGISTRY)).map_err(|e| format!("{REGISTRY}: {e}"))?;
    let mut specs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let parts: Vec<&str> = line.split_whitespace().collect();
        let bad = || {
            format!(
                "{REGISTRY}:{}: expected `links terms effects [dims=3]`, got `{line}`",
                i + 1
            )
        };
        if parts.len() != 3 && parts.len() != 4 {
            return Err(bad());
        }
        let links = parts[0].parse().map_err(|_| bad())?;
        let terms = parts[1].parse().map_err(|_| bad())?;
        let effects = parse_effects(parts[2])?;
        let dims = parse_dims(parts.get(3).copied()).ok_or_else(bad)?;
        specs.push(
            Spec::with_dims(links, terms, effects, dims)
                .map_err(|e| format!("{REGISTRY}:{}: {e}", i + 1))?,
        );
    }
    Ok(specs)
}

fn registry_text(specs: &[Spec]) -> String {
    #[derive(serde::Serialize)]
    struct Line {
        links: usize,
        terms: usize,
        effects: String,
        /// A kernel in space: the line's `dims=3`.
        space: bool,
    }
    #[derive(serde::Serialize)]
    struct Registry {
        kernels: Vec<Line>,
    }
    let kernels = specs
        .iter()
        .map(|spec| Line {
            links: spec.links,
            terms: spec.terms,
            effects: effects_text(&spec.effects),
            space: spec.is_in_space(),
        })
        .collect();
    chain_codegen::render_text("kernels.txt", REGISTRY_TEMPLATE, &Registry { kernels })
}

/// `generated/src/lib.rs`: the modules and the registry of kernels.
fn lib_text(all: &[Spec]) -> String {
    let mods: Vec<_> = all
        .iter()
        .map(|s| format_ident!("{}", s.module_name()))
        .collect();
    let all_tys: Vec<_> = all
        .iter()
        .map(|s| format_ident!("{}", s.type_name()))
        .collect();
    let in_space = space_lib_tokens(all);
    // Below, the plane's kernels (`Kernel<2>`); those in space are `in_space`'s.
    let specs: Vec<Spec> = all.iter().filter(|s| !s.is_in_space()).copied().collect();
    let specs = &specs[..];
    let tys: Vec<_> = specs
        .iter()
        .map(|s| format_ident!("{}", s.type_name()))
        .collect();
    let entries = specs.iter().filter(|s| !s.effects.beyond_seed()).map(|s| {
        let (n, m, w, l) = (s.links, s.terms, s.effects.weight, s.effects.loads);
        quote!((#n, #m, #w, #l))
    });
    let sets = specs.iter().map(|s| {
        let e = s.effects;
        let (w, l, sg, pt, fl, fr, b, am, d, sb) = (
            e.weight,
            e.loads,
            e.segments,
            e.points,
            e.free_left,
            e.free_right,
            e.buoyancy,
            e.added_mass,
            e.drag,
            e.seabed,
        );
        quote!(EffectSet {
            weight: #w,
            loads: #l,
            segments: #sg,
            points: #pt,
            free_left: #fl,
            free_right: #fr,
            buoyancy: #b,
            added_mass: #am,
            drag: #d,
            seabed: #sb,
        })
    });
    let sets: Vec<TokenStream> = sets.collect();
    let effect_entries = specs
        .iter()
        .zip(&sets)
        .filter(|(s, _)| s.effects.beyond_seed())
        .map(|(s, set)| {
            let (n, m) = (s.links, s.terms);
            quote!((#n, #m, #set))
        });
    let arms = specs.iter().zip(&tys).zip(&sets).map(|((s, ty), set)| {
        let (n, m) = (s.links, s.terms);
        quote!((#n, #m, #set) => Some(AnyKernel::#ty(Box::default())),)
    });
    let params_arms = specs.iter().zip(&tys).map(|(s, ty)| {
        if s.effects.beyond_seed() {
            quote!(AnyKernel::#ty(k) => k.set_params(p),)
        } else {
            quote!(AnyKernel::#ty(_) => Ok(()),)
        }
    });
    let tokens = quote! {
        #![no_std]
        #![cfg_attr(rustfmt, rustfmt::skip)]
        #![doc = "Fixed-size kernels generated by `cargo xtask gen`, one module per (N, M, effects) in the plane or in space (the `space_` modules); see `kernels.txt`. Each implements `chain_core::kernel::Kernel` (the plane) or `chain_core::kernel::Kernel<3>` (space), allocates nothing and builds without std (`AnyKernel` and `AnyKernel3`, which hold any of them, box it)."]

        extern crate alloc;
        use alloc::boxed::Box;

        #(pub mod #mods;)*
        #(pub use #mods::#all_tys;)*

        /// (links, terms, weight, loads) of every kernel of the seed's effects in this crate.
        pub const KERNELS: &[(usize, usize, bool, bool)] = &[#(#entries),*];

        /// (links, terms, effects) of every kernel for effects beyond the seed's.
        pub const EFFECT_KERNELS: &[(usize, usize, EffectSet)] = &[#(#effect_entries),*];

        /// Any of this crate's kernels, as one type: each on the heap, so that the type
        /// stays small whatever the largest kernel (a kernel's arrays grow with N, some
        /// 260 kB at N = 200, M = 12). Use the kernel types themselves for storage on the
        /// stack.
        #[derive(Clone, Debug)]
        pub enum AnyKernel {
            #(#tys(Box<#tys>),)*
        }

        pub use chain_core::effect_terms::EffectSet;

        /// The kernel generated for exactly these links, terms and effects, if any. A kernel
        /// for effects beyond the seed's needs its constants ([`AnyKernel::set_params`]).
        pub fn kernel_for_set(links: usize, terms: usize, set: EffectSet) -> Option<AnyKernel> {
            match (links, terms, set) {
                #(#arms)*
                _ => None,
            }
        }

        /// This crate's kernels as a `chain_core::effect_terms::KernelCatalogue`: what a coupled
        /// system (`chain_core::system::CoupledSystem::from_text_in`) or a run takes to put
        /// a line on a generated kernel where one fits.
        #[derive(Clone, Copy, Debug, Default)]
        pub struct Catalogue;

        impl chain_core::effect_terms::KernelCatalogue for Catalogue {
            type Kernel = AnyKernel;
            fn find(
                &self,
                links: usize,
                terms: usize,
                set: EffectSet,
                params: Option<&chain_core::effect_terms::EffectParams<'_>>,
            ) -> Option<AnyKernel> {
                let mut kernel = kernel_for_set(links, terms, set)?;
                match params {
                    Some(p) => kernel.set_params(p).ok().map(|_| kernel),
                    None => Some(kernel),
                }
            }
        }

        /// The kernel generated for exactly these links, terms and the seed's effects, if any.
        pub fn kernel_for(links: usize, terms: usize, weight: bool, loads: bool) -> Option<AnyKernel> {
            kernel_for_set(links, terms, EffectSet { weight, loads, ..EffectSet::default() })
        }

        /// Work to do with one concrete kernel type: code generic over the kernel is then
        /// compiled for each generated kernel's fixed sizes (see `chain_core::kernel::Shape`),
        /// which going through `AnyKernel` (run-time sizes) would lose.
        pub trait WithKernel {
            type Output;
            fn call<K: chain_core::kernel::Kernel + Clone>(self, kernel: K) -> Self::Output;
        }

        impl AnyKernel {
            /// Gives a kernel for effects its chain's constants (kernels of the seed's effects
            /// take none).
            pub fn set_params(&mut self, p: &chain_core::effect_terms::EffectParams<'_>) -> Result<(), chain_core::kernel::KernelError> {
                match self { #(#params_arms)* }
            }

            /// Hands the kernel inside, by its own type, to `work`.
            pub fn with<W: WithKernel>(self, work: W) -> W::Output {
                match self { #(AnyKernel::#tys(k) => work.call(*k),)* }
            }
        }

        impl chain_core::kernel::Kernel for AnyKernel {
            type Shape = chain_core::kernel::Dynamic;
            fn shape(&self) -> Self::Shape {
                chain_core::kernel::Dynamic { links: self.links(), terms: self.terms() }
            }
            fn links(&self) -> usize {
                match self { #(AnyKernel::#tys(k) => k.links(),)* }
            }
            fn terms(&self) -> usize {
                match self { #(AnyKernel::#tys(k) => k.terms(),)* }
            }
            fn engine(&self) -> &str {
                match self { #(AnyKernel::#tys(k) => k.engine(),)* }
            }
            fn pivot_ratio(&self) -> f64 {
                match self { #(AnyKernel::#tys(k) => k.pivot_ratio(),)* }
            }
            fn solve(&mut self, c: &chain_core::kernel::LinkConstants, s: chain_core::kernel::SeriesMut<'_>) -> Result<(), chain_core::kernel::KernelError> {
                match self { #(AnyKernel::#tys(k) => k.solve(c, s),)* }
            }
            fn solve_terms(&mut self, c: &chain_core::kernel::LinkConstants, s: chain_core::kernel::SeriesMut<'_>, terms: usize) -> Result<usize, chain_core::kernel::KernelError> {
                match self { #(AnyKernel::#tys(k) => k.solve_terms(c, s, terms),)* }
            }
            fn impact(&mut self, s: chain_core::kernel::SeriesMut<'_>, cause: chain_core::kernel::Impact, work: chain_core::kernel::JumpWork<'_>) -> Result<chain_core::kernel::Impulses, chain_core::kernel::KernelError> {
                match self { #(AnyKernel::#tys(k) => k.impact(s, cause, work),)* }
            }
        }

        #in_space
    };
    let file: syn::File = syn::parse2(tokens).expect("registry tokens parse");
    format!(
        "// @generated by `cargo xtask gen`: do not edit.\n\n{}",
        prettyplease::unparse(&file)
    )
}

/// The part of `generated/src/lib.rs` for the kernels in space (`Kernel<3>`): their table,
/// `AnyKernel3`, `kernel_in_space_for` and `WithKernel3`, beside the plane's.
fn space_lib_tokens(specs: &[Spec]) -> TokenStream {
    let space: Vec<&Spec> = specs.iter().filter(|s| s.is_in_space()).collect();
    let tys: Vec<_> = space
        .iter()
        .map(|s| format_ident!("{}", s.type_name()))
        .collect();
    let keys: Vec<TokenStream> = space
        .iter()
        .map(|s| {
            let (n, m, w, l) = (s.links, s.terms, s.effects.weight, s.effects.loads);
            quote!((#n, #m, #w, #l))
        })
        .collect();
    let core = quote!(chain_core::kernel);
    quote! {
        /// (links, terms, weight, loads) of every kernel in space (`Kernel<3>`) in this crate.
        pub const KERNELS_IN_SPACE: &[(usize, usize, bool, bool)] = &[#(#keys),*];

        /// Any of this crate's kernels in space, as one type: each on the heap, as in
        /// [`AnyKernel`]. Use the kernel types themselves for storage on the stack.
        #[derive(Clone, Debug)]
        pub enum AnyKernel3 {
            #(#tys(Box<#tys>),)*
        }

        /// The kernel in space generated for exactly these links, terms and the seed's
        /// effects, if any: what a scene in space runs on in place of
        /// `chain_core::space::SpaceKernel`, to the same numbers.
        pub fn kernel_in_space_for(links: usize, terms: usize, weight: bool, loads: bool) -> Option<AnyKernel3> {
            match (links, terms, weight, loads) {
                #(#keys => Some(AnyKernel3::#tys(Box::default())),)*
                _ => None,
            }
        }

        /// Work to do with one concrete kernel type in space, as [`WithKernel`] in the
        /// plane: the stepper is then compiled for the kernel's fixed sizes.
        pub trait WithKernel3 {
            type Output;
            fn call<K: #core::Kernel<3> + Clone>(self, kernel: K) -> Self::Output;
        }

        impl AnyKernel3 {
            /// Hands the kernel inside, by its own type, to `work`.
            pub fn with<W: WithKernel3>(self, work: W) -> W::Output {
                match self { #(AnyKernel3::#tys(k) => work.call(*k),)* }
            }
        }

        impl #core::Kernel<3> for AnyKernel3 {
            type Shape = #core::Dynamic;
            fn shape(&self) -> Self::Shape {
                #core::Dynamic { links: self.links(), terms: self.terms() }
            }
            fn links(&self) -> usize {
                match self { #(AnyKernel3::#tys(k) => k.links(),)* }
            }
            fn terms(&self) -> usize {
                match self { #(AnyKernel3::#tys(k) => k.terms(),)* }
            }
            fn engine(&self) -> &str {
                match self { #(AnyKernel3::#tys(k) => k.engine(),)* }
            }
            fn pivot_ratio(&self) -> f64 {
                match self { #(AnyKernel3::#tys(k) => k.pivot_ratio(),)* }
            }
            fn solve(&mut self, c: &#core::LinkConstants, s: #core::SeriesMut<'_, 3>) -> Result<(), #core::KernelError> {
                match self { #(AnyKernel3::#tys(k) => k.solve(c, s),)* }
            }
            fn solve_terms(&mut self, c: &#core::LinkConstants, s: #core::SeriesMut<'_, 3>, terms: usize) -> Result<usize, #core::KernelError> {
                match self { #(AnyKernel3::#tys(k) => k.solve_terms(c, s, terms),)* }
            }
        }
    }
}

/// Every file the generator owns, with the content it should have.
fn expected(specs: &[Spec]) -> Vec<(PathBuf, String, String)> {
    let mut files = Vec::new();
    for spec in specs {
        let cmd = command_for(spec);
        files.push((
            PathBuf::from(format!("generated/src/{}.rs", spec.module_name())),
            kernel_file(spec, &cmd),
            cmd,
        ));
    }
    files.push((
        PathBuf::from("generated/src/lib.rs"),
        lib_text(specs),
        "cargo xtask gen".into(),
    ));
    files.push((
        PathBuf::from(REGISTRY),
        registry_text(specs),
        "cargo xtask gen".into(),
    ));
    files
}

/// Files that differ from what the generator makes, each with the command that fixes it.
fn stale(root: &Path, specs: &[Spec]) -> Vec<(PathBuf, String)> {
    expected(specs)
        .into_iter()
        .filter(|(p, text, _)| {
            std::fs::read_to_string(root.join(p)).ok().as_deref() != Some(text.as_str())
        })
        .map(|(p, _, cmd)| (p, cmd))
        .collect()
}

fn generate(
    links: Option<usize>,
    terms: Option<usize>,
    effects: &str,
    dims: usize,
    check: bool,
) -> Result<(), String> {
    let root = root();
    let mut specs = read_registry(&root)?;
    if check {
        let bad = stale(&root, &specs);
        if bad.is_empty() {
            println!("generated/ is up to date ({} kernels)", specs.len());
            return Ok(());
        }
        let list: Vec<String> = bad
            .iter()
            .map(|(p, cmd)| format!("  {} is stale: run `{cmd}`", p.display()))
            .collect();
        return Err(format!(
            "generated files are out of date:\n{}",
            list.join("\n")
        ));
    }
    if let (Some(links), Some(terms)) = (links, terms) {
        let spec = Spec::with_dims(links, terms, parse_effects(effects)?, dims)
            .map_err(|e| e.to_string())?;
        if !specs.contains(&spec) {
            specs.push(spec);
            // The plane's kernels first, as they always were; those in space after them.
            specs.sort_by_key(|s| (s.dims, s.links, s.terms, s.effects.names().join(",")));
        }
    }
    for (p, text, _) in expected(&specs) {
        let path = root.join(&p);
        if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            std::fs::write(&path, text).map_err(|e| format!("{}: {e}", p.display()))?;
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Gen {
            links,
            terms,
            effects,
            dims,
            check,
        } => generate(links, terms, &effects, dims, check),
        Command::Accuracy {
            scene,
            out,
            repeats,
            duration,
            max_run_seconds,
        } => accuracy::report(&accuracy::Options {
            scene,
            out,
            repeats,
            duration,
            max_run_seconds,
        }),
        Command::Scaling => scaling::report(),
        Command::Space { only } => space::run(only.as_deref()),
        Command::Test => test_all(),
        Command::Effects => effects::run(),
        Command::DragCost { only, duration } => drag_cost::run(only.as_deref(), duration),
        Command::CoupledCost {
            only,
            duration,
            tolerance,
        } => coupled_cost::run(only.as_deref(), duration, tolerance),
        Command::Crossings { duration } => crossings::run_report(duration),
        Command::ReportSpeed => report_speed::report(),
        Command::Layers => layers::report(&root()),
        Command::Engines {
            scene,
            duration,
            chunk,
            links,
            terms,
            tolerance,
            kernel_rounds,
        } => engines::report(&engines::Options {
            scene,
            duration,
            chunk,
            links,
            terms,
            tolerance,
            kernel_rounds,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `cargo test --workspace`, then `python/run-tests`, from the workspace's root; stops at
/// the first that fails.
fn test_all() -> Result<(), String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // The report's tests open pages in headless Chromium: installed first when missing.
    let steps: [(&str, Vec<&str>); 3] = [
        ("tests/browser/setup", vec![]),
        (cargo.as_str(), vec!["test", "--workspace"]),
        ("python/run-tests", vec![]),
    ];
    for (program, args) in steps {
        let status = std::process::Command::new(program)
            .args(&args)
            .current_dir(&root)
            .status()
            .map_err(|e| format!("{program}: {e}"))?;
        if !status.success() {
            return Err(format!("{program} {} failed ({status})", args.join(" ")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `cargo test` fails when a checked-in generated file is stale, naming the command.
    #[test]
    fn generated_files_are_fresh() {
        let root = root();
        let specs = read_registry(&root).unwrap();
        let bad = stale(&root, &specs);
        assert!(
            bad.is_empty(),
            "stale generated files: {bad:?}; run the commands shown (or `cargo xtask gen`)"
        );
    }

    /// The shipped kernels include the seed's examples' size and another one.
    #[test]
    fn registry_has_the_seed_size_and_another() {
        let specs = read_registry(&root()).unwrap();
        let seed = Spec::new(
            10,
            5,
            EffectSet {
                weight: true,
                ..EffectSet::default()
            },
        )
        .unwrap();
        assert!(specs.contains(&seed));
        assert!(specs.iter().any(|s| s.links != 10 || s.terms != 5));
    }

    /// The shipped kernels in space are N = 10, M = 5 and N = 50, M = 12 with the weight,
    /// registered with `dims=3` after the plane's (whose lines keep their form), each
    /// regenerated by its own command.
    #[test]
    fn registry_has_the_kernels_in_space() {
        let specs = read_registry(&root()).unwrap();
        let weight = EffectSet {
            weight: true,
            ..EffectSet::default()
        };
        for (n, m) in [(10, 5), (50, 12)] {
            let spec = Spec::in_space(n, m, weight).unwrap();
            assert!(specs.contains(&spec), "N = {n}, M = {m} in space");
            assert_eq!(
                command_for(&spec),
                format!("cargo xtask gen --links {n} --terms {m} --effects weight --dims 3")
            );
        }
        let first_in_space = specs.iter().position(|s| s.is_in_space()).unwrap();
        assert!(specs[first_in_space..].iter().all(|s| s.is_in_space()));
        let text = registry_text(&specs);
        assert!(text.contains("\n10 5 weight\n") && text.contains("\n10 5 weight dims=3\n"));
        assert_eq!(parse_dims(None), Some(2));
        assert_eq!(parse_dims(Some("dims=3")), Some(3));
        assert_eq!(parse_dims(Some("3")), None);
    }
}
