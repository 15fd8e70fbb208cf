//! Independent reference integrator for chains of N uniform rigid links in space, joined by
//! ball joints, both end nodes in prescribed motion. It is written for the checks of the
//! three-dimensional path, without the power-series method and without the planar
//! reference's code ([`crate::reference`]), so that the two references check each other
//! on planar motion:
//!
//! * unknowns: the interior nodes' coordinates (3 per node); a uniform bar's exact mass
//!   matrix (R/6)[[2, 1], [1, 2]] (x) I_3 per link (a bar's velocity is linear along it; a
//!   line has no inertia about its own axis, which ball joints never load);
//! * one multiplier per length constraint phi_k = (|d_k|^2 - a^2) / 2, d_k = r_{k+1} - r_k
//!   (Jacobian row -d_k at node k, +d_k at node k + 1), the accelerations and multipliers
//!   from a dense KKT system solved by nalgebra's LU at every evaluation;
//! * classical fourth-order Runge-Kutta at a fixed step; after each step the positions go
//!   back onto the lengths by Gauss-Newton in the Euclidean metric (the planar reference
//!   uses the mass metric) and the velocities onto the constraints' rate in the mass
//!   metric; the ends always take their prescribed values.
//!
//! The end forces follow the seed's convention in space: link k carries +F_{k+1} at node
//! k + 1 and -F_k at node k, so the right support pushes the chain with F_{N+1} and the
//! left with -F_1. Each comes from its end node's own row of the equations of motion.

use nalgebra::{DMatrix, DVector};

/// A point or vector in space: x, y horizontal, z up.
pub type V3 = [f64; 3];

/// An end's prescribed position, velocity and acceleration at one time.
#[derive(Clone, Copy, Debug)]
pub struct End3 {
    pub pos: V3,
    pub vel: V3,
    pub acc: V3,
}

/// The chain: N links of total length `length`, `mass_per_length`, gravity -g e_z, a
/// distributed load besides the weight, and the two ends' motions.
pub struct Chain3 {
    pub links: usize,
    pub length: f64,
    pub mass_per_length: f64,
    pub gravity: f64,
    /// Distributed load per unit length besides the weight (N/m, towards +x, +y, +z).
    pub load: Box<dyn Fn(f64) -> V3>,
    pub left: Box<dyn Fn(f64) -> End3>,
    pub right: Box<dyn Fn(f64) -> End3>,
}

