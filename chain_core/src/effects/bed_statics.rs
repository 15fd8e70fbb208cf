//! Static equilibrium on a flat, frictionless seabed of a chain with effects: segments
//! (per-link length, mass, displacement), point bodies (clump weights, buoys, constant point
//! forces), either end anchored on the bed or both, fully submerged or dry.
//!
//! # The discrete statics (exact for the model)
//! A rigid uniform link's net weight W_l (weight less uplift) acts at its middle, so for
//! statics it may be split half to each of its nodes. With the tension T_l of link l along
//! it (e_l the unit vector from node l to node l + 1), node k balances
//!
//! T_k e_k - T_{k-1} e_{k-1} + F_k + R_k (0, 1) = 0,
//!
//! F_k the net nodal load (half the net weights of its links, plus the point bodies' uplift
//! less their weight, plus their point forces at t = 0), R_k >= 0 the bed's reaction,
//! nonzero only at a node on the bed (complementarity: y_k > b => R_k = 0), and
//! |r_{l+1} - r_l| = a_l. The prescribed ends take whatever their supports give.
//!
//! The pin forces are reported in the seed's convention ([`crate::statics::Catenary`]):
//! at node k < N + 1 the force on link k there, (H_k, V_k) = T_k e_k - (0, W_k / 2) (the link's
//! moment balance about its near node puts its direction along the force at its middle), and
//! at node N + 1 the force link N carries there, T_N e_N + (0, W_N / 2); at a node with a
//! point body or on the bed this is the force on the link after it, as in
//! [`super::points`].
//!
//! # The method: active-set Newton on the full system
//! Unknowns: the interior nodes' x_k and, for each, y_k when it is off the bed or R_k when it
//! rests on it (y_k = b), and every link's tension; equations: each interior node's two
//! balances and each link's length, (|d_l|^2 - a_l^2) / (2 a_l) = 0, with e_l written d_l / a_l
//! (equal at the solution, and it makes the system quadratic). Why this method: it is exact
//! for any segments, bodies and end positions, whereas marching from one end with two
//! unknown end forces ([`super::statics`]) cannot follow a line whose contact set is not
//! known beforehand (the lying links leave the march no direction). Newton converges
//! quadratically to round-off once the contact set is right.
//! * Feasible iterates: the start is put on or above the bed; a Newton step is cut where a
//!   free node would reach the bed, and that node is put on it (its reaction becomes an
//!   unknown). A step is backtracked (halved) until the residual, scaled by the force scale
//!   and the link lengths, decreases.
//! * When the Newton iteration has converged for a contact set, the node with the most
//!   negative reaction (if any) is released and the iteration goes on; it ends when every
//!   reaction is non-negative (the complementarity holds).
//! * Starts: the hanging shape of [`super::statics::equilibrium`] (or the uniform chain's
//!   catenary) with the nodes below the bed lifted onto it; failing that, a "tent" of two
//!   straight legs, every link at its length, with its apex at the node with the largest
//!   upward load (a buoy) or at mid-length, from which the line falls onto the bed.
//! * Linear algebra: the unknowns ordered T_0, (x_1, y_1|R_1), T_1, (x_2, ...), ... make the
//!   Jacobian banded with three sub- and three super-diagonals, so a banded LU with partial
//!   pivoting (written here: chain_core has no dense linear algebra, and the block staircase
//!   of [`crate::block`] is the dynamics' system, whose structure differs) costs O(N) per
//!   step.

use super::buoyancy::uplift_factors;
use crate::model::ChainProps;
use crate::model::{CONSISTENCY, Model, SceneError};
use crate::statics::Catenary;

/// The static shape on the bed and its forces.
#[derive(Clone, Debug)]
pub struct BedStatics {
    /// Node positions (m), k = 1..N+1.
    pub nodes: Vec<[f64; 2]>,
    /// Pin forces (H_k, V_k) (N), the seed's convention (the module's documentation).
    pub pin_forces: Vec<[f64; 2]>,
    /// Tension of each link (N).
    pub tensions: Vec<f64>,
    /// The bed's upward reaction at each interior node (N); zero off the bed and at the ends.
    pub reactions: Vec<f64>,
    /// Whether each node rests on the bed (the ends: whether they are at its height).
    pub on_bed: Vec<bool>,
    /// The net nodal loads F_k (N) the balance used.
    pub loads: Vec<[f64; 2]>,
    /// Newton steps taken in all.
    pub iterations: usize,
    /// Largest interior node's force imbalance over the force scale, with the true unit
    /// vectors d_l / |d_l|, and largest |(|d_l| - a_l)| / a_l.
    pub residual: f64,
    pub length_residual: f64,
    /// Force scale (N): the sum of the links' |W_l| and the point bodies' |loads|.
    pub force_scale: f64,
}

impl BedStatics {
    /// The shape and pin forces as the initial state takes them.
    pub fn catenary(&self) -> Catenary {
        Catenary {
            nodes: self.nodes.clone(),
            pin_forces: self.pin_forces.clone(),
            iterations: self.iterations,
        }
    }
}

