//! Every invalid scene ends in a one-line error that names the key and the reason.

use crate::common;

use chain_core::initial::initial_state;
use chain_core::scene::parse_scene;
use common::example1;

/// Parses (and builds the initial state of) a scene; returns the error text.
fn error_of(text: &str) -> String {
    match parse_scene(text) {
        Err(e) => e.to_string(),
        Ok(s) => match initial_state(&s.model, &s.initial) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("scene was accepted:\n{text}"),
        },
    }
}

fn base() -> String {
    example1(5, 0.0125, 10.0, 0.1)
}

/// (description, replace this, by this, the error must start with, and contain)
const CASES: &[(&str, &str, &str, &str, &str)] = &[
    (
        "negative axial stiffness",
        "links = 10",
        "links = 10\naxial_stiffness = -1e8",
        "chain.axial_stiffness",
        "-100000000",
    ),
    (
        "unknown key",
        "links = 10",
        "links = 10\ncolour = \"red\"",
        "chain.colour",
        "unknown field `colour`",
    ),
    (
        "unknown table",
        "[solver]",
        "[solvr]\nterms = 1\n[solver]",
        "solvr",
        "unknown field `solvr`",
    ),
    (
        "wrong type",
        "links = 10",
        "links = \"ten\"",
        "chain.links",
        "invalid type",
    ),
    (
        "float links",
        "links = 10",
        "links = 10.5",
        "chain.links",
        "invalid type",
    ),
    (
        "one link",
        "links = 10",
        "links = 1",
        "chain.links",
        "at least 2",
    ),
    (
        "zero length",
        "length = 47.0",
        "length = 0.0",
        "chain.length",
        "positive",
    ),
    (
        "negative length",
        "length = 47.0",
        "length = -47.0",
        "chain.length",
        "positive",
    ),
    (
        "zero weight",
        "weight = 50.0",
        "weight = 0",
        "chain.weight",
        "positive",
    ),
    (
        "negative weight",
        "weight = 50.0",
        "weight = -5",
        "chain.weight",
        "positive",
    ),
    ("no weight", "weight = 50.0", "", "chain.weight", "missing"),
    (
        "weight and mass",
        "weight = 50.0",
        "weight = 50.0\nmass = 5.0",
        "chain.mass",
        "not both",
    ),
    (
        "weight without gravity",
        "gravity = 9.81",
        "gravity = 0",
        "chain.weight",
        "gravity = 0",
    ),
    (
        "negative gravity",
        "gravity = 9.81",
        "gravity = -9.81",
        "chain.gravity",
        "negative",
    ),
    (
        "NaN length",
        "length = 47.0",
        "length = nan",
        "chain.length",
        "finite",
    ),
    (
        "infinite weight",
        "weight = 50.0",
        "weight = inf",
        "chain.weight",
        "finite",
    ),
    ("NaN end", "x = \"0\"", "x = nan", "left.x", "finite"),
    (
        "zero step",
        "step = 0.0125",
        "step = 0",
        "solver.step",
        "positive",
    ),
    (
        "negative step",
        "step = 0.0125",
        "step = -0.01",
        "solver.step",
        "positive",
    ),
    (
        "NaN step",
        "step = 0.0125",
        "step = nan",
        "solver.step",
        "finite",
    ),
    (
        "zero terms",
        "terms = 5",
        "terms = 0",
        "solver.terms",
        "1..=32",
    ),
    (
        "too many terms",
        "terms = 5",
        "terms = 33",
        "solver.terms",
        "1..=32",
    ),
    (
        "step and tolerance",
        "step = 0.0125",
        "step = 0.0125\ntolerance = 1e-10",
        "solver.tolerance",
        "not both",
    ),
    (
        "neither step nor tolerance",
        "step = 0.0125",
        "",
        "solver.step",
        "solver.tolerance",
    ),
    (
        "max_step with a fixed step",
        "step = 0.0125",
        "step = 0.0125\nmax_step = 0.1",
        "solver.max_step",
        "only with solver.tolerance",
    ),
    (
        "zero tolerance",
        "step = 0.0125",
        "tolerance = 0",
        "solver.tolerance",
        "positive",
    ),
    (
        "tolerance below round-off",
        "step = 0.0125",
        "tolerance = 1e-20",
        "solver.tolerance",
        "round-off",
    ),
    (
        "tolerance of one",
        "step = 0.0125",
        "tolerance = 1.0",
        "solver.tolerance",
        "1e-15..1",
    ),
    (
        "negative max_step",
        "step = 0.0125",
        "tolerance = 1e-8\nmax_step = -1",
        "solver.max_step",
        "positive",
    ),
    (
        "fixed step without terms",
        "terms = 5\n",
        "",
        "solver.terms",
        "missing",
    ),
    (
        "absurdly many rows",
        "interval = 0.1",
        "interval = 1e-300",
        "output.interval",
        "more than 1e9",
    ),
    (
        "zero interval",
        "interval = 0.1",
        "interval = 0",
        "output.interval",
        "positive",
    ),
    (
        "negative duration",
        "duration = 10",
        "duration = -1",
        "output.duration",
        "positive",
    ),
    (
        "missing section",
        "[solver]\nterms = 5\nstep = 0.0125\n",
        "",
        "scene",
        "missing field `solver`",
    ),
    (
        "bad TOML",
        "links = 10",
        "links = = 10",
        "line 3, column",
        "invalid TOML",
    ),
    (
        "expression syntax",
        "30 + 5*cos(0.5*t)",
        "30 + * 5",
        "right.x",
        "column 6",
    ),
    (
        "unbalanced parenthesis",
        "20 + 3*cos(1.25*t)",
        "20 + 3*cos(1.25*t",
        "right.y",
        "column",
    ),
    (
        "unknown function",
        "30 + 5*cos(0.5*t)",
        "30 + 5*cosh(0.5*t)",
        "right.x",
        "unknown function",
    ),
    (
        "unknown variable",
        "30 + 5*cos(0.5*t)",
        "30 + 5*cos(0.5*s)",
        "right.x",
        "unknown",
    ),
    (
        "chord longer than the chain",
        "30 + 5*cos(0.5*t)",
        "55",
        "initial.shape",
        "not less than the chain length",
    ),
    (
        "vertical ends",
        "30 + 5*cos(0.5*t)",
        "0*t",
        "initial.shape",
        "vertically aligned",
    ),
    (
        "end not defined at 0",
        "20 + 3*cos(1.25*t)",
        "20 + ln(t)",
        "right",
        "cannot be evaluated at t = 0",
    ),
    (
        "node out of range",
        "interval = 0.1",
        "interval = 0.1\nnode = 12",
        "output.node",
        "not in 1..=11",
    ),
    (
        "unknown shape",
        "[solver]",
        "[initial]\nshape = \"parabola\"\n[solver]",
        "initial.shape",
        "unknown shape",
    ),
    (
        "explicit without x",
        "[solver]",
        "[initial]\nshape = \"explicit\"\n[solver]",
        "initial.x",
        "missing",
    ),
    (
        "load on a missing link",
        "[solver]",
        "[[loads]]\nlinks = [11]\nq = 1\n[solver]",
        "loads[0].links",
        "not in 1..=10",
    ),
    (
        "load without q or p",
        "[solver]",
        "[[loads]]\nlinks = [1]\n[solver]",
        "loads[0]",
        "needs q or p",
    ),
    (
        "load expression",
        "[solver]",
        "[[loads]]\nq = \"sin(\"\n[solver]",
        "loads[0].q",
        "column",
    ),
    (
        "segments with chain.links",
        "[left]",
        "[[segments]]\nlinks = 4\nlength = 20.0\nweight = 50.0\n[left]",
        "chain.links",
        "with [[segments]]",
    ),
    (
        "segment without weight",
        "links = 10\nlength = 47.0\nweight = 50.0\ngravity = 9.81\n",
        "gravity = 9.81\n[[segments]]\nlinks = 4\nlength = 20.0\n",
        "segments[0].weight",
        "missing",
    ),
    (
        "segment of no links",
        "links = 10\nlength = 47.0\nweight = 50.0\ngravity = 9.81\n",
        "gravity = 9.81\n[[segments]]\nlinks = 0\nlength = 20.0\nweight = 5.0\n",
        "segments[0].links",
        "must be in 1..=1000000",
    ),
    (
        "free end with motion",
        "[right]",
        "[right]\nfree = true",
        "right.x",
        "a free end has no prescribed motion",
    ),
    (
        "prescribed end without motion",
        "[left]\nx = \"0\"",
        "[left]",
        "left.x",
        "or left.free = true",
    ),
    (
        "point body at a prescribed end",
        "[solver]",
        "[[points]]\nnode = 11\nmass = 5.0\n[solver]",
        "points[0].node",
        "prescribed end",
    ),
    (
        "point body off the chain",
        "[solver]",
        "[[points]]\nnode = 12\nmass = 5.0\n[solver]",
        "points[0].node",
        "not in 1..=11",
    ),
    (
        "empty point body",
        "[solver]",
        "[[points]]\nnode = 5\n[solver]",
        "points[0]",
        "needs a mass",
    ),
    (
        "negative point mass",
        "[solver]",
        "[[points]]\nnode = 5\nmass = -1.0\n[solver]",
        "points[0].mass",
        "must not be negative",
    ),
    (
        "added mass without water",
        "[solver]",
        "[added_mass]\ncoefficient = 1.0\n[solver]",
        "added_mass",
        "needs [water]",
    ),
    (
        "drag without water",
        "[solver]",
        "[drag]\nnormal = 1.2\n[solver]",
        "drag",
        "needs [water]",
    ),
    (
        "drag without diameter",
        "[solver]",
        "[water]\n[drag]\nnormal = 1.2\n[solver]",
        "drag",
        "hydrodynamic diameter",
    ),
    (
        "current without drag",
        "[solver]",
        "[water]\n[current]\nx = 1.0\n[solver]",
        "current",
        "needs [drag]",
    ),
    (
        "current expression",
        "gravity = 9.81\n",
        "gravity = 9.81\ndiameter = 0.1\n[water]\n[drag]\n[current]\nx = \"1 + x\"\n",
        "current.x",
        "allowed variables: y, t",
    ),
    (
        "water density",
        "[solver]",
        "[water]\ndensity = 0.0\n[solver]",
        "water.density",
        "must be positive",
    ),
    (
        "seabed with a fixed step",
        "[solver]",
        "[seabed]\nheight = -10.0\n[solver]",
        "seabed",
        "needs solver.tolerance",
    ),
    (
        "slack links with a fixed step",
        "[solver]",
        "[slack]\n[solver]",
        "slack",
        "needs solver.tolerance",
    ),
    (
        "restitution above 1",
        "[solver]",
        "[slack]\nrestitution = 1.5\n[solver]",
        "slack.restitution",
        "must be in 0..=1",
    ),
    (
        "seabed height not finite",
        "[solver]",
        "[seabed]\nheight = nan\n[solver]",
        "seabed.height",
        "must be a finite number",
    ),
    (
        "seabed without its height",
        "[solver]",
        "[seabed]\n[solver]",
        "seabed",
        "missing field `height`",
    ),
    (
        "slack links with drag",
        "[solver]",
        "[water]\n[drag]\n[slack]\n[solver]",
        "slack",
        "not combined with [drag]",
    ),
    (
        "a catenary below the seabed that crosses the water surface",
        "[solver]\nterms = 5\nstep = 0.0125",
        "[water]\nlevel = 10.0\n[seabed]\nheight = -1.0\n[solver]\ntolerance = 1e-9",
        "initial.shape",
        "reaches below the seabed, and the static shape on the bed is computed only for a line wholly under water or wholly dry",
    ),
];

