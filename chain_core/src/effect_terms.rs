//! The effects' arithmetic that both the hand-written effects kernel
//! ([`crate::effects::EffectKernel`]) and generated kernels for effect sets run: each
//! link's rows of the subinterval matrix with the effects' coefficients, the known terms
//! of prescribed ends, the loads frozen over a subinterval (buoyancy), the normal tensor
//! of the added mass, and the drag's running series. One definition, so that both paths
//! give the same numbers to the last bit. `no_std`, no allocation. The physics of each
//! effect is documented in its module of [`crate::effects`] (with the `std` feature).

use crate::block::MAX_COLS;
use crate::kernel::{SIXTH, THIRD};

/// Which end of the chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "std", derive(serde::Serialize))]
#[cfg_attr(feature = "std", serde(rename_all = "lowercase"))]
pub enum Side {
    /// Node 1.
    Left,
    /// Node N + 1.
    Right,
}

/// How a node's unknowns in the subinterval system are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    /// A prescribed end: (H, V).
    Prescribed,
    /// An interior node: (H, V, X, Y).
    Interior,
    /// A free end: (X, Y).
    Free,
}

impl NodeKind {
    /// The kind of node k (zero-based) of a chain of `links` links.
    #[inline]
    pub fn of(k: usize, links: usize, free: Option<Side>) -> Self {
        match (k == 0, k == links, free) {
            (true, _, Some(Side::Left)) | (_, true, Some(Side::Right)) => NodeKind::Free,
            (true, _, _) | (_, true, _) => NodeKind::Prescribed,
            _ => NodeKind::Interior,
        }
    }
    /// Column of H within the node's unknowns, if it has one.
    #[inline]
    pub fn h_col(self) -> Option<usize> {
        match self {
            NodeKind::Free => None,
            _ => Some(0),
        }
    }
    /// Column of X within the node's unknowns, if it has one.
    #[inline]
    pub fn x_col(self) -> Option<usize> {
        match self {
            NodeKind::Prescribed => None,
            NodeKind::Interior => Some(2),
            NodeKind::Free => Some(0),
        }
    }
    /// Whether the node's motion is solved for (interior or free).
    #[inline]
    pub fn moves(self) -> bool {
        self != NodeKind::Prescribed
    }
}

/// Order j of (dy^2, -dx dy, dx^2) / a^2 from the link differences' coefficients `da`,
/// `db` (orders 0..=j known): the Cauchy products of Eq. (34) for n n^T.
#[inline]
pub fn normal_tensor(j: usize, da: &[f64], db: &[f64], inv_a2: f64) -> [f64; 3] {
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for i in 0..=j {
        xx += db[i] * db[j - i];
        xy += da[i] * db[j - i];
        yy += da[i] * da[j - i];
    }
    [xx * inv_a2, -xy * inv_a2, yy * inv_a2]
}

/// The submerged part [sigma_0, sigma_1] of a link from height `y0` (node k) to `y1`
/// (node k+1) under a surface at `level`: (0, 1) fully submerged, (0, 0) dry.
#[inline]
pub fn submerged_span(y0: f64, y1: f64, level: f64) -> (f64, f64) {
    let (below0, below1) = (y0 <= level, y1 <= level);
    match (below0, below1) {
        (true, true) => (0.0, 1.0),
        (false, false) => (0.0, 0.0),
        // Crossing: the surface is at sigma = (level - y0)/(y1 - y0), strictly inside.
        (true, false) => (0.0, (level - y0) / (y1 - y0)),
        (false, true) => ((level - y0) / (y1 - y0), 1.0),
    }
}

/// The uplift force factor (sigma_1 - sigma_0) and moment factor (sigma_1^2 - sigma_0^2)/2
/// of a link's submerged part.
#[inline]
pub fn uplift_factors(y0: f64, y1: f64, level: f64) -> (f64, f64) {
    let (s0, s1) = submerged_span(y0, y1, level);
    (s1 - s0, 0.5 * (s1 * s1 - s0 * s0))
}

/// Relative velocities below this fraction of the motion's speed count as zero (round-off,
/// or too small to choose a drag branch by): in the kernel, of the link's nodes' relative
/// speeds through the order at hand; in the stepper, of the whole chain's over the
/// subinterval ([`crate::effects::drag`], "Starts from rest").
pub const ZERO_SPEED: f64 = 1e-10;