/// Why no static shape on the bed was computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BedStaticsError {
    #[error("is computed only with both ends prescribed (not for a free end)")]
    FreeEnd,
    #[error("needs gravity (gravity is 0)")]
    NoGravity,
    #[error("needs both ends on or above the seabed at {bed} m at t = 0")]
    EndBelowBed { bed: f64 },
    #[error("needs the ends closer than the chain's length {length} m: they are {chord} m apart")]
    ChordTooLong { chord: f64, length: f64 },
    #[error(
        "is computed only for a line wholly under water or wholly dry (a link would cross the surface)"
    )]
    CrossesSurface,
    #[error(
        "has no equilibrium with every link in tension: the line is too long for its ends on a frictionless bed (it would pile up on the bottom)"
    )]
    Compressed,
    #[error(
        "did not converge (scaled residual {residual}): the line may be slack on the bed, with no unique shape"
    )]
    NoConvergence { residual: f64 },
}

/// A square band matrix: `kl` sub-diagonals, `ku` super-diagonals, and room for the `kl`
/// extra super-diagonals that partial pivoting fills. Row i keeps columns
/// i - kl ..= i + kl + ku.
struct Band {
    n: usize,
    kl: usize,
    ku: usize,
    width: usize,
    data: Vec<f64>,
}

impl Band {
    fn new(n: usize, kl: usize, ku: usize) -> Self {
        let width = 2 * kl + ku + 1;
        Self {
            n,
            kl,
            ku,
            width,
            data: vec![0.0; n * width],
        }
    }

    fn index(&self, i: usize, j: usize) -> usize {
        debug_assert!(
            j + self.kl >= i && j <= i + self.kl + self.ku,
            "({i}, {j}) off band"
        );
        i * self.width + (j + self.kl - i)
    }

    fn get(&self, i: usize, j: usize) -> f64 {
        self.data[self.index(i, j)]
    }

    fn add(&mut self, i: usize, j: usize, v: f64) {
        let k = self.index(i, j);
        self.data[k] += v;
    }

    fn set(&mut self, i: usize, j: usize, v: f64) {
        let k = self.index(i, j);
        self.data[k] = v;
    }

    /// Solves A x = b in place by Gaussian elimination with partial pivoting (the matrix is
    /// overwritten). None when a pivot is zero.
    fn solve(mut self, b: &mut [f64]) -> Option<()> {
        let (n, kl) = (self.n, self.kl);
        let reach = kl + self.ku;
        for j in 0..n {
            let last = (j + kl).min(n - 1);
            let mut p = j;
            for i in j + 1..=last {
                if self.get(i, j).abs() > self.get(p, j).abs() {
                    p = i;
                }
            }
            let pivot = self.get(p, j);
            if pivot == 0.0 || !pivot.is_finite() {
                return None;
            }
            let cols = (j + reach).min(n - 1);
            if p != j {
                for c in j..=cols {
                    let (u, v) = (self.get(j, c), self.get(p, c));
                    self.set(j, c, v);
                    self.set(p, c, u);
                }
                b.swap(j, p);
            }
            for i in j + 1..=last {
                let f = self.get(i, j) / pivot;
                if f == 0.0 {
                    continue;
                }
                self.set(i, j, 0.0);
                for c in j + 1..=cols {
                    let v = self.get(j, c);
                    self.add(i, c, -f * v);
                }
                b[i] -= f * b[j];
            }
        }
        for i in (0..n).rev() {
            let cols = (i + reach).min(n - 1);
            let mut s = b[i];
            for c in i + 1..=cols {
                s -= self.get(i, c) * b[c];
            }
            b[i] = s / self.get(i, i);
        }
        Some(())
    }
}

/// Net downward load of each link W_l (N) and the net nodal loads F_k (N) with every link
/// and node under water (`wet`) or dry.
fn loads(model: &Model, props: &ChainProps, wet: bool) -> (Vec<f64>, Vec<[f64; 2]>) {
    let r = props.reference_mass;
    let n = props.links;
    let w: Vec<f64> = (0..n)
        .map(|l| (props.weight[l] - if wet { props.uplift[l] } else { 0.0 }) * r)
        .collect();
    let mut f = vec![[0.0; 2]; n + 1];
    for b in &model.physics.points {
        let eval = |e: &Option<crate::expr::Expr>| {
            e.as_ref()
                .map_or(0.0, |e| e.eval(&[0.0]).unwrap_or(f64::NAN))
        };
        f[b.node][0] += eval(&b.fx);
        f[b.node][1] += eval(&b.fy);
    }
    for (k, fk) in f.iter_mut().enumerate() {
        let uplift = if wet { props.node_uplift[k] } else { 0.0 };
        fk[1] -= (props.node_weight[k] - uplift) * r;
        if k > 0 {
            fk[1] -= 0.5 * w[k - 1];
        }
        if k < n {
            fk[1] -= 0.5 * w[k];
        }
    }
    (w, f)
}

/// The iterate: every node (the ends fixed), the tensions, the reactions and the contact set.
#[derive(Clone)]
struct Iterate {
    nodes: Vec<[f64; 2]>,
    t: Vec<f64>,
    r: Vec<f64>,
    on_bed: Vec<bool>,
}

