//! Independent reference integrator for GENERAL plane chains of N rigid pinned links, the
//! generalisation of [`crate::reference`] (same formulation, no power series, no `chain_core`):
//!
//! * segments: per-link length `a_l` and mass `R_l` (link l joins nodes l and l+1, l = 0..N-1);
//! * point masses `node_masses[k]` and applied point forces `node_force(t, k)` at the nodes,
//!   and optionally point forces `node_force_state(t, k, z_k, v_k)` that depend on the node's
//!   own position and velocity as well (a spring and a damper on a body at a free end);
//! * either end prescribed ([`End::Prescribed`]) or free ([`End::Free`]);
//! * normal added mass `A_l` (Morison: fluid inertial force per unit length
//!   -(A_l / a_l) n (n . r_tt)), giving the configuration-dependent link block
//!   (A_l / 6) [[2,1],[1,2]] (x) n n^T of the mass matrix;
//! * uniform vertical uplift per link (half to each node), gravity on links and point masses;
//! * optional Morison drag in a horizontal current U(y).
//!
//! Unknowns: ALL node coordinates z_0..z_N (x, y interleaved). Constraints: one row per link,
//! phi_l = (|z_{l+1} - z_l|^2 - a_l^2) / 2 (Jacobian -d_l at node l, +d_l at node l+1), and two rows
//! z_e = p_e(t) per prescribed end e. Equations of motion (index-1 form, dense KKT, nalgebra LU):
//!
//! ```text
//! M(z) a + G^T lambda + E^T mu = f(t, z, v),   G a = -(|v_{l+1} - v_l|^2)_l,   E a = a_e(t).
//! ```
//!
//! The constraint force on the nodes is -G^T lambda - E^T mu, so the support at a prescribed end
//! pushes its node with S = -mu. Classical RK4 at a fixed step, then projection of the positions
//! (Gauss-Newton in the mass metric) and of the velocities (exact, mass metric) onto the constraints
//! after each step; the ends always take their prescribed values (also at the RK4 stages).
//!
//! Pin-force sign convention (as in `reference`): link k carries +(H_{k+1}, V_{k+1}) at its node k+1
//! and -(H_k, V_k) at its node k.
//!
//! Energy note: with the Morison added mass (a force depending on the acceleration only, with the
//! configuration-dependent direction n), the energy that includes the added mass's kinetic energy
//! 1/2 v^T M_A v is NOT conserved by the model: d(energy)/dt = support + drag + point-force
//! power plus 1/2 v^T (dM_A/dt) v. The last term is [`GeneralChain::added_mass_power`]; it vanishes when
//! all `added_masses` are zero.

use crate::reference::EndKinematics;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use std::sync::OnceLock;

/// One end of the chain.
pub enum End {
    /// Position, velocity and acceleration of the end node as functions of time.
    Prescribed(Box<dyn Fn(f64) -> EndKinematics>),
    /// The end node moves freely (its coordinates are unknowns like interior ones).
    Free,
}

impl End {
    /// An end pinned at `p` for all times.
    pub fn fixed(p: [f64; 2]) -> End {
        End::Prescribed(Box::new(move |_| EndKinematics {
            pos: p,
            vel: [0.0; 2],
            acc: [0.0; 2],
        }))
    }
    pub fn is_free(&self) -> bool {
        matches!(self, End::Free)
    }
}

/// Horizontal current (+X) as a function of the height y (and, `Varying`, of time).
pub enum Current {
    /// The same at all heights: the drag integrand is split exactly at the sign changes of u.n, u.e.
    Uniform(f64),
    /// A profile U(y): composite rule (16 panels x 8 Gauss points per link), panels split at sign
    /// changes of u.n and u.e between their ends (root by bisection).
    Profile(Box<dyn Fn(f64) -> f64>),
    /// U(y, t): a current that ramps up or turns; along a link as `Profile`.
    Varying(Box<dyn Fn(f64, f64) -> f64>),
}

impl Current {
    pub fn at(&self, y: f64, t: f64) -> f64 {
        match self {
            Current::Uniform(u) => *u,
            Current::Profile(f) => f(y),
            Current::Varying(f) => f(y, t),
        }
    }
}

/// Morison drag: f = -1/2 rho_w d Cn |u.n| (u.n) n - 1/2 rho_w pi d Ct |u.e| (u.e) e per unit length,
/// u = v - (U(y), 0) the velocity relative to the current.
pub struct Drag {
    pub rho_w: f64,
    pub diameter: f64,
    pub cn: f64,
    pub ct: f64,
    pub current: Current,
}

/// General chain; all vectors are per link (N entries) except `node_masses` (N + 1).
pub struct GeneralChain {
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
    /// Applied point force (N, +X, +Y) at node k at time t, excluding the point mass's weight.
    pub node_force: Box<dyn Fn(f64, usize) -> [f64; 2]>,
    /// Optional applied point force (N, +X, +Y) at node k at time t that depends on the node's
    /// position z_k and velocity v_k too (a spring and a damper), added to `node_force` wherever
    /// that enters: the equations of motion, the marched pin forces, the statics (at rest, with
    /// its stiffness by central differences), the force scale and the point-force power. None
    /// (the default) leaves every result as without it.
    #[allow(clippy::type_complexity)]
    pub node_force_state: Option<Box<dyn Fn(f64, usize, [f64; 2], [f64; 2]) -> [f64; 2]>>,
    pub gravity: f64,
    pub drag: Option<Drag>,
    /// Per-link drag diameters overriding `drag.diameter` (segments of different lines).
    pub drag_diameters: Option<Vec<f64>>,
    pub left: End,
    pub right: End,
}

/// Works done on the chain since the start of [`GeneralChain::integrate`], integrated by the same
/// RK4 as the state (so an energy balance can be checked to the integrator's accuracy).
#[derive(Clone, Copy, Debug, Default)]
pub struct Work {
    pub support: f64,
    pub drag: f64,
    pub point_forces: f64,
    /// Integral of [`GeneralChain::added_mass_power`].
    pub added_mass: f64,
}

impl Work {
    pub fn total(&self) -> f64 {
        self.support + self.drag + self.point_forces + self.added_mass
    }
}

#[derive(Clone, Debug)]
pub struct GeneralSample {
    pub t: f64,
    pub nodes: Vec<[f64; 2]>,
    pub velocities: Vec<[f64; 2]>,
    pub accelerations: Vec<[f64; 2]>,
    /// DIRECT left support force (H_0, V_0) from the multipliers mu of the prescribed-end rows:
    /// the support pushes node 0 with -(H_0, V_0). It is the force between support and node 0, so it
    /// includes node 0's point mass (inertia and weight) and point force. None for a free end.
    pub left_support: Option<[f64; 2]>,
    /// DIRECT right support force (H_N, V_N) from the multipliers: the support pushes node N with
    /// +(H_N, V_N). None for a free end.
    pub right_support: Option<[f64; 2]>,
    /// DERIVED pin forces, N + 1 entries, marched with Newton's law link by link from the left (from
    /// `left_support`, or from zero at a free left end). Entry k < N is the force on link k at its
    /// node k (link k feels -(H_k, V_k)), i.e. after node k's point mass; entry N is the force
    /// link N-1 carries at its far end (before node N's point mass).
    pub pin_forces: Vec<[f64; 2]>,
    /// DERIVED right support force (marched, then node N's point-mass equation), for comparison with
    /// `right_support`; None for a free end (then the marched free-end residual is what node N's
    /// equation leaves, which should be zero: see `free_end_residual`).
    pub right_support_marched: Option<[f64; 2]>,
    /// Work integrated alongside the state since t0.
    pub work: Work,
}

/// Result of [`GeneralChain::static_shape`].
#[derive(Clone, Debug)]
pub struct StaticShape {
    pub nodes: Vec<[f64; 2]>,
    /// Marched pin forces (accelerations zero), same convention as [`GeneralSample::pin_forces`].
    pub pin_forces: Vec<[f64; 2]>,
    /// Support forces from the multipliers of the prescribed-end rows (same convention as in
    /// [`GeneralSample`]).
    pub left_support: Option<[f64; 2]>,
    pub right_support: Option<[f64; 2]>,
    /// Link multipliers lambda_l (lambda_l |d_l| ~ tension; positive in tension).
    pub multipliers: Vec<f64>,
    pub iterations: usize,
    /// Final scaled residual (forces / force scale, phi_l / a_l^2).
    pub residual: f64,
}

