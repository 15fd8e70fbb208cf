//! Independent reference integrator for plane chains of N uniform rigid links whose two end nodes
//! have prescribed motion. Conventional formulation (no power series):
//!
//! * unknowns: interior node coordinates; consistent mass matrix (R/6)[[2,1],[1,2]] (x) I_2 per link;
//! * index-1 DAE: dense KKT system for interior accelerations and one multiplier per link,
//!   solved with nalgebra's LU at every right-hand-side evaluation;
//! * fixed-step classical RK4 (order 4), followed after every step by a projection of the positions
//!   onto the length constraints (Gauss-Newton in the mass metric) and of the velocities onto the
//!   velocity constraints (exact linear projection in the mass metric); ends always take their
//!   prescribed values.
//!
//! Constraint rows are phi_k = (|z_{k+1} - z_k|^2 - a^2) / 2, so the Jacobian row of link k is
//! -d_k at node k and +d_k at node k+1, with d_k = z_{k+1} - z_k.
//!
//! Pin forces: link k carries +(H_{k+1}, V_{k+1}) at its node k+1 and -(H_k, V_k) at its node k.

use nalgebra::{DMatrix, DVector};

#[derive(Clone, Copy, Debug)]
pub struct EndKinematics {
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    pub acc: [f64; 2],
}

pub struct ReferenceChain {
    pub links: usize,
    pub length: f64,
    pub mass_per_length: f64,
    pub gravity: f64,
    /// Horizontal distributed load per unit length (+X).
    pub q: Box<dyn Fn(f64) -> f64>,
    /// Vertical distributed load per unit length, positive DOWNWARD.
    pub p: Box<dyn Fn(f64) -> f64>,
    pub left: Box<dyn Fn(f64) -> EndKinematics>,
    pub right: Box<dyn Fn(f64) -> EndKinematics>,
}

#[derive(Clone, Debug)]
pub struct Sample {
    pub t: f64,
    pub nodes: Vec<[f64; 2]>,
    pub velocities: Vec<[f64; 2]>,
    pub accelerations: Vec<[f64; 2]>,
    /// (H_k, V_k), k = 1..N+1. Entries 1..N come from the left-end force (direct, from node 1's row
    /// of the equations of motion) by Newton's law marching link by link; entry N+1 is the DIRECT
    /// right-end force (node N+1's row of the equations of motion).
    pub pin_forces: Vec<[f64; 2]>,
    /// (H_{N+1}, V_{N+1}) obtained by marching from the left end, for comparison with the direct one.
    pub right_end_force_marched: [f64; 2],
}

/// Result of the independent static solution.
#[derive(Clone, Debug)]
pub struct StaticCatenary {
    pub nodes: Vec<[f64; 2]>,
    /// Horizontal pin force H (the same at every pin).
    pub h: f64,
    /// V_k, k = 1..N+1.
    pub v: Vec<f64>,
}

/// Full-system quantities at one instant.
struct Dynamics {
    acc: Vec<[f64; 2]>,
    left_force: [f64; 2],
    right_force: [f64; 2],
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

impl ReferenceChain {
    fn a(&self) -> f64 {
        self.length / self.links as f64
    }
    fn r(&self) -> f64 {
        self.mass_per_length * self.a()
    }
    fn n_int(&self) -> usize {
        2 * (self.links - 1)
    }

    /// Full node list from the ends at `t` and the interior coordinates.
    fn full(&self, interior: &[f64], left: [f64; 2], right: [f64; 2]) -> Vec<[f64; 2]> {
        let n = self.links;
        let mut z = Vec::with_capacity(n + 1);
        z.push(left);
        for j in 0..n - 1 {
            z.push([interior[2 * j], interior[2 * j + 1]]);
        }
        z.push(right);
        z
    }

    /// (M w)_k for the full consistent mass matrix.
    fn mass_times(&self, w: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let n = self.links;
        let c = self.r() / 6.0;
        let mut out = vec![[0.0; 2]; n + 1];
        for k in 0..n {
            for d in 0..2 {
                out[k][d] += c * (2.0 * w[k][d] + w[k + 1][d]);
                out[k + 1][d] += c * (w[k][d] + 2.0 * w[k + 1][d]);
            }
        }
        out
    }

    /// Applied generalized force (weight + loads) on node k of the full system.
    fn applied(&self, t: f64) -> Vec<[f64; 2]> {
        let n = self.links;
        let a = self.a();
        let fx = 0.5 * (self.q)(t) * a;
        let fy = -0.5 * (self.r() * self.gravity + (self.p)(t) * a);
        let mut f = vec![[0.0; 2]; n + 1];
        for k in 0..n {
            for node in [k, k + 1] {
                f[node][0] += fx;
                f[node][1] += fy;
            }
        }
        f
    }

