//! Analytic continuation over subintervals, and dense output inside each.
//!
//! Subinterval p covers `t_p <= t <= t_p + T` with `t_p = p T` and `t = t_p + T tau`
//! (Eq. 19). Its series are computed from the positions and velocities at `t_p`, taken
//! from the previous subinterval's polynomials at tau = 1 (continuation): A_{k0} = x_k(1),
//! A_{k1} = T x_k'(1) / T_prev. The end nodes' coefficients of every order come from
//! Taylor-mode arithmetic on their expressions: coefficient j of f(t_p + T tau) is
//! f^{(j)}(t_p) T^j / j! (physics notes).

use crate::expr::{EvalError, Expr, TaylorWork};
use crate::kernel::{Kernel, KernelError, LinkConstants, Series, continue_coordinate, horner};
use crate::model::Model;

/// Positions and velocities of every node at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub t: f64,
    pub nodes: Vec<[f64; 2]>,
    pub velocities: Vec<[f64; 2]>,
}

/// Why a subinterval could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("at t = {t} s: {source}")]
    Kernel { t: f64, source: KernelError },
    #[error("at t = {t} s: {what}: {source}")]
    Expression {
        t: f64,
        what: String,
        source: EvalError,
    },
    #[error(
        "at t = {t} s: the solution is no longer finite (the series diverged: reduce solver.step or raise solver.terms)"
    )]
    NonFinite { t: f64 },
}

/// An expression with its preallocated Taylor buffers and its output series.
#[derive(Clone, Debug)]
struct TimeSeries {
    expr: Expr,
    what: String,
    work: TaylorWork,
    out: Vec<f64>,
}