struct Problem<'a> {
    a: &'a [f64],
    f: &'a [[f64; 2]],
    bed: f64,
    scale: f64,
}

impl Problem<'_> {
    fn links(&self) -> usize {
        self.a.len()
    }

    /// The residual in the unknowns' order (lengths over a_l, balances over the scale):
    /// row 3l link l's length, rows 3k - 2, 3k - 1 node k's balance.
    fn residual(&self, s: &Iterate) -> Vec<f64> {
        let n = self.links();
        let mut res = vec![0.0; 3 * n - 2];
        for l in 0..n {
            let d = sub(s.nodes[l + 1], s.nodes[l]);
            res[3 * l] =
                (d[0] * d[0] + d[1] * d[1] - self.a[l] * self.a[l]) / (2.0 * self.a[l] * self.a[l]);
        }
        for k in 1..n {
            let b = self.balance(s, k, false);
            res[3 * k - 2] = b[0] / self.scale;
            res[3 * k - 1] = b[1] / self.scale;
        }
        res
    }

    /// Node k's force imbalance (N), with e_l = d_l / a_l or, `exact`, d_l / |d_l|.
    fn balance(&self, s: &Iterate, k: usize, exact: bool) -> [f64; 2] {
        let e = |l: usize| {
            let d = sub(s.nodes[l + 1], s.nodes[l]);
            let m = if exact { d[0].hypot(d[1]) } else { self.a[l] };
            [d[0] / m, d[1] / m]
        };
        let (e0, e1) = (e(k - 1), e(k));
        [
            s.t[k] * e1[0] - s.t[k - 1] * e0[0] + self.f[k][0],
            s.t[k] * e1[1] - s.t[k - 1] * e0[1] + self.f[k][1] + s.r[k],
        ]
    }

    /// The residual's Euclidean norm (Newton's step is a descent direction for it).
    fn merit(&self, s: &Iterate) -> f64 {
        self.residual(s).iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// The Newton step (in the unknowns' order) for the residual `res`.
    fn step(&self, s: &Iterate, res: &[f64]) -> Option<Vec<f64>> {
        let n = self.links();
        let size = 3 * n - 2;
        let mut m = Band::new(size, 3, 3);
        let xcol = |k: usize| 3 * k - 2;
        let zcol = |k: usize| 3 * k - 1;
        for l in 0..n {
            let row = 3 * l;
            let d = sub(s.nodes[l + 1], s.nodes[l]);
            let c = 1.0 / (self.a[l] * self.a[l]);
            // Node l (if interior) and node l + 1 (if interior).
            if l > 0 {
                m.add(row, xcol(l), -d[0] * c);
                if !s.on_bed[l] {
                    m.add(row, zcol(l), -d[1] * c);
                }
            }
            if l + 1 < n {
                m.add(row, xcol(l + 1), d[0] * c);
                if !s.on_bed[l + 1] {
                    m.add(row, zcol(l + 1), d[1] * c);
                }
            }
        }
        let inv = 1.0 / self.scale;
        for k in 1..n {
            let (d0, d1) = (
                sub(s.nodes[k], s.nodes[k - 1]),
                sub(s.nodes[k + 1], s.nodes[k]),
            );
            let (q0, q1) = (s.t[k - 1] / self.a[k - 1], s.t[k] / self.a[k]);
            for (c, row) in [(0usize, 3 * k - 2), (1, 3 * k - 1)] {
                // Tensions.
                m.add(row, 3 * (k - 1), -d0[c] / self.a[k - 1] * inv);
                m.add(row, 3 * k, d1[c] / self.a[k] * inv);
                // Positions: coordinate c of nodes k - 1, k, k + 1.
                let col = |j: usize| if c == 0 { xcol(j) } else { zcol(j) };
                if k > 1 && (c == 0 || !s.on_bed[k - 1]) {
                    m.add(row, col(k - 1), q0 * inv);
                }
                if c == 0 || !s.on_bed[k] {
                    m.add(row, col(k), -(q0 + q1) * inv);
                }
                if k + 1 < n && (c == 0 || !s.on_bed[k + 1]) {
                    m.add(row, col(k + 1), q1 * inv);
                }
            }
            if s.on_bed[k] {
                m.add(3 * k - 1, zcol(k), inv);
            }
        }
        let mut b: Vec<f64> = res.iter().map(|v| -v).collect();
        m.solve(&mut b)?;
        Some(b)
    }

    /// The iterate moved by `lambda` times `step`.
    fn moved(&self, s: &Iterate, step: &[f64], lambda: f64) -> Iterate {
        let n = self.links();
        let mut out = s.clone();
        for l in 0..n {
            out.t[l] += lambda * step[3 * l];
        }
        for k in 1..n {
            out.nodes[k][0] += lambda * step[3 * k - 2];
            if s.on_bed[k] {
                out.r[k] += lambda * step[3 * k - 1];
            } else {
                out.nodes[k][1] += lambda * step[3 * k - 1];
            }
        }
        out
    }
}

fn sub(p: [f64; 2], q: [f64; 2]) -> [f64; 2] {
    [p[0] - q[0], p[1] - q[1]]
}

