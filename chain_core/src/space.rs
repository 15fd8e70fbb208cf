//! The seed's kernel in space (D = 3): N ball-jointed links under self-weight and
//! distributed loads, both ends prescribed; x and y horizontal, z up, gravity along -z
//! (docs/physics.md, "Lines in three dimensions: the method").
//!
//! # Scaled unknowns
//! As in the plane ([`crate::kernel`]): at order j, node k's pin force
//! F_{kj} = T^2 C_{kj} / R (a 3-vector, metres) at every node, and its scaled
//! acceleration alpha_{kj} = phi_{2j} A_{k,j+2} (Eq. 28, a 3-vector) inside the chain:
//! 6N unknowns.
//!
//! # Equations of link k at order j (scaled by R)
//!
//! ```text
//! (F)  F_{k+1} - F_k - (alpha_{k+1} + alpha_k)/2 = T^2 (g delta_{j0} e_z - f_{kj} / mu)
//! (ML) Pi u_j + e e.(alpha_{k+1} - alpha_k)
//!        = (e x sigma_j) / l - Pi kappa_j - e (phi_{2j} / 2l) Q_j
//! ```
//!
//! with e = Delta_{k0} / l the link's direction at the subinterval's start and l = |Delta_{k0}|
//! its actual length (never the nominal a: with a, the drift of the length leaks into the
//! axial slot and grows), Pi = I - e e^T, f the distributed load per unit length (towards
//! +x, +y, +z; the series hold its vertical component positive downwards, as the plane's
//! p), mu the mass per unit length, and
//!
//! * u_j = F_{k+1,j} - (2 alpha_{k+1,j} + alpha_{kj}) / 6, the unknown part of the effective
//!   force about node k, and kappa_j = -(T^2 g / 2) e_z delta_{j0} + T^2 f_{kj} / (2 mu) its
//!   known part (half the link's weight, and the load's share at node k + 1), so that the
//!   moment about node k is d x G = 0 with G = u + kappa, the vector form of (35c);
//! * sigma_j = sum_{r=1}^{j} Delta_{kr} x G_{k,j-r}: the known part of order j of the
//!   Cauchy product d x G (34a-34d in vector form; it carries the weight's moment);
//! * Q_j = sum_{r=1}^{j+1} Delta_{kr} . Delta_{k,j+2-r}, the known part of (37).
//!
//! The moment d x G = 0 has two independent components (its axial one vanishes). Crossed
//! with e it is -l Pi G = 0: three rows of rank two whose empty axial slot takes the
//! length constraint (37), e.(alpha_{k+1} - alpha_k) = -(phi_{2j} / 2l) Q_j. The two parts
//! are orthogonal, so (ML) is exactly {two moment rows, one length row}, and no transverse
//! frame is needed (none is smooth over every direction; links are often vertical at a
//! fairlead). The matrix depends only on e: one factorisation per subinterval serves all
//! M + 1 orders. At a planar configuration (every e and every right side in the x-z plane)
//! the y rows hold only the y unknowns with a zero right side: planar data stays planar.
//!
//! # Ordering
//! Unknowns node by node: node 1 (F), interior node k (F, alpha), node N+1 (F); rows link
//! by link, (F) then (ML), each x, y, z. [`BlockLu<3>`] eliminates along the chain in
//! O(N), with partial pivoting inside each node's block (the natural order has structural
//! zero pivots).

use alloc::vec;
use alloc::vec::Vec;

use crate::block::{BlockLu, Dim, LinkRows, Node};
use crate::kernel::{
    Dynamic, Kernel, KernelError, LinkConstants, SIXTH, Series, SeriesMut, Shape, THIRD, phi2,
};
use crate::numerics::{Residual, dot, raise_to_magnitude};
use crate::residual::{LinkBalance, NodeAtEnd, residual_over};

/// The vertical coordinate in space.
const Z: usize = 2;

/// The direction of each coordinate of the series' loads: the vertical load is positive
/// downwards, like the weight (the seed's p, and `LinkLoad::p` in every dimension), so
/// f = (load_x, load_y, -load_z) is the load towards +x, +y, +z.
const LOAD_SIGN: [f64; 3] = [1.0, 1.0, -1.0];

/// u x w.
#[inline(always)]
pub fn cross(u: [f64; 3], w: [f64; 3]) -> [f64; 3] {
    [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ]
}

/// Link direction e = d / l and 1 / l, with d = q - p from node p to node q and l = |d|
/// its actual length (the module docs' (ML): never the nominal a), as the kernels in
/// space (this one and the generated ones) take them at a subinterval's start.
#[inline(always)]
pub fn link_direction(p: [f64; 3], q: [f64; 3]) -> ([f64; 3], f64) {
    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
    let inv = 1.0 / libm::sqrt(dot(d, d));
    ([d[0] * inv, d[1] * inv, d[2] * inv], inv)
}

