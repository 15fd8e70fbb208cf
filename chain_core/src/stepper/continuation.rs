//! The series known before a subinterval's solve: each prescribed end's coordinates, each
//! load group's q and p and each point force, as Taylor series in tau of their expressions
//! (coefficient j of f(t_p + T tau) is f^(j)(t_p) T^j / j!).

use super::{StepError, Stepper};
use crate::expr::{EvalError, Expr, TaylorWork};
use crate::kernel::{Kernel, Shape, continue_coordinate};
use crate::model::{EndMotion, Model, Side, scene_coordinate};
use crate::numerics::TimePolynomial;

/// An expression with its preallocated Taylor buffers and its output series.
#[derive(Clone, Debug)]
struct TimeSeries {
    expr: Expr,
    what: String,
    work: TaylorWork,
    pub(super) out: Vec<f64>,
    /// The expression has no variable, and `out` already holds its series.
    constant: bool,
    filled: bool,
    /// A path in time that replaces the expression (a coupled end's, set by the host).
    path: Option<TimePolynomial>,
}

impl TimeSeries {
    pub(super) fn new(expr: &Expr, what: &str, len: usize) -> Self {
        Self {
            work: expr.work(len),
            expr: expr.clone(),
            what: what.to_string(),
            out: vec![0.0; len],
            constant: expr.is_constant(),
            filled: false,
            path: None,
        }
    }
    pub(super) fn fill(&mut self, t0: f64, step: f64) -> Result<(), StepError> {
        if let Some(path) = &self.path {
            path.taylor_in_time(t0, step, &mut self.out);
            return if self.out.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(StepError::Expression {
                    t: t0,
                    what: self.what.clone(),
                    source: EvalError::NonFinite { op: "the path" },
                })
            };
        }
        if self.constant && self.filled {
            // A constant's series is (c, 0, 0, ...) at any t0 and T.
            return Ok(());
        }
        self.expr
            .taylor_in_time(t0, step, &mut self.out, &mut self.work)
            .map_err(|source| StepError::Expression {
                t: t0,
                what: self.what.clone(),
                source,
            })?;
        if self.out.iter().all(|v| v.is_finite()) {
            self.filled = true;
            Ok(())
        } else {
            Err(StepError::Expression {
                t: t0,
                what: self.what.clone(),
                source: EvalError::NonFinite {
                    op: "the expression",
                },
            })
        }
    }
}

/// One load group's series (each load coordinate's, `None` where not given) and the links
/// it acts on.
#[derive(Clone, Debug)]
struct LoadSeries<const D: usize> {
    pub(super) links: Vec<usize>,
    pub(super) components: [Option<TimeSeries>; D],
}

/// The series known before each solve, from the scene's expressions, for nodes with D
/// coordinates: the prescribed ends' coordinates, each load group's components, each point
/// force.
#[derive(Clone, Debug)]
pub(super) struct KnownSeries<const D: usize> {
    /// The prescribed ends' coordinate series (left, right; each coordinate in order);
    /// `None` for a free end's.
    ends: [Option<[TimeSeries; D]>; 2],
    loads: Vec<LoadSeries<D>>,
    /// Point forces: node and series of each component given.
    node_forces: Vec<(usize, [Option<TimeSeries>; D])>,
}

impl<const D: usize> KnownSeries<D> {
    /// The expressions of `model` with their buffers for series of M = `m`: D coordinates
    /// of each end, each load and each point force, as [`scene_coordinate`] places the
    /// scene's (a coordinate the scene does not have is zero).
    pub(super) fn of(model: &Model, m: usize) -> Self {
        let physics = &model.physics;
        let pl = m + 3;
        let free = physics.free_end;
        // The scene's coordinate of coordinate i, if any ([`scene_coordinate`]).
        let scene = model.dimension();
        let source = |i: usize| {
            scene_coordinate(scene, D, i).unwrap_or_else(|| {
                panic!(
                    "a scene has no coordinate {i} of {D}: the model and the stepper disagree on D"
                )
            })
        };
        let zero = Expr::parse("0", &["t"]).expect("0 is an expression");
        let end = |side: Side, e: &EndMotion, prefix: &str| {
            (free != Some(side)).then(|| {
                core::array::from_fn(|i| match source(i).and_then(|c| e.coordinate(c)) {
                    Some((name, expr)) => TimeSeries::new(expr, &format!("{prefix}.{name}"), pl),
                    None => TimeSeries::new(&zero, &format!("{prefix} (out of its plane)"), pl),
                })
            })
        };
        let ends = [
            end(Side::Left, &model.left, "left"),
            end(Side::Right, &model.right, "right"),
        ];
        let component = |c: Option<(&str, Option<&Expr>)>, what: &str| {
            let (name, expr) = c?;
            expr.map(|e| TimeSeries::new(e, &format!("{what}.{name}"), m + 1))
        };
        let node_forces = physics
            .points
            .iter()
            .enumerate()
            .filter(|(_, b)| b.fx.is_some() || b.fy.is_some())
            .map(|(i, b)| {
                let what = format!("points[{i}]");
                let force = |c: usize| component(source(c).and_then(|c| b.force(c)), &what);
                (b.node, core::array::from_fn(force))
            })
            .collect();
        let loads = model
            .loads
            .iter()
            .enumerate()
            .map(|(i, load)| {
                let what = format!("loads[{i}]");
                let part = |c: usize| component(source(c).and_then(|c| load.component(c)), &what);
                LoadSeries {
                    links: load.links.clone(),
                    components: core::array::from_fn(part),
                }
            })
            .collect();
        Self {
            ends,
            loads,
            node_forces,
        }
    }

