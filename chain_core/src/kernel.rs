//! The per-subinterval solve: all orders of the series from the orders already known.
//!
//! # Scaled unknowns
//! At order j the unknowns of the seed are A_{k,j+2}, B_{k,j+2} (interior nodes) and
//! C_{kj}, D_{kj} (all nodes), Eq. (36). This module solves instead for
//!
//! * X_{kj} = phi_{2j} A_{k,j+2}, Y_{kj} = phi_{2j} B_{k,j+2}: the coefficient j of the
//!   second derivative in tau (Eq. 28), in metres;
//! * H_{kj} = T^2 C_{kj} / R, V_{kj} = T^2 D_{kj} / R: pin forces times T^2 per link mass,
//!   also in metres.
//!
//! Each link's four equations are divided by R (35a, 35b), by R a (35c) and by 2a/phi_{2j}
//! (37). Then every coefficient of the matrix is 1, 1/2, 1/3, 1/6 or a direction cosine
//! c_k = (A_{k+1,0} - A_{k0})/a, s_k = (B_{k+1,0} - B_{k0})/a of link k at the start of the
//! subinterval: the matrix is the same for every order j, for every step T and for every
//! mass, so one factorisation per subinterval serves all M + 1 orders
//! (docs/physics.md, "One matrix for every order").
//!
//! # Equations of link k at order j (scaled; the erratum of Eq. 35c applied)
//!
//! ```text
//! (35a)  H_{k+1} - H_k - (X_{k+1} + X_k)/2 = -T^2 q_{kj} / mu
//! (35b)  V_{k+1} - V_k - (Y_{k+1} + Y_k)/2 =  T^2 (g delta_{j0} + p_{kj} / mu)
//! (35c)  s_k [H_{k+1} - (2X_{k+1} + X_k)/6] - c_k [V_{k+1} - (2Y_{k+1} + Y_k)/6]
//!          = -T^2 g dA_{kj} / (2a) - T^2 M_{kj} / (R a)
//!            - (1/a) sum_{r<j} (Fx_{kr} dB_{k,j-r} - Fy_{kr} dA_{k,j-r})
//! (37)   c_k (X_{k+1} - X_k) + s_k (Y_{k+1} - Y_k)
//!          = -(phi_{2j} / 2a) sum_{r=1}^{j+1} (dA_{kr} dA_{k,j+2-r} + dB_{kr} dB_{k,j+2-r})
//! ```
//!
//! with `Fx_{kr} = H_{k+1,r} - (2X_{k+1,r} + X_{kr})/6` and `Fy` likewise (the known parts
//! of the Cauchy products 34a-34d), `M_{kj} = (a/2) sum_r (q_{kr} dB_{k,j-r} + p_{kr}
//! dA_{k,j-r})` (Eq. 10b for loads uniform along the link, with p positive downwards like
//! the weight, as in Eqs. 2 and 13b; the sum 34e-34f in Eq. 37), dA_{kj} = A_{k+1,j} -
//! A_{kj}, dB likewise, mu the mass per unit length and q, p the distributed loads per unit
//! length. Known end-node terms move to the right side.
//!
//! The moment of p: Eq. (10a) prints the integrand as `q (y - y_k) - p* (x - x_k)` but
//! states its value as `(P/2)(x_{k+1} - x_k) + M_k`, which is what Eq. (13c) uses; the
//! value is the consistent one (a downward load to the right of node k turns the link the
//! same way as the weight), so p enters M_k with a plus sign. The tests check it against
//! an integrator that applies the loads by virtual work.
//!
//! # Ordering
//! Unknowns node by node: node 1 (H, V), interior node k (H, V, X, Y), node N+1 (H, V);
//! rows link by link in the order (35a), (35b), (35c), (37). Each link's rows touch only its
//! two nodes' unknowns: [`crate::block`] eliminates along the chain in O(N).

use alloc::vec;
use alloc::vec::Vec;

use crate::block::{BlockLu, MAX_COLS, Singular, node_width};
pub use crate::numerics::horner;

/// phi_{2j} = (j + 1)(j + 2), Eq. (27).
#[inline]
pub fn phi2(j: usize) -> f64 {
    ((j + 1) * (j + 2)) as f64
}

/// 1/6 and 1/3, the coefficients of the link's moment equation (35c). Both kernels
/// multiply by reciprocals (here, of a, of phi_{2j}, of mu) instead of dividing: a
/// division costs several multiplications' time and sits on the solves' dependency
/// chains; the generated kernels fold the same reciprocals, so the results stay equal to
/// the last bit.
pub const SIXTH: f64 = 1.0 / 6.0;
pub const THIRD: f64 = 1.0 / 3.0;

/// The known part of the quadratic sum of Eq. (37) at order j,
/// sum_{r=1}^{j+1} (dA_r dA_{j+2-r} + dB_r dB_{j+2-r}): the sum is symmetric in
/// r <-> j + 2 - r, so it is twice the pairs r < (j + 2)/2 plus, for even j, the middle
/// term r = (j + 2)/2. The generated kernels write out these same operations in this
/// order.
#[inline(always)]
pub fn quad_sum(j: usize, da: &[f64], db: &[f64]) -> f64 {
    let mut pairs = 0.0;
    // r < (j + 2)/2.
    for r in 1..(j + 3) / 2 {
        pairs += da[r] * da[j + 2 - r] + db[r] * db[j + 2 - r];
    }
    let mut quad = 2.0 * pairs;
    if j.is_multiple_of(2) {
        let r = j / 2 + 1;
        quad += da[r] * da[r] + db[r] * db[r];
    }
    quad
}

/// Physical constants of a uniform chain, as the kernel uses them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkConstants {
    /// Link length a (m).
    pub link_length: f64,
    /// Mass per unit length mu (kg/m).
    pub mass_per_length: f64,
    /// Gravity g (m/s^2) when the self-weight effect is on, else 0.
    pub gravity: f64,
}