/// Converged scaled residual (lengths over a, balances over the force scale).
const TOLERANCE: f64 = 1e-13;
/// A residual that can no longer decrease is accepted below this (round-off floor).
const FLOOR: f64 = 1e-11;

/// The tensions (and the resting nodes' reactions) that balance the nodes best for the
/// shape of `s` as it stands: the linear least-squares problem of the balances in T alone
/// (a resting node's vertical balance is left to its reaction), by its tridiagonal normal
/// equations. A start's tensions, so that Newton's first step sees a consistent force.
fn fit_tensions(p: &Problem, s: &mut Iterate) {
    let n = p.links();
    let e = |l: usize| {
        let d = sub(s.nodes[l + 1], s.nodes[l]);
        let m = d[0].hypot(d[1]).max(f64::MIN_POSITIVE);
        [d[0] / m, d[1] / m]
    };
    let mut m = Band::new(n, 1, 1);
    let mut rhs = vec![0.0; n];
    // Node k's rows: T_k e_k - T_{k-1} e_{k-1} = -F_k (the y row dropped on the bed).
    for k in 1..n {
        let (e0, e1) = (e(k - 1), e(k));
        for c in 0..2 {
            if c == 1 && s.on_bed[k] {
                continue;
            }
            let (u, v) = (-e0[c], e1[c]);
            m.add(k - 1, k - 1, u * u);
            m.add(k, k, v * v);
            m.add(k - 1, k, u * v);
            m.add(k, k - 1, u * v);
            rhs[k - 1] -= u * p.f[k][c];
            rhs[k] -= v * p.f[k][c];
        }
    }
    let floor = 1e-6 * p.scale;
    if m.solve(&mut rhs).is_some() && rhs.iter().all(|t| t.is_finite()) {
        for l in 0..n {
            s.t[l] = rhs[l].max(floor);
        }
    }
    for k in 1..n {
        if s.on_bed[k] {
            let b = p.balance(s, k, true);
            s.r[k] = (s.r[k] - b[1]).max(0.0);
        }
    }
}

/// Takes node `k` off the bed: its height becomes an unknown again and its reaction zero.
fn release(s: &mut Iterate, k: usize) {
    s.on_bed[k] = false;
    s.r[k] = 0.0;
}

/// Puts node `k` on the bed at `bed`: its reaction becomes the unknown, from zero.
fn land(s: &mut Iterate, k: usize, bed: f64) {
    s.on_bed[k] = true;
    s.nodes[k][1] = bed;
    s.r[k] = 0.0;
}

impl Problem<'_> {
    /// At convergence for a contact set: releases the resting node whose reaction is most
    /// negative beyond the round-off floor (the bed pulls there) and says so, or says there
    /// is none (every reaction is non-negative: the complementarity holds).
    fn release_pulling(&self, s: &mut Iterate) -> bool {
        let worst = (1..self.links())
            .filter(|&k| s.on_bed[k] && s.r[k] < -FLOOR * self.scale)
            .min_by(|&i, &j| s.r[i].total_cmp(&s.r[j]));
        if let Some(k) = worst {
            release(s, k);
        }
        worst.is_some()
    }

    /// The node to release when the iteration stagnates (the contact set holds too many
    /// nodes for an equilibrium): the most negative reaction, else the resting node next
    /// to a free one (or an end) with the smallest reaction.
    fn stalled_node(&self, s: &Iterate) -> Option<usize> {
        let n = self.links();
        let held: Vec<usize> = (1..n).filter(|&k| s.on_bed[k]).collect();
        let edge = |k: usize| !s.on_bed[k - 1] || !s.on_bed[k + 1] || k == 1 || k + 1 == n;
        held.iter()
            .copied()
            .filter(|&k| s.r[k] < 0.0)
            .min_by(|&i, &j| s.r[i].total_cmp(&s.r[j]))
            .or_else(|| {
                held.iter()
                    .copied()
                    .filter(|&k| edge(k))
                    .min_by(|&i, &j| s.r[i].total_cmp(&s.r[j]))
            })
    }

    /// The free nodes at the bed (within `tiny`) that `step` would push into it.
    fn pushed_nodes(&self, s: &Iterate, step: &[f64], tiny: f64) -> Vec<usize> {
        (1..self.links())
            .filter(|&k| !s.on_bed[k] && s.nodes[k][1] <= self.bed + tiny && step[3 * k - 1] < 0.0)
            .collect()
    }

    /// The fraction of `step` at which the first free node reaches the bed (1 when none
    /// does) and that node.
    fn first_landing(&self, s: &Iterate, step: &[f64]) -> (f64, Option<usize>) {
        let mut block = 1.0;
        let mut blocking = None;
        for k in 1..self.links() {
            let dy = step[3 * k - 1];
            if !s.on_bed[k] && dy < 0.0 {
                let lam = (s.nodes[k][1] - self.bed) / -dy;
                if lam < block {
                    block = lam;
                    blocking = Some(k);
                }
            }
        }
        (block, blocking)
    }

    /// The first fraction of `step` to try, at most `block`, and whether it was capped.
    /// Far from the solution the full step can swing nodes across the line: no node moves
    /// more than half the shortest link per step (then the residual may grow for a while;
    /// near the solution the full step is taken and it falls quadratically).
    fn first_fraction(&self, s: &Iterate, step: &[f64], block: f64) -> (f64, bool) {
        let moves = (1..self.links())
            .map(|k| {
                let dy = if s.on_bed[k] { 0.0 } else { step[3 * k - 1] };
                step[3 * k - 2].hypot(dy)
            })
            .fold(0.0, f64::max);
        let cap = 0.5 * self.a.iter().copied().fold(f64::INFINITY, f64::min);
        let capped = moves > cap;
        let lambda = if capped {
            block.min(cap / moves)
        } else {
            block
        };
        (lambda, capped)
    }

    /// The backtracking line search along `step` from `s` (merit `merit`): the step is cut
    /// where the first free node reaches the bed, capped, and halved until the merit
    /// decreases (any finite merit for a capped step; no increase for the step that lands a
    /// node); the nodes a trial would put below the bed are put on its height. Returns the
    /// accepted iterate, its merit and the node the step landed (when it was taken up to
    /// that node's landing), or None after 60 halvings.
    fn line_search(
        &self,
        s: &Iterate,
        step: &[f64],
        merit: f64,
    ) -> Option<(Iterate, f64, Option<usize>)> {
        let (block, blocking) = self.first_landing(s, step);
        let (mut lambda, capped) = self.first_fraction(s, step, block);
        for _ in 0..60 {
            let mut trial = self.moved(s, step, lambda);
            for k in 1..self.links() {
                if !trial.on_bed[k] && trial.nodes[k][1] < self.bed {
                    trial.nodes[k][1] = self.bed;
                }
            }
            let m = self.merit(&trial);
            if m < merit
                || (capped && m.is_finite())
                || (blocking.is_some() && lambda == block && m <= merit)
            {
                let landed = blocking.filter(|_| lambda == block);
                return Some((trial, m, landed));
            }
            lambda *= 0.5;
        }
        None
    }
}