    /// The ends' paths of `other` (of the same scene).
    pub(super) fn copy_paths_from(&mut self, other: &KnownSeries<D>) {
        for (to, from) in self.ends.iter_mut().zip(&other.ends) {
            if let (Some(to), Some(from)) = (to, from) {
                for (to, from) in to.iter_mut().zip(from) {
                    to.path = from.path;
                }
            }
        }
    }

    /// Replaces the expressions of the prescribed end at `side` by the paths `path`, one
    /// per coordinate (a coupled end's motion over the host's step); false when that end
    /// is free.
    pub(super) fn set_end_path(&mut self, side: Side, path: [TimePolynomial; D]) -> bool {
        let end = match side {
            Side::Left => &mut self.ends[0],
            Side::Right => &mut self.ends[1],
        };
        match end {
            Some(coordinates) => {
                for (c, p) in coordinates.iter_mut().zip(path) {
                    c.path = Some(p);
                }
                true
            }
            None => false,
        }
    }
}

impl<K: Kernel<D>, const D: usize> Stepper<K, D> {
    /// Continuation (Eq. 22 at tau = 1): the moving nodes' position and velocity at the end
    /// of the last solved subinterval become orders 0 and 1 of the next, and after an
    /// event's cut the velocities (held as T v) go to the resumed trial T.
    pub(super) fn continue_series(&mut self) {
        let pl = self.kernel.shape().position_len();
        if self.solved {
            // Continuation: position and velocity at tau = 1 become orders 0 and 1.
            for k in self.moving.clone() {
                for c in &mut self.series.pos {
                    continue_coordinate(&mut c[k * pl..(k + 1) * pl]);
                }
            }
        }
        self.solved = false;
        if let Some(trial) = self.resume.take() {
            self.retrial(trial);
        }
    }

    /// Makes `trial` the next subinterval's T: the moving nodes' velocities, held as T v
    /// (order 1), go to it.
    pub(super) fn retrial(&mut self, trial: f64) {
        let pl = self.kernel.shape().position_len();
        let ratio = trial / self.step;
        for k in self.moving.clone() {
            for c in &mut self.series.pos {
                c[k * pl + 1] *= ratio;
            }
        }
        self.step = trial;
    }

    /// The series known before the solve of the subinterval starting at `t0` with the
    /// present T: the prescribed ends' coordinates, the distributed loads summed over their
    /// groups, the point forces.
    pub(super) fn fill_known(&mut self, t0: f64) -> Result<(), StepError> {
        let shape = self.kernel.shape();
        let (n, pl) = (shape.links(), shape.position_len());
        let step = self.step;
        for (end, k) in self.known.ends.iter_mut().zip([0, n]) {
            let Some(coordinates) = end else { continue };
            for (c, coords) in coordinates.iter_mut().zip(&mut self.series.pos) {
                c.fill(t0, step)?;
                coords[k * pl..(k + 1) * pl].copy_from_slice(&c.out);
            }
        }
        if !self.known.loads.is_empty() {
            let fl = shape.force_len();
            for dst in &mut self.series.load {
                dst.fill(0.0);
            }
            for load in &mut self.known.loads {
                for (series, dst) in load.components.iter_mut().zip(&mut self.series.load) {
                    if let Some(series) = series {
                        series.fill(t0, step)?;
                        for &l in &load.links {
                            for (d, v) in dst[l * fl..(l + 1) * fl].iter_mut().zip(&series.out) {
                                *d += v;
                            }
                        }
                    }
                }
            }
        }
        if !self.known.node_forces.is_empty() {
            let fl = shape.force_len();
            for dst in &mut self.series.points.force {
                dst.fill(0.0);
            }
            for (k, components) in &mut self.known.node_forces {
                for (series, dst) in components.iter_mut().zip(&mut self.series.points.force) {
                    if let Some(series) = series {
                        series.fill(t0, step)?;
                        for (d, v) in dst[*k * fl..(*k + 1) * fl].iter_mut().zip(&series.out) {
                            *d += v;
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