/// Everything computed at one instant.
struct Eval {
    acc: Vec<[f64; 2]>,
    left_support: Option<[f64; 2]>,
    right_support: Option<[f64; 2]>,
    power: Work,
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn lerp(a: [f64; 2], b: [f64; 2], s: f64) -> [f64; 2] {
    [(1.0 - s) * a[0] + s * b[0], (1.0 - s) * a[1] + s * b[1]]
}
/// Unit tangent e and unit normal n = e rotated by +90 degrees.
fn frame(z0: [f64; 2], z1: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let d = sub(z1, z0);
    let len = d[0].hypot(d[1]);
    let e = [d[0] / len, d[1] / len];
    (e, [-e[1], e[0]])
}

/// 8-point Gauss-Legendre rule on [0, 1] (nodes, weights), computed once by Newton on P_8.
fn gauss8() -> &'static [(f64, f64); 8] {
    static GL: OnceLock<[(f64, f64); 8]> = OnceLock::new();
    GL.get_or_init(|| {
        let n = 8usize;
        let legendre = |x: f64| -> (f64, f64) {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            (p1, dp)
        };
        let mut out = [(0.0, 0.0); 8];
        for (i, slot) in out.iter_mut().enumerate() {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp) = legendre(x);
                let dx = p / dp;
                x -= dx;
                if dx.abs() < 1e-17 {
                    break;
                }
            }
            let (_, dp) = legendre(x);
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            *slot = (0.5 * (1.0 + x), 0.5 * w);
        }
        out
    })
}

fn flat(z: &[[f64; 2]]) -> DVector<f64> {
    DVector::from_iterator(2 * z.len(), z.iter().flat_map(|p| [p[0], p[1]]))
}

impl GeneralChain {
    /// A chain with the given segments and ends and no other effects (no point masses or forces,
    /// no added mass, uplift or drag).
    pub fn new(lengths: Vec<f64>, masses: Vec<f64>, gravity: f64, left: End, right: End) -> Self {
        let n = lengths.len();
        assert!(n >= 1 && masses.len() == n);
        GeneralChain {
            lengths,
            masses,
            added_masses: vec![0.0; n],
            uplift: vec![0.0; n],
            node_masses: vec![0.0; n + 1],
            node_force: Box::new(|_, _| [0.0; 2]),
            node_force_state: None,
            gravity,
            drag: None,
            drag_diameters: None,
            left,
            right,
        }
    }

    /// N equal links of a uniform chain of length `length` and mass per length `mass_per_length`.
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

    /// Prescribed ends as (node index, kinematics at t), left first.
    fn ends_at(&self, t: f64) -> Vec<(usize, EndKinematics)> {
        let n = self.links();
        let mut out = Vec::with_capacity(2);
        if let End::Prescribed(f) = &self.left {
            out.push((0, f(t)));
        }
        if let End::Prescribed(f) = &self.right {
            out.push((n, f(t)));
        }
        out
    }