    /// KKT matrix [[M_ii, G_i^T], [G_i, 0]] at the full positions z.
    fn kkt(&self, z: &[[f64; 2]]) -> DMatrix<f64> {
        let n = self.links;
        let ni = self.n_int();
        let dim = ni + n;
        let c = self.r() / 6.0;
        let mut m = DMatrix::<f64>::zeros(dim, dim);
        for j in 0..n - 1 {
            for d in 0..2 {
                m[(2 * j + d, 2 * j + d)] = 4.0 * c;
                if j + 1 < n - 1 {
                    m[(2 * j + d, 2 * (j + 1) + d)] = c;
                    m[(2 * (j + 1) + d, 2 * j + d)] = c;
                }
            }
        }
        for k in 0..n {
            let dk = sub(z[k + 1], z[k]);
            let row = ni + k;
            for d in 0..2 {
                if k >= 1 {
                    let col = 2 * (k - 1) + d;
                    m[(row, col)] = -dk[d];
                    m[(col, row)] = -dk[d];
                }
                if k < n - 1 {
                    let col = 2 * k + d;
                    m[(row, col)] = dk[d];
                    m[(col, row)] = dk[d];
                }
            }
        }
        m
    }

    fn solve(&self, m: DMatrix<f64>, rhs: DVector<f64>) -> DVector<f64> {
        m.lu().solve(&rhs).expect("singular KKT matrix")
    }

    /// Accelerations (full) and end support forces at (t, z, v) with the ends' kinematics given.
    fn dynamics(
        &self,
        t: f64,
        z: &[[f64; 2]],
        v: &[[f64; 2]],
        le: &EndKinematics,
        re: &EndKinematics,
    ) -> Dynamics {
        let n = self.links;
        let ni = self.n_int();
        let c = self.r() / 6.0;
        let f = self.applied(t);
        let mut rhs = DVector::<f64>::zeros(ni + n);
        for j in 0..n - 1 {
            let k = j + 1;
            for d in 0..2 {
                let mut val = f[k][d];
                if k == 1 {
                    val -= c * le.acc[d];
                }
                if k == n - 1 {
                    val -= c * re.acc[d];
                }
                rhs[2 * j + d] = val;
            }
        }
        for k in 0..n {
            let dk = sub(z[k + 1], z[k]);
            let dv = sub(v[k + 1], v[k]);
            let mut val = -dot(dv, dv);
            if k == 0 {
                val += dot(dk, le.acc);
            }
            if k + 1 == n {
                val -= dot(dk, re.acc);
            }
            rhs[ni + k] = val;
        }
        let sol = self.solve(self.kkt(z), rhs);
        let mut acc = vec![[0.0; 2]; n + 1];
        acc[0] = le.acc;
        acc[n] = re.acc;
        for j in 0..n - 1 {
            acc[j + 1] = [sol[2 * j], sol[2 * j + 1]];
        }
        let lam_first = sol[ni];
        let lam_last = sol[ni + n - 1];
        let ma = self.mass_times(&acc);
        let d0 = sub(z[1], z[0]);
        let dn = sub(z[n], z[n - 1]);
        // Reaction on node 0 and node N: r = (M a)_e + (G^T lambda)_e - f_e.
        let mut r0 = [0.0; 2];
        let mut rn = [0.0; 2];
        for d in 0..2 {
            r0[d] = ma[0][d] - d0[d] * lam_first - f[0][d];
            rn[d] = ma[n][d] + dn[d] * lam_last - f[n][d];
        }
        Dynamics {
            acc,
            left_force: [-r0[0], -r0[1]],
            right_force: rn,
        }
    }