#[test]
fn each_bad_input_names_its_key() {
    for &(what, from, to, key, fragment) in CASES {
        let text = base();
        assert!(text.contains(from), "{what}: base scene lacks {from:?}");
        let msg = error_of(&text.replacen(from, to, 1));
        assert!(!msg.contains('\n'), "{what}: error is not one line: {msg}");
        assert!(
            msg.starts_with(key),
            "{what}: error {msg:?} does not start with {key:?}"
        );
        assert!(
            msg.contains(fragment),
            "{what}: error {msg:?} lacks {fragment:?}"
        );
    }
}

/// Explicit initial data that violate Eq. (15) or (16) by more than 1e-9 a are refused;
/// data within it are accepted.
#[test]
fn explicit_initial_data_are_checked() {
    let head = "[chain]\nlinks = 2\nlength = 2.0\nweight = 10\n[left]\nx = 0\ny = 0\n[right]\nx = \"1.2 + 0.5*t\"\ny = 0\n[solver]\nterms = 3\nstep = 0.01\n[output]\nduration = 0.1\ninterval = 0.05\n";
    // Node 2 at (0.6, -0.8): both links are 1 m long.
    let good = format!("{head}[initial]\nx = [0, 0.6, 1.2]\ny = [0, -0.8, 0]\n");
    let s = parse_scene(&good).unwrap();
    if let Err(e) = initial_state(&s.model, &s.initial) {
        panic!("consistent positions refused: {e}");
    }
    let long = format!("{head}[initial]\nx = [0, 0.6, 1.2]\ny = [0, -0.8000001, 0]\n");
    assert!(error_of(&long).contains("Eq. 15"), "{}", error_of(&long));
    let off_end = format!("{head}[initial]\nx = [0, 0.6, 1.3]\ny = [0, -0.8, 0]\n");
    assert!(error_of(&off_end).contains("prescribed end position"));
    let short_list = format!("{head}[initial]\nx = [0, 1.2]\ny = [0, 0]\n");
    assert!(error_of(&short_list).starts_with("initial.x: needs 3 values"));
    // Right end moves at 0.5 m/s along x; node 2 must then move so both links keep length:
    // v2 = (0.25, 0.1875) satisfies Eq. 16 for both links; (0.25, 0.1) does not.
    let ok_v = format!(
        "{head}[initial]\nx = [0, 0.6, 1.2]\ny = [0, -0.8, 0]\nvx = [0, 0.25, 0.5]\nvy = [0, 0.1875, 0]\n"
    );
    let s = parse_scene(&ok_v).unwrap();
    if let Err(e) = initial_state(&s.model, &s.initial) {
        panic!("consistent velocities refused: {e}");
    }
    let bad_v = format!(
        "{head}[initial]\nx = [0, 0.6, 1.2]\ny = [0, -0.8, 0]\nvx = [0, 0.25, 0.5]\nvy = [0, 0.1, 0]\n"
    );
    assert!(error_of(&bad_v).contains("Eq. 16"), "{}", error_of(&bad_v));
    let bad_end_v = format!(
        "{head}[initial]\nx = [0, 0.6, 1.2]\ny = [0, -0.8, 0]\nvx = [0, 0.25, 0.4]\nvy = [0, 0.1875, 0]\n"
    );
    assert!(error_of(&bad_end_v).contains("prescribed end velocity"));
}