/// No lead order found yet ([`PairSeries::lead`]).
pub const NO_LEAD: usize = usize::MAX;

/// Running series of one link's drag integrals for one component (normal or tangential):
/// the endpoint series and the products and quotients their closed forms need.
/// `L` is the number of orders held (M + 1 or more).
///
/// The endpoint series start at their lead order m, the first order at which either of
/// them is not zero (coefficients below the threshold before it are set to zero): w =
/// tau^m omega. The closed forms are then tau^(2m) times the same forms in omega, whose
/// divisor omega_1 - omega_0 does not vanish at tau = 0 even when both nodes start at rest
/// relative to the water. The products below are those of omega, held at index j - 2m.
#[derive(Clone, Copy, Debug)]
pub struct PairSeries<const L: usize> {
    pub w0: [f64; L],
    pub w1: [f64; L],
    sq0: [f64; L],
    sq1: [f64; L],
    cu0: [f64; L],
    cu1: [f64; L],
    p01: [f64; L],
    q0: [f64; L],
    q1: [f64; L],
    /// (omega_1 - omega_0)^2, the second quotient's divisor.
    bsq: [f64; L],
    /// Branch signs at the two nodes (0 while undecided).
    pub s0: f64,
    pub s1: f64,
    /// The lead order m ([`NO_LEAD`] while both endpoints are zero).
    pub lead: usize,
    /// Sum over the orders so far of the larger of the two nodes' |u_x| + |u_y| (m/s): the
    /// link's own speed scale for [`ZERO_SPEED`].
    bound: f64,
    /// Whether the two endpoint series have been equal, to the last bit, at every order so
    /// far (the tangential pair of a rigid link in still water or a uniform current,
    /// [`drag_order`]): one product then serves the three.
    equal: bool,
}

impl<const L: usize> PairSeries<L> {
    pub const ZERO: Self = Self {
        w0: [0.0; L],
        w1: [0.0; L],
        sq0: [0.0; L],
        sq1: [0.0; L],
        cu0: [0.0; L],
        cu1: [0.0; L],
        p01: [0.0; L],
        q0: [0.0; L],
        q1: [0.0; L],
        bsq: [0.0; L],
        s0: 0.0,
        s1: 0.0,
        lead: NO_LEAD,
        bound: 0.0,
        equal: true,
    };

    /// Sets coefficient j of the endpoint series to `v0`, `v1` (order 0 starts a new
    /// subinterval) and decides the branch signs: an endpoint's sign is that of its first
    /// coefficient above the threshold, the larger of `zero` (m/s, from the stepper) and
    /// [`ZERO_SPEED`] times the link's speed scale through order j (`speed`: the larger of
    /// its nodes' |u_x| + |u_y| at order j). Before the lead order, coefficients below the
    /// threshold are set to zero.
    #[inline(always)]
    pub fn push(&mut self, j: usize, v0: f64, v1: f64, speed: f64, zero: f64) {
        if j == 0 {
            self.s0 = 0.0;
            self.s1 = 0.0;
            self.lead = NO_LEAD;
            self.bound = 0.0;
            self.equal = true;
        }
        self.equal &= v0 == v1;
        self.bound += speed;
        let own = ZERO_SPEED * self.bound;
        let threshold = if zero > own { zero } else { own };
        let (above0, above1) = (v0.abs() > threshold, v1.abs() > threshold);
        if self.lead == NO_LEAD {
            if !above0 && !above1 {
                self.w0[j] = 0.0;
                self.w1[j] = 0.0;
                return;
            }
            self.lead = j;
        }
        self.w0[j] = v0;
        self.w1[j] = v1;
        if self.s0 == 0.0 && above0 {
            self.s0 = v0.signum();
        }
        if self.s1 == 0.0 && above1 {
            self.s1 = v1.signum();
        }
    }