    /// Minimise (v - w)^T M (v - w) over interior velocities subject to the velocity constraints,
    /// with the ends' velocities prescribed (vl, vr). `w` is a full-length vector (its end entries
    /// enter the metric: pass zeros for minimum kinetic energy, the prescribed values for a projection).
    fn project_velocities_full(
        &self,
        z: &[[f64; 2]],
        w: &[[f64; 2]],
        vl: [f64; 2],
        vr: [f64; 2],
    ) -> Vec<[f64; 2]> {
        let n = self.links;
        let ni = self.n_int();
        let c = self.r() / 6.0;
        // Gradient condition: M_ii v_i + M_ie v_e - (M w)_i + G_i^T mu = 0.
        let mw = self.mass_times(w);
        let mut rhs = DVector::<f64>::zeros(ni + n);
        for j in 0..n - 1 {
            let k = j + 1;
            for d in 0..2 {
                let mut val = mw[k][d];
                if k == 1 {
                    val -= c * vl[d];
                }
                if k == n - 1 {
                    val -= c * vr[d];
                }
                rhs[2 * j + d] = val;
            }
        }
        rhs[ni] = dot(sub(z[1], z[0]), vl);
        rhs[ni + n - 1] -= dot(sub(z[n], z[n - 1]), vr);
        let sol = self.solve(self.kkt(z), rhs);
        let mut v = vec![[0.0; 2]; n + 1];
        v[0] = vl;
        v[n] = vr;
        for j in 0..n - 1 {
            v[j + 1] = [sol[2 * j], sol[2 * j + 1]];
        }
        v
    }

    /// Gauss-Newton projection (mass metric) of the interior positions onto the length constraints.
    fn project_positions(&self, interior: &mut [f64], pl: [f64; 2], pr: [f64; 2]) {
        let n = self.links;
        let ni = self.n_int();
        let a2 = self.a() * self.a();
        for _ in 0..20 {
            let z = self.full(interior, pl, pr);
            let mut rhs = DVector::<f64>::zeros(ni + n);
            let mut worst: f64 = 0.0;
            for k in 0..n {
                let dk = sub(z[k + 1], z[k]);
                let phi = 0.5 * (dot(dk, dk) - a2);
                worst = worst.max(phi.abs());
                rhs[ni + k] = -phi;
            }
            if worst <= 1e-15 * a2 {
                return;
            }
            let sol = self.solve(self.kkt(&z), rhs);
            for i in 0..ni {
                interior[i] += sol[i];
            }
        }
    }

    /// Interior velocities of minimum kinetic energy consistent with the ends' velocities at t and the
    /// velocity constraints (z_{k+1}-z_k).(v_{k+1}-v_k) = 0; returns all N+1 velocities.
    pub fn min_kinetic_energy_velocities(&self, t: f64, nodes: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let n = self.links;
        assert!(n >= 2 && nodes.len() == n + 1);
        let w = vec![[0.0; 2]; n + 1];
        self.project_velocities_full(nodes, &w, (self.left)(t).vel, (self.right)(t).vel)
    }

    /// Velocities closest to `guess` in the kinetic-energy metric that satisfy the velocity
    /// constraints with the ends' velocities at t (the ends' entries of `guess` are ignored).
    pub fn project_velocities(
        &self,
        t: f64,
        nodes: &[[f64; 2]],
        guess: &[[f64; 2]],
    ) -> Vec<[f64; 2]> {
        let n = self.links;
        assert!(n >= 2 && nodes.len() == n + 1 && guess.len() == n + 1);
        let (vl, vr) = ((self.left)(t).vel, (self.right)(t).vel);
        let mut w = guess.to_vec();
        w[0] = vl;
        w[n] = vr;
        self.project_velocities_full(nodes, &w, vl, vr)
    }

    /// Make the state consistent at t: ends prescribed, positions and velocities projected.
    fn consistent(&self, t: f64, x: &mut [f64], v: &mut [f64]) -> (EndKinematics, EndKinematics) {
        let n = self.links;
        let le = (self.left)(t);
        let re = (self.right)(t);
        self.project_positions(x, le.pos, re.pos);
        let z = self.full(x, le.pos, re.pos);
        let w = self.full(v, le.vel, re.vel);
        let vp = self.project_velocities_full(&z, &w, le.vel, re.vel);
        for j in 0..n - 1 {
            v[2 * j] = vp[j + 1][0];
            v[2 * j + 1] = vp[j + 1][1];
        }
        (le, re)
    }

    /// Interior accelerations as a flat vector.
    fn rhs(&self, t: f64, x: &[f64], v: &[f64]) -> Vec<f64> {
        let le = (self.left)(t);
        let re = (self.right)(t);
        let z = self.full(x, le.pos, re.pos);
        let vf = self.full(v, le.vel, re.vel);
        let dy = self.dynamics(t, &z, &vf, &le, &re);
        let mut out = Vec::with_capacity(x.len());
        for k in 1..self.links {
            out.push(dy.acc[k][0]);
            out.push(dy.acc[k][1]);
        }
        out
    }

