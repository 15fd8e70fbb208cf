//! Drift control at each subinterval's start: the projection onto the length constraints
//! and their rate (and, with one-sided constraints, onto the active ones).

use super::control::dynamic;
use crate::kernel::{Series, Shape, per_coordinate, vertical};
use crate::model::Side;

/// Drift control: brings the interior nodes' positions and velocities at a subinterval's
/// start (orders 0 and 1 of its series, after continuation) back onto the length
/// constraints (14), |d_k|^2 = a^2, and their rate (16), d_k . d_k' = 0, with the ends
/// as prescribed.
///
/// Positions: Gauss-Newton on phi_k = (|d_k|^2 - a^2)/2 with the least-squares (minimum
/// Euclidean norm) correction dz = -J^T (J J^T)^-1 phi, J the constraints' Jacobian (row
/// k: -d_k at node k, +d_k at node k+1, interior nodes only). J J^T is tridiagonal (links
/// share one node), so each iteration is O(N) (Thomas' algorithm, no pivoting: J J^T is
/// symmetric positive definite while the chain is not folded onto itself); at most three
/// iterations, stopping once every |phi_k| <= 1e-15 a^2. J J^T is factorised once, at the
/// configuration before the correction, and the factors are reused by the later
/// iterations (a chord iteration: each one multiplies the error by about the relative
/// size of the correction, 1e-10 or less here) and by the velocity projection onto
/// J v = 0 (with the ends' prescribed velocities on the right), whose residual is then
/// that relative size times the velocity drift. A correction larger than 1e-6 a is
/// refactorised. Hand-written: the tridiagonal structure is what makes it O(N) and
/// allocation-free.
///
/// Written over D coordinates per node; the vertical is the last ([`vertical`]).
#[derive(Clone, Debug)]
pub struct Projector<const D: usize = 2> {
    /// Link vectors d_k of the configuration J is taken at.
    d: Vec<[f64; D]>,
    /// Thomas factors of J J^T: the off-diagonal, the elimination multipliers and the
    /// reciprocals of the eliminated diagonal.
    off: Vec<f64>,
    mult: Vec<f64>,
    inv_diag: Vec<f64>,
    rhs: Vec<f64>,
    /// Each link's length when they differ (segments); `None`: all equal to the `a` given.
    lengths: Option<Vec<f64>>,
    /// A free end, whose node is projected like an interior one.
    free: Option<Side>,
    /// The one-sided constraints' active set of the subinterval projected (resting nodes,
    /// slack links), copied from the series; empty without them.
    contact: Vec<bool>,
    slack: Vec<bool>,
    /// Largest position (m) and velocity (m/s) corrections so far.
    pub max_position: f64,
    pub max_velocity: f64,
}

/// Corrections above this fraction of a are followed by a fresh factorisation of J J^T.
const REFACTOR: f64 = 1e-6;

/// u . w over the first `len` coordinates, summed from the first (the order of the plane's
/// `u[0] w[0] + u[1] w[1]`, to the last bit).
#[inline(always)]
fn dot_first<const D: usize>(u: [f64; D], w: [f64; D], len: usize) -> f64 {
    let mut s = u[0] * w[0];
    for i in 1..len {
        s += u[i] * w[i];
    }
    s
}

/// u . w.
#[inline(always)]
fn dot<const D: usize>(u: [f64; D], w: [f64; D]) -> f64 {
    dot_first(u, w, D)
}

impl<const D: usize> Projector<D> {
    pub fn new(links: usize) -> Self {
        Self {
            d: vec![[0.0; D]; links],
            off: vec![0.0; links],
            mult: vec![0.0; links],
            inv_diag: vec![0.0; links],
            rhs: vec![0.0; links],
            lengths: None,
            free: None,
            contact: Vec::with_capacity(links + 1),
            slack: Vec::with_capacity(links),
            max_position: 0.0,
            max_velocity: 0.0,
        }
    }

    /// Projects onto links of lengths `lengths` (the `a` of [`Projector::project`] is then
    /// only the scale of its thresholds), with `free`'s node moving too.
    pub fn with_geometry(mut self, lengths: Vec<f64>, free: Option<Side>) -> Self {
        self.lengths = Some(lengths);
        self.free = free;
        self
    }