    /// Coefficient j of I_0 and I_1, once [`Self::push`] has set order j (and all lower
    /// orders); an undecided sign takes the other's. Zero below order 2m.
    #[inline(always)]
    pub fn integrals(&mut self, j: usize, with_moment: bool) -> [f64; 2] {
        let m = self.lead;
        if m == NO_LEAD || j < 2 * m {
            return [0.0, 0.0];
        }
        // Index i of the omega series' products (omega_r = w_{m+r}, known for r <= i).
        let i = j - 2 * m;
        let (w0, w1) = (&self.w0[m..], &self.w1[m..]);
        let cauchy = |a: &[f64], b: &[f64]| cauchy_at(a, b, i);
        if self.equal && !with_moment {
            // Equal endpoints decide their signs together, at the lead order: one branch,
            // and (w0^2 + w0 w1 + w1^2) / 3 is w0^2.
            let s = if self.s0 != 0.0 { self.s0 } else { 1.0 };
            return [s * cauchy(w0, w0), 0.0];
        }
        [self.sq0[i], self.sq1[i], self.p01[i]] = squares_and_product(w0, w1, i);
        // The opposite-sign branch's series, kept up to date unless both signs are decided
        // and equal (a sign decided later may still select that branch), while
        // beta_0 = omega1_0 - omega0_0 is not zero.
        let may_mix = !(self.s0 != 0.0 && self.s0 == self.s1);
        let beta = |r: usize| w1[r] - w0[r];
        let b0 = beta(0);
        if may_mix && b0 != 0.0 {
            self.cu0[i] = cauchy(&self.sq0, w0);
            self.cu1[i] = cauchy(&self.sq1, w1);
            let inv_b0 = 1.0 / b0;
            let mut acc = self.cu1[i] + self.cu0[i];
            for r in 1..=i {
                acc -= beta(r) * self.q0[i - r];
            }
            self.q0[i] = acc * inv_b0;
            if with_moment {
                // N1 = 3 w1^4 - 4 w1^3 w0 - w0^4 over beta^2.
                let mut b2 = 0.0;
                for r in 0..=i {
                    b2 += beta(r) * beta(i - r);
                }
                self.bsq[i] = b2;
                let mut acc = 3.0 * cauchy(&self.sq1, &self.sq1)
                    - 4.0 * cauchy(&self.cu1, w0)
                    - cauchy(&self.sq0, &self.sq0);
                for r in 1..=i {
                    acc -= self.bsq[r] * self.q1[i - r];
                }
                self.q1[i] = acc * (inv_b0 * inv_b0);
            }
        }
        let (s0, s1) = match (self.s0, self.s1) {
            (0.0, 0.0) => (1.0, 1.0),
            (0.0, s) | (s, 0.0) => (s, s),
            (a, b) => (a, b),
        };
        if s0 == s1 {
            let i0 = s0 * (self.sq0[i] + self.p01[i] + self.sq1[i]) * (1.0 / 3.0);
            let i1 = if with_moment {
                s0 * (self.sq0[i] * (1.0 / 12.0) + self.p01[i] * (1.0 / 6.0) + self.sq1[i] * 0.25)
            } else {
                0.0
            };
            return [i0, i1];
        }
        // Opposite signs: both decided, so beta_0 = +-(|omega1_0| + |omega0_0|) or, with
        // one decided at a later order, the other's omega_0, not zero.
        let i1 = if with_moment {
            s1 * self.q1[i] * (1.0 / 12.0)
        } else {
            0.0
        };
        [s1 * self.q0[i] * (1.0 / 3.0), i1]
    }
}

/// Coefficient i of the Cauchy product of `a` and `b`, sum_{r <= i} a_r b_{i-r}, summed
/// in order from -0.0 (as `Iterator::sum` does, so the bits are its). A plain loop: the
/// iterator form was not inlined into the drag's per-order terms, where it ran 16 % of a
/// step's instructions.
#[inline(always)]
pub fn cauchy_at(a: &[f64], b: &[f64], i: usize) -> f64 {
    let mut acc = -0.0;
    // b reversed: the same terms in the same order, without a bounds check per term.
    for (x, y) in a[..=i].iter().zip(b[..=i].iter().rev()) {
        acc += x * y;
    }
    acc
}