/// The six rows of link `l` ((F) x, y, z, then (ML) x, y, z) for its direction `e` at the
/// subinterval's start. Columns: node l's unknowns (F and, inside the chain, alpha), then
/// node l+1's.
pub fn link_rows(l: usize, links: usize, e: [f64; 3]) -> LinkRows<3> {
    let mut rows: LinkRows<3> = [[0.0; 12]; 6];
    let w = Dim::<3>::node_width(l, links);
    for i in 0..3 {
        rows[i][i] = -1.0;
        rows[i][w + i] = 1.0;
        for m in 0..3 {
            let ee = e[i] * e[m];
            let pi = if i == m { 1.0 - ee } else { -ee };
            rows[3 + i][w + m] = pi;
            if l > 0 {
                rows[3 + i][3 + m] = -pi * SIXTH - ee;
            }
            if l + 1 < links {
                rows[3 + i][w + 3 + m] = -pi * THIRD + ee;
            }
        }
        if l > 0 {
            rows[i][3 + i] = -0.5;
        }
        if l + 1 < links {
            rows[i][w + 3 + i] = -0.5;
        }
    }
    rows
}

/// Adds to link 0's six right sides the terms of node 1's known alpha (or, in the
/// impulse problem, its velocity) `v`: minus its columns of [`link_rows`] times `v`.
#[inline]
fn add_left_end(r: &mut [f64; 6], e: [f64; 3], v: [f64; 3]) {
    // -(-Pi/6 - e e^T) v = v/6 + (5/6) e (e.v).
    let ev = dot(e, v);
    for i in 0..3 {
        r[i] += 0.5 * v[i];
        r[3 + i] += (v[i] - ev * e[i]) * SIXTH + ev * e[i];
    }
}

/// Adds to link N's six right sides the terms of node N+1's known alpha or velocity `v`.
#[inline]
fn add_right_end(r: &mut [f64; 6], e: [f64; 3], v: [f64; 3]) {
    // -(-Pi/3 + e e^T) v.
    let ev = dot(e, v);
    for i in 0..3 {
        r[i] += 0.5 * v[i];
        r[3 + i] += (v[i] - ev * e[i]) * THIRD - ev * e[i];
    }
}

/// The known part of the quadratic sum of (37) at order j in space,
/// sum_{r=1}^{j+1} Delta_r . Delta_{j+2-r}, from each coordinate's differences `d[i]`.
#[inline(always)]
fn quad_sum3(j: usize, d: [&[f64]; 3]) -> f64 {
    let mut q = 0.0;
    for r in 1..=j + 1 {
        for c in d {
            q += c[r] * c[j + 2 - r];
        }
    }
    q
}

/// The hand-written kernel in space for any N >= 2 and M chosen at run time: the seed's
/// equations (self-weight, distributed loads, both ends prescribed).
#[derive(Clone, Debug)]
pub struct SpaceKernel {
    links: usize,
    terms: usize,
    lu: BlockLu<3>,
    /// The right sides of one order, six per link.
    rhs: Vec<f64>,
    /// Each node's unknowns from the last solve: F and (inside) alpha.
    sol: Vec<Node<3>>,
    /// Each link's direction e at the subinterval's start, and 1/l.
    dirs: Vec<[f64; 3]>,
    inv_len: Vec<f64>,
    /// alpha_{kr} of every node (ends included): `acc[i][k*(M+1) + r]`.
    acc: [Vec<f64>; 3],
    /// Link differences Delta_{li} = A_{l+1,i} - A_{li}: `diff[i][l*(M+3) + i]`.
    diff: [Vec<f64>; 3],
    /// Effective forces G_{lr} = u_r + kappa_r: `eff[i][l*(M+1) + r]`.
    eff: [Vec<f64>; 3],
}

/// The constants of one subinterval's orders: T^2, g, 1/mu, and whether the series carry
/// distributed loads.
struct OrderConstants {
    t2: f64,
    gravity: f64,
    inv_mu: f64,
    loads: bool,
}

impl SpaceKernel {
    /// Buffers for N links and M terms; nothing is allocated after this.
    pub fn new(links: usize, terms: usize) -> Self {
        let (n, f, p) = (links, terms + 1, terms + 3);
        Self {
            links,
            terms,
            lu: BlockLu::new(n),
            rhs: vec![0.0; 6 * n],
            sol: vec![[0.0; 6]; n + 1],
            dirs: vec![[0.0; 3]; n],
            inv_len: vec![0.0; n],
            acc: core::array::from_fn(|_| vec![0.0; (n + 1) * f]),
            diff: core::array::from_fn(|_| vec![0.0; n * p]),
            eff: core::array::from_fn(|_| vec![0.0; n * f]),
        }
    }