/// The series of one subinterval (Eq. 22 for one p): inputs and outputs of a kernel, for
/// nodes with D coordinates (the plane: D = 2, x horizontal and y up).
///
/// Coordinate i of node k (zero-based, 0..=N) has position coefficients
/// `pos[i][k*(M+3) + j]`, j = 0..=M+2 (in the plane, `pos[0]` holds the seed's A_{k+1,j}
/// and `pos[1]` its B_{k+1,j}), and scaled pin-force coefficients `force[i][k*(M+1) + j]`
/// = T^2 C_{k+1,j} / R for i = 0 (D for i = 1), j = 0..=M. The last coordinate, D - 1, is
/// the vertical ([`vertical`]). What an effect alone needs is grouped in its own buffers:
/// [`PointForces`], [`DragBuffers`], [`OneSidedBuffers`], each empty when the scene does
/// not have the effect.
#[derive(Clone, Debug)]
pub struct Series<const D: usize = 2> {
    pub links: usize,
    pub terms: usize,
    /// Subinterval length T (s).
    pub step: f64,
    /// Time at the subinterval's start t_p (s): what loads given in absolute time (a
    /// current U(y, t)) are evaluated from.
    pub t0: f64,
    /// Position coefficients, one array per coordinate.
    pub pos: [Vec<f64>; D],
    /// Scaled pin-force coefficients, one array per coordinate.
    pub force: [Vec<f64>; D],
    /// Distributed loads per unit length on link k, `load[i][k*(M+1) + j]` (N/m), the
    /// vertical one positive downwards like the weight (the seed's q and p); empty when the
    /// distributed-load effect is off.
    pub load: [Vec<f64>; D],
    /// Point forces at nodes ([`crate::effects::points`]).
    pub points: PointForces<D>,
    /// Drag's branch signs and zero ([`crate::effects::drag`]).
    pub drag: DragBuffers,
    /// The one-sided constraints' active set and multipliers ([`crate::effects::seabed`],
    /// [`crate::effects::slack`]).
    pub one_sided: OneSidedBuffers,
}

/// The vertical coordinate of nodes with D coordinates: the last (y in the plane, z in
/// space); gravity acts along its negative direction.
#[inline(always)]
pub const fn vertical(d: usize) -> usize {
    d - 1
}

/// `[f(0), .., f(D - 1)]`, by a plain loop: `core::array::from_fn` and `<[T; D]>::map`
/// go through a closure call per element that the compiler does not always inline, which
/// measured 4 % of a whole run's instructions in the dense output and the projection.
#[inline(always)]
pub fn per_coordinate<T: Copy + Default, const D: usize>(mut f: impl FnMut(usize) -> T) -> [T; D] {
    let mut v = [T::default(); D];
    for (i, vi) in v.iter_mut().enumerate() {
        *vi = f(i);
    }
    v
}

/// Point forces at nodes (N, along coordinate i), `force[i][k*(M+1) + j]`; empty unless a
/// point body has a force ([`crate::effects::points`]).
#[derive(Clone, Debug)]
pub struct PointForces<const D: usize = 2> {
    pub force: [Vec<f64>; D],
}

/// What a solve with drag keeps ([`crate::effects::drag`]).
#[derive(Clone, Debug, Default)]
pub struct DragBuffers {
    /// Drag branch signs, 4 per link (normal at node l, at node l+1, tangential at node l,
    /// at node l+1): the signs a solve used (0: a relative velocity that stayed zero
    /// through order M). Empty without drag.
    pub signs: Vec<f64>,
    /// Relative velocities (m/s) at or below this count as zero when a solve chooses the
    /// drag's branches, beside each link's own round-off scale ("Starts from rest"); set by
    /// the stepper from the chain's motion.
    pub zero: f64,
}

/// The one-sided constraints' active set over the subinterval and their multipliers'
/// series ([`crate::effects::seabed`], [`crate::effects::slack`]). Empty without them.
#[derive(Clone, Debug, Default)]
pub struct OneSidedBuffers {
    /// Whether node k rests on the bed.
    pub contact: Vec<bool>,
    /// Whether link l is slack.
    pub slack: Vec<bool>,
    /// Bed reaction of each node, scaled like `force`: `reaction[k*(M+1) + j]` (zero off
    /// the bed).
    pub reaction: Vec<f64>,
    /// Mean tension T_l of each link, scaled like `force`: `tension[l*(M+1) + j]`.
    pub tension: Vec<f64>,
}