/// Coefficient i of w0^2, w1^2 and w0 w1 in one pass, each summed in the order of r from
/// -0.0 (the bits of three [`cauchy_at`]).
#[inline(always)]
fn squares_and_product(w0: &[f64], w1: &[f64], i: usize) -> [f64; 3] {
    let (mut sq0, mut sq1, mut p01) = (-0.0, -0.0, -0.0);
    let reversed = w0[..=i].iter().rev().zip(w1[..=i].iter().rev());
    for ((&a0, &a1), (&b0, &b1)) in w0[..=i].iter().zip(&w1[..=i]).zip(reversed) {
        sq0 += a0 * b0;
        sq1 += a1 * b1;
        p01 += a0 * b1;
    }
    [sq0, sq1, p01]
}

/// I_0 and I_1 of the closed forms for values `w0`, `w1` with branch signs `s0`, `s1`.
#[inline]
pub fn integrals_at(w0: f64, w1: f64, s0: f64, s1: f64) -> [f64; 2] {
    if s0 == s1 || s0 == 0.0 || s1 == 0.0 {
        let s = if s0 != 0.0 {
            s0
        } else if s1 != 0.0 {
            s1
        } else {
            1.0
        };
        [
            s * (w0 * w0 + w0 * w1 + w1 * w1) / 3.0,
            s * (w0 * w0 / 12.0 + w0 * w1 / 6.0 + w1 * w1 / 4.0),
        ]
    } else {
        let b = w1 - w0;
        let (w0_2, w1_2) = (w0 * w0, w1 * w1);
        [
            s1 * (w1_2 * w1 + w0_2 * w0) / (3.0 * b),
            s1 * (3.0 * w1_2 * w1_2 - 4.0 * w1_2 * w1 * w0 - w0_2 * w0_2) / (12.0 * b * b),
        ]
    }
}

/// The exact closed forms (true signs of `w0`, `w1`): the drag the residual check compares
/// the series with.
#[inline]
pub fn exact_integrals(w0: f64, w1: f64) -> [f64; 2] {
    integrals_at(w0, w1, w0.signum(), w1.signum())
}

/// The effects' coefficients of link l's rows: its mass ratio rho = R_l / R, its added
/// mass ratio alpha (of its submerged part), the point masses over R at its near node (used
/// at a free near end) and at its far node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkCoefficients {
    pub rho: f64,
    pub alpha: f64,
    pub mu_near: f64,
    pub mu_far: f64,
}

/// The four rows of a link (35a, 35b, 35c, 37) for directions `[c, s]` with the effects'
/// coefficients (`crate::effects::kernel` writes the equations). Columns: the near node's
/// unknowns (`near` gives their layout), then the far node's from column `w`.
#[inline]
pub fn link_rows(
    near: NodeKind,
    far: NodeKind,
    w: usize,
    k: &LinkCoefficients,
    [c, s]: [f64; 2],
) -> [[f64; MAX_COLS]; 4] {
    let (rho, alpha) = (k.rho, k.alpha);
    let inertia = rho + alpha;
    let mu_far = k.mu_far;
    let mut rows = [[0.0; MAX_COLS]; 4];
    // (35a), (35b): H'_{l+1} - H_l.
    if let Some(h) = far.h_col() {
        rows[0][w + h] = 1.0;
        rows[1][w + h + 1] = 1.0;
        rows[2][w + h] = s;
        rows[2][w + h + 1] = -c;
    }
    if let Some(h) = near.h_col() {
        rows[0][h] = -1.0;
        rows[1][h + 1] = -1.0;
    }
    // N_0 = n n^T at the start: [[s^2, -cs], [-cs, c^2]].
    let (nxx, nxy, nyy) = (s * s, -c * s, c * c);
    if let Some(x) = near.x_col() {
        rows[0][x] = -0.5 * rho - 0.5 * alpha * nxx;
        rows[0][x + 1] = -0.5 * alpha * nxy;
        rows[1][x] = -0.5 * alpha * nxy;
        rows[1][x + 1] = -0.5 * rho - 0.5 * alpha * nyy;
        if near == NodeKind::Free {
            // Free left end: -H_l = -mu_l X_l + G_l.
            rows[0][x] -= k.mu_near;
            rows[1][x + 1] -= k.mu_near;
        }
        rows[2][x] = -s * inertia * SIXTH;
        rows[2][x + 1] = c * inertia * SIXTH;
        rows[3][x] = -c;
        rows[3][x + 1] = -s;
    }
    if let Some(x) = far.x_col() {
        rows[0][w + x] = -0.5 * rho - 0.5 * alpha * nxx - mu_far;
        rows[0][w + x + 1] = -0.5 * alpha * nxy;
        rows[1][w + x] = -0.5 * alpha * nxy;
        rows[1][w + x + 1] = -0.5 * rho - 0.5 * alpha * nyy - mu_far;
        let kf = inertia * THIRD + mu_far;
        rows[2][w + x] = -s * kf;
        rows[2][w + x + 1] = c * kf;
        rows[3][w + x] = c;
        rows[3][w + x + 1] = s;
    }
    rows
}