    /// Factorisation of the last solved subinterval (for diagnostics).
    pub fn factors(&self) -> &BlockLu<3> {
        &self.lu
    }

    /// Each link's direction and reciprocal length from the node positions `node(k)`, and
    /// the factorised matrix they give.
    fn factor_at(&mut self, node: impl Fn(usize) -> [f64; 3]) -> Result<(), KernelError> {
        for l in 0..self.links {
            let (e, inv) = link_direction(node(l), node(l + 1));
            self.inv_len[l] = inv;
            self.dirs[l] = e;
            self.lu.set_link(l, &link_rows(l, self.links, self.dirs[l]));
        }
        self.lu.factor()?;
        Ok(())
    }

    /// The least-kinetic-energy velocities of the nodes at `nodes` with the ends moving at
    /// `left` and `right` (the seed's Eq. 16 in space): by Kelvin's theorem the motion
    /// started impulsively from rest, i.e. the subinterval's system with accelerations
    /// replaced by velocities, pin forces by pin impulses, no weight and no lower orders.
    /// Same matrix, one back-substitution. Returns every node's velocity, ends included.
    pub fn impulse_velocities(
        &mut self,
        nodes: &[[f64; 3]],
        left: [f64; 3],
        right: [f64; 3],
    ) -> Result<Vec<[f64; 3]>, KernelError> {
        let n = self.links;
        self.factor_at(|k| nodes[k])?;
        self.rhs.fill(0.0);
        let (mut first, mut last) = ([0.0; 6], [0.0; 6]);
        add_left_end(&mut first, self.dirs[0], left);
        add_right_end(&mut last, self.dirs[n - 1], right);
        for i in 0..6 {
            self.rhs[i] += first[i];
            self.rhs[6 * (n - 1) + i] += last[i];
        }
        self.lu.solve(&self.rhs, &mut self.sol);
        Ok((0..=n)
            .map(|k| match k {
                0 => left,
                k if k == n => right,
                k => [self.sol[k][3], self.sol[k][4], self.sol[k][5]],
            })
            .collect())
    }

    /// Whether the series have this kernel's sizes.
    fn check_shape(&self, s: &SeriesMut<'_, 3>) -> Result<(), KernelError> {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let loads = !s.load[0].is_empty();
        let fits = (0..3).all(|i| {
            s.pos[i].len() == (n + 1) * pl
                && s.force[i].len() == (n + 1) * fl
                && (!loads || s.load[i].len() == n * fl)
        });
        if fits {
            Ok(())
        } else {
            Err(KernelError::Shape { links: n, terms: m })
        }
    }

