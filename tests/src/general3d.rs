//! Independent reference integrator for GENERAL chains of N rigid links in SPACE joined by
//! ball joints: the formulation of [`crate::general`] lifted to three coordinates (x, y
//! horizontal, z up, gravity -g e_z), for the checks of the effects in space. It does not
//! depend on `chain_core`, on the power-series method or on the planar references' code:
//!
//! * segments: per-link length `a_l` and mass `R_l` (link l joins nodes l and l+1,
//!   l = 0..N-1), the uniform bar's mass matrix (R_l / 6) [[2,1],[1,2]] (x) I_3 per link;
//! * point masses `node_masses[k]` and applied point forces `node_force(t, k)` at the nodes
//!   (N, towards +x, +y, +z), and optionally `node_force_state(t, k, r_k, v_k)` depending on
//!   the node's own position and velocity (a spring and a damper on a body);
//! * either end prescribed ([`End::Prescribed`], position, velocity and acceleration as
//!   functions of t) or free ([`End::Free`]);
//! * uniform vertical uplift per link (total force, half to each node), gravity on links and
//!   point masses;
//! * normal added mass `A_l`: the Morison fluid inertia per unit length
//!   -(A_l / a_l) Pi_l r_tt with Pi_l = I - e_l e_l^T the projector onto the link's
//!   (two-dimensional) normal plane, e_l the unit tangent; with the linear velocity field of a
//!   rigid link its virtual work gives the configuration-dependent block
//!   (A_l / 6) [[2,1],[1,2]] (x) Pi_l of the mass matrix;
//! * optional Morison drag in a horizontal current U(z, t) = (U_x, U_y, 0) of any direction:
//!   per unit length f = -c_n |w_n| w_n - c_t |w_t| w_t e with w = v(s) - U(z(s), t) the
//!   velocity relative to the water at the point s in [0, 1] along the link (v and z linear
//!   in s), w_t = e . w, w_n = Pi w, c_n = rho_w d C_n / 2, c_t = rho_w pi d C_t / 2. The
//!   generalized forces are the virtual work a_l int_0^1 (1 - s, s) f(s) ds on the two nodes.
//!
//! Drag quadrature: 16 panels per link, each split where w_t changes sign (a kink of
//! |w_t| w_t, generic in space) and where |w_n|^2 has an interior extremum (w_n . w_n'
//! changes sign, w_n' by central differences; in space w_n = 0 only at isolated points, but
//! in planar motion it vanishes on a moving point of every link and the split there makes the
//! integrand smooth on both sides), roots by bisection; then 8-point Gauss-Legendre on every
//! piece. For a uniform current and planar data the pieces are exact polynomials.
//!
//! Unknowns: ALL node coordinates r_0..r_N (x, y, z interleaved). Constraints: one row per
//! link, phi_l = (|r_{l+1} - r_l|^2 - a_l^2) / 2 (Jacobian -d_l at node l, +d_l at node l+1),
//! and three rows r_e = p_e(t) per prescribed end e. Equations of motion (index-1 form, dense
//! KKT, nalgebra LU):
//!
//! ```text
//! M(r) a + G^T lambda + E^T mu = f(t, r, v),   G a = -(|v_{l+1} - v_l|^2)_l,   E a = a_e(t).
//! ```
//!
//! Classical RK4 at a fixed step (the ends overridden by their prescribed values at every
//! stage), then the positions projected back onto the lengths (Gauss-Newton in the mass
//! metric) and the velocities onto the constraints' rate (exact, mass metric) after each
//! step. The works of the supports, the drag, the point forces and the added-mass term are
//! integrated by the same RK4 as the state.
//!
//! End forces, in the seed's convention in space (as `reference3d`): link k carries +F_{k+1}
//! at its node k+1 and -F_k at its node k; the left support pushes node 0 with -F_1
//! ([`Sample::left_force`] = mu of the left rows) and the right support pushes node N with
//! +F_{N+1} ([`Sample::right_force`] = -mu of the right rows).
//!
//! Energy note (as in `general`): Morison's added-mass force ignores the rotation of Pi, so
//! d(energy)/dt = support + drag + point-force power + 1/2 v^T (dM_A/dt) v, the last term
//! being [`GeneralChain3::added_mass_power`] (zero without added mass).

use crate::reference3d::{End3, V3};
use nalgebra::{DMatrix, DVector};
use std::sync::OnceLock;

/// One end of the chain.
pub enum End {
    /// Position, velocity and acceleration of the end node as functions of time.
    Prescribed(Box<dyn Fn(f64) -> End3>),
    /// The end node moves freely.
    Free,
}

impl End {
    /// An end pinned at `p` for all times.
    pub fn fixed(p: V3) -> End {
        End::Prescribed(Box::new(move |_| End3 {
            pos: p,
            vel: [0.0; 3],
            acc: [0.0; 3],
        }))
    }
    pub fn is_free(&self) -> bool {
        matches!(self, End::Free)
    }
}

/// Horizontal current (U_x, U_y) as a function of the height z (and, `Varying`, of time).
pub enum Current {
    /// The same at all heights.
    Uniform([f64; 2]),
    /// A profile U(z).
    Profile(Box<dyn Fn(f64) -> [f64; 2]>),
    /// U(z, t).
    Varying(Box<dyn Fn(f64, f64) -> [f64; 2]>),
}

impl Current {
    pub fn at(&self, z: f64, t: f64) -> [f64; 2] {
        match self {
            Current::Uniform(u) => *u,
            Current::Profile(f) => f(z),
            Current::Varying(f) => f(z, t),
        }
    }
}

/// Morison drag: f = -1/2 rho_w d C_n |w_n| w_n - 1/2 rho_w pi d C_t |w_t| w_t e per unit
/// length, w = v - (U_x(z), U_y(z), 0).
pub struct Drag {
    pub rho_w: f64,
    pub diameter: f64,
    pub cn: f64,
    pub ct: f64,
    pub current: Current,
}