/// Adds to a link's right sides the terms of a prescribed end's known second derivatives
/// (or velocities) `(xa, ya)`: `near` for the link's near node, else its far node.
#[inline]
pub fn add_prescribed(
    r: &mut [f64; 4],
    near: bool,
    rho: f64,
    alpha: f64,
    [c, s]: [f64; 2],
    xa: f64,
    ya: f64,
) {
    let inertia = rho + alpha;
    let (nxx, nxy, nyy) = (s * s, -c * s, c * c);
    r[0] += 0.5 * rho * xa + 0.5 * alpha * (nxx * xa + nxy * ya);
    r[1] += 0.5 * rho * ya + 0.5 * alpha * (nxy * xa + nyy * ya);
    if near {
        r[2] += inertia * SIXTH * (s * xa - c * ya);
        r[3] += c * xa + s * ya;
    } else {
        r[2] += inertia * THIRD * (s * xa - c * ya);
        r[3] -= c * xa + s * ya;
    }
}

/// A resting node's Y column exchanged for its bed reaction's (`crate::effects::seabed`) in
/// a link's rows (`rests`: whether its near and far node rest on the bed): the reaction
/// acts like a point force at the far node (and at a free near end); `slack` when row 3 is
/// the link's stretch balance (`crate::effects::slack`).
#[inline]
pub fn contact_columns(
    near: NodeKind,
    far: NodeKind,
    w: usize,
    [c, s]: [f64; 2],
    slack: bool,
    [near_rests, far_rests]: [bool; 2],
    rows: &mut [[f64; MAX_COLS]; 4],
) {
    if let Some(x) = far.x_col().filter(|_| far_rests) {
        let col = w + x + 1;
        rows[0][col] = 0.0;
        rows[1][col] = 1.0;
        rows[2][col] = -c;
        rows[3][col] = if slack { s } else { 0.0 };
    }
    if let Some(x) = near.x_col().filter(|_| near_rests) {
        let col = x + 1;
        let free = near == NodeKind::Free;
        rows[0][col] = 0.0;
        rows[1][col] = if free { 1.0 } else { 0.0 };
        rows[2][col] = 0.0;
        rows[3][col] = if free && slack { -s } else { 0.0 };
    }
}

/// The known part of a slack link's stretch balance at order j (`crate::effects::slack`):
/// minus the sum over r < j of E_r . d_{j-r} and the vertical load's shares, with E the
/// stretch forces' series (`e`: x, y), d the link vector's (`d`: dA, dB) and `shares` the
/// factor T^2 (P_l - 2 W_l) of dB_j in the shares (nothing at order 0); the caller divides
/// by a_l.
#[inline]
pub fn stretch_balance_known(e: [&[f64]; 2], d: [&[f64]; 2], j: usize, shares: f64) -> f64 {
    let mut sum = 0.0;
    for r in 0..j {
        sum += e[0][r] * d[0][j - r] + e[1][r] * d[1][j - r];
    }
    let shares = if j == 0 { 0.0 } else { shares * d[1][j] };
    -(sum + shares)
}

/// Order j of E . d plus the vertical load's shares (as in [`stretch_balance_known`],
/// with E of order j now solved): twice a_l times the link's mean tension T_l.
#[inline]
pub fn stretch_projection(e: [&[f64]; 2], d: [&[f64]; 2], j: usize, shares: f64) -> f64 {
    let mut sum = 0.0;
    for r in 0..=j {
        sum += e[0][r] * d[0][j - r] + e[1][r] * d[1][j - r];
    }
    if j > 0 {
        sum += shares * d[1][j];
    }
    sum
}