impl<const D: usize> Series<D> {
    /// Zeroed series for N links and M terms; `loads` reserves the load series.
    pub fn new(links: usize, terms: usize, loads: bool) -> Self {
        let nodes = links + 1;
        let load_len = if loads { links * (terms + 1) } else { 0 };
        Self {
            links,
            terms,
            step: 0.0,
            t0: 0.0,
            pos: core::array::from_fn(|_| vec![0.0; nodes * (terms + 3)]),
            force: core::array::from_fn(|_| vec![0.0; nodes * (terms + 1)]),
            load: core::array::from_fn(|_| vec![0.0; load_len]),
            points: PointForces {
                force: core::array::from_fn(|_| Vec::new()),
            },
            drag: DragBuffers::default(),
            one_sided: OneSidedBuffers::default(),
        }
    }
    /// Reserves the one-sided constraints' active set and multiplier series.
    pub fn with_unilateral(mut self) -> Self {
        let (n, f) = (self.links, self.terms + 1);
        self.one_sided = OneSidedBuffers {
            contact: vec![false; n + 1],
            slack: vec![false; n],
            reaction: vec![0.0; (n + 1) * f],
            tension: vec![0.0; n * f],
        };
        self
    }
    /// Reserves the drag branch signs.
    pub fn with_drag_signs(mut self) -> Self {
        self.drag.signs = vec![0.0; 4 * self.links];
        self
    }
    /// Reserves the point-force series of every node.
    pub fn with_node_forces(mut self) -> Self {
        let len = (self.links + 1) * (self.terms + 1);
        self.points.force = core::array::from_fn(|_| vec![0.0; len]);
        self
    }
    /// Number of position coefficients per node, M + 3.
    #[inline]
    pub fn position_len(&self) -> usize {
        self.terms + 3
    }
    /// Number of force coefficients per node, M + 1.
    #[inline]
    pub fn force_len(&self) -> usize {
        self.terms + 1
    }
    /// Takes the values of `other`, series of the same sizes and effects, without
    /// allocating.
    pub fn copy_from(&mut self, other: &Series<D>) {
        let pairs = (self.pos.iter_mut().zip(&other.pos))
            .chain(self.force.iter_mut().zip(&other.force))
            .chain(self.load.iter_mut().zip(&other.load))
            .chain(self.points.force.iter_mut().zip(&other.points.force));
        for (to, from) in pairs {
            to.copy_from_slice(from);
        }
        self.drag.signs.copy_from_slice(&other.drag.signs);
        let (s, o) = (&mut self.one_sided, &other.one_sided);
        s.reaction.copy_from_slice(&o.reaction);
        s.tension.copy_from_slice(&o.tension);
        s.contact.copy_from_slice(&o.contact);
        s.slack.copy_from_slice(&o.slack);
        self.step = other.step;
        self.t0 = other.t0;
        self.drag.zero = other.drag.zero;
    }
    /// Coordinate i's position coefficients of node k (zero-based).
    pub fn node_position(&self, i: usize, k: usize) -> &[f64] {
        let l = self.position_len();
        &self.pos[i][k * l..(k + 1) * l]
    }
    /// Coordinate i's scaled force coefficients of node k (zero-based).
    pub fn node_force(&self, i: usize, k: usize) -> &[f64] {
        let l = self.force_len();
        &self.force[i][k * l..(k + 1) * l]
    }
}

/// Adds to link 0's four right sides (35a, 35b, 35c, 37) the terms of node 1's known
/// second derivatives (or, in the impulse problem, velocities) `(xa, ya)`.
#[inline]
fn add_left_end(r: &mut [f64; 4], [c, s]: [f64; 2], xa: f64, ya: f64) {
    r[0] += 0.5 * xa;
    r[1] += 0.5 * ya;
    r[2] += s * SIXTH * xa - c * SIXTH * ya;
    r[3] += c * xa + s * ya;
}

/// Adds to link N's right sides the terms of node N+1's known `(xa, ya)`.
#[inline]
fn add_right_end(r: &mut [f64; 4], [c, s]: [f64; 2], xa: f64, ya: f64) {
    r[0] += 0.5 * xa;
    r[1] += 0.5 * ya;
    r[2] += s * THIRD * xa - c * THIRD * ya;
    r[3] -= c * xa + s * ya;
}

/// Analytic continuation of one coordinate of one node (Eqs. 19, 22): its value and its
/// derivative in tau at tau = 1 become orders 0 and 1 of the next subinterval (same T).
#[inline]
pub fn continue_coordinate(coeffs: &mut [f64]) {
    let (mut pos, mut vel) = (0.0, 0.0);
    for (j, cj) in coeffs.iter().enumerate() {
        pos += cj;
        vel += j as f64 * cj;
    }
    coeffs[0] = pos;
    coeffs[1] = vel;
}

/// A borrowed view of one subinterval's series, in the layout of [`Series`]: what a
/// kernel reads and writes. Generated kernels check the lengths once and then work on
/// fixed-size arrays.
#[derive(Debug)]
pub struct SeriesMut<'a, const D: usize = 2> {
    /// Subinterval length T (s).
    pub step: f64,
    /// See [`Series::t0`].
    pub t0: f64,
    /// See [`Series::pos`].
    pub pos: [&'a mut [f64]; D],
    /// See [`Series::force`].
    pub force: [&'a mut [f64]; D],
    /// Load series per link, empty when the distributed-load effect is off.
    pub load: [&'a [f64]; D],
    /// Point-force series per node, empty when no point body has a force.
    pub points: [&'a [f64]; D],
    /// See [`Series::drag`].
    pub drag: DragView<'a>,
    /// The one-sided constraints' active set and multipliers ([`Series::one_sided`]),
    /// empty without them. An impact ([`Kernel::impact`]) may release constraints here; a
    /// solve does not change them.
    pub one_sided: OneSidedView<'a>,
}

/// A borrowed [`DragBuffers`].
#[derive(Debug)]
pub struct DragView<'a> {
    pub signs: &'a mut [f64],
    pub zero: f64,
}

/// A borrowed [`OneSidedBuffers`].
#[derive(Debug)]
pub struct OneSidedView<'a> {
    pub contact: &'a mut [bool],
    pub slack: &'a mut [bool],
    pub reaction: &'a mut [f64],
    pub tension: &'a mut [f64],
}

impl OneSidedView<'static> {
    /// No one-sided constraints.
    pub fn empty() -> Self {
        OneSidedView {
            contact: &mut [],
            slack: &mut [],
            reaction: &mut [],
            tension: &mut [],
        }
    }
}

impl<const D: usize> SeriesMut<'static, D> {
    /// A view of nothing: no coefficients, loads or effect buffers. The fixed-size drivers
    /// fill in what their kernels read (`SeriesMut { pos, force, ..SeriesMut::bare() }`).
    pub fn bare() -> Self {
        SeriesMut {
            step: 0.0,
            t0: 0.0,
            pos: core::array::from_fn(|_| &mut [][..]),
            force: core::array::from_fn(|_| &mut [][..]),
            load: [&[]; D],
            points: [&[]; D],
            drag: DragView {
                signs: &mut [],
                zero: 0.0,
            },
            one_sided: OneSidedView::empty(),
        }
    }
}