/// The active-set Newton iteration from `start`. Returns the solution and the steps taken.
fn solve_from(p: &Problem, mut s: Iterate) -> Result<(Iterate, usize), BedStaticsError> {
    let n = p.links();
    let tiny = 1e-14 * p.a.iter().sum::<f64>();
    let mut steps = 0;
    let budget = 200 + 20 * n;
    let mut merit = p.merit(&s);
    // Stagnation: no 10% decrease in 8 steps means the contact set admits no
    // equilibrium (too many nodes held on the bed); one is released, as at convergence.
    let (mut best, mut since) = (merit, 0usize);
    loop {
        if steps > budget || !merit.is_finite() {
            return Err(BedStaticsError::NoConvergence { residual: merit });
        }
        if merit < 0.9 * best {
            (best, since) = (merit, 0);
        } else {
            since += 1;
        }
        if since > 8
            && merit > TOLERANCE
            && let Some(k) = p.stalled_node(&s)
        {
            release(&mut s, k);
            fit_tensions(p, &mut s);
            merit = p.merit(&s);
            (best, since) = (merit, 0);
            continue;
        }
        let res = p.residual(&s);
        if merit <= TOLERANCE {
            // Converged for this contact set: release the most negative reaction, if any.
            if !p.release_pulling(&mut s) {
                return Ok((s, steps));
            }
            merit = p.merit(&s);
            continue;
        }
        steps += 1;
        let Some(step) = p.step(&s, &res) else {
            return Err(BedStaticsError::NoConvergence { residual: merit });
        };
        // A free node on the bed that the step would push into it goes onto it first.
        let pushed = p.pushed_nodes(&s, &step, tiny);
        if !pushed.is_empty() {
            for k in pushed {
                land(&mut s, k, p.bed);
            }
            merit = p.merit(&s);
            continue;
        }
        match p.line_search(&s, &step, merit) {
            Some((trial, m, landed)) => {
                s = trial;
                merit = m;
                if let Some(k) = landed {
                    land(&mut s, k, p.bed);
                    merit = p.merit(&s);
                }
            }
            None if merit <= FLOOR => {
                // Round-off floor: treat as converged for this contact set.
                if !p.release_pulling(&mut s) {
                    return Ok((s, steps));
                }
                merit = p.merit(&s);
            }
            None => return Err(BedStaticsError::NoConvergence { residual: merit }),
        }
    }
}

/// A start from `nodes` (the ends replaced by the prescribed ones), lifted onto the bed
/// where below it, with the tensions `t` (or the force scale).
fn start(p: &Problem, nodes: &[[f64; 2]], t: Option<Vec<f64>>) -> Iterate {
    let n = p.links();
    let mut nodes = nodes.to_vec();
    let mut on_bed = vec![false; n + 1];
    let mut r = vec![0.0; n + 1];
    for k in 1..n {
        if nodes[k][1] <= p.bed {
            nodes[k][1] = p.bed;
            on_bed[k] = true;
            r[k] = (-p.f[k][1]).max(0.0);
        }
    }
    let fit = t.is_none();
    let mut s = Iterate {
        nodes,
        t: t.unwrap_or_else(|| vec![p.scale; n]),
        r,
        on_bed,
    };
    if fit {
        fit_tensions(p, &mut s);
    }
    s
}