/// Kinetic energy over R (J/kg) of node velocities `vel` (m/s): each link's consistent
/// mass rho_l / 6 (|v_l|^2 + v_l.v_{l+1} + |v_{l+1}|^2), the normal added mass `alpha`
/// (empty: none) on the normal components at directions `dirs`, and the point masses
/// `node_mass` (empty: none); the caller multiplies by R.
#[inline]
pub fn kinetic_energy(
    rho: &[f64],
    alpha: &[f64],
    dirs: &[[f64; 2]],
    node_mass: &[f64],
    vel: impl Fn(usize) -> [f64; 2],
) -> f64 {
    let mut e = 0.0;
    for l in 0..rho.len() {
        let (v0, v1) = (vel(l), vel(l + 1));
        let quad = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
        e += rho[l] * SIXTH * (quad(v0, v0) + quad(v0, v1) + quad(v1, v1));
        let alpha = alpha.get(l).copied().unwrap_or(0.0);
        if alpha != 0.0 {
            let [c, s] = dirs[l];
            let (n0, n1) = (-s * v0[0] + c * v0[1], -s * v1[0] + c * v1[1]);
            e += alpha * SIXTH * (n0 * n0 + n0 * n1 + n1 * n1);
        }
    }
    for (k, mu) in node_mass.iter().enumerate() {
        let v = vel(k);
        e += 0.5 * mu * (v[0] * v[0] + v[1] * v[1]);
    }
    e
}

/// A link's loads frozen over a subinterval from its nodes' heights `y0`, `y1` at the
/// start: net downward load P_l / R, its moment factor W_l / R, the added mass over R of
/// its submerged part and the submerged fraction (1 without water), from its weight,
/// full uplift and full added mass over R (`crate::effects::buoyancy`).
#[inline]
pub fn frozen_link(
    weight: f64,
    uplift: f64,
    added: f64,
    level: Option<f64>,
    y0: f64,
    y1: f64,
) -> [f64; 4] {
    let (f, fm) = match level {
        Some(level) => uplift_factors(y0, y1, level),
        None => (0.0, 0.0),
    };
    [
        weight - uplift * f,
        0.5 * weight - uplift * fm,
        added * f,
        if level.is_some() { f } else { 1.0 },
    ]
}

/// A point body's net downward load over R (weight less uplift while under water).
#[inline]
pub fn frozen_node(weight: f64, uplift: f64, level: Option<f64>, y: f64) -> f64 {
    let wet = match level {
        Some(level) => y <= level,
        None => false,
    };
    weight - if wet { uplift } else { 0.0 }
}

/// The chain's per-link and per-node constants relative to the reference link mass R, as a
/// kernel for effects takes them (`crate::model::ChainProps::params`).
#[derive(Clone, Copy, Debug)]
pub struct EffectParams<'a> {
    /// Link lengths a_l (m), mass ratios R_l / R, weights g R_l / R and full uplifts
    /// rho_w g A_l a_l / R (m/s^2), full added masses over R, drag coefficients per unit
    /// length c_n, c_t (empty without drag).
    pub a: &'a [f64],
    pub rho: &'a [f64],
    pub weight: &'a [f64],
    pub uplift: &'a [f64],
    pub added: &'a [f64],
    pub drag_n: &'a [f64],
    pub drag_t: &'a [f64],
    /// Point masses over R, their weights and full uplifts over R (m/s^2), per node.
    pub node_mass: &'a [f64],
    pub node_weight: &'a [f64],
    pub node_uplift: &'a [f64],
    pub level: Option<f64>,
    pub reference_mass: f64,
    pub gravity: f64,
    /// A uniform current (m/s), or `None` (still water, or a profile, which kernels
    /// taking these parameters do not handle).
    pub current: Option<f64>,
    /// The seabed's height (m), with bed contact.
    pub bed: Option<f64>,
}