    /// One classical RK4 step of size h on (x, v).
    fn rk4_step(&self, t: f64, h: f64, x: &mut [f64], v: &mut [f64]) {
        let m = x.len();
        let axpy = |base: &[f64], k: &[f64], s: f64| -> Vec<f64> {
            (0..m).map(|i| base[i] + s * k[i]).collect()
        };
        let k1x = v.to_vec();
        let k1v = self.rhs(t, x, v);
        let x2 = axpy(x, &k1x, 0.5 * h);
        let v2 = axpy(v, &k1v, 0.5 * h);
        let k2x = v2.clone();
        let k2v = self.rhs(t + 0.5 * h, &x2, &v2);
        let x3 = axpy(x, &k2x, 0.5 * h);
        let v3 = axpy(v, &k2v, 0.5 * h);
        let k3x = v3.clone();
        let k3v = self.rhs(t + 0.5 * h, &x3, &v3);
        let x4 = axpy(x, &k3x, h);
        let v4 = axpy(v, &k3v, h);
        let k4x = v4.clone();
        let k4v = self.rhs(t + h, &x4, &v4);
        for i in 0..m {
            x[i] += h / 6.0 * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]);
            v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }

    fn sample(
        &self,
        t: f64,
        x: &[f64],
        v: &[f64],
        le: &EndKinematics,
        re: &EndKinematics,
    ) -> Sample {
        let n = self.links;
        let z = self.full(x, le.pos, re.pos);
        let vf = self.full(v, le.vel, re.vel);
        let dy = self.dynamics(t, &z, &vf, le, re);
        let r = self.r();
        let a = self.a();
        let (q, p) = ((self.q)(t), (self.p)(t));
        let mut pins = Vec::with_capacity(n + 1);
        pins.push(dy.left_force);
        for k in 0..n {
            let [h0, v0] = pins[k];
            let h1 = h0 + 0.5 * r * (dy.acc[k][0] + dy.acc[k + 1][0]) - q * a;
            let v1 = v0 + 0.5 * r * (dy.acc[k][1] + dy.acc[k + 1][1]) + r * self.gravity + p * a;
            pins.push([h1, v1]);
        }
        let marched = pins[n];
        pins[n] = dy.right_force;
        Sample {
            t,
            nodes: z,
            velocities: vf,
            accelerations: dy.acc,
            pin_forces: pins,
            right_end_force_marched: marched,
        }
    }

    /// Integrate from t0 with the given state, fixed step `h` (the step is shortened to land exactly on
    /// each sample time), and return a Sample at each of `times` (ascending, >= t0).
    /// The initial state is first made consistent (ends set to their prescribed values, positions and
    /// velocities projected onto the constraints), which leaves a consistent state unchanged.
    pub fn integrate(
        &self,
        t0: f64,
        nodes: &[[f64; 2]],
        velocities: &[[f64; 2]],
        h: f64,
        times: &[f64],
    ) -> Vec<Sample> {
        let n = self.links;
        assert!(n >= 2 && nodes.len() == n + 1 && velocities.len() == n + 1 && h > 0.0);
        let mut x: Vec<f64> = nodes[1..n].iter().flat_map(|p| [p[0], p[1]]).collect();
        let mut v: Vec<f64> = velocities[1..n].iter().flat_map(|p| [p[0], p[1]]).collect();
        let (mut le, mut re) = self.consistent(t0, &mut x, &mut v);
        let mut t = t0;
        let mut out = Vec::with_capacity(times.len());
        for &target in times {
            assert!(target >= t, "sample times must be ascending and >= t0");
            // Steps counted from the start of the interval to avoid drift of t.
            let start = t;
            let mut i: u64 = 0;
            while t < target {
                let next = start + (i + 1) as f64 * h;
                let (step_end, last) = if next >= target - 1e-9 * h {
                    (target, true)
                } else {
                    (next, false)
                };
                let step = step_end - t;
                self.rk4_step(t, step, &mut x, &mut v);
                t = step_end;
                let ends = self.consistent(t, &mut x, &mut v);
                le = ends.0;
                re = ends.1;
                i += 1;
                if last {
                    break;
                }
            }
            out.push(self.sample(t, &x, &v, &le, &re));
        }
        out
    }

    /// Kinetic + potential energy (potential = sum R g (y_k+y_{k+1})/2, datum y = 0).
    pub fn energy(&self, nodes: &[[f64; 2]], velocities: &[[f64; 2]]) -> f64 {
        let r = self.r();
        let mut e = 0.0;
        for k in 0..self.links {
            let (v0, v1) = (velocities[k], velocities[k + 1]);
            e += r / 6.0 * (dot(v0, v0) + dot(v0, v1) + dot(v1, v1));
            e += r * self.gravity * 0.5 * (nodes[k][1] + nodes[k + 1][1]);
        }
        e
    }