/// Two straight legs from `left` and `right` meeting at node `m`, every link at its length,
/// the apex on the upper side of the chord; None when no such triangle exists.
fn tent(a: &[f64], m: usize, left: [f64; 2], right: [f64; 2]) -> Option<Vec<[f64; 2]>> {
    let l1: f64 = a[..m].iter().sum();
    let l2: f64 = a[m..].iter().sum();
    let d = sub(right, left);
    let c = d[0].hypot(d[1]);
    if !(c > (l1 - l2).abs() && c < l1 + l2) {
        return None;
    }
    let u = [d[0] / c, d[1] / c];
    let mut nrm = [-u[1], u[0]];
    if nrm[1] < 0.0 {
        nrm = [-nrm[0], -nrm[1]];
    }
    let s = (l1 * l1 - l2 * l2 + c * c) / (2.0 * c);
    let h = (l1 * l1 - s * s).max(0.0).sqrt();
    let apex = [
        left[0] + s * u[0] + h * nrm[0],
        left[1] + s * u[1] + h * nrm[1],
    ];
    let mut nodes = vec![left];
    let mut along = 0.0;
    for l in 0..a.len() {
        along += a[l];
        let q = if l < m {
            let f = along / l1;
            [
                left[0] + f * (apex[0] - left[0]),
                left[1] + f * (apex[1] - left[1]),
            ]
        } else {
            let f = (along - l1) / l2;
            [
                apex[0] + f * (right[0] - apex[0]),
                apex[1] + f * (right[1] - apex[1]),
            ]
        };
        nodes.push(q);
    }
    *nodes.last_mut().expect("links") = right;
    Some(nodes)
}

/// A polyline from the lower end along the bed (at its height, or the end's if above it)
/// towards the other end while the links left can still reach it, then straight to it.
fn lying(a: &[f64], bed: f64, left: [f64; 2], right: [f64; 2]) -> Vec<[f64; 2]> {
    let n = a.len();
    let flip = right[1] < left[1];
    let (p0, p1) = if flip { (right, left) } else { (left, right) };
    let order: Vec<f64> = if flip {
        a.iter().rev().copied().collect()
    } else {
        a.to_vec()
    };
    let dir = if p1[0] >= p0[0] { 1.0 } else { -1.0 };
    let mut nodes = vec![[p0[0], p0[1].max(bed)]];
    nodes[0] = p0;
    for l in 0..n {
        let p = nodes[l];
        let rest: f64 = order[l + 1..].iter().sum();
        let along = [p[0] + dir * order[l], p[1]];
        let q = if rest > (p1[0] - along[0]).hypot(p1[1] - along[1]) {
            along
        } else {
            let to = sub(p1, p);
            let d = to[0].hypot(to[1]).max(f64::MIN_POSITIVE);
            [p[0] + order[l] * to[0] / d, p[1] + order[l] * to[1] / d]
        };
        nodes.push(q);
    }
    nodes[n] = p1;
    if flip {
        nodes.reverse();
    }
    nodes
}

/// The static shape of `model` on the seabed at `bed` between the prescribed `left` and
/// `right` (both on or above it), from the starts of the module's documentation in turn.
pub fn bed_equilibrium(
    model: &Model,
    bed: f64,
    left: [f64; 2],
    right: [f64; 2],
) -> Result<BedStatics, BedStaticsError> {
    bed_equilibrium_from(model, bed, left, right, None)
}

/// [`bed_equilibrium`] from a given first shape (all N + 1 nodes; lifted onto the bed where
/// below it), or from the module's starts when `guess` is None.
pub fn bed_equilibrium_from(
    model: &Model,
    bed: f64,
    left: [f64; 2],
    right: [f64; 2],
    guess: Option<&[[f64; 2]]>,
) -> Result<BedStatics, BedStaticsError> {
    let props = ChainProps::of(model);
    let n = props.links;
    check_ends(&props, bed, left, right)?;
    let wet = wet_by_ends(&props, bed, left, right)?;
    let (w, f) = loads(model, &props, wet);
    let problem = Problem {
        a: &props.a,
        f: &f,
        bed,
        scale: force_scale(model, &w, &f),
    };
    let starts = match guess {
        Some(g) => {
            let mut g = g.to_vec();
            g[0] = left;
            g[n] = right;
            vec![start(&problem, &g, None)]
        }
        None => starts(model, &problem, &w, left, right),
    };
    let (s, steps) = first_solution(&problem, starts)?;
    finish(model, &problem, &w, s, steps, wet)
}

/// What the method needs of the ends: both prescribed, under gravity, on or above the bed
/// (to 1e-9 of a mean link) and closer together than the chain's length.
fn check_ends(
    props: &ChainProps,
    bed: f64,
    left: [f64; 2],
    right: [f64; 2],
) -> Result<(), BedStaticsError> {
    if props.free.is_some() {
        return Err(BedStaticsError::FreeEnd);
    }
    if props.gravity == 0.0 {
        return Err(BedStaticsError::NoGravity);
    }
    let length: f64 = props.a.iter().sum();
    let tol = 1e-9 * length / props.links as f64;
    if left[1] < bed - tol || right[1] < bed - tol {
        return Err(BedStaticsError::EndBelowBed { bed });
    }
    let chord = sub(right, left);
    let chord = chord[0].hypot(chord[1]);
    if chord.is_nan() || chord >= length {
        return Err(BedStaticsError::ChordTooLong { chord, length });
    }
    Ok(())
}