/// The relative velocities' series of one link's two nodes (m/s), coefficient i at index i:
/// near node (x, y), far node (x, y).
#[derive(Clone, Copy, Debug)]
pub struct NodeVelocities<'a> {
    pub near: [&'a [f64]; 2],
    pub far: [&'a [f64]; 2],
}

/// Order j of a link's drag force (F_x, F_y, N) and moment about its near node (the seed's
/// sense): the endpoint series' coefficient j, the branch signs ([`PairSeries::push`]:
/// decided by each endpoint's first coefficient above the threshold, so a start from rest
/// takes the branch the motion is about to take), the closed-form integrals' coefficient j
/// and their products with the direction series (`crate::effects::drag`). `i0n`, `i0t`
/// hold the link's I_0 series (orders below j set by earlier calls); `zero` is the
/// stepper's threshold for a relative velocity to count as zero (m/s).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn drag_order<const L: usize>(
    normal: &mut PairSeries<L>,
    tangential: &mut PairSeries<L>,
    i0n: &mut [f64],
    i0t: &mut [f64],
    u: NodeVelocities<'_>,
    zero: f64,
    j: usize,
    (da, db, inv_a): (&[f64], &[f64], f64),
    (cn, ct, a): (f64, f64, f64),
    rigid: bool,
) -> [f64; 3] {
    // The link's speed scale at order j: the larger of its nodes' |u_x| + |u_y|.
    let size = |v: [&[f64]; 2]| v[0][j].abs() + v[1][j].abs();
    let (near, far) = (size(u.near), size(u.far));
    let speed = if near > far { near } else { far };
    // Coefficient j of n . u_k and e . u_k, n = (-dB, dA)/a, e = (dA, dB)/a, for both
    // nodes in one pass over the direction's orders (each sum in the order of i).
    let (da, db) = (&da[..=j], &db[..=j]);
    let [(nx, ny), (fx, fy)] = [u.near, u.far].map(|v| (&v[0][..=j], &v[1][..=j]));
    let (mut near_n, mut near_t, mut far_n, mut far_t) = (0.0, 0.0, 0.0, 0.0);
    // The velocities reversed (u_{j-i} beside d_i): the same terms in the same order,
    // without a bounds check per term.
    let velocities = nx
        .iter()
        .rev()
        .zip(ny.iter().rev())
        .zip(fx.iter().rev().zip(fy.iter().rev()));
    for ((&dai, &dbi), ((&ux, &uy), (&vx, &vy))) in da.iter().zip(db).zip(velocities) {
        near_n += -dbi * ux + dai * uy;
        near_t += dai * ux + dbi * uy;
        far_n += -dbi * vx + dai * vy;
        far_t += dai * vx + dbi * vy;
    }
    normal.push(j, near_n * inv_a, far_n * inv_a, speed, zero);
    if rigid {
        // A rigid link's nodes move alike along it (e . (u_1 - u_0) = d . d' / a = 0, the
        // length constraint's order j), so in still water or a uniform current the two
        // tangential components differ by round-off only: both take their mean.
        let t = 0.5 * (near_t + far_t) * inv_a;
        tangential.push(j, t, t, speed, zero);
    } else {
        tangential.push(j, near_t * inv_a, far_t * inv_a, speed, zero);
    }
    let [n0, n1] = normal.integrals(j, true);
    let [t0, _] = tangential.integrals(j, false);
    i0n[j] = n0;
    i0t[j] = t0;
    // F = -a (c_n I0n n + c_t I0t e): Cauchy products with the direction series.
    let (i0n, i0t) = (&i0n[..=j], &i0t[..=j]);
    let (mut fx, mut fy) = (0.0, 0.0);
    let directions = da.iter().rev().zip(db.iter().rev());
    for ((&n, &t), (&dai, &dbi)) in i0n.iter().zip(i0t).zip(directions) {
        let (dai, dbi) = (dai * inv_a, dbi * inv_a);
        let (gn, gt) = (cn * n, ct * t);
        fx += gn * -dbi + gt * dai;
        fy += gn * dai + gt * dbi;
    }
    [-a * fx, -a * fy, cn * a * a * n1]
}