/// The state at one sample time, with the end forces F_1 and F_{N+1}.
#[derive(Clone, Debug)]
pub struct Sample3 {
    pub t: f64,
    pub nodes: Vec<V3>,
    pub velocities: Vec<V3>,
    pub accelerations: Vec<V3>,
    pub left_force: V3,
    pub right_force: V3,
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl Chain3 {
    fn a(&self) -> f64 {
        self.length / self.links as f64
    }

    /// A link's mass R.
    fn r(&self) -> f64 {
        self.mass_per_length * self.a()
    }

    fn interior(&self) -> usize {
        3 * (self.links - 1)
    }

    fn nodes(&self, x: &[f64], left: V3, right: V3) -> Vec<V3> {
        let mut z = Vec::with_capacity(self.links + 1);
        z.push(left);
        z.extend(x.chunks(3).map(|c| [c[0], c[1], c[2]]));
        z.push(right);
        z
    }

    /// (M w) at every node for the whole chain's mass matrix.
    fn mass_times(&self, w: &[V3]) -> Vec<V3> {
        let c = self.r() / 6.0;
        let mut out = vec![[0.0; 3]; self.links + 1];
        for k in 0..self.links {
            for d in 0..3 {
                out[k][d] += c * (2.0 * w[k][d] + w[k + 1][d]);
                out[k + 1][d] += c * (w[k][d] + 2.0 * w[k + 1][d]);
            }
        }
        out
    }

    /// The weight and the load at every node: half of each link's on each of its nodes
    /// (exact for a uniform load on a rigid bar).
    fn applied(&self, t: f64) -> Vec<V3> {
        let (a, w) = (self.a(), (self.load)(t));
        let node = [
            0.5 * w[0] * a,
            0.5 * w[1] * a,
            0.5 * (w[2] * a - self.r() * self.gravity),
        ];
        let mut f = vec![[0.0; 3]; self.links + 1];
        for k in 0..self.links {
            for j in [k, k + 1] {
                for d in 0..3 {
                    f[j][d] += node[d];
                }
            }
        }
        f
    }

    /// [[M_ii, G^T], [G, 0]] at the positions z (interior columns only).
    fn kkt(&self, z: &[V3]) -> DMatrix<f64> {
        let (n, ni) = (self.links, self.interior());
        let c = self.r() / 6.0;
        let mut m = DMatrix::<f64>::zeros(ni + n, ni + n);
        for j in 0..n - 1 {
            for d in 0..3 {
                m[(3 * j + d, 3 * j + d)] = 4.0 * c;
                if j + 2 < n {
                    m[(3 * j + d, 3 * (j + 1) + d)] = c;
                    m[(3 * (j + 1) + d, 3 * j + d)] = c;
                }
            }
        }
        for k in 0..n {
            let dk = sub(z[k + 1], z[k]);
            for d in 0..3 {
                // node k (interior when k >= 1) and node k + 1 (interior when k + 1 < n)
                if k >= 1 {
                    let col = 3 * (k - 1) + d;
                    m[(ni + k, col)] = -dk[d];
                    m[(col, ni + k)] = -dk[d];
                }
                if k + 1 < n {
                    let col = 3 * k + d;
                    m[(ni + k, col)] = dk[d];
                    m[(col, ni + k)] = dk[d];
                }
            }
        }
        m
    }

    /// The KKT system's interior rows: `values` at the interior nodes less the ends' known
    /// `left` and `right` (accelerations or velocities) times their mass coupling R/6 to
    /// the neighbouring interior node.
    fn interior_rows(&self, rhs: &mut DVector<f64>, values: &[V3], left: V3, right: V3) {
        let (n, c) = (self.links, self.r() / 6.0);
        for j in 0..n - 1 {
            for d in 0..3 {
                let mut val = values[j + 1][d];
                if j == 0 {
                    val -= c * left[d];
                }
                if j + 2 == n {
                    val -= c * right[d];
                }
                rhs[3 * j + d] = val;
            }
        }
    }

    fn solve(m: DMatrix<f64>, rhs: DVector<f64>) -> DVector<f64> {
        m.lu().solve(&rhs).expect("a singular KKT matrix")
    }

    /// Accelerations at every node and the end forces (F_1, F_{N+1}) at (t, z, v).
    fn dynamics(&self, t: f64, z: &[V3], v: &[V3], le: &End3, re: &End3) -> (Vec<V3>, V3, V3) {
        let (n, ni) = (self.links, self.interior());
        let f = self.applied(t);
        let mut rhs = DVector::<f64>::zeros(ni + n);
        self.interior_rows(&mut rhs, &f, le.acc, re.acc);
        // d_k . (r''_{k+1} - r''_k) = -|d'_k|^2, the ends' accelerations moved right
        for k in 0..n {
            let (dk, dv) = (sub(z[k + 1], z[k]), sub(v[k + 1], v[k]));
            let mut val = -dot(dv, dv);
            if k == 0 {
                val += dot(dk, le.acc);
            }
            if k + 1 == n {
                val -= dot(dk, re.acc);
            }
            rhs[ni + k] = val;
        }
        let sol = Self::solve(self.kkt(z), rhs);
        let mut acc = vec![[0.0; 3]; n + 1];
        acc[0] = le.acc;
        acc[n] = re.acc;
        for j in 0..n - 1 {
            acc[j + 1] = [sol[3 * j], sol[3 * j + 1], sol[3 * j + 2]];
        }
        // An end node's row: M a + G^T lambda = f + (the support's force on the chain)
        let ma = self.mass_times(&acc);
        let (d0, dn) = (sub(z[1], z[0]), sub(z[n], z[n - 1]));
        let (l0, ln) = (sol[ni], sol[ni + n - 1]);
        let mut left = [0.0; 3];
        let mut right = [0.0; 3];
        for d in 0..3 {
            left[d] = -(ma[0][d] - d0[d] * l0 - f[0][d]);
            right[d] = ma[n][d] + dn[d] * ln - f[n][d];
        }
        (acc, left, right)
    }

    /// The interior velocities closest to `w` in the kinetic-energy metric that meet the
    /// constraints' rate with the ends' velocities `vl`, `vr`; all N + 1 velocities.
    fn project_velocities(&self, z: &[V3], w: &[V3], vl: V3, vr: V3) -> Vec<V3> {
        let (n, ni) = (self.links, self.interior());
        let mut rhs = DVector::<f64>::zeros(ni + n);
        self.interior_rows(&mut rhs, &self.mass_times(w), vl, vr);
        rhs[ni] = dot(sub(z[1], z[0]), vl);
        rhs[ni + n - 1] -= dot(sub(z[n], z[n - 1]), vr);
        let sol = Self::solve(self.kkt(z), rhs);
        let mut v = vec![[0.0; 3]; n + 1];
        v[0] = vl;
        v[n] = vr;
        for j in 0..n - 1 {
            v[j + 1] = [sol[3 * j], sol[3 * j + 1], sol[3 * j + 2]];
        }
        v
    }

    /// Gauss-Newton onto the lengths in the Euclidean metric: dx = -G^T (G G^T)^-1 phi.
    fn project_positions(&self, x: &mut [f64], left: V3, right: V3) {
        let n = self.links;
        let a2 = self.a() * self.a();
        for _ in 0..20 {
            let z = self.nodes(x, left, right);
            let d: Vec<V3> = (0..n).map(|k| sub(z[k + 1], z[k])).collect();
            let phi: Vec<f64> = d.iter().map(|dk| 0.5 * (dot(*dk, *dk) - a2)).collect();
            if phi.iter().all(|p| p.abs() <= 1e-15 * a2) {
                return;
            }
            // G G^T is tridiagonal: links k and k +- 1 share an interior node.
            let mut ggt = DMatrix::<f64>::zeros(n, n);
            for k in 0..n {
                let interior_ends = (k >= 1) as usize + (k + 1 < n) as usize;
                ggt[(k, k)] = interior_ends as f64 * dot(d[k], d[k]);
                if k + 1 < n {
                    ggt[(k, k + 1)] = -dot(d[k], d[k + 1]);
                    ggt[(k + 1, k)] = -dot(d[k], d[k + 1]);
                }
            }
            let mu = Self::solve(ggt, DVector::from_vec(phi));
            for k in 0..n {
                for c in 0..3 {
                    if k >= 1 {
                        x[3 * (k - 1) + c] += d[k][c] * mu[k];
                    }
                    if k + 1 < n {
                        x[3 * k + c] -= d[k][c] * mu[k];
                    }
                }
            }
        }
    }

    /// The interior velocities of least kinetic energy for the ends' velocities at t; all
    /// N + 1 velocities.
    pub fn min_kinetic_energy_velocities(&self, t: f64, nodes: &[V3]) -> Vec<V3> {
        let zero = vec![[0.0; 3]; self.links + 1];
        self.project_velocities(nodes, &zero, (self.left)(t).vel, (self.right)(t).vel)
    }

    /// The velocities closest to `guess` in the kinetic-energy metric that meet the
    /// constraints' rate with the ends' velocities at t.
    pub fn consistent_velocities(&self, t: f64, nodes: &[V3], guess: &[V3]) -> Vec<V3> {
        let (vl, vr) = ((self.left)(t).vel, (self.right)(t).vel);
        let mut w = guess.to_vec();
        w[0] = vl;
        w[self.links] = vr;
        self.project_velocities(nodes, &w, vl, vr)
    }

    fn consistent(&self, t: f64, x: &mut [f64], v: &mut [f64]) -> (End3, End3) {
        let (le, re) = ((self.left)(t), (self.right)(t));
        self.project_positions(x, le.pos, re.pos);
        let z = self.nodes(x, le.pos, re.pos);
        let w = self.nodes(v, le.vel, re.vel);
        let vp = self.project_velocities(&z, &w, le.vel, re.vel);
        for (j, p) in vp[1..self.links].iter().enumerate() {
            v[3 * j..3 * j + 3].copy_from_slice(p);
        }
        (le, re)
    }

    fn rates(&self, t: f64, x: &[f64], v: &[f64]) -> Vec<f64> {
        let (le, re) = ((self.left)(t), (self.right)(t));
        let z = self.nodes(x, le.pos, re.pos);
        let vf = self.nodes(v, le.vel, re.vel);
        let (acc, _, _) = self.dynamics(t, &z, &vf, &le, &re);
        acc[1..self.links].iter().flatten().copied().collect()
    }

    fn rk4_step(&self, t: f64, h: f64, x: &mut [f64], v: &mut [f64]) {
        let ahead = |base: &[f64], k: &[f64], s: f64| -> Vec<f64> {
            base.iter().zip(k).map(|(b, k)| b + s * k).collect()
        };
        let k1v = self.rates(t, x, v);
        let (x2, v2) = (ahead(x, v, 0.5 * h), ahead(v, &k1v, 0.5 * h));
        let k2v = self.rates(t + 0.5 * h, &x2, &v2);
        let (x3, v3) = (ahead(x, &v2, 0.5 * h), ahead(v, &k2v, 0.5 * h));
        let k3v = self.rates(t + 0.5 * h, &x3, &v3);
        let (x4, v4) = (ahead(x, &v3, h), ahead(v, &k3v, h));
        let k4v = self.rates(t + h, &x4, &v4);
        for i in 0..x.len() {
            x[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }

    fn sample(&self, t: f64, x: &[f64], v: &[f64], le: &End3, re: &End3) -> Sample3 {
        let z = self.nodes(x, le.pos, re.pos);
        let vf = self.nodes(v, le.vel, re.vel);
        let (acc, left_force, right_force) = self.dynamics(t, &z, &vf, le, re);
        Sample3 {
            t,
            nodes: z,
            velocities: vf,
            accelerations: acc,
            left_force,
            right_force,
        }
    }

    /// From the state (`nodes`, `velocities`) at t0, made consistent first (the ends set,
    /// positions and velocities projected: a consistent state is unchanged), at a fixed
    /// step `h` (shortened to land on each sample time): a sample at each of `times`
    /// (ascending, >= t0).
    pub fn integrate(
        &self,
        t0: f64,
        nodes: &[V3],
        velocities: &[V3],
        h: f64,
        times: &[f64],
    ) -> Vec<Sample3> {
        let n = self.links;
        assert!(n >= 2 && nodes.len() == n + 1 && velocities.len() == n + 1 && h > 0.0);
        let mut x: Vec<f64> = nodes[1..n].iter().flatten().copied().collect();
        let mut v: Vec<f64> = velocities[1..n].iter().flatten().copied().collect();
        let (mut le, mut re) = self.consistent(t0, &mut x, &mut v);
        let mut t = t0;
        let mut out = Vec::with_capacity(times.len());
        for &target in times {
            assert!(target >= t, "sample times ascending from t0");
            // Steps counted from the interval's start, so that t does not drift.
            let start = t;
            let mut i = 0u64;
            while t < target {
                let next = start + (i + 1) as f64 * h;
                let end = if next >= target - 1e-9 * h {
                    target
                } else {
                    next
                };
                self.rk4_step(t, end - t, &mut x, &mut v);
                t = end;
                (le, re) = self.consistent(t, &mut x, &mut v);
                i += 1;
            }
            out.push(self.sample(t, &x, &v, &le, &re));
        }
        out
    }

    /// Kinetic plus potential energy (the weight's, datum z = 0).
    pub fn energy(&self, nodes: &[V3], velocities: &[V3]) -> f64 {
        let r = self.r();
        (0..self.links)
            .map(|k| {
                let (v0, v1) = (velocities[k], velocities[k + 1]);
                r / 6.0 * (dot(v0, v0) + dot(v0, v1) + dot(v1, v1))
                    + r * self.gravity * 0.5 * (nodes[k][2] + nodes[k + 1][2])
            })
            .sum()
    }
}