impl OneSidedView<'_> {
    /// The same view for a shorter borrow.
    pub fn reborrow(&mut self) -> OneSidedView<'_> {
        OneSidedView {
            contact: self.contact,
            slack: self.slack,
            reaction: self.reaction,
            tension: self.tension,
        }
    }
}

impl<const D: usize> SeriesMut<'_, D> {
    /// Zeroes the orders above `terms` of what a solve of that many terms leaves unsolved:
    /// positions of orders `terms` + 3 to M + 2 of the nodes `moving` says move by the
    /// equations (not the prescribed ends, whose path is known to every order), every
    /// node's pin forces and every bed reaction and link tension of orders `terms` + 1 to
    /// M. The series then read as those of `terms` terms wherever they are summed.
    pub fn clear_orders_above(&mut self, terms: usize, m: usize, moving: impl Fn(usize) -> bool) {
        let (pl, fl) = (m + 3, m + 1);
        let nodes = self.force[0].len() / fl;
        for k in 0..nodes {
            if moving(k) {
                for c in self.pos.iter_mut() {
                    c[k * pl + terms + 3..(k + 1) * pl].fill(0.0);
                }
            }
            for c in self.force.iter_mut() {
                c[k * fl + terms + 1..(k + 1) * fl].fill(0.0);
            }
        }
        for c in [&mut *self.one_sided.reaction, &mut *self.one_sided.tension] {
            for chunk in c.chunks_exact_mut(fl) {
                chunk[terms + 1..].fill(0.0);
            }
        }
    }

    /// The same view for a shorter borrow (to hand to a kernel and keep this one).
    pub fn reborrow(&mut self) -> SeriesMut<'_, D> {
        SeriesMut {
            step: self.step,
            t0: self.t0,
            pos: self.pos.each_mut().map(|c| &mut **c),
            force: self.force.each_mut().map(|c| &mut **c),
            load: self.load,
            points: self.points,
            drag: DragView {
                signs: self.drag.signs,
                zero: self.drag.zero,
            },
            one_sided: self.one_sided.reborrow(),
        }
    }
}

impl<const D: usize> Series<D> {
    /// The view a kernel works on.
    pub fn view(&mut self) -> SeriesMut<'_, D> {
        SeriesMut {
            step: self.step,
            t0: self.t0,
            pos: self.pos.each_mut().map(|c| c.as_mut_slice()),
            force: self.force.each_mut().map(|c| c.as_mut_slice()),
            load: self.load.each_ref().map(|c| c.as_slice()),
            points: self.points.force.each_ref().map(|c| c.as_slice()),
            drag: DragView {
                signs: &mut self.drag.signs,
                zero: self.drag.zero,
            },
            one_sided: OneSidedView {
                contact: &mut self.one_sided.contact,
                slack: &mut self.one_sided.slack,
                reaction: &mut self.one_sided.reaction,
                tension: &mut self.one_sided.tension,
            },
        }
    }
}

/// A kernel could not solve a subinterval.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum KernelError {
    #[error(
        "the subinterval's matrix is singular (at node {node}): the chain is taut or folded straight"
    )]
    Singular { node: usize },
    #[error("the series buffers do not fit this kernel (N = {links}, M = {terms})")]
    Shape { links: usize, terms: usize },
    #[error("the current U(y, t) cannot be evaluated at a node's height (node {node})")]
    Current { node: usize },
    #[error("this kernel has no one-sided constraints and cannot compute impacts")]
    NoImpacts,
    #[error(
        "the drag on link {link} is no longer finite (order {order} of its series): a relative velocity or the current is not finite there"
    )]
    Drag { link: usize, order: usize },
}

impl From<Singular> for KernelError {
    fn from(s: Singular) -> Self {
        KernelError::Singular { node: s.node + 1 }
    }
}

/// The sizes of a subinterval's series: N links and M terms, known at run time
/// ([`Dynamic`], the generic kernel) or at compile time ([`Fixed`], generated kernels).
///
/// The stepper's per-subinterval routines (continuation, step-length rule, rescaling,
/// residual check, drift projection) are written once against this trait. With a
/// [`Fixed`] shape every loop bound is a constant, and the compiler unrolls and
/// specialises the same source for the generated kernel's size: the arithmetic, and so
/// the result, is the same to the last bit either way.
pub trait Shape: Copy + core::fmt::Debug {
    /// Number of links N.
    fn links(self) -> usize;
    /// Number of orders M.
    fn terms(self) -> usize;
    /// Nodes, N + 1.
    #[inline(always)]
    fn nodes(self) -> usize {
        self.links() + 1
    }
    /// Position coefficients per node, M + 3.
    #[inline(always)]
    fn position_len(self) -> usize {
        self.terms() + 3
    }
    /// Force coefficients per node, M + 1.
    #[inline(always)]
    fn force_len(self) -> usize {
        self.terms() + 1
    }
}

/// Sizes known at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dynamic {
    pub links: usize,
    pub terms: usize,
}

impl Shape for Dynamic {
    #[inline(always)]
    fn links(self) -> usize {
        self.links
    }
    #[inline(always)]
    fn terms(self) -> usize {
        self.terms
    }
}

/// Sizes fixed at compile time: N links, M terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Fixed<const N: usize, const M: usize>;

impl<const N: usize, const M: usize> Shape for Fixed<N, M> {
    #[inline(always)]
    fn links(self) -> usize {
        N
    }
    #[inline(always)]
    fn terms(self) -> usize {
        M
    }
}