/// Which effects are on: the one effect-set type of the project. A generated kernel's set
/// (`chain_codegen::Spec::effects`, the registry `generated/kernels.txt`, the `--effects`
/// of `cargo xtask gen` and of `chain_solver!`), and what a model uses
/// (`crate::model::Model::effects`); the effects' data are the model's
/// (`crate::model::Physics`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct EffectSet {
    /// Self-weight (gravity terms of Eqs. 35b, 35c).
    pub weight: bool,
    /// Distributed loads q, p (Eqs. 3, 10b, 25).
    pub loads: bool,
    /// Links of their own lengths and masses (`crate::effects::segments`): every kernel
    /// for effects beyond the seed's.
    pub segments: bool,
    /// Point masses and point forces at nodes (`crate::effects::points`).
    pub points: bool,
    /// Node 1 free (`crate::effects::free_end`).
    pub free_left: bool,
    /// Node N+1 free.
    pub free_right: bool,
    /// Still water: submerged weights (`crate::effects::buoyancy`).
    pub buoyancy: bool,
    /// Normal added mass (`crate::effects::added_mass`).
    pub added_mass: bool,
    /// Morison drag (`crate::effects::drag`), in still water or a uniform current.
    pub drag: bool,
    /// A flat seabed: nodes resting on it, landings and lift-offs
    /// (`crate::effects::seabed`).
    pub seabed: bool,
}

impl EffectSet {
    /// Every effect name a spec may list.
    pub const NAMES: [&'static str; 10] = [
        "weight",
        "loads",
        "segments",
        "points",
        "free_left",
        "free_right",
        "buoyancy",
        "added_mass",
        "drag",
        "seabed",
    ];

    /// Sets the effect called `name`; false when there is no such effect.
    pub fn set(&mut self, name: &str) -> bool {
        match name {
            "weight" => self.weight = true,
            "loads" => self.loads = true,
            "segments" => self.segments = true,
            "points" => self.points = true,
            "free_left" => self.free_left = true,
            "free_right" => self.free_right = true,
            "buoyancy" => self.buoyancy = true,
            "added_mass" => self.added_mass = true,
            "drag" => self.drag = true,
            "seabed" => self.seabed = true,
            _ => return false,
        }
        true
    }

    /// The names of the effects on, in canonical order.
    pub fn names(&self) -> alloc::vec::Vec<&'static str> {
        let on = [
            self.weight,
            self.loads,
            self.segments,
            self.points,
            self.free_left,
            self.free_right,
            self.buoyancy,
            self.added_mass,
            self.drag,
            self.seabed,
        ];
        Self::NAMES
            .iter()
            .zip(on)
            .filter_map(|(n, on)| on.then_some(*n))
            .collect()
    }

    /// The names of the effects on, comma-separated as `--effects` takes them, or `none`.
    pub fn list(&self) -> alloc::string::String {
        let names = self.names();
        if names.is_empty() {
            "none".into()
        } else {
            names.join(",")
        }
    }

    /// Whether any effect beyond the seed's (weight, loads) is on: the kernel is then one
    /// for `crate::effects` (the effects kernel's arithmetic).
    pub fn beyond_seed(&self) -> bool {
        self.segments
            || self.points
            || self.free_left
            || self.free_right
            || self.buoyancy
            || self.added_mass
            || self.drag
            || self.seabed
    }
}

/// Kernels made for fixed sizes and effects before the run (the generated crate's), as a
/// caller hands them to code that builds its own kernels (a coupled system, `chain run`'s
/// choice), so that `chain_core` need not depend on the crate that holds them.
pub trait KernelCatalogue {
    /// The kernels' type (one type for all of them, such as the generated `AnyKernel`).
    type Kernel: crate::kernel::Kernel + Clone;
    /// The kernel made for exactly `links` links, `terms` orders and the effects `set`, if
    /// there is one; `params` are the chain's constants, which a kernel for effects beyond
    /// the seed's takes (`None` for the seed's effects). `None` when no kernel fits, or
    /// when the kernel refuses the constants.
    fn find(
        &self,
        links: usize,
        terms: usize,
        set: EffectSet,
        params: Option<&EffectParams<'_>>,
    ) -> Option<Self::Kernel>;
}

/// The catalogue of no kernels: every line on the hand-written kernels.
#[derive(Clone, Copy, Debug, Default)]
pub struct HandWritten;

impl KernelCatalogue for HandWritten {
    type Kernel = crate::kernel::GenericKernel;
    fn find(
        &self,
        _links: usize,
        _terms: usize,
        _set: EffectSet,
        _params: Option<&EffectParams<'_>>,
    ) -> Option<crate::kernel::GenericKernel> {
        None
    }
}