    /// Link vectors of order 0 of `series` into `d`.
    #[inline]
    fn load_links<S: Shape>(&mut self, shape: S, series: &Series<D>) {
        let pl = shape.position_len();
        for k in 0..shape.links() {
            self.d[k] = per_coordinate(|i| series.pos[i][(k + 1) * pl] - series.pos[i][k * pl]);
        }
    }

    /// Factorises J J^T at `d` (Thomas' forward elimination). With `ONE_SIDED`, J has no
    /// row for a slack link (an identity row in its place) and no column for the vertical
    /// coordinate of a node resting on the bed (`self.contact`, `self.slack`).
    #[inline]
    fn factor<S: Shape, const ONE_SIDED: bool>(&mut self, shape: S) {
        let n = shape.links();
        // The products over node k's coordinates that the projection moves: a resting
        // node's horizontal ones only.
        let dot_at = |k: usize, u: [f64; D], w: [f64; D]| {
            if ONE_SIDED && self.contact[k] {
                dot_first(u, w, vertical(D))
            } else {
                dot(u, w)
            }
        };
        let mut prev_inv = 0.0;
        let (free_left, free_right) = (
            self.free == Some(Side::Left),
            self.free == Some(Side::Right),
        );
        for k in 0..n {
            // The end links touch one moving node (two at a free end), the others two.
            let (near, far) = (k > 0 || free_left, k + 1 < n || free_right);
            // Links k and k+1 share interior node k+1: J_k J_{k+1}^T = -d_k . d_{k+1}.
            self.off[k] = if k + 1 < n {
                if ONE_SIDED && (self.slack[k] || self.slack[k + 1]) {
                    0.0
                } else {
                    -dot_at(k + 1, self.d[k], self.d[k + 1])
                }
            } else {
                0.0
            };
            let mut diag = if !ONE_SIDED {
                f64::from(near as u8 + far as u8) * dot(self.d[k], self.d[k])
            } else if self.slack[k] {
                1.0
            } else {
                let d = self.d[k];
                let part = |moves: bool, node: usize| if moves { dot_at(node, d, d) } else { 0.0 };
                part(near, k) + part(far, k + 1)
            };
            if k > 0 {
                let w = self.off[k - 1] * prev_inv;
                self.mult[k] = w;
                diag -= w * self.off[k - 1];
            }
            prev_inv = 1.0 / diag;
            self.inv_diag[k] = prev_inv;
        }
    }

    /// Solves (J J^T) lambda = rhs in place with the factors (`rhs` becomes lambda).
    #[inline]
    fn solve<S: Shape>(&mut self, shape: S) {
        let n = shape.links();
        for k in 1..n {
            self.rhs[k] -= self.mult[k] * self.rhs[k - 1];
        }
        self.rhs[n - 1] *= self.inv_diag[n - 1];
        for k in (0..n - 1).rev() {
            self.rhs[k] = (self.rhs[k] - self.off[k] * self.rhs[k + 1]) * self.inv_diag[k];
        }
    }

    /// Subtracts J^T lambda (lambda in `rhs`, J at the current `d`) from coefficient
    /// `order` of the interior nodes: node i moves by d_i lambda_i - d_{i-1} lambda_{i-1}
    /// (with `ONE_SIDED`, a resting node only along the bed; a slack link's lambda is
    /// zero). Returns the largest component moved.
    #[inline]
    fn correct<S: Shape, const ONE_SIDED: bool>(
        &self,
        shape: S,
        series: &mut Series<D>,
        order: usize,
    ) -> f64 {
        let pl = shape.position_len();
        let n = shape.links();
        let mut largest = 0.0f64;
        // Node i's coordinates moved by `delta`: a resting node's horizontal ones only.
        let mut shift = |i: usize, delta: [f64; D]| {
            let moves = if ONE_SIDED && self.contact[i] {
                vertical(D)
            } else {
                D
            };
            for (c, &d) in delta.iter().enumerate().take(moves) {
                series.pos[c][i * pl + order] += d;
                largest = largest.max(d.abs());
            }
        };
        for i in 1..n {
            shift(
                i,
                per_coordinate(|c| self.d[i][c] * self.rhs[i] - self.d[i - 1][c] * self.rhs[i - 1]),
            );
        }
        // A free end moves with its one link: +d_0 lambda_0 at node 1, -d_{N-1} lambda_{N-1}
        // at node N+1.
        match self.free {
            None => {}
            Some(Side::Left) => shift(0, per_coordinate(|c| self.d[0][c] * self.rhs[0])),
            Some(Side::Right) => shift(n, per_coordinate(|c| -self.d[n - 1][c] * self.rhs[n - 1])),
        }
        largest
    }