/// Solves the orders of one subinterval. Implemented by the hand-written generic kernel
/// and by generated fixed-size kernels; the stepper drives either through this trait. For
/// nodes with D coordinates: every kernel today is the plane's, D = 2 (the default), and a
/// kernel in space will implement `Kernel<3>`.
pub trait Kernel<const D: usize = 2> {
    /// The series' sizes, as the per-subinterval routines of the stepper see them.
    type Shape: Shape;
    /// This kernel's sizes.
    fn shape(&self) -> Self::Shape;
    /// Number of links N.
    fn links(&self) -> usize;
    /// Number of orders M (orders j = 0..=M are solved).
    fn terms(&self) -> usize;
    /// Given, in `s`, orders 0 and 1 of the interior nodes' positions, every order of the
    /// end nodes' positions and (when on) the load series, fills orders 2..=M+2 of the
    /// interior positions and orders 0..=M of every pin force: the M + 1 linear systems
    /// (35a-35c, 37), one factorisation, one back-substitution per order.
    fn solve(&mut self, c: &LinkConstants, s: SeriesMut<'_, D>) -> Result<(), KernelError>;
    /// [`Kernel::solve`] of orders 0..=`terms` only (`terms` at most M): what a subinterval
    /// forced shorter than the series' reach needs ("Orders that fit the step",
    /// docs/physics.md). Fills the orders up to `terms` as `solve` does, leaves the higher
    /// ones as they were (the caller clears them, [`SeriesMut::clear_orders_above`]), and
    /// returns the number of terms it solved. The default solves all M.
    fn solve_terms(
        &mut self,
        c: &LinkConstants,
        s: SeriesMut<'_, D>,
        terms: usize,
    ) -> Result<usize, KernelError> {
        let _ = terms;
        self.solve(c, s).map(|()| self.terms())
    }
    /// What ran, for summaries: `generic`, or the generated kernel's name.
    fn engine(&self) -> &str;
    /// The largest pivot magnitude over the smallest in the last factorisation: a cheap
    /// estimate of the per-subinterval matrix's condition, infinite when the system is
    /// singular (a chain taut or folded straight). Its square estimates the condition
    /// number: `tests/tests/integration/conditioning.rs` finds the condition number of the assembled
    /// matrix between 0.37 and 6 times it, on nearly straight and random chains.
    fn pivot_ratio(&self) -> f64;

    /// The velocity jump of an impact at the subinterval's start ([`crate::effects::seabed`],
    /// [`crate::effects::slack`]): reads positions (order 0), velocities (order 1) and the
    /// active set of `s`, writes the velocities after the impact into order 1. Only kernels with one-sided constraints have
    /// impacts; the default refuses.
    fn impact(
        &mut self,
        _s: SeriesMut<'_, D>,
        _cause: Impact<D>,
        _work: JumpWork<'_, D>,
    ) -> Result<Impulses<D>, KernelError> {
        Err(KernelError::NoImpacts)
    }
}

/// Normal speed (m/s) below which an impact is gentle: plastic whatever the restitution,
/// and its impulses release no other constraint (a release by such small impulses is
/// undone at once by the forces: two taut links on either side of a slack one would
/// release each other without end).
pub const GENTLE_IMPACT: f64 = 1e-3;

/// What causes an impact ([`Kernel::impact`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Impact<const D: usize = 2> {
    /// Node k (zero-based) lands on the bed (already marked resting in the series).
    /// `gentle`: slower than [`crate::kernel::GENTLE_IMPACT`], its impulses release
    /// nothing.
    Landing { node: usize, gentle: bool },
    /// Link l (zero-based) snaps taut (already marked taut) with restitution e.
    Snap {
        link: usize,
        restitution: f64,
        gentle: bool,
    },
    /// The initial velocities made consistent with the one-sided constraints: the velocity
    /// change of least kinetic energy that keeps the resting nodes on the bed and the taut
    /// links at their length, releasing (one-sided, as in any impact) a node the start
    /// would pull into the bed or a link it would push. `left` and `right` are the
    /// prescribed ends' velocity jumps (zero when the series' velocities already hold the
    /// ends' own: a projection of given velocities; the ends' velocities with every other
    /// node at rest: the least-energy start itself, the kinetic energy of the result being
    /// what is least).
    Start { left: [f64; D], right: [f64; D] },
}

/// The rounds' work space of an impact, owned by whoever asks for the impact
/// ([`Kernel::impact`]), as faer's routines take their scratch space: the
/// kernel keeps only its matrix and its solve ([`crate::jump`]). For nodes with D coordinates; N + 1 nodes,
/// N links.
#[derive(Debug)]
pub struct JumpWork<'a, const D: usize = 2> {
    /// Node velocities before the impact (m/s).
    pub before: &'a mut [[f64; D]],
    /// Node velocity jumps of the last round's solve (m/s).
    pub jump: &'a mut [[f64; D]],
    /// The nodes and links this impact's impulses released.
    pub released_nodes: &'a mut [bool],
    pub released_links: &'a mut [bool],
}

impl<const D: usize> JumpWork<'_, D> {
    /// The same work space for a shorter borrow.
    pub fn reborrow(&mut self) -> JumpWork<'_, D> {
        JumpWork {
            before: self.before,
            jump: self.jump,
            released_nodes: self.released_nodes,
            released_links: self.released_links,
        }
    }
}

/// Storage for a [`JumpWork`] of a chain of N links (set-up only: it allocates).
#[derive(Clone, Debug, Default)]
pub struct JumpBuffers<const D: usize = 2> {
    before: Vec<[f64; D]>,
    jump: Vec<[f64; D]>,
    released_nodes: Vec<bool>,
    released_links: Vec<bool>,
}

