//! The series known before a subinterval's solve: each prescribed end's coordinates, each
//! load group's q and p and each point force, as Taylor series in tau of their expressions
//! (coefficient j of f(t_p + T tau) is f^(j)(t_p) T^j / j!).

use super::{StepError, Stepper};
use crate::expr::{EvalError, Expr, TaylorWork};
use crate::kernel::{Kernel, Shape, continue_coordinate};
use crate::model::{Model, Side};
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

/// One load group's series and the links it acts on.
#[derive(Clone, Debug)]
struct LoadSeries {
    pub(super) links: Vec<usize>,
    pub(super) q: Option<TimeSeries>,
    pub(super) p: Option<TimeSeries>,
}

/// The series known before each solve, from the scene's expressions: the prescribed ends'
/// coordinates, each load group's q and p, each point force.
#[derive(Clone, Debug)]
pub(super) struct KnownSeries {
    /// The prescribed ends' coordinate series (left x, y, right x, y); `None` for a free
    /// end's.
    ends: [Option<TimeSeries>; 4],
    loads: Vec<LoadSeries>,
    /// Point forces: node and series of each component given.
    node_forces: Vec<(usize, Option<TimeSeries>, Option<TimeSeries>)>,
}

impl KnownSeries {
    /// The expressions of `model` with their buffers for series of M = `m`.
    pub(super) fn of(model: &Model, m: usize) -> Self {
        let physics = &model.physics;
        let pl = m + 3;
        let free = physics.free_end;
        let left = (free != Some(Side::Left)).then_some(&model.left);
        let right = (free != Some(Side::Right)).then_some(&model.right);
        let ends = [
            left.map(|e| TimeSeries::new(&e.x, "left.x", pl)),
            left.map(|e| TimeSeries::new(&e.y, "left.y", pl)),
            right.map(|e| TimeSeries::new(&e.x, "right.x", pl)),
            right.map(|e| TimeSeries::new(&e.y, "right.y", pl)),
        ];
        let node_forces = physics
            .points
            .iter()
            .enumerate()
            .filter(|(_, b)| b.fx.is_some() || b.fy.is_some())
            .map(|(i, b)| {
                let series = |e: &Option<Expr>, c: &str| {
                    e.as_ref()
                        .map(|e| TimeSeries::new(e, &format!("points[{i}].{c}"), m + 1))
                };
                (b.node, series(&b.fx, "fx"), series(&b.fy, "fy"))
            })
            .collect();
        let loads = model
            .loads
            .iter()
            .enumerate()
            .map(|(i, load)| LoadSeries {
                links: load.links.clone(),
                q: load
                    .q
                    .as_ref()
                    .map(|e| TimeSeries::new(e, &format!("loads[{i}].q"), m + 1)),
                p: load
                    .p
                    .as_ref()
                    .map(|e| TimeSeries::new(e, &format!("loads[{i}].p"), m + 1)),
            })
            .collect();
        Self {
            ends,
            loads,
            node_forces,
        }
    }
}

impl KnownSeries {
    /// The ends' paths of `other` (of the same scene).
    pub(super) fn copy_paths_from(&mut self, other: &KnownSeries) {
        for (to, from) in self.ends.iter_mut().zip(&other.ends) {
            if let (Some(to), Some(from)) = (to, from) {
                to.path = from.path;
            }
        }
    }

    /// Replaces the expressions of the prescribed end at `side` by the paths `x`, `y` (a
    /// coupled end's motion over the host's step); false when that end is free.
    pub(super) fn set_end_path(
        &mut self,
        side: Side,
        x: TimePolynomial,
        y: TimePolynomial,
    ) -> bool {
        let first = match side {
            Side::Left => 0,
            Side::Right => 2,
        };
        match &mut self.ends[first..first + 2] {
            [Some(ex), Some(ey)] => {
                ex.path = Some(x);
                ey.path = Some(y);
                true
            }
            _ => false,
        }
    }
}

impl<K: Kernel> Stepper<K> {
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
            // Velocities are held as T v: to the new trial T.
            let ratio = trial / self.step;
            for k in self.moving.clone() {
                for c in &mut self.series.pos {
                    c[k * pl + 1] *= ratio;
                }
            }
            self.step = trial;
        }
    }

    /// The series known before the solve of the subinterval starting at `t0` with the
    /// present T: the prescribed ends' coordinates, the distributed loads summed over their
    /// groups, the point forces.
    pub(super) fn fill_known(&mut self, t0: f64) -> Result<(), StepError> {
        let shape = self.kernel.shape();
        let (n, pl) = (shape.links(), shape.position_len());
        let step = self.step;
        for (i, end) in self.known.ends.iter_mut().enumerate() {
            let Some(end) = end else { continue };
            end.fill(t0, step)?;
            let (k, coords) = match i {
                0 => (0, &mut self.series.pos[0]),
                1 => (0, &mut self.series.pos[1]),
                2 => (n, &mut self.series.pos[0]),
                _ => (n, &mut self.series.pos[1]),
            };
            coords[k * pl..(k + 1) * pl].copy_from_slice(&end.out);
        }
        if !self.known.loads.is_empty() {
            let fl = shape.force_len();
            let [q, p] = &mut self.series.load;
            q.fill(0.0);
            p.fill(0.0);
            for load in &mut self.known.loads {
                for (series, dst) in [(&mut load.q, &mut *q), (&mut load.p, &mut *p)] {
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
            let [gx, gy] = &mut self.series.points.force;
            gx.fill(0.0);
            gy.fill(0.0);
            for (k, fx, fy) in &mut self.known.node_forces {
                for (series, dst) in [(fx, &mut *gx), (fy, &mut *gy)] {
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