impl TimeSeries {
    fn new(expr: &Expr, what: &str, len: usize) -> Self {
        Self {
            work: expr.work(len),
            expr: expr.clone(),
            what: what.to_string(),
            out: vec![0.0; len],
        }
    }
    fn fill(&mut self, t0: f64, step: f64) -> Result<(), StepError> {
        self.expr
            .taylor_in_time(t0, step, &mut self.out, &mut self.work)
            .map_err(|source| StepError::Expression {
                t: t0,
                what: self.what.clone(),
                source,
            })?;
        if self.out.iter().all(|v| v.is_finite()) {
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
    links: Vec<usize>,
    q: Option<TimeSeries>,
    p: Option<TimeSeries>,
}

/// Drives a [`Kernel`] from one subinterval to the next.
pub struct Stepper<K: Kernel> {
    kernel: K,
    constants: LinkConstants,
    series: Series,
    ends: [TimeSeries; 4],
    loads: Vec<LoadSeries>,
    step: f64,
    /// Start of subinterval 0 (s).
    t_start: f64,
    /// Index p of the next subinterval to compute.
    next: u64,
    /// Whether `series` holds a solved subinterval.
    solved: bool,
}

impl<K: Kernel> Stepper<K> {
    /// A stepper with subinterval length `step`, starting at `state`: subinterval p starts
    /// at t_p = state.t + p T.
    pub fn new(model: &Model, kernel: K, state: &State, step: f64) -> Self {
        let n = model.chain.links;
        let m = kernel.terms();
        assert_eq!(kernel.links(), n, "kernel and model disagree on N");
        let effects = model.effects();
        let mut series = Series::new(n, m, effects.distributed_loads);
        let pl = series.position_len();
        for k in 0..=n {
            series.x[k * pl] = state.nodes[k][0];
            series.y[k * pl] = state.nodes[k][1];
            series.x[k * pl + 1] = step * state.velocities[k][0];
            series.y[k * pl + 1] = step * state.velocities[k][1];
        }
        series.step = step;
        let ends = [
            TimeSeries::new(&model.left.x, "left.x", pl),
            TimeSeries::new(&model.left.y, "left.y", pl),
            TimeSeries::new(&model.right.x, "right.x", pl),
            TimeSeries::new(&model.right.y, "right.y", pl),
        ];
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
        let constants = LinkConstants {
            link_length: model.chain.link_length(),
            mass_per_length: model.chain.mass_per_length,
            gravity: if effects.self_weight {
                model.chain.gravity
            } else {
                0.0
            },
        };
        Self {
            kernel,
            constants,
            series,
            ends,
            loads,
            step,
            t_start: state.t,
            next: 0,
            solved: false,
        }
    }

    /// Subinterval length T (s).
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Start time t_p of subinterval p.
    pub fn start_of(&self, p: u64) -> f64 {
        self.t_start + p as f64 * self.step
    }

    /// Index of the last solved subinterval.
    pub fn current(&self) -> Option<u64> {
        if self.solved {
            Some(self.next - 1)
        } else {
            None
        }
    }

    /// The series of the last solved subinterval.
    pub fn series(&self) -> &Series {
        &self.series
    }

    /// The kernel (for diagnostics).
    pub fn kernel(&self) -> &K {
        &self.kernel
    }

    /// Link constants used by the kernel.
    pub fn constants(&self) -> &LinkConstants {
        &self.constants
    }

    /// Computes the next subinterval: continuation from the previous one (if any), end and
    /// load series, then the kernel's M + 1 solves.
    pub fn advance(&mut self) -> Result<(), StepError> {
        let n = self.series.links;
        let pl = self.series.position_len();
        let p = self.next;
        let t0 = self.start_of(p);
        if self.solved {
            // Continuation: position and velocity at tau = 1 become orders 0 and 1.
            for k in 1..n {
                continue_coordinate(&mut self.series.x[k * pl..(k + 1) * pl]);
                continue_coordinate(&mut self.series.y[k * pl..(k + 1) * pl]);
            }
        }
        self.solved = false;
        let step = self.step;
        for (i, end) in self.ends.iter_mut().enumerate() {
            end.fill(t0, step)?;
            let (k, coords) = match i {
                0 => (0, &mut self.series.x),
                1 => (0, &mut self.series.y),
                2 => (n, &mut self.series.x),
                _ => (n, &mut self.series.y),
            };
            coords[k * pl..(k + 1) * pl].copy_from_slice(&end.out);
        }
        if !self.loads.is_empty() {
            let fl = self.series.force_len();
            self.series.q.fill(0.0);
            self.series.p.fill(0.0);
            for load in &mut self.loads {
                for (series, dst) in [
                    (&mut load.q, &mut self.series.q),
                    (&mut load.p, &mut self.series.p),
                ] {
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
        self.series.step = step;
        self.kernel
            .solve(&self.constants, self.series.view())
            .map_err(|source| StepError::Kernel { t: t0, source })?;
        let finite = self
            .series
            .x
            .iter()
            .chain(&self.series.y)
            .chain(&self.series.h)
            .chain(&self.series.v)
            .all(|v| v.is_finite());
        if !finite {
            return Err(StepError::NonFinite { t: t0 });
        }
        self.next += 1;
        self.solved = true;
        Ok(())
    }

    /// Dense output of the last solved subinterval at local time tau in [0, 1].
    pub fn dense(&self) -> Dense<'_> {
        Dense {
            series: &self.series,
            constants: &self.constants,
        }
    }
}

/// Evaluation of one subinterval's polynomials (positions to tau^(M+2), pin forces to
/// tau^M) at any tau, with no extra solve.
pub struct Dense<'a> {
    series: &'a Series,
    constants: &'a LinkConstants,
}

/// Value and first two derivatives in tau of a polynomial, by Horner's rule.
#[inline]
fn horner2(c: &[f64], tau: f64) -> [f64; 3] {
    let mut p = 0.0;
    let mut d1 = 0.0;
    let mut d2 = 0.0;
    for &cj in c.iter().rev() {
        d2 = d2 * tau + 2.0 * d1;
        d1 = d1 * tau + p;
        p = p * tau + cj;
    }
    [p, d1, d2]
}

impl Dense<'_> {
    /// Node positions (m) at tau into `out` (N + 1 entries).
    pub fn positions(&self, tau: f64, out: &mut [[f64; 2]]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = [
                horner(self.series.node_x(k), tau),
                horner(self.series.node_y(k), tau),
            ];
        }
    }

    /// Positions (m), velocities (m/s) and accelerations (m/s^2) at tau.
    pub fn kinematics(
        &self,
        tau: f64,
        pos: &mut [[f64; 2]],
        vel: &mut [[f64; 2]],
        acc: &mut [[f64; 2]],
    ) {
        let t = self.series.step;
        for k in 0..pos.len() {
            let hx = horner2(self.series.node_x(k), tau);
            let hy = horner2(self.series.node_y(k), tau);
            pos[k] = [hx[0], hy[0]];
            vel[k] = [hx[1] / t, hy[1] / t];
            acc[k] = [hx[2] / (t * t), hy[2] / (t * t)];
        }
    }

    /// Pin forces (H_k, V_k) in newtons at tau, in the seed's convention.
    pub fn pin_forces(&self, tau: f64, out: &mut [[f64; 2]]) {
        let scale = self.force_scale();
        for (k, o) in out.iter_mut().enumerate() {
            *o = [
                scale * horner(self.series.node_h(k), tau),
                scale * horner(self.series.node_v(k), tau),
            ];
        }
    }

    /// R / T^2: converts the kernel's scaled forces to newtons.
    pub fn force_scale(&self) -> f64 {
        let c = self.constants;
        c.mass_per_length * c.link_length / (self.series.step * self.series.step)
    }
}