/// A kernel that solves like the generic one and then spoils one coefficient: the pin force
/// V at node 3, order 2 (a stand-in for any arithmetic that goes wrong), to check what the
/// stepper says about a value that is not finite.
struct Spoiled(chain_core::kernel::GenericKernel);

impl chain_core::kernel::Kernel for Spoiled {
    type Shape = chain_core::kernel::Dynamic;
    fn shape(&self) -> Self::Shape {
        self.0.shape()
    }
    fn links(&self) -> usize {
        self.0.links()
    }
    fn terms(&self) -> usize {
        self.0.terms()
    }
    fn solve(
        &mut self,
        c: &chain_core::kernel::LinkConstants,
        s: chain_core::kernel::SeriesMut<'_>,
    ) -> Result<(), chain_core::kernel::KernelError> {
        let fl = self.0.terms() + 1;
        let mut s = s;
        self.0.solve(c, s.reborrow())?;
        s.force[1][2 * fl + 2] = f64::NAN;
        Ok(())
    }
    fn engine(&self) -> &str {
        "spoiled"
    }
    fn pivot_ratio(&self) -> f64 {
        self.0.pivot_ratio()
    }
}

/// A value that is not finite is named by quantity, node and order, and the advice fits
/// the stepping: a fixed step's names solver.step and solver.terms, a tolerance-driven
/// run's says what was tried (and does not tell the user to reduce a step they did not set).
#[test]
fn a_value_that_is_not_finite_is_named() {
    use chain_core::kernel::{GenericKernel, Kernel};
    use chain_core::stepper::{Stepper, Stepping};
    let s = common::scene(&common::example1(5, 0.0125, 1.0, 0.1));
    let init = chain_core::initial::initial_state(&s.model, &s.initial).unwrap();
    for stepping in [
        Stepping::Fixed { step: 0.0125 },
        Stepping::Adaptive {
            tolerance: 1e-9,
            max_step: 1.0,
        },
    ] {
        let kernel = Spoiled(GenericKernel::new(10, 5));
        assert_eq!(kernel.links(), 10);
        let mut stepper = Stepper::with_stepping(&s.model, kernel, &init.state, stepping);
        let err = stepper.advance().unwrap_err().to_string();
        assert!(
            err.starts_with("at t = 0 s: the pin force at node 3 (order 2) is no longer finite"),
            "{err}"
        );
        match stepping {
            Stepping::Fixed { .. } => {
                assert!(
                    err.contains("solver.step") && err.contains("solver.terms"),
                    "{err}"
                )
            }
            Stepping::Adaptive { .. } => assert!(
                err.contains("tolerance-driven") && !err.contains("reduce solver.step"),
                "{err}"
            ),
        }
    }
}