/// Whether the line is wholly under water (else wholly dry), decided by the ends (and
/// checked on the solution by [`finish`]): an error when they are on either side of the
/// surface, or above it with the bed under it.
fn wet_by_ends(
    props: &ChainProps,
    bed: f64,
    left: [f64; 2],
    right: [f64; 2],
) -> Result<bool, BedStaticsError> {
    match props.level {
        None => Ok(false),
        Some(level) if left[1] <= level && right[1] <= level => Ok(true),
        Some(level) if left[1] > level && right[1] > level && bed > level => Ok(false),
        Some(_) => Err(BedStaticsError::CrossesSurface),
    }
}

/// The force scale (N): the sum of the links' |W_l| and of the point bodies' own loads'
/// magnitudes (F_k less the halves of its links' W_l), or 1 when that is zero.
fn force_scale(model: &Model, w: &[f64], f: &[[f64; 2]]) -> f64 {
    let scale = w.iter().map(|v| v.abs()).sum::<f64>()
        + model
            .physics
            .points
            .iter()
            .map(|b| {
                let k = b.node;
                let own = [
                    f[k][0],
                    f[k][1]
                        + 0.5 * if k > 0 { w[k - 1] } else { 0.0 }
                        + 0.5 * w.get(k).copied().unwrap_or(0.0),
                ];
                own[0].hypot(own[1])
            })
            .sum::<f64>();
    if scale > 0.0 { scale } else { 1.0 }
}

/// The module's starts in turn: the hanging shape (if any), the line lying along the bed
/// from the lower end, then the tents with their apex at the largest upward load (if any)
/// and at mid-length (those that exist).
fn starts(model: &Model, p: &Problem, w: &[f64], left: [f64; 2], right: [f64; 2]) -> Vec<Iterate> {
    let mut starts: Vec<Iterate> = hanging_start(model, p, w, left, right)
        .into_iter()
        .collect();
    // Lying along the bed from the lower end, then straight to the other.
    starts.push(start(p, &lying(p.a, p.bed, left, right), None));
    // The tent: apex at the largest upward load, else at mid-length.
    let up = (1..p.links())
        .filter(|&k| p.f[k][1] > 0.0)
        .max_by(|&i, &j| p.f[i][1].total_cmp(&p.f[j][1]));
    for m in up.into_iter().chain([mid_length_node(p.a)]) {
        if let Some(nodes) = tent(p.a, m, left, right) {
            starts.push(start(p, &nodes, None));
        }
    }
    starts
}

/// The hanging start: the shape of [`super::statics::equilibrium`] (or the uniform chain's
/// catenary) lifted onto the bed, each link's tension that of the force at its middle,
/// |(H_l, V_l + W_l / 2)|, and at least 1e-3 of the force scale. None when neither shape is
/// found.
fn hanging_start(
    model: &Model,
    p: &Problem,
    w: &[f64],
    left: [f64; 2],
    right: [f64; 2],
) -> Option<Iterate> {
    let n = p.links();
    let hanging = super::statics::equilibrium(model, left, right)
        .or_else(|_| crate::statics::catenary(&model.chain, left, right));
    let c = hanging.ok().filter(|c| c.nodes.len() == n + 1)?;
    let pins = &c.pin_forces;
    let tensions = (0..n)
        .map(|l| {
            (pins[l][0])
                .hypot(pins[l][1] + 0.5 * w[l])
                .max(1e-3 * p.scale)
        })
        .collect();
    Some(start(p, &c.nodes, Some(tensions)))
}

/// The interior node at mid-length: the first whose arc length from the left end reaches
/// half the chain's length.
fn mid_length_node(a: &[f64]) -> usize {
    let n = a.len();
    let length: f64 = a.iter().sum();
    let mut run = 0.0;
    for (l, al) in a.iter().enumerate() {
        run += al;
        if run >= 0.5 * length {
            return (l + 1).clamp(1, n - 1);
        }
    }
    1
}

/// The iteration from each start in turn, to the first that converges with every link in
/// tension. A chain only pulls: an equilibrium with a link in compression (an inverted
/// arch Newton may find) is not the line's, and the next start is tried. The error when
/// none converges: [`BedStaticsError::Compressed`] if one found such an arch, else the last
/// start's.
fn first_solution(p: &Problem, starts: Vec<Iterate>) -> Result<(Iterate, usize), BedStaticsError> {
    let mut last = BedStaticsError::NoConvergence {
        residual: f64::INFINITY,
    };
    for s0 in starts {
        match solve_from(p, s0) {
            Ok((s, _)) if s.t.iter().any(|&t| t <= 0.0) => last = BedStaticsError::Compressed,
            Ok(solved) => return Ok(solved),
            Err(e) => {
                if !matches!(last, BedStaticsError::Compressed) {
                    last = e;
                }
            }
        }
    }
    Err(last)
}