impl<const D: usize> JumpBuffers<D> {
    pub fn new(links: usize) -> Self {
        Self {
            before: vec![[0.0; D]; links + 1],
            jump: vec![[0.0; D]; links + 1],
            released_nodes: vec![false; links + 1],
            released_links: vec![false; links],
        }
    }
    /// The work space in these buffers.
    pub fn work(&mut self) -> JumpWork<'_, D> {
        JumpWork {
            before: &mut self.before,
            jump: &mut self.jump,
            released_nodes: &mut self.released_nodes,
            released_links: &mut self.released_links,
        }
    }
}

/// What an impact did ([`Kernel::impact`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impulses<const D: usize = 2> {
    /// Impulses of the pin forces (H_1, V_1) and (H_{N+1}, V_{N+1}) at prescribed ends
    /// (N s), in the seed's sign convention.
    pub left: [f64; D],
    pub right: [f64; D],
    /// The snapping link's tension impulse, or the landing node's bed impulse (N s).
    pub impulse: f64,
    /// Kinetic energy before and after (J).
    pub energy_before: f64,
    pub energy_after: f64,
}

// By hand: `Default` for `[f64; D]` is not implemented for a generic D.
impl<const D: usize> Default for Impulses<D> {
    fn default() -> Self {
        Self {
            left: [0.0; D],
            right: [0.0; D],
            impulse: 0.0,
            energy_before: 0.0,
            energy_after: 0.0,
        }
    }
}

/// The four rows of link `l` (35a, 35b, 35c, 37 in that order) in scaled form, for the
/// configuration at the start of the subinterval: only the link's direction cosines
/// (c, s) enter. Columns: node l's unknowns (H, V and, inside the chain, X, Y), then node
/// l+1's.
pub fn link_block(l: usize, links: usize, dir: [f64; 2]) -> [[f64; MAX_COLS]; 4] {
    let [c, s] = dir;
    let mut rows = [[0.0; MAX_COLS]; 4];
    let w = node_width(l, links);
    // (35a): H_{k+1} - H_k - X_{k+1}/2 - X_k/2
    rows[0][0] = -1.0;
    rows[0][w] = 1.0;
    // (35b): V_{k+1} - V_k - Y_{k+1}/2 - Y_k/2
    rows[1][1] = -1.0;
    rows[1][w + 1] = 1.0;
    // (35c): s H_{k+1} - c V_{k+1} - s (2X_{k+1} + X_k)/6 + c (2Y_{k+1} + Y_k)/6
    rows[2][w] = s;
    rows[2][w + 1] = -c;
    if l > 0 {
        rows[0][2] = -0.5;
        rows[1][3] = -0.5;
        rows[2][2] = -s * SIXTH;
        rows[2][3] = c * SIXTH;
        // (37): c (X_{k+1} - X_k) + s (Y_{k+1} - Y_k)
        rows[3][2] = -c;
        rows[3][3] = -s;
    }
    if l + 1 < links {
        rows[0][w + 2] = -0.5;
        rows[1][w + 3] = -0.5;
        rows[2][w + 2] = -s * THIRD;
        rows[2][w + 3] = c * THIRD;
        rows[3][w + 2] = c;
        rows[3][w + 3] = s;
    }
    rows
}

/// Assembles and factorises the matrix of Eqs. (35a-35c, 37) for the link directions
/// `dirs`.
pub fn factor(lu: &mut BlockLu, dirs: &[[f64; 2]]) -> Result<(), Singular> {
    let n = lu.links();
    for (l, &d) in dirs.iter().enumerate() {
        lu.set_link(l, &link_block(l, n, d));
    }
    lu.factor()
}

/// The hand-written kernel for any N >= 2 and M chosen at run time.
#[derive(Clone, Debug)]
pub struct GenericKernel {
    links: usize,
    terms: usize,
    work: OrderBuffers,
}

/// What the orders of one subinterval keep between them, in the one layout both
/// hand-written kernels use (the seed's [`GenericKernel`] and the effects kernel,
/// `crate::effects::EffectKernel`); nothing is allocated after [`OrderBuffers::new`].
#[derive(Clone, Debug)]
pub struct OrderBuffers {
    /// The subinterval's factorised matrix, the right sides of one order (4 per link).
    pub lu: BlockLu,
    pub rhs: Vec<f64>,
    /// Unknowns of each node from the last solve: H, V and (inside) X, Y.
    pub sol: Vec<[f64; 4]>,
    /// Each link's direction cosines at the subinterval's start.
    pub dirs: Vec<[f64; 2]>,
    /// X_{kr}, Y_{kr} of every node (ends included): `ax[k*(M+1) + r]`.
    pub ax: Vec<f64>,
    pub ay: Vec<f64>,
    /// Link differences dA_{li} = A_{l+1,i} - A_{li} and dB_{li}: `da[l*(M+3) + i]`.
    pub da: Vec<f64>,
    pub db: Vec<f64>,
    /// Effective forces Fx_{lr} = H_{l+1,r} - (2X_{l+1,r} + X_{lr})/6 and Fy (35c):
    /// `fx[l*(M+1) + r]`.
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
}

impl OrderBuffers {
    /// Buffers for N links and M terms.
    pub fn new(links: usize, terms: usize) -> Self {
        let n = links;
        let f = terms + 1;
        Self {
            lu: BlockLu::new(n),
            rhs: vec![0.0; 4 * n],
            sol: vec![[0.0; 4]; n + 1],
            dirs: vec![[0.0; 2]; n],
            ax: vec![0.0; (n + 1) * f],
            ay: vec![0.0; (n + 1) * f],
            da: vec![0.0; n * (terms + 3)],
            db: vec![0.0; n * (terms + 3)],
            fx: vec![0.0; n * f],
            fy: vec![0.0; n * f],
        }
    }
}

impl GenericKernel {
    /// Buffers for N links and M terms; nothing is allocated after this.
    pub fn new(links: usize, terms: usize) -> Self {
        Self {
            links,
            terms,
            work: OrderBuffers::new(links, terms),
        }
    }