    /// What every order reads before the first is solved: the prescribed ends' alpha of
    /// every order (Eq. 28) and each link's differences of orders 0 and 1.
    fn start_orders(&mut self, s: &SeriesMut<'_, 3>) {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        for i in 0..3 {
            for &k in &[0, n] {
                for j in 0..=m {
                    self.acc[i][k * fl + j] = phi2(j) * s.pos[i][k * pl + j + 2];
                }
            }
            for l in 0..n {
                for r in 0..2 {
                    self.diff[i][l * pl + r] = s.pos[i][(l + 1) * pl + r] - s.pos[i][l * pl + r];
                }
            }
        }
    }

    /// kappa_j of link l: half its weight at order 0 and the load's share at node l + 1
    /// (scaled by R).
    #[inline(always)]
    fn known_effective(
        &self,
        s: &SeriesMut<'_, 3>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) -> [f64; 3] {
        let fl = self.terms + 1;
        let mut kappa = [0.0; 3];
        if j == 0 {
            kappa[Z] = -0.5 * c.t2 * c.gravity;
        }
        if c.loads {
            for i in 0..3 {
                kappa[i] += 0.5 * c.t2 * c.inv_mu * LOAD_SIGN[i] * s.load[i][l * fl + j];
            }
        }
        kappa
    }

    /// The six right sides of link l at order j: (F) with the weight and the loads, (ML)
    /// with the known parts of the moment's Cauchy product, the effective force's known
    /// part and the known part of (37), and the prescribed ends' known alpha moved over.
    #[inline(always)]
    fn link_right_sides(
        &self,
        s: &SeriesMut<'_, 3>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) -> [f64; 6] {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let (e, inv_l) = (self.dirs[l], self.inv_len[l]);
        let d = |i: usize| &self.diff[i][l * pl..(l + 1) * pl];
        let g = |i: usize| &self.eff[i][l * fl..(l + 1) * fl];
        let mut r = [0.0; 6];
        if j == 0 {
            r[Z] = c.t2 * c.gravity;
        }
        if c.loads {
            for i in 0..3 {
                r[i] -= c.t2 * c.inv_mu * LOAD_SIGN[i] * s.load[i][l * fl + j];
            }
        }
        // sigma_j = sum_{r=1}^{j} Delta_r x G_{j-r}.
        let mut sigma = [0.0; 3];
        for q in 1..=j {
            let dq = [d(0)[q], d(1)[q], d(2)[q]];
            let gq = [g(0)[j - q], g(1)[j - q], g(2)[j - q]];
            let x = cross(dq, gq);
            for i in 0..3 {
                sigma[i] += x[i];
            }
        }
        let es = cross(e, sigma);
        let kappa = self.known_effective(s, c, l, j);
        let ek = dot(e, kappa);
        let lambda = -phi2(j) * 0.5 * inv_l * quad_sum3(j, [d(0), d(1), d(2)]);
        for i in 0..3 {
            r[3 + i] = es[i] * inv_l - (kappa[i] - ek * e[i]) + lambda * e[i];
        }
        if l == 0 {
            let v = [self.acc[0][j], self.acc[1][j], self.acc[2][j]];
            add_left_end(&mut r, e, v);
        }
        if l + 1 == n {
            let v = [
                self.acc[0][n * fl + j],
                self.acc[1][n * fl + j],
                self.acc[2][n * fl + j],
            ];
            add_right_end(&mut r, e, v);
        }
        r
    }

    /// Node k's unknowns of order j from the solution: its pin force and, inside the
    /// chain, its alpha and the position coefficients A_{k,j+2} = alpha / phi_{2j}.
    #[inline(always)]
    fn node_unknowns(&mut self, s: &mut SeriesMut<'_, 3>, k: usize, j: usize, inv_phi: f64) {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let u = self.sol[k];
        for i in 0..3 {
            s.force[i][k * fl + j] = u[i];
            if k > 0 && k < n {
                self.acc[i][k * fl + j] = u[3 + i];
                s.pos[i][k * pl + j + 2] = u[3 + i] * inv_phi;
            }
        }
    }

    /// What later orders reuse of link l at order j: its effective force G_{lj} and its
    /// differences of order j + 2.
    #[inline(always)]
    fn link_forces(&mut self, s: &SeriesMut<'_, 3>, c: &OrderConstants, l: usize, j: usize) {
        let m = self.terms;
        let (pl, fl) = (m + 3, m + 1);
        let kappa = self.known_effective(s, c, l, j);
        let (k0, k1) = (l, l + 1);
        for i in 0..3 {
            let a = &self.acc[i];
            self.eff[i][l * fl + j] = s.force[i][k1 * fl + j]
                - (2.0 * a[k1 * fl + j] + a[k0 * fl + j]) * SIXTH
                + kappa[i];
            let q = j + 2;
            self.diff[i][l * pl + q] = s.pos[i][k1 * pl + q] - s.pos[i][k0 * pl + q];
        }
    }
}

impl Kernel<3> for SpaceKernel {
    type Shape = Dynamic;
    fn shape(&self) -> Dynamic {
        Dynamic {
            links: self.links,
            terms: self.terms,
        }
    }
    fn links(&self) -> usize {
        self.links
    }
    fn terms(&self) -> usize {
        self.terms
    }
    fn engine(&self) -> &str {
        "generic"
    }
    fn pivot_ratio(&self) -> f64 {
        self.lu.pivot_ratio()
    }

    /// One factorisation of the subinterval's matrix (the link directions of order 0),
    /// then for each order j = 0..=M the links' right sides, one substitution, the nodes'
    /// unknowns and the links' effective forces the later orders reuse.
    fn solve(&mut self, c: &LinkConstants, s: SeriesMut<'_, 3>) -> Result<(), KernelError> {
        self.solve_terms(c, s, self.terms).map(|_| ())
    }