    /// Prescribed node indices, left first (the order of the mu rows).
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
        self.links() + 2 * self.prescribed_nodes().len()
    }

    /// Full mass matrix M(z): links' consistent bar matrices, added mass with the links' normals at z,
    /// point masses.
    fn mass_matrix(&self, z: &[[f64; 2]]) -> DMatrix<f64> {
        let n = self.links();
        let nz = 2 * (n + 1);
        let mut m = DMatrix::<f64>::zeros(nz, nz);
        for l in 0..n {
            let c = self.masses[l] / 6.0;
            let ca = self.added_masses[l] / 6.0;
            let nn = if ca != 0.0 {
                let (_, nv) = frame(z[l], z[l + 1]);
                [
                    [nv[0] * nv[0], nv[0] * nv[1]],
                    [nv[1] * nv[0], nv[1] * nv[1]],
                ]
            } else {
                [[0.0; 2]; 2]
            };
            for (i, j, b) in [
                (l, l, 2.0),
                (l, l + 1, 1.0),
                (l + 1, l, 1.0),
                (l + 1, l + 1, 2.0),
            ] {
                for p in 0..2 {
                    for q in 0..2 {
                        let id = if p == q { 1.0 } else { 0.0 };
                        m[(2 * i + p, 2 * j + q)] += b * (c * id + ca * nn[p][q]);
                    }
                }
            }
        }
        for k in 0..=n {
            m[(2 * k, 2 * k)] += self.node_masses[k];
            m[(2 * k + 1, 2 * k + 1)] += self.node_masses[k];
        }
        m
    }

    /// (M(z) w)_k.
    fn mass_times(&self, z: &[[f64; 2]], w: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let mw = self.mass_matrix(z) * flat(w);
        (0..w.len()).map(|k| [mw[2 * k], mw[2 * k + 1]]).collect()
    }

    /// C = [G; E]: link rows, then two rows per prescribed end.
    fn constraint_matrix(&self, z: &[[f64; 2]]) -> DMatrix<f64> {
        let n = self.links();
        let nz = 2 * (n + 1);
        let pres = self.prescribed_nodes();
        let mut c = DMatrix::<f64>::zeros(n + 2 * pres.len(), nz);
        for l in 0..n {
            let d = sub(z[l + 1], z[l]);
            for p in 0..2 {
                c[(l, 2 * l + p)] = -d[p];
                c[(l, 2 * (l + 1) + p)] = d[p];
            }
        }
        for (j, &node) in pres.iter().enumerate() {
            for p in 0..2 {
                c[(n + 2 * j + p, 2 * node + p)] = 1.0;
            }
        }
        c
    }

    fn kkt(mass: &DMatrix<f64>, c: &DMatrix<f64>) -> DMatrix<f64> {
        let nz = mass.nrows();
        let m = c.nrows();
        let mut k = DMatrix::<f64>::zeros(nz + m, nz + m);
        k.view_mut((0, 0), (nz, nz)).copy_from(mass);
        k.view_mut((nz, 0), (m, nz)).copy_from(c);
        k.view_mut((0, nz), (nz, m)).copy_from(&c.transpose());
        k
    }

    fn solve(m: DMatrix<f64>, rhs: DVector<f64>) -> DVector<f64> {
        m.lu().solve(&rhs).expect("singular KKT matrix")
    }

    /// Generalized drag forces on the two nodes of link l by virtual work.
    fn link_drag(
        &self,
        d: &Drag,
        l: usize,
        t: f64,
        z: &[[f64; 2]],
        v: &[[f64; 2]],
    ) -> [[f64; 2]; 2] {
        let (z0, z1, v0, v1) = (z[l], z[l + 1], v[l], v[l + 1]);
        let a = self.lengths[l];
        let (e, nv) = frame(z0, z1);
        let dia = self.drag_diameters.as_ref().map_or(d.diameter, |v| v[l]);
        let cn = 0.5 * d.rho_w * dia * d.cn;
        let ct = 0.5 * d.rho_w * std::f64::consts::PI * dia * d.ct;
        // Relative normal and tangential velocity components at sigma.
        let comps = |s: f64| -> (f64, f64) {
            let vs = lerp(v0, v1, s);
            let y = (1.0 - s) * z0[1] + s * z1[1];
            let u = [vs[0] - d.current.at(y, t), vs[1]];
            (dot(u, nv), dot(u, e))
        };
        let mut breaks = vec![0.0];
        let add_roots = |s0: f64, s1: f64, exact_linear: bool, breaks: &mut Vec<f64>| {
            let (n0, t0) = comps(s0);
            let (n1, t1) = comps(s1);
            let mut roots = Vec::new();
            for (which, f0, f1) in [(0usize, n0, n1), (1usize, t0, t1)] {
                if f0 * f1 < 0.0 {
                    if exact_linear {
                        roots.push(s0 + (s1 - s0) * f0 / (f0 - f1));
                    } else {
                        let g = |s: f64| if which == 0 { comps(s).0 } else { comps(s).1 };
                        let (mut lo, mut hi, mut flo) = (s0, s1, f0);
                        for _ in 0..80 {
                            let mid = 0.5 * (lo + hi);
                            let fm = g(mid);
                            if fm == 0.0 {
                                lo = mid;
                                hi = mid;
                                break;
                            }
                            if (fm < 0.0) == (flo < 0.0) {
                                lo = mid;
                                flo = fm;
                            } else {
                                hi = mid;
                            }
                            if hi - lo < 1e-16 {
                                break;
                            }
                        }
                        roots.push(0.5 * (lo + hi));
                    }
                }
            }
            roots.sort_by(|a, b| a.partial_cmp(b).unwrap());
            breaks.extend(roots);
            breaks.push(s1);
        };
        match d.current {
            Current::Uniform(_) => add_roots(0.0, 1.0, true, &mut breaks),
            Current::Profile(_) | Current::Varying(_) => {
                let panels = 16;
                for p in 0..panels {
                    let s0 = p as f64 / panels as f64;
                    let s1 = (p + 1) as f64 / panels as f64;
                    add_roots(s0, s1, false, &mut breaks);
                }
            }
        }
        let mut out = [[0.0; 2]; 2];
        for w in breaks.windows(2) {
            let (s0, s1) = (w[0], w[1]);
            if s1 <= s0 {
                continue;
            }
            for &(xi, wi) in gauss8() {
                let s = s0 + (s1 - s0) * xi;
                let wt = (s1 - s0) * wi * a;
                let (un, ut) = comps(s);
                let fnm = -cn * un.abs() * un;
                let ftm = -ct * ut.abs() * ut;
                let f = [fnm * nv[0] + ftm * e[0], fnm * nv[1] + ftm * e[1]];
                for p in 0..2 {
                    out[0][p] += wt * (1.0 - s) * f[p];
                    out[1][p] += wt * s * f[p];
                }
            }
        }
        out
    }

    /// Generalized drag forces at every node (zeros without drag).
    pub fn drag_forces(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let n = self.links();
        let mut f = vec![[0.0; 2]; n + 1];
        if let Some(d) = &self.drag {
            for l in 0..n {
                let g = self.link_drag(d, l, t, z, v);
                for p in 0..2 {
                    f[l][p] += g[0][p];
                    f[l + 1][p] += g[1][p];
                }
            }
        }
        f
    }

    /// Conservative generalized forces: link weights and uplift (half to each node), point masses'
    /// weights.
    fn conservative_forces(&self) -> Vec<[f64; 2]> {
        let n = self.links();
        let g = self.gravity;
        let mut f = vec![[0.0; 2]; n + 1];
        for l in 0..n {
            let fy = 0.5 * (self.uplift[l] - self.masses[l] * g);
            f[l][1] += fy;
            f[l + 1][1] += fy;
        }
        for k in 0..=n {
            f[k][1] -= self.node_masses[k] * g;
        }
        f
    }

    /// The applied point force at node k: `node_force`, plus `node_force_state` at the node's
    /// position and velocity when there is one.
    fn point_force(&self, t: f64, k: usize, zk: [f64; 2], vk: [f64; 2]) -> [f64; 2] {
        let f = (self.node_force)(t, k);
        match &self.node_force_state {
            None => f,
            Some(fs) => {
                let g = fs(t, k, zk, vk);
                [f[0] + g[0], f[1] + g[1]]
            }
        }
    }

    fn point_forces(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]]) -> Vec<[f64; 2]> {
        (0..=self.links())
            .map(|k| self.point_force(t, k, z[k], v[k]))
            .collect()
    }

    /// Accelerations, support forces and powers at (t, z, v); z and v must have the prescribed ends'
    /// values already.
    fn evaluate(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]]) -> Eval {
        let n = self.links();
        let nz = 2 * (n + 1);
        let ends = self.ends_at(t);
        let mass = self.mass_matrix(z);
        let c = self.constraint_matrix(z);
        let fc = self.conservative_forces();
        let fp = self.point_forces(t, z, v);
        let fd = self.drag_forces(t, z, v);
        let mut rhs = DVector::<f64>::zeros(nz + c.nrows());
        for k in 0..=n {
            for p in 0..2 {
                rhs[2 * k + p] = fc[k][p] + fp[k][p] + fd[k][p];
            }
        }
        for l in 0..n {
            let dv = sub(v[l + 1], v[l]);
            rhs[nz + l] = -dot(dv, dv);
        }
        for (j, (_, ek)) in ends.iter().enumerate() {
            for p in 0..2 {
                rhs[nz + n + 2 * j + p] = ek.acc[p];
            }
        }
        let sol = Self::solve(Self::kkt(&mass, &c), rhs);
        let acc: Vec<[f64; 2]> = (0..=n).map(|k| [sol[2 * k], sol[2 * k + 1]]).collect();
        let mut left_support = None;
        let mut right_support = None;
        let mut support_power = 0.0;
        for (j, (node, ek)) in ends.iter().enumerate() {
            let mu = [sol[nz + n + 2 * j], sol[nz + n + 2 * j + 1]];
            // Support force on the node S = -mu.
            support_power += -dot(mu, ek.vel);
            if *node == 0 {
                left_support = Some(mu);
            } else {
                right_support = Some([-mu[0], -mu[1]]);
            }
        }
        let mut drag_power = 0.0;
        let mut point_power = 0.0;
        for k in 0..=n {
            drag_power += dot(fd[k], v[k]);
            point_power += dot(fp[k], v[k]);
        }
        Eval {
            acc,
            left_support,
            right_support,
            power: Work {
                support: support_power,
                drag: drag_power,
                point_forces: point_power,
                added_mass: self.added_mass_power(z, v),
            },
        }
    }

    /// Total force on link l other than the pin forces: weight, uplift, added-mass force
    /// -A n (n . mean acceleration), and the drag (if `with_drag`).
    #[allow(clippy::too_many_arguments)]
    fn link_force(
        &self,
        l: usize,
        t: f64,
        z: &[[f64; 2]],
        v: &[[f64; 2]],
        acc: &[[f64; 2]],
        with_drag: bool,
    ) -> [f64; 2] {
        let mut f = [0.0, self.uplift[l] - self.masses[l] * self.gravity];
        if self.added_masses[l] != 0.0 {
            let (_, nv) = frame(z[l], z[l + 1]);
            let am = lerp(acc[l], acc[l + 1], 0.5);
            let s = -self.added_masses[l] * dot(nv, am);
            f[0] += s * nv[0];
            f[1] += s * nv[1];
        }
        if with_drag && let Some(d) = &self.drag {
            let g = self.link_drag(d, l, t, z, v);
            f[0] += g[0][0] + g[1][0];
            f[1] += g[0][1] + g[1][1];
        }
        f
    }

    /// Marched pin forces from the left and the marched right support force (see GeneralSample).
    fn march(
        &self,
        t: f64,
        z: &[[f64; 2]],
        v: &[[f64; 2]],
        acc: &[[f64; 2]],
        left_support: Option<[f64; 2]>,
        with_drag: bool,
    ) -> (Vec<[f64; 2]>, [f64; 2]) {
        let n = self.links();
        let g = self.gravity;
        // Node k: m a = S + P_k - P'_k + F_k - m g y^, so P_k = m a - F_k + m g y^ + P'_k - S.
        let node_out = |k: usize, incoming: [f64; 2]| -> [f64; 2] {
            let m = self.node_masses[k];
            let f = self.point_force(t, k, z[k], v[k]);
            [
                m * acc[k][0] - f[0] + incoming[0],
                m * acc[k][1] - f[1] + m * g + incoming[1],
            ]
        };
        let ls = left_support.unwrap_or([0.0; 2]);
        // At node 0: S = -left_support, P'_0 = 0.
        let mut pins = Vec::with_capacity(n + 1);
        pins.push(node_out(0, ls));
        let mut far = [0.0; 2];
        for l in 0..n {
            let fl = self.link_force(l, t, z, v, acc, with_drag);
            let am = lerp(acc[l], acc[l + 1], 0.5);
            let r = self.masses[l];
            let p = pins[l];
            far = [p[0] + r * am[0] - fl[0], p[1] + r * am[1] - fl[1]];
            if l + 1 < n {
                pins.push(node_out(l + 1, far));
            }
        }
        pins.push(far);
        // Node N: m a = S - P'_N + F - m g y^  =>  S = m a + P'_N - F + m g y^.
        (pins, node_out(n, far))
    }

    /// Minimise (v - w)^T M (v - w) subject to G v = 0 and the prescribed ends' velocities.
    fn project_velocities_full(&self, t: f64, z: &[[f64; 2]], w: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let n = self.links();
        let nz = 2 * (n + 1);
        let mass = self.mass_matrix(z);
        let c = self.constraint_matrix(z);
        let mw = &mass * flat(w);
        let mut rhs = DVector::<f64>::zeros(nz + c.nrows());
        rhs.rows_mut(0, nz).copy_from(&mw);
        for (j, (_, ek)) in self.ends_at(t).iter().enumerate() {
            for p in 0..2 {
                rhs[nz + n + 2 * j + p] = ek.vel[p];
            }
        }
        let sol = Self::solve(Self::kkt(&mass, &c), rhs);
        (0..=n).map(|k| [sol[2 * k], sol[2 * k + 1]]).collect()
    }

    /// Gauss-Newton projection (mass metric) of the positions onto the length constraints, the
    /// prescribed ends held (they must already be set).
    fn project_positions(&self, z: &mut [[f64; 2]]) {
        let n = self.links();
        let nz = 2 * (n + 1);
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
                z[k][0] += sol[2 * k];
                z[k][1] += sol[2 * k + 1];
            }
        }
    }

    fn set_ends(&self, t: f64, z: &mut [[f64; 2]], v: &mut [[f64; 2]]) {
        for (node, ek) in self.ends_at(t) {
            z[node] = ek.pos;
            v[node] = ek.vel;
        }
    }

    fn consistent(&self, t: f64, z: &mut [[f64; 2]], v: &mut [[f64; 2]]) {
        self.set_ends(t, z, v);
        self.project_positions(z);
        let vp = self.project_velocities_full(t, z, v);
        v.copy_from_slice(&vp);
    }

    /// Velocities of minimum kinetic energy (mass metric, including added and point masses)
    /// consistent with the prescribed ends' velocities at t and the velocity constraints.
    pub fn min_kinetic_energy_velocities(&self, t: f64, nodes: &[[f64; 2]]) -> Vec<[f64; 2]> {
        self.check();
        assert_eq!(nodes.len(), self.links() + 1);
        let w = vec![[0.0; 2]; nodes.len()];
        self.project_velocities_full(t, nodes, &w)
    }

    /// Velocities closest to `guess` in the mass metric satisfying the velocity constraints and the
    /// prescribed ends' velocities at t.
    pub fn project_velocities(
        &self,
        t: f64,
        nodes: &[[f64; 2]],
        guess: &[[f64; 2]],
    ) -> Vec<[f64; 2]> {
        self.check();
        let mut w = guess.to_vec();
        let mut z = nodes.to_vec();
        self.set_ends(t, &mut z, &mut w);
        self.project_velocities_full(t, &z, &w)
    }

    /// Accelerations and powers at stage (t, z, v), ends overridden by their prescribed values.
    fn stage(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]]) -> (Vec<[f64; 2]>, Work) {
        let mut z = z.to_vec();
        let mut v = v.to_vec();
        self.set_ends(t, &mut z, &mut v);
        let e = self.evaluate(t, &z, &v);
        (e.acc, e.power)
    }

    fn rk4_step(&self, t: f64, h: f64, z: &mut [[f64; 2]], v: &mut [[f64; 2]], w: &mut Work) {
        let axpy = |base: &[[f64; 2]], k: &[[f64; 2]], s: f64| -> Vec<[f64; 2]> {
            base.iter()
                .zip(k)
                .map(|(b, k)| [b[0] + s * k[0], b[1] + s * k[1]])
                .collect()
        };
        let k1x = v.to_vec();
        let (k1v, p1) = self.stage(t, z, v);
        let x2 = axpy(z, &k1x, 0.5 * h);
        let v2 = axpy(v, &k1v, 0.5 * h);
        let (k2v, p2) = self.stage(t + 0.5 * h, &x2, &v2);
        let x3 = axpy(z, &v2, 0.5 * h);
        let v3 = axpy(v, &k2v, 0.5 * h);
        let (k3v, p3) = self.stage(t + 0.5 * h, &x3, &v3);
        let x4 = axpy(z, &v3, h);
        let v4 = axpy(v, &k3v, h);
        let (k4v, p4) = self.stage(t + h, &x4, &v4);
        for k in 0..z.len() {
            for p in 0..2 {
                z[k][p] += h / 6.0 * (k1x[k][p] + 2.0 * v2[k][p] + 2.0 * v3[k][p] + v4[k][p]);
                v[k][p] += h / 6.0 * (k1v[k][p] + 2.0 * k2v[k][p] + 2.0 * k3v[k][p] + k4v[k][p]);
            }
        }
        let comb = |a: f64, b: f64, c: f64, d: f64| h / 6.0 * (a + 2.0 * b + 2.0 * c + d);
        w.support += comb(p1.support, p2.support, p3.support, p4.support);
        w.drag += comb(p1.drag, p2.drag, p3.drag, p4.drag);
        w.point_forces += comb(
            p1.point_forces,
            p2.point_forces,
            p3.point_forces,
            p4.point_forces,
        );
        w.added_mass += comb(p1.added_mass, p2.added_mass, p3.added_mass, p4.added_mass);
    }

    fn sample(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]], work: Work) -> GeneralSample {
        let e = self.evaluate(t, z, v);
        let (pins, right_marched) = self.march(t, z, v, &e.acc, e.left_support, true);
        GeneralSample {
            t,
            nodes: z.to_vec(),
            velocities: v.to_vec(),
            accelerations: e.acc,
            left_support: e.left_support,
            right_support: e.right_support,
            pin_forces: pins,
            right_support_marched: if self.right.is_free() {
                None
            } else {
                Some(right_marched)
            },
            work,
        }
    }

    /// For a free right end: the force the marched pin forces leave unbalanced at node N (zero up to
    /// round-off when the dynamics is right).
    pub fn free_end_residual(&self, sample: &GeneralSample) -> [f64; 2] {
        let (_, r) = self.march(
            sample.t,
            &sample.nodes,
            &sample.velocities,
            &sample.accelerations,
            sample.left_support,
            true,
        );
        r
    }

    /// Integrate from t0 with the given state, fixed step `h` (shortened to land exactly on each
    /// sample time), and return a sample at each of `times` (ascending, >= t0). The initial state is
    /// first made consistent (prescribed ends set, positions and velocities projected), which leaves
    /// a consistent state unchanged.
    pub fn integrate(
        &self,
        t0: f64,
        nodes: &[[f64; 2]],
        velocities: &[[f64; 2]],
        h: f64,
        times: &[f64],
    ) -> Vec<GeneralSample> {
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
                let (step_end, last) = if next >= target - 1e-9 * h {
                    (target, true)
                } else {
                    (next, false)
                };
                self.rk4_step(t, step_end - t, &mut z, &mut v, &mut work);
                t = step_end;
                self.consistent(t, &mut z, &mut v);
                i += 1;
                if last {
                    break;
                }
            }
            out.push(self.sample(t, &z, &v, work));
        }
        out
    }

    /// Kinetic energy (links, added mass with the normals of `nodes`, point masses) plus potential
    /// energy (weights of links and point masses, minus uplift times the link midpoint height; datum
    /// y = 0).
    pub fn energy(&self, nodes: &[[f64; 2]], velocities: &[[f64; 2]]) -> f64 {
        let g = self.gravity;
        let (z, v) = (nodes, velocities);
        let mut e = 0.0;
        for l in 0..self.links() {
            let (v0, v1) = (v[l], v[l + 1]);
            e += self.masses[l] / 6.0 * (dot(v0, v0) + dot(v0, v1) + dot(v1, v1));
            if self.added_masses[l] != 0.0 {
                let (_, nv) = frame(z[l], z[l + 1]);
                let (w0, w1) = (dot(nv, v0), dot(nv, v1));
                e += self.added_masses[l] / 6.0 * (w0 * w0 + w0 * w1 + w1 * w1);
            }
            e += (self.masses[l] * g - self.uplift[l]) * 0.5 * (z[l][1] + z[l + 1][1]);
        }
        for k in 0..=self.links() {
            e += 0.5 * self.node_masses[k] * dot(v[k], v[k]) + self.node_masses[k] * g * z[k][1];
        }
        e
    }

    /// Power of the drag forces on the chain (integral of f . v, v the chain's velocity, not the
    /// relative one) = sum over nodes of the generalized drag force times the node velocity.
    /// Zero without drag.
    pub fn drag_power(&self, t: f64, nodes: &[[f64; 2]], velocities: &[[f64; 2]]) -> f64 {
        let f = self.drag_forces(t, nodes, velocities);
        f.iter().zip(velocities).map(|(f, v)| dot(*f, *v)).sum()
    }

    /// Power of the applied point forces `node_force(t, k)` (those that depend on time only;
    /// with `node_force_state`, see [`Self::point_force_power_at`]).
    pub fn point_force_power(&self, t: f64, velocities: &[[f64; 2]]) -> f64 {
        (0..velocities.len())
            .map(|k| dot((self.node_force)(t, k), velocities[k]))
            .sum()
    }

    /// Power of all the applied point forces, `node_force` and `node_force_state` at the
    /// nodes' positions and velocities (the point-force power of [`Work`]).
    pub fn point_force_power_at(&self, t: f64, nodes: &[[f64; 2]], velocities: &[[f64; 2]]) -> f64 {
        (0..velocities.len())
            .map(|k| {
                dot(
                    self.point_force(t, k, nodes[k], velocities[k]),
                    velocities[k],
                )
            })
            .sum()
    }

    /// 1/2 v^T (dM_A/dt) v: the part of d(energy)/dt not accounted for by the applied forces, because
    /// Morison's added-mass force -(A/a) n (n . r_tt) ignores the rotation of n (see module doc).
    /// Per link: (A/6) sum_ij B_ij (n . v_i)(n_dot . v_j), B = [[2,1],[1,2]].
    pub fn added_mass_power(&self, nodes: &[[f64; 2]], velocities: &[[f64; 2]]) -> f64 {
        let mut p = 0.0;
        for l in 0..self.links() {
            let am = self.added_masses[l];
            if am == 0.0 {
                continue;
            }
            let d = sub(nodes[l + 1], nodes[l]);
            let len = d[0].hypot(d[1]);
            let (e, nv) = frame(nodes[l], nodes[l + 1]);
            let dv = sub(velocities[l + 1], velocities[l]);
            let ed = dot(e, dv);
            let edot = [(dv[0] - ed * e[0]) / len, (dv[1] - ed * e[1]) / len];
            let ndot = [-edot[1], edot[0]];
            let vs = [velocities[l], velocities[l + 1]];
            let b = [[2.0, 1.0], [1.0, 2.0]];
            for i in 0..2 {
                for j in 0..2 {
                    p += am / 6.0 * b[i][j] * dot(nv, vs[i]) * dot(ndot, vs[j]);
                }
            }
        }
        p
    }

    /// Power of the support forces on the chain: -(H_0, V_0) . v_0 + (H_N, V_N) . v_N over the
    /// prescribed ends (direct support forces).
    pub fn support_power(&self, sample: &GeneralSample) -> f64 {
        let n = self.links();
        let mut p = 0.0;
        if let Some(s) = sample.left_support {
            p -= dot(s, sample.velocities[0]);
        }
        if let Some(s) = sample.right_support {
            p += dot(s, sample.velocities[n]);
        }
        p
    }

    /// Static applied forces at t (conservative + point forces, + drag of the current on the chain at
    /// rest if `with_drag`).
    fn static_forces(&self, t: f64, z: &[[f64; 2]], with_drag: bool) -> Vec<[f64; 2]> {
        let mut f = self.conservative_forces();
        let zero = vec![[0.0; 2]; z.len()];
        for (k, fp) in self.point_forces(t, z, &zero).into_iter().enumerate() {
            f[k][0] += fp[0];
            f[k][1] += fp[1];
        }
        if with_drag {
            for (k, fd) in self.drag_forces(t, z, &zero).into_iter().enumerate() {
                f[k][0] += fd[0];
                f[k][1] += fd[1];
            }
        }
        f
    }

    fn force_scale(&self, t: f64) -> f64 {
        let g = self.gravity;
        let mut s = 0.0;
        for l in 0..self.links() {
            s += self.masses[l] * g + self.uplift[l].abs();
        }
        for k in 0..=self.links() {
            let f = (self.node_force)(t, k);
            s += self.node_masses[k] * g + f[0].abs() + f[1].abs();
        }
        s.max(1e-300)
    }

    /// [`Self::force_scale`] with the sizes of `node_force_state` at (z, v) added (the same
    /// number without it).
    fn force_scale_at(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]]) -> f64 {
        let mut s = self.force_scale(t);
        if let Some(fs) = &self.node_force_state {
            for k in 0..=self.links() {
                let f = fs(t, k, z[k], v[k]);
                s += f[0].abs() + f[1].abs();
            }
        }
        s
    }

    /// Static equilibrium at time t with the ends prescribed (positions at t) or free, without drag.
    /// Damped Newton on (positions, lambda, mu) for f - G^T lambda - E^T mu = 0, phi = 0,
    /// z_e = p_e(t), from `guess_nodes` (multipliers initialised by least squares). Panics if it does
    /// not converge.
    pub fn static_shape(&self, t: f64, guess_nodes: &[[f64; 2]]) -> StaticShape {
        self.static_solve(t, guess_nodes, false)
    }

    /// As [`Self::static_shape`], with the drag of `self.drag`'s current on the chain at rest
    /// (u = -(U(y), 0)); the Jacobian of the drag forces is taken by central differences.
    pub fn static_shape_in_current(&self, t: f64, guess_nodes: &[[f64; 2]]) -> StaticShape {
        assert!(self.drag.is_some(), "static_shape_in_current needs drag");
        self.static_solve(t, guess_nodes, true)
    }

    fn static_solve(&self, t: f64, guess: &[[f64; 2]], with_drag: bool) -> StaticShape {
        self.check();
        let n = self.links();
        let nz = 2 * (n + 1);
        let pres = self.prescribed_nodes();
        assert!(
            !pres.is_empty(),
            "statics needs at least one prescribed end"
        );
        assert_eq!(guess.len(), n + 1);
        let m = self.n_constraints();
        let ends = self.ends_at(t);
        let fs = self.force_scale_at(t, guess, &vec![[0.0; 2]; n + 1]);
        let aref = self.lengths.iter().sum::<f64>() / n as f64;
        let mut z = guess.to_vec();
        for (node, ek) in &ends {
            z[*node] = ek.pos;
        }
        // Multipliers by least squares: (C C^T) y = C f.
        let mut y = {
            let c = self.constraint_matrix(&z);
            let f = flat(&self.static_forces(t, &z, with_drag));
            (&c * c.transpose())
                .lu()
                .solve(&(&c * f))
                .expect("degenerate constraints at the guess")
        };
        let residual = |z: &[[f64; 2]], y: &DVector<f64>| -> (DVector<f64>, f64) {
            let c = self.constraint_matrix(z);
            let f = flat(&self.static_forces(t, z, with_drag));
            let rz = f - c.transpose() * y;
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
                for p in 0..2 {
                    let e = z[*node][p] - ek.pos[p];
                    r[nz + n + 2 * j + p] = e;
                    merit += (e / aref).powi(2);
                }
            }
            (r, merit.sqrt())
        };
        let (mut r, mut merit) = residual(&z, &y);
        let mut iterations = 0;
        while iterations < 200 && merit > 1e-15 {
            iterations += 1;
            // Jacobian [[df/dz - sum lambda_l H_l, -C^T], [C, 0]].
            let c = self.constraint_matrix(&z);
            let mut jac = DMatrix::<f64>::zeros(nz + m, nz + m);
            if with_drag || self.node_force_state.is_some() {
                for col in 0..nz {
                    let hstep = 1e-6 * aref;
                    let (k, p) = (col / 2, col % 2);
                    let mut zp = z.clone();
                    zp[k][p] += hstep;
                    let fp = self.static_forces(t, &zp, with_drag);
                    zp[k][p] -= 2.0 * hstep;
                    let fm = self.static_forces(t, &zp, with_drag);
                    for kk in 0..=n {
                        for q in 0..2 {
                            jac[(2 * kk + q, col)] = (fp[kk][q] - fm[kk][q]) / (2.0 * hstep);
                        }
                    }
                }
            }
            for l in 0..n {
                let lam = y[l];
                for p in 0..2 {
                    let (i0, i1) = (2 * l + p, 2 * (l + 1) + p);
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
                    zt[k][0] += alpha * step[2 * k];
                    zt[k][1] += alpha * step[2 * k + 1];
                }
                let yt = &y + alpha * step.rows(nz, m);
                let (rt, mt) = residual(&zt, &yt);
                if mt < merit {
                    z = zt;
                    y = yt;
                    r = rt;
                    merit = mt;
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
        let mut left_support = None;
        let mut right_support = None;
        for (j, &node) in pres.iter().enumerate() {
            let mu = [y[n + 2 * j], y[n + 2 * j + 1]];
            if node == 0 {
                left_support = Some(mu);
            } else {
                right_support = Some([-mu[0], -mu[1]]);
            }
        }
        let zero = vec![[0.0; 2]; n + 1];
        let (pin_forces, _) = self.march(t, &z, &zero, &zero, left_support, with_drag);
        StaticShape {
            nodes: z,
            pin_forces,
            left_support,
            right_support,
            multipliers: (0..n).map(|l| y[l]).collect(),
            iterations,
            residual: merit,
        }
    }

    /// Small oscillations about a static equilibrium `nodes_at_rest` (ends held at their given
    /// positions if prescribed; no drag; point forces taken at t = 0): angular frequencies (rad/s,
    /// ascending) and the node displacement shapes (each scaled to a largest node displacement of 1).
    /// Null-space method: Z spans ker [G; E], K_eff = Z^T (sum_l lambda_l Hess phi_l) Z,
    /// M_eff = Z^T M Z, Cholesky transform and symmetric eigen.
    pub fn linear_modes(&self, nodes_at_rest: &[[f64; 2]]) -> (Vec<f64>, Vec<Vec<[f64; 2]>>) {
        self.check();
        assert!(
            self.node_force_state.is_none(),
            "linear_modes does not take the stiffness and damping of node_force_state"
        );
        let n = self.links();
        let nz = 2 * (n + 1);
        let z = nodes_at_rest;
        assert_eq!(z.len(), n + 1);
        let c = self.constraint_matrix(z);
        let m = c.nrows();
        let f = flat(&self.static_forces(0.0, z, false));
        let y = (&c * c.transpose())
            .lu()
            .solve(&(&c * &f))
            .expect("degenerate constraints");
        let eq = (&f - c.transpose() * &y).norm();
        assert!(
            eq <= 1e-8 * self.force_scale(0.0),
            "linear_modes: nodes are not at a static equilibrium (residual {eq:e} N)"
        );
        let mut k = DMatrix::<f64>::zeros(nz, nz);
        for l in 0..n {
            for p in 0..2 {
                let (i0, i1) = (2 * l + p, 2 * (l + 1) + p);
                k[(i0, i0)] += y[l];
                k[(i1, i1)] += y[l];
                k[(i0, i1)] -= y[l];
                k[(i1, i0)] -= y[l];
            }
        }
        // Null space of C from the eigenvectors of C^T C with the smallest eigenvalues.
        let ctc = c.transpose() * &c;
        let se = SymmetricEigen::new(ctc);
        let mut order: Vec<usize> = (0..nz).collect();
        order.sort_by(|&i, &j| se.eigenvalues[i].partial_cmp(&se.eigenvalues[j]).unwrap());
        let dim = nz - m;
        let zmat = DMatrix::from_fn(nz, dim, |r, col| se.eigenvectors[(r, order[col])]);
        let mass = self.mass_matrix(z);
        let meff = zmat.transpose() * &mass * &zmat;
        let keff = zmat.transpose() * &k * &zmat;
        let chol = meff
            .cholesky()
            .expect("reduced mass matrix not positive definite");
        let l = chol.l();
        let x = l.solve_lower_triangular(&keff).unwrap();
        let a = l.solve_lower_triangular(&x.transpose()).unwrap();
        let a = 0.5 * (&a + a.transpose());
        let ae = SymmetricEigen::new(a);
        let mut idx: Vec<usize> = (0..dim).collect();
        idx.sort_by(|&i, &j| ae.eigenvalues[i].partial_cmp(&ae.eigenvalues[j]).unwrap());
        let lt = l.transpose();
        let mut freqs = Vec::with_capacity(dim);
        let mut shapes = Vec::with_capacity(dim);
        for &i in &idx {
            freqs.push(ae.eigenvalues[i].max(0.0).sqrt());
            let qv = lt
                .solve_upper_triangular(&ae.eigenvectors.column(i).into_owned())
                .unwrap();
            let dz = &zmat * qv;
            let mut s: Vec<[f64; 2]> = (0..=n).map(|kk| [dz[2 * kk], dz[2 * kk + 1]]).collect();
            let big = s.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
            for p in &mut s {
                p[0] /= big;
                p[1] /= big;
            }
            shapes.push(s);
        }
        (freqs, shapes)
    }

    /// Angular frequencies (rad/s, ascending) of [`Self::linear_modes`].
    pub fn linear_frequencies(&self, nodes_at_rest: &[[f64; 2]]) -> Vec<f64> {
        self.linear_modes(nodes_at_rest).0
    }

    /// d(energy)/dt computed directly from a sample: v^T M a + 1/2 v^T (dM/dt) v + grad(V) . v.
    /// For checks of the power balance.
    pub fn energy_rate(&self, s: &GeneralSample) -> f64 {
        let ma = self.mass_times(&s.nodes, &s.accelerations);
        let fc = self.conservative_forces();
        let mut r = self.added_mass_power(&s.nodes, &s.velocities);
        for k in 0..=self.links() {
            r += dot(s.velocities[k], ma[k]) - dot(fc[k], s.velocities[k]);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{ReferenceChain, static_catenary};
    use crate::scenes;

    fn moving_right() -> End {
        End::Prescribed(Box::new(scenes::moving_right))
    }

    /// Straight chain hanging vertically from (0, 0).
    fn vertical(chain: &GeneralChain) -> Vec<[f64; 2]> {
        let mut z = vec![[0.0, 0.0]];
        let mut y = 0.0;
        for a in &chain.lengths {
            y -= a;
            z.push([0.0, y]);
        }
        z
    }

    fn max_dist(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max)
    }

    /// Example 1 (N = 10, L = 47 m, 50 N/m, left fixed at (0,0), right moving), from the static
    /// catenary at t = 0. Both integrators solve the same equations with the same RK4 steps and
    /// projections, so they differ by round-off only: bound 1e-9 m.
    #[test]
    fn agrees_with_reference_on_example1() {
        let (n, l, g) = (scenes::N, scenes::L, scenes::G);
        let rho = scenes::WEIGHT / g;
        let cat = static_catenary(n, l, scenes::WEIGHT, scenes::LEFT, scenes::RIGHT);
        let reference = ReferenceChain {
            links: n,
            length: l,
            mass_per_length: rho,
            gravity: g,
            q: Box::new(|_| 0.0),
            p: Box::new(|_| 0.0),
            left: scenes::fixed(scenes::LEFT),
            right: Box::new(scenes::moving_right),
        };
        let general = GeneralChain::uniform(n, l, rho, g, End::fixed(scenes::LEFT), moving_right());
        let times: Vec<f64> = (1..=20).map(|i| 0.1 * i as f64).collect();
        let zero = vec![[0.0; 2]; n + 1];
        let h = 2e-3;
        let rs = reference.integrate(0.0, &cat.nodes, &zero, h, &times);
        let gs = general.integrate(0.0, &cat.nodes, &zero, h, &times);
        let mut worst: f64 = 0.0;
        let mut worst_f: f64 = 0.0;
        for (r, s) in rs.iter().zip(&gs) {
            worst = worst.max(max_dist(&r.nodes, &s.nodes));
            let (lf, rf) = (s.left_support.unwrap(), s.right_support.unwrap());
            let dl = (lf[0] - r.pin_forces[0][0]).hypot(lf[1] - r.pin_forces[0][1]);
            let dr = (rf[0] - r.pin_forces[n][0]).hypot(rf[1] - r.pin_forces[n][1]);
            worst_f = worst_f.max(dl).max(dr);
            // Marched right support agrees with the direct one.
            let rm = s.right_support_marched.unwrap();
            assert!((rm[0] - rf[0]).hypot(rm[1] - rf[1]) < 1e-8 * 2500.0);
        }
        eprintln!("vs reference: positions {worst:e} m, support forces {worst_f:e} N");
        assert!(worst < 1e-9, "positions differ by {worst:e} m");
        assert!(
            worst_f < 1e-8 * 2500.0,
            "support forces differ by {worst_f:e} N"
        );
    }

    /// Uniform catenary: the Newton statics on (positions, multipliers) and the reference's
    /// tan(theta) closure solve the same equilibrium, both to near machine precision: 1e-9 m, and
    /// support forces to 1e-9 relative. The guess is a crude parabola.
    #[test]
    fn statics_agree_with_static_catenary() {
        let (n, l, w) = (10, 47.0, 50.0);
        let cat = static_catenary(n, l, w, [0.0, 0.0], [35.0, 23.0]);
        let chain = GeneralChain::uniform(
            n,
            l,
            w / 9.81,
            9.81,
            End::fixed([0.0, 0.0]),
            End::fixed([35.0, 23.0]),
        );
        let guess: Vec<[f64; 2]> = (0..=n)
            .map(|k| {
                let s = k as f64 / n as f64;
                [35.0 * s, 23.0 * s - 20.0 * s * (1.0 - s)]
            })
            .collect();
        let st = chain.static_shape(0.0, &guess);
        let err = max_dist(&st.nodes, &cat.nodes);
        eprintln!(
            "statics: {err:e} m after {} Newton iterations",
            st.iterations
        );
        assert!(err < 1e-9, "static shape differs by {err:e} m");
        let (lf, rf) = (st.left_support.unwrap(), st.right_support.unwrap());
        let scale = w * l;
        assert!((lf[0] - cat.h).abs() < 1e-9 * scale && (lf[1] - cat.v[0]).abs() < 1e-9 * scale);
        assert!((rf[0] - cat.h).abs() < 1e-9 * scale && (rf[1] - cat.v[n]).abs() < 1e-9 * scale);
        for (k, p) in st.pin_forces.iter().enumerate() {
            assert!((p[0] - cat.h).abs() < 1e-9 * scale && (p[1] - cat.v[k]).abs() < 1e-9 * scale);
        }
    }

    /// Bernoulli's hanging chain: omega_n = (j_{0,n} / 2) sqrt(g / L). The discrete chain converges
    /// as N grows; omega_1 within 1 % at N = 40 and its error decreasing with N.
    #[test]
    fn hanging_chain_frequencies_converge_to_bernoulli() {
        let (l, g) = (10.0, 9.81);
        let j0 = [2.404825557695773, 5.520078110286311, 8.653727912911013];
        let mut prev = [f64::INFINITY; 3];
        for n in [10, 20, 40] {
            let chain = GeneralChain::uniform(n, l, 2.0, g, End::fixed([0.0, 0.0]), End::Free);
            let w = chain.linear_frequencies(&vertical(&chain));
            assert_eq!(w.len(), n);
            let mut errs = [0.0; 3];
            for i in 0..3 {
                let exact = 0.5 * j0[i] * (g / l).sqrt();
                errs[i] = (w[i] - exact).abs() / exact;
                assert!(
                    errs[i] < prev[i],
                    "N = {n}, mode {}: error {} not < {}",
                    i + 1,
                    errs[i],
                    prev[i]
                );
            }
            eprintln!("N = {n}: relative errors of omega_1..3 = {errs:?}");
            prev = errs;
        }
        assert!(prev[0] < 0.01);
    }

    /// Hanging chain N = 10 started in mode 1 with 1e-5 m amplitude: the zero-crossing period of
    /// the free end's x equals 2 pi / omega_1 to 1e-4 (nonlinear shift ~ amplitude^2, RK4 phase error
    /// (omega h)^4 ~ 1e-8, crossing times from cubic Hermite interpolation).
    #[test]
    fn mode_one_oscillates_at_omega_one() {
        let (n, l, g) = (10, 10.0, 9.81);
        let chain = GeneralChain::uniform(n, l, 2.0, g, End::fixed([0.0, 0.0]), End::Free);
        let rest = vertical(&chain);
        let (w, shapes) = chain.linear_modes(&rest);
        let eps = 1e-5;
        let z0: Vec<[f64; 2]> = rest
            .iter()
            .zip(&shapes[0])
            .map(|(p, s)| [p[0] + eps * s[0], p[1] + eps * s[1]])
            .collect();
        let zero = vec![[0.0; 2]; n + 1];
        let period = 2.0 * std::f64::consts::PI / w[0];
        let dt = 0.01;
        let times: Vec<f64> = (1..=((2.6 * period / dt) as usize))
            .map(|i| dt * i as f64)
            .collect();
        let s = chain.integrate(0.0, &z0, &zero, dt, &times);
        let mut crossings = Vec::new();
        for win in s.windows(2) {
            let (x0, x1) = (win[0].nodes[n][0], win[1].nodes[n][0]);
            if x0 * x1 < 0.0 {
                let (v0, v1) = (win[0].velocities[n][0] * dt, win[1].velocities[n][0] * dt);
                let herm = |u: f64| {
                    let (u2, u3) = (u * u, u * u * u);
                    (2.0 * u3 - 3.0 * u2 + 1.0) * x0
                        + (u3 - 2.0 * u2 + u) * v0
                        + (-2.0 * u3 + 3.0 * u2) * x1
                        + (u3 - u2) * v1
                };
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if (herm(mid) < 0.0) == (x0 < 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                crossings.push(win[0].t + dt * 0.5 * (lo + hi));
            }
        }
        assert!(crossings.len() >= 5, "{crossings:?}");
        let measured = (crossings[4] - crossings[0]) / 2.0;
        let rel = (measured / period - 1.0).abs();
        eprintln!("mode 1: period {measured} vs 2 pi / omega_1 = {period}: rel {rel:e}");
        assert!(rel < 1e-4, "period {measured} vs {period}: {rel:e}");
    }

    /// Segmented chain with point masses, a fixed end and a free end, released with a velocity.
    fn segmented(added: bool) -> (GeneralChain, Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let lengths = vec![1.0, 1.4, 0.8, 1.2, 1.0, 1.6];
        let masses = vec![10.0, 14.0, 6.0, 15.0, 9.0, 12.0];
        let mut c = GeneralChain::new(lengths, masses, 9.81, End::fixed([0.0, 0.0]), End::Free);
        c.node_masses = vec![1.0, 3.0, 0.0, 5.0, 0.0, 2.0, 4.0];
        c.uplift = vec![20.0, 0.0, 30.0, 0.0, 10.0, 0.0];
        if added {
            c.added_masses = vec![2.0, 3.0, 1.0, 2.5, 2.0, 3.0];
        }
        let angles: [f64; 6] = [0.9, 0.7, 0.5, 0.3, 0.1, -0.1];
        let mut z = vec![[0.0, 0.0]];
        for (l, th) in angles.iter().enumerate() {
            let p = z[l];
            let a = c.lengths[l];
            z.push([p[0] + a * th.sin(), p[1] - a * th.cos()]);
        }
        let v: Vec<[f64; 2]> = (0..=6).map(|k| [0.3 * k as f64, 0.1 * k as f64]).collect();
        (c, z, v)
    }

    fn max_kinetic(c: &GeneralChain, s: &[GeneralSample]) -> f64 {
        let mut ke: f64 = 0.0;
        for x in s {
            let pot = c.energy(&x.nodes, &vec![[0.0; 2]; x.nodes.len()]);
            ke = ke.max(c.energy(&x.nodes, &x.velocities) - pot);
        }
        ke
    }

    /// Energy conservation (fixed end, free end, point masses, segments, uplift, h = 5e-4 s, 5 s).
    /// Without added mass E is conserved; with it E - E0 equals the RK4-integrated added-mass power
    /// (module doc). Bound 1e-9 of the largest kinetic energy: RK4's O(h^4) error at this step.
    #[test]
    fn energy_is_conserved_with_free_end_point_masses_and_added_mass() {
        for added in [false, true] {
            let (c, z, v) = segmented(added);
            let times: Vec<f64> = (1..=50).map(|i| 0.1 * i as f64).collect();
            let s = c.integrate(0.0, &z, &v, 5e-4, &times);
            let s0 = &c.integrate(0.0, &z, &v, 5e-4, &[0.0])[0];
            let e0 = c.energy(&s0.nodes, &s0.velocities);
            let scale = max_kinetic(&c, &s);
            let mut drift: f64 = 0.0;
            let mut am: f64 = 0.0;
            for x in &s {
                let e = c.energy(&x.nodes, &x.velocities);
                drift = drift.max((e - e0 - x.work.total()).abs() / scale);
                am = am.max(x.work.added_mass.abs() / scale);
                let r = c.free_end_residual(x);
                assert!(r[0].hypot(r[1]) < 1e-9 * c.force_scale(x.t));
                // Instantaneous balance: direct rate = support + drag + point + added-mass power.
                let rate = c.energy_rate(x);
                let pw = c.support_power(x)
                    + c.drag_power(x.t, &x.nodes, &x.velocities)
                    + c.point_force_power(x.t, &x.velocities)
                    + c.added_mass_power(&x.nodes, &x.velocities);
                assert!((rate - pw).abs() < 1e-9 * scale, "{rate} vs {pw}");
            }
            eprintln!(
                "added mass {added}: drift {drift:e}, added-mass work up to {am:e} (of KE max)"
            );
            assert!(drift < 1e-9, "energy drift {drift:e}");
            if !added {
                assert_eq!(am, 0.0);
            }
        }
    }

    /// A body on a spring and a damper at the free end (`node_force_state`, depending on the
    /// node's position and velocity): the statics hold it where the spring balances the chain's
    /// pull and the body's weight (1e-9 of the force scale); released with a velocity, E - E0 is
    /// the RK4-integrated work of the spring and the damper (1e-9 of the largest kinetic energy),
    /// the instantaneous balance holds with `point_force_power_at`, the damper takes energy out,
    /// and the marched free-end residual vanishes (1e-9 of the force scale).
    #[test]
    fn spring_and_damper_at_the_free_end() {
        let n = 6;
        let mut c = GeneralChain::uniform(n, 12.0, 2.0, 9.81, End::fixed([0.0, 0.0]), End::Free);
        c.node_masses[n] = 30.0;
        let (k, d, p_eq) = ([400.0, 900.0], [20.0, 40.0], [9.0, 3.0]);
        let body = move |z: [f64; 2], v: [f64; 2]| -> [f64; 2] {
            [0, 1].map(|i| -k[i] * (z[i] - p_eq[i]) - d[i] * v[i])
        };
        c.node_force_state = Some(Box::new(
            move |_, node, z, v| {
                if node == n { body(z, v) } else { [0.0; 2] }
            },
        ));
        let guess: Vec<[f64; 2]> = (0..=n)
            .map(|j| {
                let s = j as f64 / n as f64;
                [9.0 * s, 3.0 * s - 4.0 * s * (1.0 - s)]
            })
            .collect();
        let st = c.static_shape(0.0, &guess);
        let rest = vec![[0.0; 2]; n + 1];
        let scale = c.force_scale_at(0.0, &st.nodes, &rest);
        let f = body(st.nodes[n], [0.0; 2]);
        let pull = st.pin_forces[n];
        let r = [
            f[0] - pull[0],
            f[1] - c.node_masses[n] * c.gravity - pull[1],
        ];
        eprintln!(
            "spring at the free end: rests at {:?} after {} iterations, balance {:e} N",
            st.nodes[n],
            st.iterations,
            r[0].hypot(r[1])
        );
        assert!(r[0].hypot(r[1]) < 1e-9 * scale, "{r:?}");
        let v: Vec<[f64; 2]> = (0..=n).map(|j| [0.2 * j as f64, -0.1 * j as f64]).collect();
        let times: Vec<f64> = (0..=30).map(|i| 0.1 * i as f64).collect();
        let s = c.integrate(0.0, &st.nodes, &v, 1e-3, &times);
        let e0 = c.energy(&s[0].nodes, &s[0].velocities);
        let ke = max_kinetic(&c, &s);
        for x in &s {
            let e = c.energy(&x.nodes, &x.velocities);
            assert!((e - e0 - x.work.total()).abs() < 1e-9 * ke);
            let rate = c.energy_rate(x);
            let pw = c.support_power(x) + c.point_force_power_at(x.t, &x.nodes, &x.velocities);
            assert!((rate - pw).abs() < 1e-9 * ke, "{rate} vs {pw}");
            let r = c.free_end_residual(x);
            let scale = c.force_scale_at(x.t, &x.nodes, &x.velocities);
            assert!(r[0].hypot(r[1]) < 1e-9 * scale);
        }
        // The spring's potential energy about its neutral point, for the damper's loss.
        let spring =
            |z: [f64; 2]| 0.5 * (k[0] * (z[0] - p_eq[0]).powi(2) + k[1] * (z[1] - p_eq[1]).powi(2));
        let last = s.last().unwrap();
        let total = |x: &GeneralSample| c.energy(&x.nodes, &x.velocities) + spring(x.nodes[n]);
        assert!(total(last) < total(&s[0]), "the damper dissipates");
    }

    /// Drag in a uniform current, fixed end, free end: E(0) - E(T) = -integral of drag_power,
    /// trapezoid over samples every 0.5 ms (= the step): 1e-6 relative (trapezoid error ~ dt^2 P'' T / 12).
    #[test]
    fn drag_energy_loss_matches_drag_power() {
        let (mut c, z, v) = segmented(false);
        c.drag = Some(Drag {
            rho_w: 1025.0,
            diameter: 0.08,
            cn: 1.2,
            ct: 0.4,
            current: Current::Uniform(0.5),
        });
        let dt = 5e-4;
        let times: Vec<f64> = (0..=4000).map(|i| dt * i as f64).collect();
        let s = c.integrate(0.0, &z, &v, dt, &times);
        let mut integral = 0.0;
        for w in s.windows(2) {
            let p0 = c.drag_power(w[0].t, &w[0].nodes, &w[0].velocities);
            let p1 = c.drag_power(w[1].t, &w[1].nodes, &w[1].velocities);
            integral += 0.5 * dt * (p0 + p1);
        }
        let last = s.last().unwrap();
        let de = c.energy(&last.nodes, &last.velocities) - c.energy(&s[0].nodes, &s[0].velocities);
        let rel = (de - integral).abs() / integral.abs();
        eprintln!("drag: dE = {de}, integral = {integral}, rel {rel:e}");
        assert!(rel < 1e-6);
        // RK4-integrated work: to the integrator's accuracy.
        let rk = (de - last.work.drag).abs() / integral.abs();
        eprintln!("drag: RK4-integrated work vs dE: rel {rk:e}");
        assert!(rk < 1e-9);
    }

    /// Power balance with both ends prescribed (one moving), a current profile, point masses and
    /// time-dependent point forces: E(T) - E(0) = support + drag + point-force work (RK4-integrated),
    /// 1e-9 relative to the largest |work| term; marched and direct right support agree.
    #[test]
    fn power_balance_with_moving_end_profile_current_and_point_forces() {
        let n = 10;
        let cat = static_catenary(n, 47.0, 50.0, scenes::LEFT, scenes::RIGHT);
        let mut c = GeneralChain::uniform(
            n,
            47.0,
            50.0 / 9.81,
            9.81,
            End::fixed(scenes::LEFT),
            moving_right(),
        );
        c.node_masses[3] = 20.0;
        c.node_masses[n] = 5.0;
        c.added_masses = vec![1.0; n];
        c.node_force = Box::new(|t, k| {
            if k == 6 {
                [100.0 * t.sin(), -50.0]
            } else {
                [0.0; 2]
            }
        });
        c.drag = Some(Drag {
            rho_w: 1025.0,
            diameter: 0.05,
            cn: 1.0,
            ct: 0.3,
            current: Current::Profile(Box::new(|y| 0.3 + 0.02 * y)),
        });
        let zero = vec![[0.0; 2]; n + 1];
        let times: Vec<f64> = (0..=20).map(|i| 0.1 * i as f64).collect();
        let s = c.integrate(0.0, &cat.nodes, &zero, 2e-3, &times);
        let e0 = c.energy(&s[0].nodes, &s[0].velocities);
        let mut big: f64 = 0.0;
        for x in &s {
            let w = x.work;
            big = big
                .max(w.support.abs())
                .max(w.drag.abs())
                .max(w.point_forces.abs());
        }
        for x in &s {
            let e = c.energy(&x.nodes, &x.velocities);
            assert!((e - e0 - x.work.total()).abs() < 1e-9 * big);
            let (rm, rd) = (x.right_support_marched.unwrap(), x.right_support.unwrap());
            assert!((rm[0] - rd[0]).hypot(rm[1] - rd[1]) < 1e-9 * c.force_scale(x.t));
        }
    }

    /// A chain hanging from a fixed point in a uniform current: static_shape_in_current converges;
    /// the support force balances weight, uplift and the drag computed independently (at rest in a
    /// uniform current f is constant along each link, so its integral is a_l f: 1e-9 relative), and the marched pin force vanishes at the free end (1e-9).
    #[test]
    fn static_chain_in_current_balances_drag() {
        let n = 10;
        let mut c = GeneralChain::uniform(n, 20.0, 3.0, 9.81, End::fixed([0.0, 0.0]), End::Free);
        c.uplift = vec![10.0; n];
        let (rho_w, dia, cn, ct, u) = (1025.0, 0.05, 1.2, 0.5, 0.8);
        c.drag = Some(Drag {
            rho_w,
            diameter: dia,
            cn,
            ct,
            current: Current::Uniform(u),
        });
        let st = c.static_shape_in_current(0.0, &vertical(&c));
        let z = &st.nodes;
        assert!(z[n][0] > 1.0, "chain should trail downstream: {:?}", z[n]);
        let mut total = [0.0, 0.0];
        for l in 0..n {
            total[1] += c.uplift[l] - c.masses[l] * c.gravity;
            let (e, nv) = frame(z[l], z[l + 1]);
            let uu = [-u, 0.0];
            let (un, ut) = (dot(uu, nv), dot(uu, e));
            let fn_ = -0.5 * rho_w * dia * cn * un.abs() * un;
            let ft = -0.5 * rho_w * std::f64::consts::PI * dia * ct * ut.abs() * ut;
            let a = c.lengths[l];
            total[0] += a * (fn_ * nv[0] + ft * e[0]);
            total[1] += a * (fn_ * nv[1] + ft * e[1]);
        }
        // Equilibrium: -left_support + total applied = 0.
        let ls = st.left_support.unwrap();
        let scale = total[0].hypot(total[1]);
        eprintln!(
            "current: {} iterations, balance error {:e} N of {scale:.1} N, free-end force {:e} N",
            st.iterations,
            (ls[0] - total[0]).hypot(ls[1] - total[1]),
            st.pin_forces[n][0].hypot(st.pin_forces[n][1])
        );
        assert!(
            (ls[0] - total[0]).hypot(ls[1] - total[1]) < 1e-9 * scale,
            "{ls:?} vs {total:?}"
        );
        let end = st.pin_forces[n];
        assert!(
            end[0].hypot(end[1]) < 1e-9 * scale,
            "free end force {end:?}"
        );
        // Both prescribed ends, in current: marched and direct right supports agree.
        let mut c2 = GeneralChain::uniform(
            n,
            47.0,
            5.0,
            9.81,
            End::fixed([0.0, 0.0]),
            End::fixed([35.0, 23.0]),
        );
        c2.drag = Some(Drag {
            rho_w,
            diameter: dia,
            cn,
            ct,
            current: Current::Uniform(1.0),
        });
        let cat = static_catenary(n, 47.0, 5.0 * 9.81, [0.0, 0.0], [35.0, 23.0]);
        let st2 = c2.static_shape_in_current(0.0, &cat.nodes);
        let (rm, rd) = (st2.pin_forces[n], st2.right_support.unwrap());
        assert!((rm[0] - rd[0]).hypot(rm[1] - rd[1]) < 1e-9 * c2.force_scale(0.0));
    }

    /// The split Gauss quadrature of the drag against a brute-force midpoint rule (400 000 points,
    /// error ~ 1e-11 relative; the kinks of |u.n| u.n cost the midpoint rule only O(dx^3) per kink)
    /// on a link whose u.n and u.e change sign inside, for a uniform current and a profile.
    /// Bound 1e-9 relative.
    #[test]
    fn drag_quadrature_matches_brute_force() {
        let mut c = GeneralChain::uniform(1, 2.0, 1.0, 9.81, End::Free, End::Free);
        let z = vec![[0.0, 0.0], [1.2, -1.6]];
        let v = vec![[1.5, 0.3], [-0.9, 1.1]];
        for current in [
            Current::Uniform(0.2),
            Current::Profile(Box::new(|y: f64| 0.2 + 0.5 * y + 0.3 * y * y)),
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
            let (e, nv) = frame(z[0], z[1]);
            let (kn, kt) = (
                0.5 * 1000.0 * 0.1 * 1.1,
                0.5 * 1000.0 * std::f64::consts::PI * 0.1 * 0.6,
            );
            let m = 400_000;
            let mut want = [[0.0; 2]; 2];
            let mut crossings = 0;
            let mut prev_sign = 0.0;
            for i in 0..m {
                let s = (i as f64 + 0.5) / m as f64;
                let vs = lerp(v[0], v[1], s);
                let y = lerp(z[0], z[1], s)[1];
                let u = [vs[0] - d.current.at(y, 0.0), vs[1]];
                let (un, ut) = (dot(u, nv), dot(u, e));
                if i > 0 && un.signum() != prev_sign {
                    crossings += 1;
                }
                prev_sign = un.signum();
                let f = [
                    -kn * un.abs() * un * nv[0] - kt * ut.abs() * ut * e[0],
                    -kn * un.abs() * un * nv[1] - kt * ut.abs() * ut * e[1],
                ];
                let w = c.lengths[0] / m as f64;
                for p in 0..2 {
                    want[0][p] += w * (1.0 - s) * f[p];
                    want[1][p] += w * s * f[p];
                }
            }
            assert!(crossings >= 1, "test link should have a sign change of u.n");
            let scale = want[0][0].hypot(want[0][1]) + want[1][0].hypot(want[1][1]);
            for k in 0..2 {
                let err = (got[k][0] - want[k][0]).hypot(got[k][1] - want[k][1]);
                assert!(
                    err < 1e-9 * scale,
                    "node {k}: {:?} vs {:?}",
                    got[k],
                    want[k]
                );
            }
        }
    }

    /// Gauss rule sanity: integrates x^15 exactly on [0, 1].
    #[test]
    fn gauss8_is_exact_to_degree_15() {
        let s: f64 = gauss8().iter().map(|(x, w)| w * x.powi(15)).sum();
        assert!((s - 1.0 / 16.0).abs() < 1e-15);
        let s: f64 = gauss8().iter().map(|(_, w)| w).sum();
        assert!((s - 1.0).abs() < 1e-15);
    }
}