    /// Analytic d(energy)/dt from a sample's velocities and accelerations: v^T M a + sum R g (vy_k+vy_{k+1})/2.
    pub fn energy_rate(&self, sample: &Sample) -> f64 {
        let ma = self.mass_times(&sample.accelerations);
        let r = self.r();
        let mut s = 0.0;
        for k in 0..=self.links {
            s += dot(sample.velocities[k], ma[k]);
        }
        for k in 0..self.links {
            s += r * self.gravity * 0.5 * (sample.velocities[k][1] + sample.velocities[k + 1][1]);
        }
        s
    }

    /// Power of the support forces on the chain: (H_{N+1},V_{N+1}).v_{N+1} - (H_1,V_1).v_1, plus the loads' power.
    pub fn support_power(&self, sample: &Sample) -> f64 {
        let n = self.links;
        let a = self.a();
        let (q, p) = ((self.q)(sample.t), (self.p)(sample.t));
        let vs = &sample.velocities;
        let mut pw = dot(sample.pin_forces[n], vs[n]) - dot(sample.pin_forces[0], vs[0]);
        for k in 0..n {
            pw += q * a * 0.5 * (vs[k][0] + vs[k + 1][0]) - p * a * 0.5 * (vs[k][1] + vs[k + 1][1]);
        }
        pw
    }
}

/// Static catenary of N uniform links (weight `weight_per_length` per unit length) hanging between pins
/// `left` and `right` (right[0] > left[0]). Own derivation: with H the constant horizontal pin force and
/// V_{k+1} = V_k + w a, moment balance of link k about its node k gives
/// tan(theta_k) = (V_k + V_{k+1}) / (2 H) = (V_1 + w a (k - 1/2)) / H; the two closure conditions
/// sum a cos(theta_k) = dx, sum a sin(theta_k) = dy are solved for (H, V_1) by damped Newton.
/// For self-tests only.
pub fn static_catenary(
    links: usize,
    length: f64,
    weight_per_length: f64,
    left: [f64; 2],
    right: [f64; 2],
) -> StaticCatenary {
    let n = links;
    let a = length / n as f64;
    let wa = weight_per_length * a;
    let (dx, dy) = (right[0] - left[0], right[1] - left[1]);
    assert!(dx > 0.0 && (dx * dx + dy * dy).sqrt() < length);
    let resid = |h: f64, v1: f64| -> ([f64; 2], [[f64; 2]; 2]) {
        let mut f = [-dx, -dy];
        let mut j = [[0.0; 2]; 2];
        for k in 1..=n {
            let s = v1 + wa * (k as f64 - 0.5);
            let r = (h * h + s * s).sqrt();
            let r3 = r * r * r;
            f[0] += a * h / r;
            f[1] += a * s / r;
            j[0][0] += a * s * s / r3;
            j[0][1] += -a * h * s / r3;
            j[1][0] += -a * h * s / r3;
            j[1][1] += a * h * h / r3;
        }
        (f, j)
    };
    let w_total = weight_per_length * length;
    let mut h = 0.5 * w_total;
    let mut v1 = -0.5 * w_total * (1.0 - dy / length);
    for _ in 0..200 {
        let (f, j) = resid(h, v1);
        let norm = f[0].hypot(f[1]);
        if norm < 1e-14 * length {
            break;
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let dh = -(j[1][1] * f[0] - j[0][1] * f[1]) / det;
        let dv = -(-j[1][0] * f[0] + j[0][0] * f[1]) / det;
        let mut lam = 1.0;
        loop {
            let (hn, vn) = (h + lam * dh, v1 + lam * dv);
            if hn > 0.0 {
                let (fnew, _) = resid(hn, vn);
                if fnew[0].hypot(fnew[1]) < norm || lam < 1e-12 {
                    h = hn;
                    v1 = vn;
                    break;
                }
            }
            lam *= 0.5;
        }
    }
    let mut nodes = vec![left];
    let mut v = vec![v1];
    for k in 1..=n {
        let s = v1 + wa * (k as f64 - 0.5);
        let r = (h * h + s * s).sqrt();
        let last = nodes[k - 1];
        nodes.push([last[0] + a * h / r, last[1] + a * s / r]);
        v.push(v1 + wa * k as f64);
    }
    nodes[n] = right;
    StaticCatenary { nodes, h, v }
}