    fn solve_terms(
        &mut self,
        c: &LinkConstants,
        mut s: SeriesMut<'_, 3>,
        terms: usize,
    ) -> Result<usize, KernelError> {
        let (n, m) = (self.links, terms.min(self.terms));
        self.check_shape(&s)?;
        let o = OrderConstants {
            t2: s.step * s.step,
            gravity: c.gravity,
            inv_mu: 1.0 / c.mass_per_length,
            loads: !s.load[0].is_empty(),
        };
        let pl = self.terms + 3;
        let pos = &s.pos;
        let node = |k: usize| [pos[0][k * pl], pos[1][k * pl], pos[2][k * pl]];
        self.factor_at(node)?;
        self.start_orders(&s);
        for j in 0..=m {
            let inv_phi = 1.0 / phi2(j);
            for l in 0..n {
                let r = self.link_right_sides(&s, &o, l, j);
                self.rhs[6 * l..6 * l + 6].copy_from_slice(&r);
            }
            self.lu.solve(&self.rhs, &mut self.sol);
            for k in 0..=n {
                self.node_unknowns(&mut s, k, j, inv_phi);
            }
            for l in 0..n {
                self.link_forces(&s, &o, l, j);
            }
        }
        Ok(m)
    }
}

/// The seed's residuals in space of a solved subinterval at tau = 1 (see [`Residual`]):
/// each link's length (14) and rate (16) ([`residual_over`]) and its moment about node k,
/// d x G / a, every component, against the chain's force scale ([`SpaceBalance`]).
pub fn space_residual<S: Shape>(shape: S, series: &Series<3>, c: &LinkConstants) -> Residual {
    residual_over(shape, series, &mut SpaceBalance::new(series, c))
}

/// The seed's link balance in space at tau = 1 ([`LinkBalance`]).
pub struct SpaceBalance<'a> {
    series: &'a Series<3>,
    fl: usize,
    loads: bool,
    t2_g: f64,
    inv_a: f64,
    inv_a2: f64,
    /// T^2 / (2 mu), the loads' share in G.
    load_share: f64,
}

impl<'a> SpaceBalance<'a> {
    /// The constants of `series`'s subinterval, once per check.
    pub fn new(series: &'a Series<3>, c: &LinkConstants) -> Self {
        let (a, t) = (c.link_length, series.step);
        let loads = !series.load[0].is_empty();
        Self {
            series,
            fl: series.force_len(),
            loads,
            t2_g: t * t * c.gravity,
            inv_a: 1.0 / a,
            inv_a2: 1.0 / (a * a),
            load_share: 0.5 * t * t / c.mass_per_length,
        }
    }
}

impl LinkBalance<3> for SpaceBalance<'_> {
    fn scale_floor(&self) -> f64 {
        self.t2_g
    }

    fn inv_length_squared(&self, _l: usize) -> f64 {
        self.inv_a2
    }

    /// The moment about node k at tau = 1, d x G / a with G = F_{k+1} - (2 alpha_{k+1} +
    /// alpha_k)/6 - (T^2 g / 2) e_z + T^2 f / (2 mu): its largest component.
    fn balance(&mut self, k: usize, left: &NodeAtEnd<3>, right: &NodeAtEnd<3>) -> [f64; 3] {
        let d = left.link_to(right);
        let (ra, la) = (right.acceleration(), left.acceleration());
        let mut g = [0.0; 3];
        for i in 0..3 {
            g[i] = right.force[i] - (2.0 * ra[i] + la[i]) * SIXTH;
        }
        g[Z] -= 0.5 * self.t2_g;
        if self.loads {
            let fl = self.fl;
            for i in 0..3 {
                let f = crate::numerics::horner(&self.series.load[i][k * fl..(k + 1) * fl], 1.0);
                g[i] += self.load_share * LOAD_SIGN[i] * f;
            }
        }
        let mut moment = 0.0;
        for v in cross(d, g) {
            raise_to_magnitude(&mut moment, v * self.inv_a);
        }
        [0.0, 0.0, moment]
    }

    fn checks_force(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar configuration splits: with every link in the x-z plane, the y rows of
    /// (F) and (ML) hold only y unknowns, and the x, z rows none of them.
    #[test]
    fn planar_links_split_the_rows() {
        let n = 4;
        for l in 0..n {
            let t = 0.3 + l as f64;
            let rows = link_rows(l, n, [t.cos(), 0.0, t.sin()]);
            let w = Dim::<3>::node_width(l, n);
            let wn = Dim::<3>::node_width(l + 1, n);
            // Local columns 1 (F_y) and 4 (alpha_y) of each node are the y unknowns.
            let is_y = |col: usize| (if col < w { col } else { col - w }) % 3 == 1;
            for (r, row) in rows.iter().enumerate() {
                let y_row = r % 3 == 1;
                for (col, &v) in row.iter().enumerate().take(w + wn) {
                    if v != 0.0 {
                        assert_eq!(is_y(col), y_row, "link {l}, row {r}, col {col}");
                    }
                }
            }
        }
    }
}