    /// Projects orders 0 (positions) and 1 (tau-velocities, T v) of `series`' interior
    /// nodes; records the largest corrections.
    pub fn project(&mut self, series: &mut Series<D>, a: f64) {
        self.project_in(dynamic(series), series, a)
    }

    /// [`Projector::project`] for a series of shape `shape`. With one-sided constraints
    /// (`series.contact`, `series.slack` not empty) onto the active ones: the taut links'
    /// lengths and rates, the resting nodes staying on the bed (their vertical coordinate
    /// and velocity, exactly the bed's and zero, are not moved), the slack links free.
    #[inline]
    pub fn project_in<S: Shape>(&mut self, shape: S, series: &mut Series<D>, a: f64) {
        if series.one_sided.contact.is_empty() && series.one_sided.slack.is_empty() {
            self.project_with::<S, false>(shape, series, a);
        } else {
            let n = shape.links();
            self.contact.clear();
            self.contact.extend_from_slice(&series.one_sided.contact);
            self.contact.resize(n + 1, false);
            self.slack.clear();
            self.slack.extend_from_slice(&series.one_sided.slack);
            self.slack.resize(n, false);
            self.project_with::<S, true>(shape, series, a);
        }
    }

    /// [`Projector::project_in`], the one-sided rows compiled in or out.
    #[inline]
    fn project_with<S: Shape, const ONE_SIDED: bool>(
        &mut self,
        shape: S,
        series: &mut Series<D>,
        a: f64,
    ) {
        let n = shape.links();
        let pl = shape.position_len();
        let t = series.step;
        let mut factored = false;
        let mut moved = 0.0f64;
        for _ in 0..3 {
            self.load_links(shape, series);
            let mut worst = 0.0f64;
            // The uniform chain's loop apart: no per-link length to load.
            match &self.lengths {
                None => {
                    for k in 0..n {
                        let d = self.d[k];
                        let phi = 0.5 * (dot(d, d) - a * a);
                        self.rhs[k] = phi;
                        worst = worst.max(phi.abs());
                    }
                }
                Some(lengths) => {
                    for k in 0..n {
                        let (d, ak) = (self.d[k], lengths[k]);
                        let phi = 0.5 * (dot(d, d) - ak * ak);
                        self.rhs[k] = phi;
                        worst = worst.max(phi.abs());
                    }
                }
            }
            if ONE_SIDED {
                // A slack link is free within its length: no row.
                worst = 0.0;
                for k in 0..n {
                    if self.slack[k] {
                        self.rhs[k] = 0.0;
                    }
                    worst = worst.max(self.rhs[k].abs());
                }
            }
            if worst <= 1e-15 * a * a {
                break;
            }
            if !factored {
                self.factor::<S, ONE_SIDED>(shape);
                factored = true;
            }
            self.solve(shape);
            let dz = self.correct::<S, ONE_SIDED>(shape, series, 0);
            moved = moved.max(dz);
        }
        self.max_position = self.max_position.max(moved);
        // Velocities at the projected positions.
        self.load_links(shape, series);
        for k in 0..n {
            let dv: [f64; D] =
                per_coordinate(|i| series.pos[i][(k + 1) * pl + 1] - series.pos[i][k * pl + 1]);
            self.rhs[k] = if ONE_SIDED && self.slack[k] {
                0.0
            } else {
                dot(self.d[k], dv)
            };
        }
        if !factored || moved > REFACTOR * a {
            self.factor::<S, ONE_SIDED>(shape);
        }
        self.solve(shape);
        let dv = self.correct::<S, ONE_SIDED>(shape, series, 1);
        self.max_velocity = self.max_velocity.max(dv / t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of `n` links of length 1 with M = 2, near its constraints but not on them:
    /// nodes along a wave with a perturbation, moving. Coordinate 0 is x, `up` the
    /// vertical and `side` (if any) the third, filled by `lateral(k)`.
    fn chain<const D: usize>(n: usize, up: usize, lateral: impl Fn(usize) -> f64) -> Series<D> {
        let mut s = Series::<D>::new(n, 2, false);
        s.step = 1.0;
        let pl = s.position_len();
        for k in 0..=n {
            let kf = k as f64;
            s.pos[0][k * pl] = 0.8 * kf + 1e-4 * (3.0 * kf).sin();
            s.pos[up][k * pl] = 0.55 * (0.9 * kf).sin();
            s.pos[0][k * pl + 1] = 0.01 * (1.3 * kf).cos();
            s.pos[up][k * pl + 1] = 0.02 * (0.7 * kf).sin();
            for c in 1..D {
                if c != up {
                    s.pos[c][k * pl] = lateral(k);
                    s.pos[c][k * pl + 1] = 0.5 * lateral(k);
                }
            }
        }
        s
    }

    /// The projection written over D is the plane's at D = 2 and, at D = 3, keeps planar
    /// data planar to the last bit: a chain in the x-z plane projected in space gives the
    /// plane's numbers exactly (the products of a zero coordinate add exact zeros), and
    /// its out-of-plane coordinate stays zero. Bound: equality, since the arithmetic is
    /// the same operations in the same order.
    #[test]
    fn planar_data_stays_planar_in_space() {
        let n = 7;
        let mut plane = chain::<2>(n, 1, |_| 0.0);
        let mut space = chain::<3>(n, 2, |_| 0.0);
        Projector::<2>::new(n).project(&mut plane, 1.0);
        Projector::<3>::new(n).project(&mut space, 1.0);
        assert_eq!(space.pos[0], plane.pos[0]);
        assert_eq!(space.pos[2], plane.pos[1]);
        assert!(space.pos[1].iter().all(|&y| y == 0.0));
    }

    /// Out of the plane at D = 3, a chain of unit links in space with its interior nodes
    /// moved by up to 1e-6 (a drift) is brought back onto every link's length and its rate:
    /// |d_k|^2 = a^2 to 1e-13 of a^2 (the chord iterations stop at 1e-15 a^2) and
    /// d_k . d_k' = 0 to 1e-7 (m^2/s here): the velocity step solves with J J^T factorised
    /// before the position correction, which leaves the correction's relative size, 1e-6,
    /// times the velocity drift, 1e-2, times a few links' worth (the type's doc).
    #[test]
    fn projection_in_space_holds_the_constraints() {
        let n = 7;
        let mut s = Series::<3>::new(n, 2, false);
        s.step = 1.0;
        let pl = s.position_len();
        let mut node = [0.0; 3];
        for k in 0..=n {
            let kf = k as f64;
            for c in 0..3 {
                let drift = if k > 0 && k < n {
                    1e-6 * (kf + c as f64).sin()
                } else {
                    0.0
                };
                s.pos[c][k * pl] = node[c] + drift;
                s.pos[c][k * pl + 1] = 0.01 * (1.3 * kf + c as f64).cos();
            }
            // The next unit link: azimuth and elevation varying along the chain.
            let (azimuth, elevation) = (0.4 * kf, 0.6 * (0.8 * kf).sin());
            let d = [
                elevation.cos() * azimuth.cos(),
                elevation.cos() * azimuth.sin(),
                elevation.sin(),
            ];
            node = per_coordinate(|c| node[c] + d[c]);
        }
        Projector::<3>::new(n).project(&mut s, 1.0);
        for k in 0..n {
            let d: [f64; 3] = per_coordinate(|c| s.pos[c][(k + 1) * pl] - s.pos[c][k * pl]);
            let dv: [f64; 3] =
                per_coordinate(|c| s.pos[c][(k + 1) * pl + 1] - s.pos[c][k * pl + 1]);
            let length = dot(d, d) - 1.0;
            let rate = dot(d, dv);
            assert!(length.abs() < 1e-13, "link {k}: |d|^2 - a^2 = {length}");
            assert!(rate.abs() < 1e-7, "link {k}: d . d' = {rate}");
        }
    }
}