/// A state-dependent point force (t, node, position, velocity) -> force.
pub type StateForce = Box<dyn Fn(f64, usize, V3, V3) -> V3>;

/// General chain in space; all vectors are per link (N entries) except `node_masses`
/// (N + 1).
pub struct GeneralChain3 {
    /// a_l (m).
    pub lengths: Vec<f64>,
    /// R_l (kg per link).
    pub masses: Vec<f64>,
    /// A_l (kg per link), normal added mass.
    pub added_masses: Vec<f64>,
    /// Vertical upward force per link in total (N), uniformly distributed (half to each node).
    pub uplift: Vec<f64>,
    /// Point mass at each node (kg), weight m_k g downwards.
    pub node_masses: Vec<f64>,
    /// Applied point force (N, +x, +y, +z) at node k at time t, excluding the point mass's
    /// weight.
    pub node_force: Box<dyn Fn(f64, usize) -> V3>,
    /// Optional point force at node k depending on the node's position and velocity too,
    /// added to `node_force` wherever that enters (equations of motion, marched pin forces,
    /// statics at rest, force scale, point-force power).
    pub node_force_state: Option<StateForce>,
    pub gravity: f64,
    pub drag: Option<Drag>,
    /// Per-link drag diameters overriding `drag.diameter`.
    pub drag_diameters: Option<Vec<f64>>,
    pub left: End,
    pub right: End,
}

/// Works done on the chain since the start of [`GeneralChain3::integrate`], integrated by
/// the same RK4 as the state.
#[derive(Clone, Copy, Debug, Default)]
pub struct Work {
    pub support: f64,
    pub drag: f64,
    pub point_forces: f64,
    /// Integral of [`GeneralChain3::added_mass_power`].
    pub added_mass: f64,
}

impl Work {
    pub fn total(&self) -> f64 {
        self.support + self.drag + self.point_forces + self.added_mass
    }
}

/// The state at one sample time.
#[derive(Clone, Debug)]
pub struct Sample {
    pub t: f64,
    pub nodes: Vec<V3>,
    pub velocities: Vec<V3>,
    pub accelerations: Vec<V3>,
    /// F_1 from the multipliers of the left end's rows: the left support pushes node 0 with
    /// -F_1 (it includes node 0's point mass and point force). None for a free end.
    pub left_force: Option<V3>,
    /// F_{N+1}: the right support pushes node N with +F_{N+1}. None for a free end.
    pub right_force: Option<V3>,
    /// Marched pin forces, N + 1 entries, from the left (from `left_force`, or zero at a free
    /// left end) with Newton's law link by link: entry k < N is the force link k carries at
    /// its node k (it feels minus it), after node k's point mass; entry N the force link N-1
    /// carries at node N, before node N's point mass.
    pub pin_forces: Vec<V3>,
    /// The right support force from the march (then node N's equation), for comparison with
    /// `right_force`; None for a free end (see [`GeneralChain3::free_end_residual`]).
    pub right_force_marched: Option<V3>,
    /// Works since t0.
    pub work: Work,
}

/// Result of [`GeneralChain3::static_shape`].
#[derive(Clone, Debug)]
pub struct StaticShape {
    pub nodes: Vec<V3>,
    /// Marched pin forces at rest, as [`Sample::pin_forces`].
    pub pin_forces: Vec<V3>,
    pub left_force: Option<V3>,
    pub right_force: Option<V3>,
    /// Link multipliers lambda_l (lambda_l a_l = tension).
    pub multipliers: Vec<f64>,
    pub iterations: usize,
    /// Final scaled residual (forces / force scale, phi_l / a_l^2, end offsets / mean length).
    pub residual: f64,
}

struct Eval {
    acc: Vec<V3>,
    left_force: Option<V3>,
    right_force: Option<V3>,
    power: Work,
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn lerp(a: V3, b: V3, s: f64) -> V3 {
    [0, 1, 2].map(|p| (1.0 - s) * a[p] + s * b[p])
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
/// Unit tangent of the link from r0 to r1.
fn tangent(r0: V3, r1: V3) -> V3 {
    let d = sub(r1, r0);
    let len = norm(d);
    d.map(|c| c / len)
}

/// Gauss-Legendre rule of 8 points on [0, 1] (nodes, weights): roots of P_8 by Newton from
/// Chebyshev-like starts, weights 2 / ((1 - x^2) P_8'(x)^2).
fn gauss_legendre8() -> &'static [(f64, f64); 8] {
    static RULE: OnceLock<[(f64, f64); 8]> = OnceLock::new();
    RULE.get_or_init(|| {
        const N: usize = 8;
        // P_N and P_N' by the three-term recurrence.
        let p = |x: f64| -> (f64, f64) {
            let (mut a, mut b) = (1.0, x);
            for k in 2..=N {
                let c = ((2 * k - 1) as f64 * x * b - (k - 1) as f64 * a) / k as f64;
                a = b;
                b = c;
            }
            (b, N as f64 * (a - x * b) / (1.0 - x * x))
        };
        let mut rule = [(0.0, 0.0); N];
        for (i, slot) in rule.iter_mut().enumerate() {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (N as f64 + 0.5)).cos();
            for _ in 0..50 {
                let (v, dv) = p(x);
                let step = v / dv;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dv) = p(x);
            *slot = (0.5 * (1.0 + x), 1.0 / ((1.0 - x * x) * dv * dv));
        }
        rule
    })
}