/// The result of a converged iterate: exact end positions, pin forces, residuals, and the
/// check that the water assumption holds.
fn finish(
    model: &Model,
    p: &Problem,
    w: &[f64],
    s: Iterate,
    iterations: usize,
    wet: bool,
) -> Result<BedStatics, BedStaticsError> {
    let n = p.links();
    if let Some(water) = model.physics.water {
        // Every link must be as assumed: wholly submerged, or wholly dry.
        let ok = (0..n).all(|l| {
            let frac = uplift_factors(s.nodes[l][1], s.nodes[l + 1][1], water.level).0;
            if wet { frac == 1.0 } else { frac == 0.0 }
        }) && s.nodes.iter().all(|q| (q[1] <= water.level) == wet);
        if !ok {
            return Err(BedStaticsError::CrossesSurface);
        }
    }
    let mut pin_forces = Vec::with_capacity(n + 1);
    for l in 0..n {
        let d = sub(s.nodes[l + 1], s.nodes[l]);
        let m = d[0].hypot(d[1]);
        pin_forces.push([s.t[l] * d[0] / m, s.t[l] * d[1] / m - 0.5 * w[l]]);
    }
    let d = sub(s.nodes[n], s.nodes[n - 1]);
    let m = d[0].hypot(d[1]);
    pin_forces.push([
        s.t[n - 1] * d[0] / m,
        s.t[n - 1] * d[1] / m + 0.5 * w[n - 1],
    ]);
    let residual = (1..n)
        .map(|k| {
            let b = p.balance(&s, k, true);
            b[0].hypot(b[1]) / p.scale
        })
        .fold(0.0, f64::max);
    let length_residual = (0..n)
        .map(|l| {
            let d = sub(s.nodes[l + 1], s.nodes[l]);
            (d[0].hypot(d[1]) - p.a[l]).abs() / p.a[l]
        })
        .fold(0.0, f64::max);
    let mut on_bed = s.on_bed.clone();
    let tol = 1e-9 * p.a.iter().sum::<f64>() / n as f64;
    on_bed[0] = (s.nodes[0][1] - p.bed).abs() <= tol;
    on_bed[n] = (s.nodes[n][1] - p.bed).abs() <= tol;
    let mut reactions = s.r.clone();
    for k in 0..=n {
        if !s.on_bed[k] {
            reactions[k] = 0.0;
        }
    }
    Ok(BedStatics {
        nodes: s.nodes,
        pin_forces,
        tensions: s.t,
        reactions,
        on_bed,
        loads: p.f.to_vec(),
        iterations,
        residual,
        length_residual,
        force_scale: p.scale,
    })
}

/// The static shape with part of the chain lying on the seabed at `bed`.
///
/// A uniform chain without point bodies (in water, fully submerged, with its submerged
/// weight, or dry) anchored on the bed at the left end with the fairlead above it to the
/// right keeps [`crate::statics::seabed_statics`] (the shipped scenes' starts, unchanged to
/// the bit). Every other line with both ends prescribed on or above the bed (segments, point
/// bodies, the anchor on either side, both ends on the bed), and that case when
/// `seabed_statics` finds no shape, is solved by
/// [`crate::effects::bed_statics::bed_equilibrium`]; a free end and a line crossing the
/// water surface are refused.
pub fn static_shape_on_bed(
    model: &Model,
    bed: f64,
    left: [f64; 2],
    right: [f64; 2],
) -> Result<Catenary, SceneError> {
    let p = &model.physics;
    let a = model.chain.link_length();
    let uniform = p.segments.is_empty() && p.points.is_empty() && p.free_end.is_none();
    let anchored_left =
        (left[1] - bed).abs() <= CONSISTENCY * a && right[1] > bed && right[0] > left[0];
    let submerged_or_dry = p.water.is_none_or(|w| w.level >= right[1]);
    if uniform && anchored_left && submerged_or_dry {
        let mut chain = model.chain.clone();
        if let Some(w) = p.water {
            // The submerged weight.
            chain.gravity *= 1.0 - w.density * p.displacement / chain.mass_per_length;
        }
        match crate::statics::seabed_statics(&chain, left, right) {
            Ok(s) => {
                let mut nodes = s.nodes;
                for q in nodes.iter_mut().take(s.touchdown + 1) {
                    q[1] = bed;
                }
                return Ok(Catenary {
                    nodes,
                    pin_forces: s.pin_forces,
                    iterations: 0,
                });
            }
            Err(old) => {
                return bed_equilibrium(model, bed, left, right)
                    .map(|s| s.catenary())
                    .map_err(|_| SceneError::new("initial.shape", old.to_string()));
            }
        }
    }
    bed_equilibrium(model, bed, left, right)
        .map(|s| s.catenary())
        .map_err(|e| {
            SceneError::new(
                "initial.shape",
                format!(
                    "the hanging shape at t = 0 reaches below the seabed, and the static shape on the bed {e}; give [initial] shape = \"explicit\" positions"
                ),
            )
        })
}