    /// Factorisation of the last solved subinterval (for diagnostics).
    pub fn factors(&self) -> &BlockLu {
        &self.work.lu
    }

    /// Direction cosines of each link from the order-0 positions, times 1/a.
    fn load_directions(&mut self, inv_a: f64, s: &SeriesMut<'_>) {
        let pl = self.terms + 3;
        for l in 0..self.links {
            let dx = s.pos[0][(l + 1) * pl] - s.pos[0][l * pl];
            let dy = s.pos[1][(l + 1) * pl] - s.pos[1][l * pl];
            self.work.dirs[l] = [dx * inv_a, dy * inv_a];
        }
    }
}

impl Kernel for GenericKernel {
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
        self.work.lu.pivot_ratio()
    }

    /// One factorisation of the subinterval's matrix (the link directions of order 0),
    /// then for each order j = 0..=M the links' right sides (35a-35c, 37), one
    /// substitution, the nodes' unknowns and the links' forces the later orders reuse.
    fn solve(&mut self, c: &LinkConstants, s: SeriesMut<'_>) -> Result<(), KernelError> {
        self.solve_terms(c, s, self.terms).map(|_| ())
    }

    fn solve_terms(
        &mut self,
        c: &LinkConstants,
        mut s: SeriesMut<'_>,
        terms: usize,
    ) -> Result<usize, KernelError> {
        let (n, m) = (self.links, terms.min(self.terms));
        self.check_shape(&s)?;
        let inv_a = 1.0 / c.link_length;
        let o = OrderConstants {
            t2: s.step * s.step,
            gravity: c.gravity,
            inv_a,
            half_inv_a: 0.5 * inv_a,
            inv_mu: 1.0 / c.mass_per_length,
            loads: !s.load[0].is_empty(),
        };
        self.load_directions(inv_a, &s);
        factor(&mut self.work.lu, &self.work.dirs)?;
        self.start_orders(&s);
        for j in 0..=m {
            let rd_scale = -phi2(j) * o.half_inv_a;
            let inv_phi = 1.0 / phi2(j);
            for l in 0..n {
                let r = self.link_right_sides(&s, &o, l, j, rd_scale);
                for (i, v) in r.into_iter().enumerate() {
                    self.work.rhs[4 * l + i] = v;
                }
            }
            self.work.lu.solve(&self.work.rhs, &mut self.work.sol);
            for node in 0..=n {
                self.node_unknowns(&mut s, node, j, inv_phi);
            }
            for l in 0..n {
                self.link_forces(&mut s, l, j);
            }
        }
        Ok(m)
    }
}

/// The constants of one subinterval's orders: T^2, g, 1/a, 1/(2a), 1/mu, and whether the
/// series carry distributed loads.
struct OrderConstants {
    t2: f64,
    gravity: f64,
    inv_a: f64,
    half_inv_a: f64,
    inv_mu: f64,
    loads: bool,
}

impl GenericKernel {
    /// Whether the series have this kernel's sizes.
    #[inline]
    fn check_shape(&self, s: &SeriesMut<'_>) -> Result<(), KernelError> {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let loads = !s.load[0].is_empty();
        if s.pos[0].len() != (n + 1) * pl
            || s.pos[1].len() != (n + 1) * pl
            || s.force[0].len() != (n + 1) * fl
            || s.force[1].len() != (n + 1) * fl
            || (loads && (s.load[0].len() != n * fl || s.load[1].len() != n * fl))
        {
            return Err(KernelError::Shape { links: n, terms: m });
        }
        Ok(())
    }

