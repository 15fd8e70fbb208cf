//! Generated kernels in space (`generated::SpaceKernelN10M5Weight`,
//! `generated::SpaceKernelN50M12Weight`, and one with distributed loads expanded here by
//! `chain_solver!(.., dims = 3)`) against the hand-written kernel in space
//! (`chain_core::space::SpaceKernel`) over whole tolerance-driven runs, through the one
//! stepper (`Stepper::<K, 3>`) and run loop. A generated kernel performs `SpaceKernel`'s
//! operations in the same order, less products with a structural zero (which change at
//! most the sign of an exact zero), so the runs take the same steps and give the same
//! numbers: every series coefficient after every subinterval and every output row are
//! compared bit for bit (`f64::to_bits`), and where the data are planar (exact zeros
//! whose sign a left-out product may flip) with `==`.

use chain_core::initial::initial_state_in_space;
use chain_core::kernel::{Kernel, Series};
use chain_core::run::{Observer, Row, RunOptions, run};
use chain_core::scene::{Scene, parse_scene};
use chain_core::space::SpaceKernel;
use chain_core::stepper::Stepper;

chain_macros::chain_solver!(links = 6, terms = 8, effects = [weight, loads], dims = 3);

/// One output row: t, nodes, pin forces.
type RowValues = (f64, Vec<[f64; 3]>, Vec<[f64; 3]>);

/// Every output row of a run.
struct Rows(Vec<RowValues>);

impl Observer<3> for Rows {
    fn row(&mut self, r: &Row<'_, 3>) -> Result<(), String> {
        self.0.push((r.t, r.nodes.to_vec(), r.forces.to_vec()));
        Ok(())
    }
}

fn scene(text: &str) -> Scene {
    parse_scene(text).unwrap_or_else(|e| panic!("{e}"))
}

/// `scenes/example1_space.toml` with `links` links and M = `terms`.
fn example1_space(links: usize, terms: usize) -> String {
    let text = include_str!("../../../scenes/example1_space.toml");
    assert!(text.contains("links = 10\n") && text.contains("terms = 12\n"));
    text.replace("links = 10\n", &format!("links = {links}\n"))
        .replace("terms = 12\n", &format!("terms = {terms}\n"))
}

/// Values whose bits differ, and values that differ as numbers (`!=`: a zero of either
/// sign is equal to the other), between two series.
fn series_differences(a: &Series<3>, b: &Series<3>) -> (usize, usize) {
    let (mut bits, mut values) = (0, 0);
    for i in 0..3 {
        let pairs = a.pos[i].iter().zip(&b.pos[i]);
        for (x, y) in pairs.chain(a.force[i].iter().zip(&b.force[i])) {
            bits += usize::from(x.to_bits() != y.to_bits());
            values += usize::from(x != y);
        }
    }
    (bits, values)
}

/// What a lockstep run of the two kernels found.
struct Lockstep {
    subintervals: u64,
    /// Series values whose bits differ, and that differ as numbers, over every subinterval.
    bits: usize,
    values: usize,
}

/// The scene's stepper on `SpaceKernel` and on `kernel`, advanced together until
/// `duration`, their whole series (positions and pin forces, every coordinate, node and
/// order) compared after every subinterval; the two must take the same steps.
fn lockstep<K: Kernel<3>>(s: &Scene, kernel: K, duration: f64) -> Lockstep {
    let init = initial_state_in_space(&s.model, &s.initial).unwrap_or_else(|e| panic!("{e}"));
    let hand = SpaceKernel::new(s.model.chain.links, s.solver.terms);
    let mut a = Stepper::with_settings(&s.model, hand, &init.state, &s.solver);
    let mut b = Stepper::with_settings(&s.model, kernel, &init.state, &s.solver);
    let mut out = Lockstep {
        subintervals: 0,
        bits: 0,
        values: 0,
    };
    while a.next_start() < duration {
        a.advance().unwrap_or_else(|e| panic!("hand-written: {e}"));
        b.advance().unwrap_or_else(|e| panic!("generated: {e}"));
        assert_eq!(a.span(), b.span(), "not the same subinterval");
        let (bits, values) = series_differences(a.series(), b.series());
        out.bits += bits;
        out.values += values;
        out.subintervals += 1;
    }
    out
}