/// A root of g in [s0, s1] by bisection, g(s0) = g0 and g(s1) of the other sign.
fn bisect(g: impl Fn(f64) -> f64, s0: f64, s1: f64, g0: f64) -> f64 {
    let (mut lo, mut hi, mut glo) = (s0, s1, g0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let gm = g(mid);
        if gm == 0.0 {
            return mid;
        }
        if (gm < 0.0) == (glo < 0.0) {
            lo = mid;
            glo = gm;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn flat(z: &[V3]) -> DVector<f64> {
    DVector::from_iterator(3 * z.len(), z.iter().flatten().copied())
}

fn unflat(x: &DVector<f64>, nodes: usize) -> Vec<V3> {
    (0..nodes)
        .map(|k| [x[3 * k], x[3 * k + 1], x[3 * k + 2]])
        .collect()
}

impl GeneralChain3 {
    /// A chain with the given segments and ends and no other effects.
    pub fn new(lengths: Vec<f64>, masses: Vec<f64>, gravity: f64, left: End, right: End) -> Self {
        let n = lengths.len();
        assert!(n >= 1 && masses.len() == n);
        GeneralChain3 {
            lengths,
            masses,
            added_masses: vec![0.0; n],
            uplift: vec![0.0; n],
            node_masses: vec![0.0; n + 1],
            node_force: Box::new(|_, _| [0.0; 3]),
            node_force_state: None,
            gravity,
            drag: None,
            drag_diameters: None,
            left,
            right,
        }
    }

    /// N equal links of a uniform chain.
    pub fn uniform(
        links: usize,
        length: f64,
        mass_per_length: f64,
        gravity: f64,
        left: End,
        right: End,
    ) -> Self {
        let a = length / links as f64;
        Self::new(
            vec![a; links],
            vec![mass_per_length * a; links],
            gravity,
            left,
            right,
        )
    }

    pub fn links(&self) -> usize {
        self.lengths.len()
    }

    fn check(&self) {
        let n = self.links();
        assert!(
            self.masses.len() == n
                && self.added_masses.len() == n
                && self.uplift.len() == n
                && self.node_masses.len() == n + 1,
            "per-link vectors need N entries, node_masses N + 1"
        );
    }

    /// Prescribed ends as (node, kinematics at t), left first (the order of the mu rows).
    fn ends_at(&self, t: f64) -> Vec<(usize, End3)> {
        let mut out = Vec::with_capacity(2);
        if let End::Prescribed(f) = &self.left {
            out.push((0, f(t)));
        }
        if let End::Prescribed(f) = &self.right {
            out.push((self.links(), f(t)));
        }
        out
    }

    fn prescribed_nodes(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(2);
        if !self.left.is_free() {
            out.push(0);
        }
        if !self.right.is_free() {
            out.push(self.links());
        }
        out
    }

    fn n_constraints(&self) -> usize {
        self.links() + 3 * self.prescribed_nodes().len()
    }

    /// M(r): the links' bar matrices, the added mass with the links' Pi at r, point masses.
    fn mass_matrix(&self, z: &[V3]) -> DMatrix<f64> {
        let n = self.links();
        let mut m = DMatrix::<f64>::zeros(3 * (n + 1), 3 * (n + 1));
        for l in 0..n {
            let c = self.masses[l] / 6.0;
            let ca = self.added_masses[l] / 6.0;
            let e = if ca != 0.0 {
                tangent(z[l], z[l + 1])
            } else {
                [0.0; 3]
            };
            for (i, j, b) in [
                (l, l, 2.0),
                (l, l + 1, 1.0),
                (l + 1, l, 1.0),
                (l + 1, l + 1, 2.0),
            ] {
                for p in 0..3 {
                    for q in 0..3 {
                        let id = if p == q { 1.0 } else { 0.0 };
                        let pi = if ca != 0.0 { id - e[p] * e[q] } else { 0.0 };
                        m[(3 * i + p, 3 * j + q)] += b * (c * id + ca * pi);
                    }
                }
            }
        }
        for k in 0..=n {
            for p in 0..3 {
                m[(3 * k + p, 3 * k + p)] += self.node_masses[k];
            }
        }
        m
    }

    /// C = [G; E].
    fn constraint_matrix(&self, z: &[V3]) -> DMatrix<f64> {
        let n = self.links();
        let pres = self.prescribed_nodes();
        let mut c = DMatrix::<f64>::zeros(n + 3 * pres.len(), 3 * (n + 1));
        for l in 0..n {
            let d = sub(z[l + 1], z[l]);
            for p in 0..3 {
                c[(l, 3 * l + p)] = -d[p];
                c[(l, 3 * (l + 1) + p)] = d[p];
            }
        }
        for (j, &node) in pres.iter().enumerate() {
            for p in 0..3 {
                c[(n + 3 * j + p, 3 * node + p)] = 1.0;
            }
        }
        c
    }

    fn kkt(mass: &DMatrix<f64>, c: &DMatrix<f64>) -> DMatrix<f64> {
        let (nz, m) = (mass.nrows(), c.nrows());
        let mut k = DMatrix::<f64>::zeros(nz + m, nz + m);
        k.view_mut((0, 0), (nz, nz)).copy_from(mass);
        k.view_mut((nz, 0), (m, nz)).copy_from(c);
        k.view_mut((0, nz), (nz, m)).copy_from(&c.transpose());
        k
    }

    fn solve(m: DMatrix<f64>, rhs: DVector<f64>) -> DVector<f64> {
        m.lu().solve(&rhs).expect("singular KKT matrix")
    }

    /// Generalized drag forces on the two nodes of link l by virtual work (module doc).
    fn link_drag(&self, d: &Drag, l: usize, t: f64, z: &[V3], v: &[V3]) -> [V3; 2] {
        let (z0, z1, v0, v1) = (z[l], z[l + 1], v[l], v[l + 1]);
        let a = self.lengths[l];
        let e = tangent(z0, z1);
        let dia = self.drag_diameters.as_ref().map_or(d.diameter, |v| v[l]);
        let cn = 0.5 * d.rho_w * dia * d.cn;
        let ct = 0.5 * d.rho_w * std::f64::consts::PI * dia * d.ct;
        // (w_n, w_t) at s.
        let comps = |s: f64| -> (V3, f64) {
            let vs = lerp(v0, v1, s);
            let height = (1.0 - s) * z0[2] + s * z1[2];
            let u = d.current.at(height, t);
            let w = [vs[0] - u[0], vs[1] - u[1], vs[2]];
            let wt = dot(w, e);
            ([0, 1, 2].map(|p| w[p] - wt * e[p]), wt)
        };
        // The derivative of |w_n|^2 / 2 up to a positive factor: w_n . (w_n(s+h) - w_n(s-h)).
        let slope = |s: f64| -> f64 {
            let h = 1e-7;
            let (wn, _) = comps(s);
            let (wp, _) = comps(s + h);
            let (wm, _) = comps(s - h);
            dot(wn, sub(wp, wm))
        };
        let tang = |s: f64| comps(s).1;
        let panels = 16;
        let mut breaks = vec![0.0];
        for p in 0..panels {
            let s0 = p as f64 / panels as f64;
            let s1 = (p + 1) as f64 / panels as f64;
            let mut roots = Vec::with_capacity(2);
            let (t0, t1) = (tang(s0), tang(s1));
            if t0 * t1 < 0.0 {
                roots.push(bisect(tang, s0, s1, t0));
            }
            let (g0, g1) = (slope(s0), slope(s1));
            if g0 * g1 < 0.0 {
                roots.push(bisect(slope, s0, s1, g0));
            }
            roots.sort_by(|x, y| x.partial_cmp(y).unwrap());
            breaks.extend(roots);
            breaks.push(s1);
        }
        let mut out = [[0.0; 3]; 2];
        for w in breaks.windows(2) {
            let (s0, s1) = (w[0], w[1]);
            if s1 <= s0 {
                continue;
            }
            for &(xi, wi) in gauss_legendre8() {
                let s = s0 + (s1 - s0) * xi;
                let wt = (s1 - s0) * wi * a;
                let (wn, wtan) = comps(s);
                let fnm = -cn * norm(wn);
                let ftm = -ct * wtan.abs() * wtan;
                for p in 0..3 {
                    let f = fnm * wn[p] + ftm * e[p];
                    out[0][p] += wt * (1.0 - s) * f;
                    out[1][p] += wt * s * f;
                }
            }
        }
        out
    }

    /// Generalized drag forces at every node (zeros without drag).
    pub fn drag_forces(&self, t: f64, z: &[V3], v: &[V3]) -> Vec<V3> {
        let n = self.links();
        let mut f = vec![[0.0; 3]; n + 1];
        if let Some(d) = &self.drag {
            for l in 0..n {
                let g = self.link_drag(d, l, t, z, v);
                for p in 0..3 {
                    f[l][p] += g[0][p];
                    f[l + 1][p] += g[1][p];
                }
            }
        }
        f
    }

    /// Link weights and uplift (half to each node), point masses' weights.
    fn conservative_forces(&self) -> Vec<V3> {
        let n = self.links();
        let g = self.gravity;
        let mut f = vec![[0.0; 3]; n + 1];
        for l in 0..n {
            let fz = 0.5 * (self.uplift[l] - self.masses[l] * g);
            f[l][2] += fz;
            f[l + 1][2] += fz;
        }
        for k in 0..=n {
            f[k][2] -= self.node_masses[k] * g;
        }
        f
    }

    /// `node_force` plus `node_force_state` at the node's position and velocity.
    fn point_force(&self, t: f64, k: usize, zk: V3, vk: V3) -> V3 {
        let f = (self.node_force)(t, k);
        match &self.node_force_state {
            None => f,
            Some(fs) => {
                let g = fs(t, k, zk, vk);
                [f[0] + g[0], f[1] + g[1], f[2] + g[2]]
            }
        }
    }

    fn point_forces(&self, t: f64, z: &[V3], v: &[V3]) -> Vec<V3> {
        (0..=self.links())
            .map(|k| self.point_force(t, k, z[k], v[k]))
            .collect()
    }

    /// Accelerations, end forces and powers at (t, z, v), the ends already at their values.
    fn evaluate(&self, t: f64, z: &[V3], v: &[V3]) -> Eval {
        let n = self.links();
        let nz = 3 * (n + 1);
        let ends = self.ends_at(t);
        let mass = self.mass_matrix(z);
        let c = self.constraint_matrix(z);
        let fc = self.conservative_forces();
        let fp = self.point_forces(t, z, v);
        let fd = self.drag_forces(t, z, v);
        let mut rhs = DVector::<f64>::zeros(nz + c.nrows());
        for k in 0..=n {
            for p in 0..3 {
                rhs[3 * k + p] = fc[k][p] + fp[k][p] + fd[k][p];
            }
        }
        for l in 0..n {
            let dv = sub(v[l + 1], v[l]);
            rhs[nz + l] = -dot(dv, dv);
        }
        for (j, (_, ek)) in ends.iter().enumerate() {
            for p in 0..3 {
                rhs[nz + n + 3 * j + p] = ek.acc[p];
            }
        }
        let sol = Self::solve(Self::kkt(&mass, &c), rhs);
        let acc = unflat(&sol, n + 1);
        let (mut left_force, mut right_force) = (None, None);
        let mut support = 0.0;
        for (j, (node, ek)) in ends.iter().enumerate() {
            let mu = [0, 1, 2].map(|p| sol[nz + n + 3 * j + p]);
            // The support's force on the node is -mu.
            support -= dot(mu, ek.vel);
            if *node == 0 {
                left_force = Some(mu);
            } else {
                right_force = Some(mu.map(|x| -x));
            }
        }
        let (mut drag, mut point) = (0.0, 0.0);
        for k in 0..=n {
            drag += dot(fd[k], v[k]);
            point += dot(fp[k], v[k]);
        }
        Eval {
            acc,
            left_force,
            right_force,
            power: Work {
                support,
                drag,
                point_forces: point,
                added_mass: self.added_mass_power(z, v),
            },
        }
    }

    /// Total force on link l other than the pin forces: weight, uplift, the added-mass force
    /// -A Pi (mean acceleration) and (if `with_drag`) the drag.
    fn link_force(&self, l: usize, t: f64, z: &[V3], v: &[V3], acc: &[V3], with_drag: bool) -> V3 {
        let mut f = [0.0, 0.0, self.uplift[l] - self.masses[l] * self.gravity];
        if self.added_masses[l] != 0.0 {
            let e = tangent(z[l], z[l + 1]);
            let am = lerp(acc[l], acc[l + 1], 0.5);
            let ae = dot(e, am);
            for p in 0..3 {
                f[p] -= self.added_masses[l] * (am[p] - ae * e[p]);
            }
        }
        if with_drag && let Some(d) = &self.drag {
            let g = self.link_drag(d, l, t, z, v);
            for p in 0..3 {
                f[p] += g[0][p] + g[1][p];
            }
        }
        f
    }

    /// Marched pin forces from the left and the marched right support force (see [`Sample`]).
    fn march(
        &self,
        t: f64,
        z: &[V3],
        v: &[V3],
        acc: &[V3],
        left_force: Option<V3>,
        with_drag: bool,
    ) -> (Vec<V3>, V3) {
        let n = self.links();
        let g = self.gravity;
        // Node k: m a = S + P_{k-1 side} - P_k + F_k - m g e_z, so the force passed on is
        // m a - F_k + m g e_z + (incoming) with the support's -S folded into the incoming.
        let node_out = |k: usize, incoming: V3| -> V3 {
            let m = self.node_masses[k];
            let f = self.point_force(t, k, z[k], v[k]);
            let mut out = [0, 1, 2].map(|p| m * acc[k][p] - f[p] + incoming[p]);
            out[2] += m * g;
            out
        };
        let mut pins = Vec::with_capacity(n + 1);
        pins.push(node_out(0, left_force.unwrap_or([0.0; 3])));
        let mut far = [0.0; 3];
        for l in 0..n {
            let fl = self.link_force(l, t, z, v, acc, with_drag);
            let am = lerp(acc[l], acc[l + 1], 0.5);
            let p = pins[l];
            far = [0, 1, 2].map(|q| p[q] + self.masses[l] * am[q] - fl[q]);
            if l + 1 < n {
                pins.push(node_out(l + 1, far));
            }
        }
        pins.push(far);
        (pins, node_out(n, far))
    }

    /// Minimise (v - w)^T M (v - w) subject to G v = 0 and the prescribed ends' velocities.
    fn project_velocities_full(&self, t: f64, z: &[V3], w: &[V3]) -> Vec<V3> {
        let n = self.links();
        let nz = 3 * (n + 1);
        let mass = self.mass_matrix(z);
        let c = self.constraint_matrix(z);
        let mut rhs = DVector::<f64>::zeros(nz + c.nrows());
        rhs.rows_mut(0, nz).copy_from(&(&mass * flat(w)));
        for (j, (_, ek)) in self.ends_at(t).iter().enumerate() {
            for p in 0..3 {
                rhs[nz + n + 3 * j + p] = ek.vel[p];
            }
        }
        let sol = Self::solve(Self::kkt(&mass, &c), rhs);
        unflat(&sol, n + 1)
    }

    /// Gauss-Newton projection (mass metric) of the positions onto the lengths, the
    /// prescribed ends held.
    fn project_positions(&self, z: &mut [V3]) {
        let n = self.links();
        let nz = 3 * (n + 1);
        for _ in 0..30 {
            let mut rhs = DVector::<f64>::zeros(nz + self.n_constraints());
            let mut converged = true;
            for l in 0..n {
                let d = sub(z[l + 1], z[l]);
                let a2 = self.lengths[l] * self.lengths[l];
                let phi = 0.5 * (dot(d, d) - a2);
                if phi.abs() > 1e-15 * a2 {
                    converged = false;
                }
                rhs[nz + l] = -phi;
            }
            if converged {
                return;
            }
            let sol = Self::solve(
                Self::kkt(&self.mass_matrix(z), &self.constraint_matrix(z)),
                rhs,
            );
            for k in 0..=n {
                for p in 0..3 {
                    z[k][p] += sol[3 * k + p];
                }
            }
        }
    }

    fn set_ends(&self, t: f64, z: &mut [V3], v: &mut [V3]) {
        for (node, ek) in self.ends_at(t) {
            z[node] = ek.pos;
            v[node] = ek.vel;
        }
    }

    fn consistent(&self, t: f64, z: &mut [V3], v: &mut [V3]) {
        self.set_ends(t, z, v);
        self.project_positions(z);
        let vp = self.project_velocities_full(t, z, v);
        v.copy_from_slice(&vp);
    }

    /// Velocities of least kinetic energy (mass metric, with added and point masses) that
    /// meet the constraints' rate with the prescribed ends' velocities at t.
    pub fn min_kinetic_energy_velocities(&self, t: f64, nodes: &[V3]) -> Vec<V3> {
        self.check();
        assert_eq!(nodes.len(), self.links() + 1);
        self.project_velocities_full(t, nodes, &vec![[0.0; 3]; nodes.len()])
    }

    /// The velocities closest to `guess` in the mass metric that meet the constraints' rate
    /// with the prescribed ends' velocities at t.
    pub fn consistent_velocities(&self, t: f64, nodes: &[V3], guess: &[V3]) -> Vec<V3> {
        self.check();
        let mut w = guess.to_vec();
        let mut z = nodes.to_vec();
        self.set_ends(t, &mut z, &mut w);
        self.project_velocities_full(t, &z, &w)
    }

    fn stage(&self, t: f64, z: &[V3], v: &[V3]) -> (Vec<V3>, Work) {
        let mut z = z.to_vec();
        let mut v = v.to_vec();
        self.set_ends(t, &mut z, &mut v);
        let e = self.evaluate(t, &z, &v);
        (e.acc, e.power)
    }

    fn rk4_step(&self, t: f64, h: f64, z: &mut [V3], v: &mut [V3], w: &mut Work) {
        let ahead = |base: &[V3], k: &[V3], s: f64| -> Vec<V3> {
            base.iter()
                .zip(k)
                .map(|(b, k)| [0, 1, 2].map(|p| b[p] + s * k[p]))
                .collect()
        };
        let k1x = v.to_vec();
        let (k1v, p1) = self.stage(t, z, v);
        let (x2, v2) = (ahead(z, &k1x, 0.5 * h), ahead(v, &k1v, 0.5 * h));
        let (k2v, p2) = self.stage(t + 0.5 * h, &x2, &v2);
        let (x3, v3) = (ahead(z, &v2, 0.5 * h), ahead(v, &k2v, 0.5 * h));
        let (k3v, p3) = self.stage(t + 0.5 * h, &x3, &v3);
        let (x4, v4) = (ahead(z, &v3, h), ahead(v, &k3v, h));
        let (k4v, p4) = self.stage(t + h, &x4, &v4);
        for k in 0..z.len() {
            for p in 0..3 {
                z[k][p] += h / 6.0 * (k1x[k][p] + 2.0 * v2[k][p] + 2.0 * v3[k][p] + v4[k][p]);
                v[k][p] += h / 6.0 * (k1v[k][p] + 2.0 * k2v[k][p] + 2.0 * k3v[k][p] + k4v[k][p]);
            }
        }
        let comb = |f: fn(&Work) -> f64| h / 6.0 * (f(&p1) + 2.0 * f(&p2) + 2.0 * f(&p3) + f(&p4));
        w.support += comb(|w| w.support);
        w.drag += comb(|w| w.drag);
        w.point_forces += comb(|w| w.point_forces);
        w.added_mass += comb(|w| w.added_mass);
    }

    fn sample(&self, t: f64, z: &[V3], v: &[V3], work: Work) -> Sample {
        let e = self.evaluate(t, z, v);
        let (pins, right_marched) = self.march(t, z, v, &e.acc, e.left_force, true);
        Sample {
            t,
            nodes: z.to_vec(),
            velocities: v.to_vec(),
            accelerations: e.acc,
            left_force: e.left_force,
            right_force: e.right_force,
            pin_forces: pins,
            right_force_marched: if self.right.is_free() {
                None
            } else {
                Some(right_marched)
            },
            work,
        }
    }

    /// For a free right end: the force the marched pin forces leave unbalanced at node N
    /// (zero up to round-off when the dynamics is right).
    pub fn free_end_residual(&self, s: &Sample) -> V3 {
        let (_, r) = self.march(
            s.t,
            &s.nodes,
            &s.velocities,
            &s.accelerations,
            s.left_force,
            true,
        );
        r
    }

    /// From the state at t0, made consistent first (ends set, positions and velocities
    /// projected: a consistent state is unchanged), at the fixed step `h` (shortened to land
    /// on each sample time): a sample at each of `times` (ascending, >= t0).
    pub fn integrate(
        &self,
        t0: f64,
        nodes: &[V3],
        velocities: &[V3],
        h: f64,
        times: &[f64],
    ) -> Vec<Sample> {
        self.check();
        let n = self.links();
        assert!(nodes.len() == n + 1 && velocities.len() == n + 1 && h > 0.0);
        let mut z = nodes.to_vec();
        let mut v = velocities.to_vec();
        self.consistent(t0, &mut z, &mut v);
        let mut work = Work::default();
        let mut t = t0;
        let mut out = Vec::with_capacity(times.len());
        for &target in times {
            assert!(target >= t, "sample times must be ascending and >= t0");
            let start = t;
            let mut i: u64 = 0;
            while t < target {
                let next = start + (i + 1) as f64 * h;
                let step_end = if next >= target - 1e-9 * h {
                    target
                } else {
                    next
                };
                self.rk4_step(t, step_end - t, &mut z, &mut v, &mut work);
                t = step_end;
                self.consistent(t, &mut z, &mut v);
                i += 1;
            }
            out.push(self.sample(t, &z, &v, work));
        }
        out
    }

    /// Kinetic energy (links, added mass with the Pi of `nodes`, point masses) plus potential
    /// energy (weights of links and point masses less the uplift at the link midpoints;
    /// datum z = 0).
    pub fn energy(&self, nodes: &[V3], velocities: &[V3]) -> f64 {
        let g = self.gravity;
        let (z, v) = (nodes, velocities);
        let mut e = 0.0;
        for l in 0..self.links() {
            let (v0, v1) = (v[l], v[l + 1]);
            e += self.masses[l] / 6.0 * (dot(v0, v0) + dot(v0, v1) + dot(v1, v1));
            if self.added_masses[l] != 0.0 {
                let t = tangent(z[l], z[l + 1]);
                // v_i^T Pi v_j = v_i . v_j - (e . v_i)(e . v_j).
                let pij = |a: V3, b: V3| dot(a, b) - dot(t, a) * dot(t, b);
                e += self.added_masses[l] / 6.0 * (pij(v0, v0) + pij(v0, v1) + pij(v1, v1));
            }
            e += (self.masses[l] * g - self.uplift[l]) * 0.5 * (z[l][2] + z[l + 1][2]);
        }
        for k in 0..=self.links() {
            e += 0.5 * self.node_masses[k] * dot(v[k], v[k]) + self.node_masses[k] * g * z[k][2];
        }
        e
    }

    /// Power of the drag on the chain: the generalized drag forces times the node
    /// velocities (= the integral of f . v along the chain).
    pub fn drag_power(&self, t: f64, nodes: &[V3], velocities: &[V3]) -> f64 {
        let f = self.drag_forces(t, nodes, velocities);
        f.iter().zip(velocities).map(|(f, v)| dot(*f, *v)).sum()
    }

    /// Power of all the applied point forces (`node_force` and `node_force_state`).
    pub fn point_force_power(&self, t: f64, nodes: &[V3], velocities: &[V3]) -> f64 {
        (0..velocities.len())
            .map(|k| {
                dot(
                    self.point_force(t, k, nodes[k], velocities[k]),
                    velocities[k],
                )
            })
            .sum()
    }

    /// 1/2 v^T (dM_A/dt) v (module doc). With dPi/dt = -(e' e^T + e e'^T),
    /// e' = (d' - (e . d') e) / |d|, d' = v_{l+1} - v_l, per link
    /// -(A/6) sum_ij B_ij (e . v_i)(e' . v_j), B = [[2,1],[1,2]].
    pub fn added_mass_power(&self, nodes: &[V3], velocities: &[V3]) -> f64 {
        let mut p = 0.0;
        for l in 0..self.links() {
            let am = self.added_masses[l];
            if am == 0.0 {
                continue;
            }
            let len = norm(sub(nodes[l + 1], nodes[l]));
            let e = tangent(nodes[l], nodes[l + 1]);
            let dv = sub(velocities[l + 1], velocities[l]);
            let ed = dot(e, dv);
            let edot = [0, 1, 2].map(|q| (dv[q] - ed * e[q]) / len);
            let vs = [velocities[l], velocities[l + 1]];
            let b = [[2.0, 1.0], [1.0, 2.0]];
            for i in 0..2 {
                for j in 0..2 {
                    p -= am / 6.0 * b[i][j] * dot(e, vs[i]) * dot(edot, vs[j]);
                }
            }
        }
        p
    }

    /// Power of the supports on the chain: -F_1 . v_0 + F_{N+1} . v_N over the prescribed
    /// ends.
    pub fn support_power(&self, s: &Sample) -> f64 {
        let n = self.links();
        let mut p = 0.0;
        if let Some(f) = s.left_force {
            p -= dot(f, s.velocities[0]);
        }
        if let Some(f) = s.right_force {
            p += dot(f, s.velocities[n]);
        }
        p
    }

    /// d(energy)/dt from a sample: v^T M a + 1/2 v^T (dM/dt) v - f_conservative . v.
    pub fn energy_rate(&self, s: &Sample) -> f64 {
        let n = self.links();
        let ma = unflat(
            &(self.mass_matrix(&s.nodes) * flat(&s.accelerations)),
            n + 1,
        );
        let fc = self.conservative_forces();
        let mut r = self.added_mass_power(&s.nodes, &s.velocities);
        for k in 0..=n {
            r += dot(s.velocities[k], ma[k]) - dot(fc[k], s.velocities[k]);
        }
        r
    }

    /// Static applied forces at t: conservative and point forces at rest, and the drag of
    /// the current on the chain at rest if `with_drag`.
    fn static_forces(&self, t: f64, z: &[V3], with_drag: bool) -> Vec<V3> {
        let mut f = self.conservative_forces();
        let zero = vec![[0.0; 3]; z.len()];
        for (k, fp) in self.point_forces(t, z, &zero).into_iter().enumerate() {
            for p in 0..3 {
                f[k][p] += fp[p];
            }
        }
        if with_drag {
            for (k, fd) in self.drag_forces(t, z, &zero).into_iter().enumerate() {
                for p in 0..3 {
                    f[k][p] += fd[p];
                }
            }
        }
        f
    }

    /// A force scale at (t, z, v): weights, uplifts and point forces' sizes.
    pub fn force_scale(&self, t: f64, z: &[V3], v: &[V3]) -> f64 {
        let g = self.gravity;
        let mut s = 0.0;
        for l in 0..self.links() {
            s += self.masses[l] * g + self.uplift[l].abs();
        }
        for k in 0..=self.links() {
            let f = self.point_force(t, k, z[k], v[k]);
            s += self.node_masses[k] * g + f.iter().map(|x| x.abs()).sum::<f64>();
        }
        s.max(1e-300)
    }

    /// Static equilibrium at t with the ends prescribed (positions at t) or free, without
    /// drag: damped Newton on (positions, lambda, mu) for f - G^T lambda - E^T mu = 0,
    /// phi = 0, r_e = p_e(t), from `guess` (multipliers by least squares). Panics if it does
    /// not converge.
    pub fn static_shape(&self, t: f64, guess: &[V3]) -> StaticShape {
        self.static_solve(t, guess, false)
    }

    /// As [`Self::static_shape`], with the drag of the current on the chain at rest
    /// (w = -(U_x, U_y, 0)); the Jacobian of the drag by central differences.
    pub fn static_shape_in_current(&self, t: f64, guess: &[V3]) -> StaticShape {
        assert!(self.drag.is_some(), "static_shape_in_current needs drag");
        self.static_solve(t, guess, true)
    }

    fn static_solve(&self, t: f64, guess: &[V3], with_drag: bool) -> StaticShape {
        self.check();
        let n = self.links();
        let nz = 3 * (n + 1);
        let pres = self.prescribed_nodes();
        assert!(!pres.is_empty(), "statics needs a prescribed end");
        assert_eq!(guess.len(), n + 1);
        let m = self.n_constraints();
        let ends = self.ends_at(t);
        let fs = self.force_scale(t, guess, &vec![[0.0; 3]; n + 1]);
        let aref = self.lengths.iter().sum::<f64>() / n as f64;
        let mut z = guess.to_vec();
        for (node, ek) in &ends {
            z[*node] = ek.pos;
        }
        let mut y = {
            let c = self.constraint_matrix(&z);
            let f = flat(&self.static_forces(t, &z, with_drag));
            (&c * c.transpose())
                .lu()
                .solve(&(&c * f))
                .expect("degenerate constraints at the guess")
        };
        let residual = |z: &[V3], y: &DVector<f64>| -> (DVector<f64>, f64) {
            let c = self.constraint_matrix(z);
            let rz = flat(&self.static_forces(t, z, with_drag)) - c.transpose() * y;
            let mut r = DVector::<f64>::zeros(nz + m);
            r.rows_mut(0, nz).copy_from(&rz);
            let mut merit = rz.norm_squared() / (fs * fs);
            for l in 0..n {
                let d = sub(z[l + 1], z[l]);
                let a2 = self.lengths[l] * self.lengths[l];
                let phi = 0.5 * (dot(d, d) - a2);
                r[nz + l] = phi;
                merit += (phi / a2).powi(2);
            }
            for (j, (node, ek)) in ends.iter().enumerate() {
                for p in 0..3 {
                    let off = z[*node][p] - ek.pos[p];
                    r[nz + n + 3 * j + p] = off;
                    merit += (off / aref).powi(2);
                }
            }
            (r, merit.sqrt())
        };
        let (mut r, mut merit) = residual(&z, &y);
        let mut iterations = 0;
        while iterations < 200 && merit > 1e-15 {
            iterations += 1;
            let c = self.constraint_matrix(&z);
            let mut jac = DMatrix::<f64>::zeros(nz + m, nz + m);
            if with_drag || self.node_force_state.is_some() {
                let hstep = 1e-6 * aref;
                for col in 0..nz {
                    let (k, p) = (col / 3, col % 3);
                    let mut zp = z.clone();
                    zp[k][p] += hstep;
                    let fp = self.static_forces(t, &zp, with_drag);
                    zp[k][p] -= 2.0 * hstep;
                    let fm = self.static_forces(t, &zp, with_drag);
                    for kk in 0..=n {
                        for q in 0..3 {
                            jac[(3 * kk + q, col)] = (fp[kk][q] - fm[kk][q]) / (2.0 * hstep);
                        }
                    }
                }
            }
            for l in 0..n {
                let lam = y[l];
                for p in 0..3 {
                    let (i0, i1) = (3 * l + p, 3 * (l + 1) + p);
                    jac[(i0, i0)] -= lam;
                    jac[(i1, i1)] -= lam;
                    jac[(i0, i1)] += lam;
                    jac[(i1, i0)] += lam;
                }
            }
            jac.view_mut((nz, 0), (m, nz)).copy_from(&c);
            jac.view_mut((0, nz), (nz, m)).copy_from(&(-c.transpose()));
            let step = Self::solve(jac, -&r);
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..40 {
                let mut zt = z.clone();
                for k in 0..=n {
                    for p in 0..3 {
                        zt[k][p] += alpha * step[3 * k + p];
                    }
                }
                let yt = &y + alpha * step.rows(nz, m);
                let (rt, mt) = residual(&zt, &yt);
                if mt < merit {
                    (z, y, r, merit) = (zt, yt, rt, mt);
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        assert!(
            merit < 1e-11,
            "static_shape did not converge: scaled residual {merit:e} after {iterations} iterations"
        );
        let (mut left_force, mut right_force) = (None, None);
        for (j, &node) in pres.iter().enumerate() {
            let mu = [0, 1, 2].map(|p| y[n + 3 * j + p]);
            if node == 0 {
                left_force = Some(mu);
            } else {
                right_force = Some(mu.map(|x| -x));
            }
        }
        let zero = vec![[0.0; 3]; n + 1];
        let (pin_forces, _) = self.march(t, &z, &zero, &zero, left_force, with_drag);
        StaticShape {
            nodes: z,
            pin_forces,
            left_force,
            right_force,
            multipliers: (0..n).map(|l| y[l]).collect(),
            iterations,
            residual: merit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Gauss rule integrates s^15 exactly on [0, 1] and its weights sum to 1.
    #[test]
    fn gauss_rule_is_exact_to_degree_15() {
        let s: f64 = gauss_legendre8().iter().map(|(x, w)| w * x.powi(15)).sum();
        assert!((s - 1.0 / 16.0).abs() < 1e-15);
        let s: f64 = gauss_legendre8().iter().map(|(_, w)| w).sum();
        assert!((s - 1.0).abs() < 1e-15);
    }

    /// The split composite quadrature of the drag against a brute-force midpoint rule
    /// (400 000 points; its error ~ 1e-11 relative, the kinks costing O(dx^3) each) on a
    /// link in space whose w_t changes sign and whose |w_n| passes close to zero, for a
    /// uniform current and a turning profile. Bound 1e-8 relative.
    #[test]
    fn drag_quadrature_matches_brute_force() {
        let mut c = GeneralChain3::uniform(1, 2.0, 1.0, 9.81, End::Free, End::Free);
        let z = vec![[0.0, 0.0, 0.0], [1.2, 0.4, -1.5491933384829668]];
        let v = vec![[1.5, 0.3, 0.2], [-0.9, -0.5, 1.1]];
        for current in [
            Current::Uniform([0.2, -0.1]),
            Current::Profile(Box::new(|h: f64| [0.2 + 0.5 * h, 0.3 * h * h - 0.1])),
        ] {
            c.drag = Some(Drag {
                rho_w: 1000.0,
                diameter: 0.1,
                cn: 1.1,
                ct: 0.6,
                current,
            });
            let d = c.drag.as_ref().unwrap();
            let got = c.link_drag(d, 0, 0.0, &z, &v);
            let e = tangent(z[0], z[1]);
            let (kn, kt) = (
                0.5 * 1000.0 * 0.1 * 1.1,
                0.5 * 1000.0 * std::f64::consts::PI * 0.1 * 0.6,
            );
            let m = 400_000;
            let mut want = [[0.0; 3]; 2];
            for i in 0..m {
                let s = (i as f64 + 0.5) / m as f64;
                let vs = lerp(v[0], v[1], s);
                let u = d.current.at(lerp(z[0], z[1], s)[2], 0.0);
                let w = [vs[0] - u[0], vs[1] - u[1], vs[2]];
                let wt = dot(w, e);
                let wn = [0, 1, 2].map(|p| w[p] - wt * e[p]);
                let h = c.lengths[0] / m as f64;
                for p in 0..3 {
                    let f = -kn * norm(wn) * wn[p] - kt * wt.abs() * wt * e[p];
                    want[0][p] += h * (1.0 - s) * f;
                    want[1][p] += h * s * f;
                }
            }
            let scale = norm(want[0]) + norm(want[1]);
            for k in 0..2 {
                let err = norm(sub(got[k], want[k]));
                assert!(
                    err < 1e-8 * scale,
                    "node {k}: {:?} vs {:?}",
                    got[k],
                    want[k]
                );
            }
        }
    }
}