    /// What every order reads before the first is solved: the prescribed ends' second
    /// derivatives of every order, X_{kj} = phi_{2j} A_{k,j+2} (Eq. 28), and each link's
    /// differences dA_{li}, dB_{li} of the orders known so far (0 and 1; order i + 2 once
    /// order i is solved, [`Self::link_forces`]), each computed once.
    #[inline]
    fn start_orders(&mut self, s: &SeriesMut<'_>) {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        for &k in &[0, n] {
            for j in 0..=m {
                self.work.ax[k * fl + j] = phi2(j) * s.pos[0][k * pl + j + 2];
                self.work.ay[k * fl + j] = phi2(j) * s.pos[1][k * pl + j + 2];
            }
        }
        for l in 0..n {
            for i in 0..2 {
                self.work.da[l * pl + i] = s.pos[0][(l + 1) * pl + i] - s.pos[0][l * pl + i];
                self.work.db[l * pl + i] = s.pos[1][(l + 1) * pl + i] - s.pos[1][l * pl + i];
            }
        }
    }

    /// The four right sides of link l at order j, (35a), (35b), (35c) and (37): the
    /// weight and its moment, the known parts of the Cauchy products (34a-34d, r < j), the
    /// distributed loads and their moment M_{lj} (34e-34f), the known part of the
    /// quadratic sum of (37) (`rd_scale` = -phi_{2j}/(2a)), and the prescribed ends'
    /// known accelerations moved to the right side.
    #[inline(always)]
    fn link_right_sides(
        &self,
        s: &SeriesMut<'_>,
        c: &OrderConstants,
        l: usize,
        j: usize,
        rd_scale: f64,
    ) -> [f64; 4] {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let (t2, inv_a, half_inv_a, inv_mu) = (c.t2, c.inv_a, c.half_inv_a, c.inv_mu);
        let (k0, k1) = (l, l + 1);
        let [cl, sl] = self.work.dirs[l];
        let da = &self.work.da[l * pl..(l + 1) * pl];
        let db = &self.work.db[l * pl..(l + 1) * pl];
        let mut ra = 0.0;
        let mut rb = if j == 0 { t2 * c.gravity } else { 0.0 };
        // Weight moment (P/2) dA_{kj}, scaled by 1/(R a): g dA / (2a).
        let mut rc = -t2 * c.gravity * da[j] * half_inv_a;
        // Known parts of the Cauchy products (34a-34d): r < j.
        let mut cauchy = 0.0;
        for r in 0..j {
            cauchy += self.work.fx[l * fl + r] * db[j - r] - self.work.fy[l * fl + r] * da[j - r];
        }
        rc -= cauchy * inv_a;
        if c.loads {
            let q = &s.load[0][l * fl..(l + 1) * fl];
            let p = &s.load[1][l * fl..(l + 1) * fl];
            ra -= t2 * q[j] * inv_mu;
            rb += t2 * p[j] * inv_mu;
            let mut moment = 0.0;
            for r in 0..=j {
                moment += q[r] * db[j - r] + p[r] * da[j - r];
            }
            rc -= t2 * moment * (half_inv_a * inv_mu);
        }
        // (37): the known part of alpha_{j+2} + beta_{j+2}.
        let rd = quad_sum(j, da, db) * rd_scale;
        // Known accelerations of the end nodes move to the right side.
        let mut r = [ra, rb, rc, rd];
        if k0 == 0 {
            add_left_end(&mut r, [cl, sl], self.work.ax[j], self.work.ay[j]);
        }
        if k1 == n {
            add_right_end(
                &mut r,
                [cl, sl],
                self.work.ax[n * fl + j],
                self.work.ay[n * fl + j],
            );
        }
        r
    }

    /// Node k's unknowns of order j from the solution (36): its pin force H_{kj}, V_{kj}
    /// and, at an interior node, its accelerations X_{kj}, Y_{kj} and the position
    /// coefficients A_{k,j+2} = X_{kj} / phi_{2j}, B_{k,j+2} (Eq. 28).
    #[inline(always)]
    fn node_unknowns(&mut self, s: &mut SeriesMut<'_>, k: usize, j: usize, inv_phi: f64) {
        let (n, m) = (self.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let u = self.work.sol[k];
        s.force[0][k * fl + j] = u[0];
        s.force[1][k * fl + j] = u[1];
        if k > 0 && k < n {
            let (xa, ya) = (u[2], u[3]);
            self.work.ax[k * fl + j] = xa;
            self.work.ay[k * fl + j] = ya;
            s.pos[0][k * pl + j + 2] = xa * inv_phi;
            s.pos[1][k * pl + j + 2] = ya * inv_phi;
        }
    }

    /// What later orders reuse of link l at order j: the effective forces at its far node
    /// (the known parts of the Cauchy products 34a-34d),
    /// Fx_{lj} = H_{l+1,j} - (2X_{l+1,j} + X_{lj})/6 and Fy_{lj} likewise, and its
    /// differences dA, dB of order j + 2.
    #[inline(always)]
    fn link_forces(&mut self, s: &mut SeriesMut<'_>, l: usize, j: usize) {
        let m = self.terms;
        let (pl, fl) = (m + 3, m + 1);
        let (k0, k1) = (l, l + 1);
        self.work.fx[l * fl + j] = s.force[0][k1 * fl + j]
            - (2.0 * self.work.ax[k1 * fl + j] + self.work.ax[k0 * fl + j]) * SIXTH;
        self.work.fy[l * fl + j] = s.force[1][k1 * fl + j]
            - (2.0 * self.work.ay[k1 * fl + j] + self.work.ay[k0 * fl + j]) * SIXTH;
        let i = j + 2;
        self.work.da[l * pl + i] = s.pos[0][k1 * pl + i] - s.pos[0][k0 * pl + i];
        self.work.db[l * pl + i] = s.pos[1][k1 * pl + i] - s.pos[1][k0 * pl + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::block::tests::lcg;

    /// Column of node k's first unknown in the plane's node-by-node ordering.
    fn offset(k: usize, n: usize) -> usize {
        crate::block::tests::offset::<2>(k, n)
    }

    /// The block elimination solves the staircase system of random link directions: the
    /// residual against the dense matrix built from the same link blocks is at round-off
    /// (1e-13 of the right side's size times the order; partial pivoting is backward
    /// stable and these systems are well conditioned, so more would be a bug).
    #[test]
    fn block_solve_has_round_off_residual() {
        let mut seed = 11u64;
        for &n in &[2usize, 3, 5, 17, 60] {
            let dirs: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    let t = 3.0 * lcg(&mut seed);
                    [t.cos(), t.sin()]
                })
                .collect();
            let mut lu = BlockLu::new(n);
            factor(&mut lu, &dirs).unwrap();
            let size = 4 * n;
            let mut dense = vec![vec![0.0; size]; size];
            for l in 0..n {
                let block = link_block(l, n, dirs[l]);
                let (w0, w1) = (node_width(l, n), node_width(l + 1, n));
                for r in 0..4 {
                    for c in 0..w0 + w1 {
                        let col = if c < w0 {
                            offset(l, n) + c
                        } else {
                            offset(l + 1, n) + c - w0
                        };
                        dense[4 * l + r][col] = block[r][c];
                    }
                }
            }
            let rhs: Vec<f64> = (0..size).map(|_| lcg(&mut seed)).collect();
            let mut x = vec![[0.0; 4]; n + 1];
            lu.solve(&rhs, &mut x);
            let flat: Vec<f64> = (0..=n)
                .flat_map(|k| x[k][..node_width(k, n)].to_vec())
                .collect();
            for i in 0..size {
                let r: f64 = (0..size).map(|j| dense[i][j] * flat[j]).sum::<f64>() - rhs[i];
                assert!(
                    r.abs() < 1e-13 * size as f64,
                    "N = {n}, row {i}: residual {r}"
                );
            }
        }
    }

    /// All links along one line (a chain folded straight): the system is singular.
    #[test]
    fn straight_chain_is_singular() {
        let mut lu = BlockLu::new(3);
        assert!(factor(&mut lu, &[[1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]]).is_err());
    }
}