/// The scene's whole run (`chain_core::run::run`, its output rows) on `kernel`.
fn rows<K: Kernel<3>>(s: &Scene, kernel: K) -> Rows {
    let init = initial_state_in_space(&s.model, &s.initial).unwrap_or_else(|e| panic!("{e}"));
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

/// Output values (nodes and pin forces) whose bits differ between two runs with the same
/// rows.
fn row_differences(a: &Rows, b: &Rows) -> usize {
    assert_eq!(a.0.len(), b.0.len(), "not the same output rows");
    let mut bits = 0;
    for (ra, rb) in a.0.iter().zip(&b.0) {
        assert_eq!(ra.0.to_bits(), rb.0.to_bits());
        let nodes = ra.1.iter().zip(&rb.1);
        for (p, q) in nodes.chain(ra.2.iter().zip(&rb.2)) {
            bits += (0..3).filter(|&i| p[i].to_bits() != q[i].to_bits()).count();
        }
    }
    bits
}

/// `scenes/example1_space.toml`'s motion (the fairlead in all three axes, tolerance 1e-10)
/// at N = 10 and M = 5, its 20 s: the generated kernel in space and `SpaceKernel` take the
/// same subintervals, and every series coefficient after every one and every output value
/// has the same bits. Bound: zero differing bits (the same operations in the same order).
#[test]
fn example1_in_space_at_m5_is_the_space_kernels_to_the_bit() {
    let s = scene(&example1_space(10, 5));
    let found = lockstep(&s, generated::SpaceKernelN10M5Weight::new(), 20.0);
    eprintln!(
        "example 1 in space, N = 10, M = 5: {} subintervals, {} differing bits",
        found.subintervals, found.bits
    );
    assert!(found.subintervals > 1000);
    assert_eq!((found.bits, found.values), (0, 0));
    let hand = rows(&s, SpaceKernel::new(10, 5));
    let generated = rows(&s, generated::SpaceKernelN10M5Weight::new());
    assert_eq!(row_differences(&hand, &generated), 0);
    assert_eq!(hand.0.len(), 201);
}

/// Both ends of a 50-link chain moving in all three axes (the anchor on a small orbit, the
/// fairlead sweeping metres across the vertical plane the line starts in), tolerance 1e-10
/// at M = 12, 10 s: the generated kernel in space (N = 50, M = 12) and `SpaceKernel` give
/// the same series after every subinterval and the same output rows, to the bit. Bound:
/// zero differing bits.
#[test]
fn fifty_links_moving_in_three_axes_at_m12_are_the_space_kernels_to_the_bit() {
    let text = "[chain]\nlinks = 50\nlength = 47.0\nweight = 50.0\ngravity = 9.81\n\
        [left]\nx = \"0.6*sin(0.9*t)\"\ny = \"1.2*sin(0.6*t + 0.3)\"\nz = \"0.8*sin(1.1*t + 1)\"\n\
        [right]\nx = \"30 + 5*sin(0.5*t + 1.2)\"\ny = \"2 + 4*sin(0.7*t)\"\nz = \"20 + 3*sin(1.25*t + 0.4)\"\n\
        [solver]\nterms = 12\ntolerance = 1e-10\n\
        [output]\nduration = 10.0\ninterval = 0.1\n";
    let s = scene(text);
    let found = lockstep(&s, generated::SpaceKernelN50M12Weight::new(), 10.0);
    eprintln!(
        "50 links, three axes, M = 12: {} subintervals, {} differing bits",
        found.subintervals, found.bits
    );
    assert!(found.subintervals > 100);
    assert_eq!((found.bits, found.values), (0, 0));
    let hand = rows(&s, SpaceKernel::new(50, 12));
    let generated = rows(&s, generated::SpaceKernelN50M12Weight::new());
    assert_eq!(row_differences(&hand, &generated), 0);
}

/// Distributed loads in all three directions on part of the chain, varying in time, on a
/// kernel with loads expanded by `chain_solver!(links = 6, terms = 8, effects = [weight,
/// loads], dims = 3)`: the same series as `SpaceKernel`'s after every subinterval, to the
/// bit, over 10 s at tolerance 1e-10; and a solve of fewer orders than M
/// (`Kernel::solve_terms`, as a subinterval forced short takes) gives `SpaceKernel`'s
/// orders too. Bound: zero differing bits.
#[test]
fn loads_in_space_on_a_macro_kernel_are_the_space_kernels_to_the_bit() {
    let text = "[chain]\nlinks = 6\nlength = 12.0\nweight = 40.0\n\
        [left]\nx = 0\ny = 0\nz = 0\n\
        [right]\nx = \"8 + sin(0.7*t)\"\ny = \"1.5*sin(0.4*t)\"\nz = \"3 + 0.5*cos(1.1*t)\"\n\
        [[loads]]\nlinks = [2, 3, 4]\nfx = \"30*sin(0.8*t)\"\nfy = \"-20 + t\"\nfz = \"15*cos(0.3*t)\"\n\
        [solver]\nterms = 8\ntolerance = 1e-10\n\
        [output]\nduration = 10.0\ninterval = 0.1\n";
    let s = scene(text);
    assert!(s.model.effects().loads);
    let found = lockstep(&s, SpaceKernelN6M8WeightLoads::new(), 10.0);
    eprintln!(
        "loads in space, N = 6, M = 8: {} subintervals, {} differing bits",
        found.subintervals, found.bits
    );
    assert!(found.subintervals > 100);
    assert_eq!((found.bits, found.values), (0, 0));
    // Fewer orders than M on the last subinterval's series.
    let init = initial_state_in_space(&s.model, &s.initial).unwrap();
    let mut stepper =
        Stepper::with_settings(&s.model, SpaceKernel::new(6, 8), &init.state, &s.solver);
    for _ in 0..20 {
        stepper.advance().unwrap();
    }
    let c = *stepper.constants();
    let (mut a, mut b) = (stepper.series().clone(), stepper.series().clone());
    let solved_a = SpaceKernel::new(6, 8).solve_terms(&c, a.view(), 5).unwrap();
    let mut kernel = SpaceKernelN6M8WeightLoads::new();
    let solved_b = kernel.solve_terms(&c, b.view(), 5).unwrap();
    assert_eq!((solved_a, solved_b), (5, 5));
    assert_eq!(series_differences(&a, &b), (0, 0));
}

/// Example 1 written in space in the plane y = 0 (every y, every y force and every y row
/// of the matrix an exact zero): the generated kernel in space gives `SpaceKernel`'s
/// subintervals and series, equal as numbers (`==`) in every coefficient over 10 s; their
/// bits may differ only in the sign of an exact zero, where a product with a structural
/// zero that the generated kernel leaves out would have added a zero of the other sign
/// (counted and printed).
#[test]
fn planar_data_in_space_are_the_space_kernels_as_numbers() {
    let text = example1_space(10, 5)
        .replace("y = \"4*sin(0.35*t)\"", "y = \"0\"")
        .replace("duration = 20.0", "duration = 10.0");
    let s = scene(&text);
    let found = lockstep(&s, generated::SpaceKernelN10M5Weight::new(), 10.0);
    eprintln!(
        "planar data in space: {} subintervals, {} values with other bits (signs of zeros), {} other values",
        found.subintervals, found.bits, found.values
    );
    assert!(found.subintervals > 500);
    assert_eq!(found.values, 0);
}

/// `chain run` of a scene in space (example 1 in space at M = 5, 5 s) picks the generated
/// kernel in space with `--engine auto` and `generated`, names it in summary.json's
/// `solver.engine`, and writes the very files of `--engine generic` (nodes.csv and
/// forces.csv byte for byte); `--engine generated` without a matching kernel (the shipped
/// scene's M = 12 at N = 10) is an error that names the command generating one.
#[test]
fn chain_run_in_space_uses_the_generated_kernel_when_one_matches() {
    use chain_cli::{Engine, RunArgs};
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("space_generated");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("example1_space_m5.toml");
    std::fs::write(&scene, example1_space(10, 5)).unwrap();
    let run_with = |engine: Engine, scene: &std::path::Path, name: &str| {
        let args = RunArgs {
            scene: scene.to_path_buf(),
            out: dir.join(name),
            duration: Some(5.0),
            progress: false,
            engine,
            report: false,
        };
        chain_cli::run(&args).map(|o| {
            assert!(o.completed, "{:?}", o.error);
            o.summary["solver"]["engine"].as_str().unwrap().to_string()
        })
    };
    let auto = run_with(Engine::Auto, &scene, "auto").unwrap();
    let forced = run_with(Engine::Generated, &scene, "generated").unwrap();
    let generic = run_with(Engine::Generic, &scene, "generic").unwrap();
    assert_eq!(
        (auto.as_str(), generic.as_str()),
        ("generated space_n10_m5_weight", "generic")
    );
    assert_eq!(forced, auto);
    for file in ["nodes.csv", "forces.csv"] {
        let read = |name: &str| std::fs::read(dir.join(name).join(file)).unwrap();
        assert!(read("auto") == read("generic"), "{file} differs");
    }
    let shipped =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/example1_space.toml");
    let err = run_with(Engine::Generated, &shipped, "none")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no generated kernel in space for N = 10, M = 12")
            && err.contains("cargo xtask gen --links 10 --terms 12 --effects weight --dims 3"),
        "{err}"
    );
}
