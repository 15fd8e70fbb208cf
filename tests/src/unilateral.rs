//! Independent reference integrator for UNILATERAL effects on a plane chain of N rigid pinned links:
//! contact with a flat, frictionless seabed y = b and (optionally) slack links. Same formulation as
//! [`crate::general`] (node coordinates, dense KKT with nalgebra, classical RK4 at a fixed step with
//! projection after each step); it does not depend on `chain_core`.
//!
//! # Model
//!
//! * Nodes r_0..r_N; link l (l = 0..N-1) joins nodes l and l+1, length a_l, mass R_l, consistent
//!   mass (kinetic energy R_l/6 (|v_l|^2 + v_l.v_{l+1} + |v_{l+1}|^2)), half of its weight to each
//!   node; point masses `node_masses[k]`; gravity towards -y. Ends [`End::Prescribed`] or
//!   [`End::Free`] (reused from [`crate::general`]).
//! * Active set: `contact[k]` (node k on the bed: constraint y_k = b, reaction R_k >= 0 upwards) and
//!   `slack[l]` (link l slack: no length constraint, |d_l| <= a_l; its mass matrix and weight are
//!   unchanged). Prescribed ends are never in contact.
//! * Dynamics of a fixed active set (index-1 DAE, dense KKT):
//!   `M a + C^T lambda = f`, `C a = rhs`, rows of C: taut links (phi_l = (|d_l|^2 - a_l^2)/2,
//!   Jacobian -d_l at node l, +d_l at node l+1, rhs -|v_{l+1} - v_l|^2), contact nodes (e_y at node
//!   k, rhs 0), prescribed ends (two rows each, rhs the end's acceleration). The constraint force on
//!   the nodes is -C^T lambda.
//! * Events (event functions, valid while >= 0): landing y_k - b (off-bed movable nodes); lift-off
//!   R_k (contact nodes); slack T_l (taut links, only with slack on); snap a_l^2 - |d_l|^2 (slack
//!   links). A crossing inside a step is located by bisection on the step length (each trial is
//!   ONE RK4 step of that length from the step start, then projected) to [`TIME_TOL`] = 1e-13 s; the
//!   state is taken on the far side of the crossing, and all events at that instant are resolved
//!   one at a time (impacts first, the earliest estimated crossing first, then releases, the most
//!   negative force first), re-checking after each, until the state is consistent. The same
//!   resolution runs at t0 (negative reactions/tensions released).
//! * Impacts (landing, snap): v+ minimises (v+ - v-)^T M (v+ - v-) subject to all active rows'
//!   velocity forms (taut links d.(v_{l+1} - v_l) = 0, contact vy_k = 0, prescribed ends v_e = the
//!   prescribed velocity) including the new one; for a snap the new row is
//!   d.(v+_{l+1} - v+_l) = -e d.(v-_{l+1} - v-_l) (e = restitution). With e = 0 the snapped link is
//!   taut afterwards; with e > 0 it stays slack (positions are projected onto |d_l| = a_l first in
//!   both cases). ADDITION to the brief's model (the main solver has it too, on the speed's
//!   magnitude): a snap whose stretching speed d.(v-_{l+1} - v-_l)/a_l is below
//!   `snap_plastic_speed` (default 1e-3 m/s) is plastic whatever e; without it e > 0 chatters without end (Zeno) once a slack link is pulled persistently, e.g.
//!   two adjacent slack links at full length next to the fairlead snapping alternately every 1e-8 s.
//!   With bilateral impacts, simultaneous plastic impacts applied one after the other give the
//!   same v+ as one simultaneous impact (orthogonal projections in the M-metric onto nested
//!   affine subspaces); with unilateral ones only while nothing is released.
//!   At an event instant an impact applies to a node below the bed (a link overstretched) that is
//!   approaching (vy < 0; d.dv > 0), or that crossed in the step just taken.
//! * Unilateral impulses (`unilateral_impacts`, default true; the main solver's law): the impulse
//!   problem above is solved with every active row as an equality; then among the impulses of the
//!   OTHER one-sided rows (the tension impulses Lambda_l a_l of the taut links other than the
//!   snapping one, the bed impulses of the resting nodes other than the landing one) the most
//!   negative is found; if it is below -max(1e-9 x the largest |impulse| of that solve (taut
//!   links including the snapping one, resting nodes including the landing one), 1e-12 x the
//!   largest |component| of v- x the chain's mass) that row is released
//!   (the link goes slack, the node leaves the bed) and the impulse problem is solved again from
//!   the same v-; repeated until none is negative. Then, among the candidates (rows released in
//!   this impact; with slack links, slack links at their full length, |d_l|^2 >= a_l^2 (1 - 1e-9);
//!   nodes at the bed, y_k <= b + 1e-9 a_0, not resting), the one that v+ violates most (a link
//!   stretching, d.(v+_{l+1} - v+_l)/a_l > tol, a node moving into the bed, -vy+_k > tol;
//!   tol = 1e-9 x the largest |component| of v-) is engaged (taut, resting) and the loop goes on,
//!   until no impulse is negative and no candidate is violated (the main solver's law,
//!   `chain_core::effects::kernel`'s `impact_jump`). What the impact released and closed besides
//!   its own row is logged at its instant after it (`follow_up` events: Liftoff, Landing, Snap,
//!   Slack in that order, each by index, with no impulse or loss of their own: the impact's
//!   event carries all the impulses). A row engaged this way holds only to 1e-9, so the
//!   positions are then projected onto the final active set and the impulse problem solved
//!   there once more (the potential energy this changes is booked as `projection_energy`).
//!   Without slack links (`slack: None`) the links are rigid and bilateral: only bed rows are
//!   released then. With `unilateral_impacts = false` every active row keeps its impulse
//!   whatever its sign and nothing is engaged (bilateral impacts: a taut link may push, a
//!   resting node may be pulled down). The impact's own row is never released, so its impulse
//!   may come out negative once another row is engaged. This law can chatter: two taut links
//!   with a slack one between them snap alternately, each plastic snap releasing the other
//!   through the slack link's consistent mass, at a floor of speeds set by the event
//!   thresholds (~1e-6 m/s) without an accumulation point (self-test
//!   `chatter_of_the_unilateral_law`); `max_events` stops such a run.
//! * Note: a slack link keeps its consistent mass, so it still couples its nodes inertially: a
//!   slack link at a prescribed end transmits an inertial force (and impulses) to the support, and
//!   the nodes below a slack link do not fall freely.
//!
//! # Sign conventions
//!
//! * Tension T_l = lambda_l a_l: the constraint force on node l is +T_l d_l/a_l and on node l+1 is
//!   -T_l d_l/a_l; T_l > 0 in a hanging chain. (With `general.rs`'s convention M a + G^T lambda = f
//!   the constraint force is -G^T lambda, so T_l = +lambda_l a_l.) Slack links report T_l = 0.
//! * Reaction R_k = -lambda_k of the contact row: the bed pushes node k up with R_k (0 off the bed).
//! * Support forces as in `general.rs`: with mu the multipliers of an end's two rows, the support
//!   pushes the end node with -mu; `left_support` = (H_1, V_1) = mu (the support pushes the chain
//!   with -(H_1, V_1)), `right_support` = (H_{N+1}, V_{N+1}) = -mu (the support pushes the chain
//!   with +(H_{N+1}, V_{N+1})). Both include the end node's point mass.
//! * Impulses: landing: bed impulse on the node (N s, up positive); snap: tension impulse of the link
//!   (N s, positive when it pulls the nodes together), i.e. Lambda_l a_l.
//! * Energy: kinetic + gravitational potential (datum y = 0).
//!   Per impact, `dissipated` = 1/2 (v+ - v-)^T M (v+ - v-) and `ke_before - ke_after`; exactly
//!   `ke_before - ke_after = dissipated - support_impulse_work - restitution_work`, with
//!   `support_impulse_work` the impulsive supports' work (impulse on the chain . end velocity) and
//!   `restitution_work` the snapping row's (its impulse against the target -e d.(v-_{l+1} - v-_l));
//!   with only the snapping row changing its rate this is `(1 - e)/(1 + e) dissipated -
//!   support_impulse_work`, but not once the impact engages or releases other rows.
//!   Energy balance: E(t) - E(t0) = support_work(t) - impact_losses(t) + projection_energy(t),
//!   where `support_work` is the continuous supports' work (integrated by the same RK4 stages as
//!   the state), `impact_losses` the sum of ke_before - ke_after and `projection_energy` that of
//!   the potential energy changed by projecting onto rows an impact engaged (module doc above).
//!
//! # API
//!
//! ```text
//! pub struct ContactChain { lengths, masses, node_masses, gravity, left: End, right: End,
//!                           bed: Option<f64>, slack: Option<f64 /* restitution e */>,
//!                           snap_plastic_speed: f64, unilateral_impacts: bool,
//!                           max_events: usize }
//! ContactChain::new(lengths: Vec<f64>, masses: Vec<f64>, gravity: f64, left: End, right: End) -> Self
//! ContactChain::integrate(&self, t0: f64, nodes: &[[f64; 2]], velocities: &[[f64; 2]],
//!     contact: Vec<bool> /* N+1 */, slack: Vec<bool> /* N */, step: f64, sample_times: &[f64])
//!     -> (Vec<ContactSample>, Vec<ContactEvent>)
//! ContactChain::energy(&self, nodes, velocities) -> f64;  kinetic_energy(&self, velocities) -> f64
//! ContactChain::potential_energy(&self, nodes) -> f64
//! ```
//!
//! Steps lie on the grid t0 + i h (the step after an event ends at the next grid point) and are
//! shortened to land exactly on each sample time (no interpolation). The initial state is made
//! consistent first (ends set, positions and velocities projected onto the given active set).

use crate::general::End;
use crate::reference::EndKinematics;
use nalgebra::{DMatrix, DVector};

/// Bisection stops when the bracket of an event time is shorter than this (s).
pub const TIME_TOL: f64 = 1e-13;
/// Event thresholds: an event function triggers when it falls below -EPS * scale (scale: the chain
/// length for y - b, the total weight for R and T, a_l^2 for a_l^2 - |d_l|^2).
const EPS_GAP: f64 = 1e-13;
const EPS_FORCE: f64 = 1e-12;
const EPS_STRETCH: f64 = 1e-13;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// A node reaches the bed (plastic impact).
    Landing,
    /// A contact node's reaction reaches zero (released, no jump).
    Liftoff,
    /// A taut link's tension reaches zero (released, no jump).
    Slack,
    /// A slack link reaches its length (impact with restitution e).
    Snap,
}

#[derive(Clone, Debug)]
pub struct ContactEvent {
    pub t: f64,
    pub kind: EventKind,
    /// Node index (landing, lift-off) or link index (slack, snap).
    pub index: usize,
    /// Landing: the bed's impulse on the node (N s, up positive). Snap: tension impulse of the link
    /// (N s, positive pulling). 0 for the releases.
    pub impulse: f64,
    pub ke_before: f64,
    pub ke_after: f64,
    /// 1/2 (v+ - v-)^T M (v+ - v-).
    pub dissipated: f64,
    /// Work of the supports' impulses on the chain (impulse . prescribed end velocity).
    pub support_impulse_work: f64,
    /// Restitution coefficient applied (snaps: `slack`'s e, or 0 below `snap_plastic_speed`;
    /// 0 for landings and releases).
    pub restitution: f64,
    /// Bed impulses of all contact nodes in this impact (N + 1 entries, up positive; 0 off the bed
    /// and for releases).
    pub bed_impulses: Vec<f64>,
    /// Tension impulses of all taut (and the snapping) links (N entries; 0 for releases).
    pub tension_impulses: Vec<f64>,
    /// Work of the snapping row's impulse against its restitution target, -Lambda_s b_s with
    /// b_s = -e d.(v-_{l+1} - v-_l) (0 for plastic impacts): exactly
    /// `ke_before - ke_after = dissipated - support_impulse_work - restitution_work`.
    pub restitution_work: f64,
    /// Change of potential energy by the positions projected onto rows the impact engaged (J).
    pub projection_energy: f64,
    /// A row released or closed by the impact logged just before (same t; no impulse or loss of
    /// its own).
    pub follow_up: bool,
}

#[derive(Clone, Debug)]
pub struct ContactSample {
    pub t: f64,
    pub nodes: Vec<[f64; 2]>,
    pub velocities: Vec<[f64; 2]>,
    pub accelerations: Vec<[f64; 2]>,
    /// T_l (N entries; 0 for slack links).
    pub tensions: Vec<f64>,
    /// R_k (N + 1 entries; 0 off the bed).
    pub reactions: Vec<f64>,
    /// (H_1, V_1) = mu of the left end's rows; None for a free end.
    pub left_support: Option<[f64; 2]>,
    /// (H_{N+1}, V_{N+1}) = -mu of the right end's rows; None for a free end.
    pub right_support: Option<[f64; 2]>,
    pub contact: Vec<bool>,
    pub slack: Vec<bool>,
    /// Kinetic + potential energy.
    pub energy: f64,
    pub kinetic: f64,
    /// Work of the (continuous) support forces since t0, integrated with the state's RK4 stages.
    pub support_work: f64,
    /// Sum over the impacts so far of ke_before - ke_after.
    pub impact_losses: f64,
    /// Sum over the impacts so far of `dissipated`.
    pub dissipated: f64,
    /// Sum over the impacts so far of `support_impulse_work`.
    pub support_impulse_work: f64,
    /// Sum over the impacts so far of `projection_energy`.
    pub projection_energy: f64,
    /// Number of events logged up to this sample.
    pub events: usize,
}

/// Chain with a flat seabed and/or slack links.
pub struct ContactChain {
    /// a_l (m), N entries.
    pub lengths: Vec<f64>,
    /// R_l (kg per link), N entries.
    pub masses: Vec<f64>,
    /// Point mass at each node (kg), N + 1 entries.
    pub node_masses: Vec<f64>,
    pub gravity: f64,
    pub left: End,
    pub right: End,
    /// Height b of the flat seabed; None: no bed.
    pub bed: Option<f64>,
    /// Some(e): links may go slack, snaps with restitution e in [0, 1]; None: all links rigid.
    pub slack: Option<f64>,
    /// A snap whose stretching speed d.(v_{l+1} - v_l)/a_l (m/s) before the impact is below this
    /// is plastic whatever e (the link becomes taut). Without it, e > 0 gives Zeno chattering when
    /// a slack link is pulled persistently (and a wedge chatter between two adjacent slack links at
    /// full length). Default ([`ContactChain::new`]): [`SNAP_PLASTIC_SPEED`].
    pub snap_plastic_speed: f64,
    /// true (default): impacts release the taut links whose tension impulse and the resting
    /// nodes whose bed impulse come out negative, and are solved again (module doc); false:
    /// bilateral impacts, every active row keeps its impulse.
    pub unilateral_impacts: bool,
    /// `integrate` panics ("chattering?") when more events than this are logged (default
    /// 100 000).
    pub max_events: usize,
    /// Vertical upward force per link in total (N), half to each node (submerged links'
    /// buoyancy), N entries (default zeros). Counted in [`ContactChain::potential_energy`].
    pub uplift: Vec<f64>,
    /// Morison drag, computed by [`crate::general::GeneralChain::drag_forces`] of this chain
    /// (its lengths and `drag` are what is used): the same quadrature along each link, split
    /// at the relative velocities' sign changes. None: no drag. The drag's work is not in the
    /// energy bookkeeping of this integrator.
    pub drag: Option<crate::general::GeneralChain>,
}

/// Default of [`ContactChain::snap_plastic_speed`] (m/s).
pub const SNAP_PLASTIC_SPEED: f64 = 1e-3;
/// An impact releases a one-sided row whose impulse is below -RELEASE_IMPULSE x the largest
/// |impulse| of the solve (the main solver's threshold).
pub const RELEASE_IMPULSE: f64 = 1e-9;

#[derive(Clone, Debug)]
struct Active {
    contact: Vec<bool>,
    slack: Vec<bool>,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Row {
    Link(usize),
    Bed(usize),
    End(usize, usize),
}

struct Eval {
    acc: Vec<[f64; 2]>,
    tensions: Vec<f64>,
    reactions: Vec<f64>,
    left_support: Option<[f64; 2]>,
    right_support: Option<[f64; 2]>,
    support_power: f64,
}

#[derive(Clone, Copy, Default)]
struct Totals {
    support_work: f64,
    losses: f64,
    dissipated: f64,
    impulse_work: f64,
    projection: f64,
}

type Nodes = Vec<[f64; 2]>;

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn flat(z: &[[f64; 2]]) -> DVector<f64> {
    DVector::from_iterator(2 * z.len(), z.iter().flat_map(|p| [p[0], p[1]]))
}
fn unflat(x: &DVector<f64>, nodes: usize) -> Nodes {
    (0..nodes).map(|k| [x[2 * k], x[2 * k + 1]]).collect()
}

fn eps(kind: EventKind) -> f64 {
    match kind {
        EventKind::Landing => EPS_GAP,
        EventKind::Liftoff | EventKind::Slack => EPS_FORCE,
        EventKind::Snap => EPS_STRETCH,
    }
}

impl ContactChain {
    /// Chain without point masses, bed or slack.
    pub fn new(lengths: Vec<f64>, masses: Vec<f64>, gravity: f64, left: End, right: End) -> Self {
        let n = lengths.len();
        assert!(n >= 1 && masses.len() == n);
        ContactChain {
            lengths,
            masses,
            node_masses: vec![0.0; n + 1],
            gravity,
            left,
            right,
            bed: None,
            slack: None,
            snap_plastic_speed: SNAP_PLASTIC_SPEED,
            unilateral_impacts: true,
            max_events: 100_000,
            uplift: vec![0.0; n],
            drag: None,
        }
    }

    pub fn links(&self) -> usize {
        self.lengths.len()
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

    fn end_at(&self, node: usize, t: f64) -> EndKinematics {
        let e = if node == 0 { &self.left } else { &self.right };
        match e {
            End::Prescribed(f) => f(t),
            End::Free => unreachable!("free end has no kinematics"),
        }
    }

    fn movable(&self, k: usize) -> bool {
        let left_end = k == 0 && !self.left.is_free();
        let right_end = k == self.links() && !self.right.is_free();
        !left_end && !right_end
    }

    fn length_scale(&self) -> f64 {
        self.lengths.iter().sum()
    }

    fn weight_scale(&self) -> f64 {
        let w: f64 = self.masses.iter().sum::<f64>() + self.node_masses.iter().sum::<f64>();
        (w * self.gravity).max(1e-300)
    }

    fn mass_matrix(&self) -> DMatrix<f64> {
        let n = self.links();
        let nz = 2 * (n + 1);
        let mut m = DMatrix::<f64>::zeros(nz, nz);
        for l in 0..n {
            let c = self.masses[l] / 6.0;
            for (i, j, b) in [
                (l, l, 2.0),
                (l, l + 1, 1.0),
                (l + 1, l, 1.0),
                (l + 1, l + 1, 2.0),
            ] {
                for p in 0..2 {
                    m[(2 * i + p, 2 * j + p)] += b * c;
                }
            }
        }
        for k in 0..=n {
            m[(2 * k, 2 * k)] += self.node_masses[k];
            m[(2 * k + 1, 2 * k + 1)] += self.node_masses[k];
        }
        m
    }

    fn forces(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let n = self.links();
        let g = self.gravity;
        let mut f = match &self.drag {
            Some(d) => d.drag_forces(t, z, v),
            None => vec![[0.0; 2]; n + 1],
        };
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

    /// Active rows: taut links (and `extra`, a slack link treated as a length row), contact nodes,
    /// prescribed ends.
    fn rows(&self, act: &Active, extra: Option<usize>) -> Vec<Row> {
        let n = self.links();
        let mut r = Vec::new();
        for l in 0..n {
            if !act.slack[l] || extra == Some(l) {
                r.push(Row::Link(l));
            }
        }
        for k in 0..=n {
            if act.contact[k] {
                r.push(Row::Bed(k));
            }
        }
        for node in self.prescribed_nodes() {
            r.push(Row::End(node, 0));
            r.push(Row::End(node, 1));
        }
        r
    }

    fn kkt(&self, z: &[[f64; 2]], rows: &[Row]) -> DMatrix<f64> {
        let nz = z.len() * 2;
        let m = rows.len();
        let mut k = DMatrix::<f64>::zeros(nz + m, nz + m);
        k.view_mut((0, 0), (nz, nz)).copy_from(&self.mass_matrix());
        for (i, row) in rows.iter().enumerate() {
            let mut put = |col: usize, val: f64| {
                k[(nz + i, col)] = val;
                k[(col, nz + i)] = val;
            };
            match *row {
                Row::Link(l) => {
                    let d = sub(z[l + 1], z[l]);
                    for p in 0..2 {
                        put(2 * l + p, -d[p]);
                        put(2 * (l + 1) + p, d[p]);
                    }
                }
                Row::Bed(node) => put(2 * node + 1, 1.0),
                Row::End(node, p) => put(2 * node + p, 1.0),
            }
        }
        k
    }

    fn solve(k: DMatrix<f64>, rhs: DVector<f64>) -> DVector<f64> {
        k.lu()
            .solve(&rhs)
            .expect("singular KKT matrix (dependent constraints?)")
    }

    fn set_ends(&self, t: f64, z: &mut [[f64; 2]], v: &mut [[f64; 2]]) {
        for node in self.prescribed_nodes() {
            let e = self.end_at(node, t);
            z[node] = e.pos;
            v[node] = e.vel;
        }
    }

    /// Accelerations and forces at (t, z, v) for the active set; z and v hold the ends' values.
    fn evaluate(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]], act: &Active) -> Eval {
        let n = self.links();
        let nz = 2 * (n + 1);
        let rows = self.rows(act, None);
        let f = self.forces(t, z, v);
        let mut rhs = DVector::<f64>::zeros(nz + rows.len());
        for k in 0..=n {
            rhs[2 * k] = f[k][0];
            rhs[2 * k + 1] = f[k][1];
        }
        for (i, row) in rows.iter().enumerate() {
            rhs[nz + i] = match *row {
                Row::Link(l) => {
                    let dv = sub(v[l + 1], v[l]);
                    -dot(dv, dv)
                }
                Row::Bed(_) => 0.0,
                Row::End(node, p) => self.end_at(node, t).acc[p],
            };
        }
        let sol = Self::solve(self.kkt(z, &rows), rhs);
        let mut tensions = vec![0.0; n];
        let mut reactions = vec![0.0; n + 1];
        let mut mu = [[0.0; 2]; 2];
        for (i, row) in rows.iter().enumerate() {
            let m = sol[nz + i];
            match *row {
                Row::Link(l) => tensions[l] = m * self.lengths[l],
                Row::Bed(k) => reactions[k] = -m,
                Row::End(node, p) => mu[usize::from(node != 0)][p] = m,
            }
        }
        let mut support_power = 0.0;
        let (mut left_support, mut right_support) = (None, None);
        for node in self.prescribed_nodes() {
            let j = usize::from(node != 0);
            support_power -= dot(mu[j], v[node]);
            if node == 0 {
                left_support = Some(mu[0]);
            } else {
                right_support = Some([-mu[1][0], -mu[1][1]]);
            }
        }
        Eval {
            acc: unflat(&sol, n + 1),
            tensions,
            reactions,
            left_support,
            right_support,
            support_power,
        }
    }

    /// Gauss-Newton projection (mass metric) of the positions onto the active rows (and `extra`);
    /// the ends must already hold their prescribed positions.
    fn project_positions(&self, z: &mut [[f64; 2]], act: &Active, extra: Option<usize>) {
        let n = self.links();
        let nz = 2 * (n + 1);
        let rows = self.rows(act, extra);
        let lscale = self.length_scale();
        for _ in 0..30 {
            let mut rhs = DVector::<f64>::zeros(nz + rows.len());
            let mut converged = true;
            for (i, row) in rows.iter().enumerate() {
                let (res, scale) = match *row {
                    Row::Link(l) => {
                        let d = sub(z[l + 1], z[l]);
                        let a2 = self.lengths[l] * self.lengths[l];
                        (0.5 * (dot(d, d) - a2), a2)
                    }
                    Row::Bed(k) => (z[k][1] - self.bed.expect("contact without a bed"), lscale),
                    Row::End(..) => (0.0, 1.0),
                };
                if res.abs() > 1e-15 * scale {
                    converged = false;
                }
                rhs[nz + i] = -res;
            }
            if converged {
                return;
            }
            let sol = Self::solve(self.kkt(z, &rows), rhs);
            for k in 0..=n {
                z[k][0] += sol[2 * k];
                z[k][1] += sol[2 * k + 1];
            }
        }
    }

    /// v+ minimising |v+ - w|_M subject to the active rows' velocity forms (ends: their prescribed
    /// velocity at t; links, contacts: 0; `snap` = (link, right side) adds that link's row).
    /// Returns v+ and the multipliers with their rows.
    fn project_velocities(
        &self,
        t: f64,
        z: &[[f64; 2]],
        w: &[[f64; 2]],
        act: &Active,
        snap: Option<(usize, f64)>,
    ) -> (Nodes, Vec<(Row, f64)>) {
        let n = self.links();
        let nz = 2 * (n + 1);
        let rows = self.rows(act, snap.map(|s| s.0));
        let mut rhs = DVector::<f64>::zeros(nz + rows.len());
        rhs.rows_mut(0, nz)
            .copy_from(&(self.mass_matrix() * flat(w)));
        for (i, row) in rows.iter().enumerate() {
            rhs[nz + i] = match *row {
                Row::Link(l) => match snap {
                    Some((s, r)) if s == l => r,
                    _ => 0.0,
                },
                Row::Bed(_) => 0.0,
                Row::End(node, p) => self.end_at(node, t).vel[p],
            };
        }
        let sol = Self::solve(self.kkt(z, &rows), rhs);
        let mult = rows
            .iter()
            .enumerate()
            .map(|(i, r)| (*r, sol[nz + i]))
            .collect();
        (unflat(&sol, n + 1), mult)
    }

    /// Ends set, positions and velocities projected onto the active set.
    fn consistent(&self, t: f64, z: &mut [[f64; 2]], v: &mut Nodes, act: &Active) {
        self.set_ends(t, z, v);
        self.project_positions(z, act, None);
        *v = self.project_velocities(t, z, v, act, None).0;
    }

    fn stage(&self, t: f64, z: &[[f64; 2]], v: &[[f64; 2]], act: &Active) -> (Nodes, f64) {
        let mut z = z.to_vec();
        let mut v = v.to_vec();
        self.set_ends(t, &mut z, &mut v);
        let e = self.evaluate(t, &z, &v, act);
        (e.acc, e.support_power)
    }

    /// One RK4 step of length h from (t, z, v), then projected; returns the new state and the
    /// support work over the step.
    fn step(
        &self,
        t: f64,
        h: f64,
        z: &[[f64; 2]],
        v: &[[f64; 2]],
        act: &Active,
    ) -> (Nodes, Nodes, f64) {
        let axpy = |base: &[[f64; 2]], k: &[[f64; 2]], s: f64| -> Nodes {
            base.iter()
                .zip(k)
                .map(|(b, k)| [b[0] + s * k[0], b[1] + s * k[1]])
                .collect()
        };
        let (k1v, p1) = self.stage(t, z, v, act);
        let x2 = axpy(z, v, 0.5 * h);
        let v2 = axpy(v, &k1v, 0.5 * h);
        let (k2v, p2) = self.stage(t + 0.5 * h, &x2, &v2, act);
        let x3 = axpy(z, &v2, 0.5 * h);
        let v3 = axpy(v, &k2v, 0.5 * h);
        let (k3v, p3) = self.stage(t + 0.5 * h, &x3, &v3, act);
        let x4 = axpy(z, &v3, h);
        let v4 = axpy(v, &k3v, h);
        let (k4v, p4) = self.stage(t + h, &x4, &v4, act);
        let mut zn = z.to_vec();
        let mut vn = v.to_vec();
        for k in 0..z.len() {
            for p in 0..2 {
                zn[k][p] += h / 6.0 * (v[k][p] + 2.0 * v2[k][p] + 2.0 * v3[k][p] + v4[k][p]);
                vn[k][p] += h / 6.0 * (k1v[k][p] + 2.0 * k2v[k][p] + 2.0 * k3v[k][p] + k4v[k][p]);
            }
        }
        self.consistent(t + h, &mut zn, &mut vn, act);
        (zn, vn, h / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4))
    }

    /// Event functions of the active set, normalised (kind, index, value); valid while value >= 0.
    fn event_values(
        &self,
        t: f64,
        z: &[[f64; 2]],
        v: &[[f64; 2]],
        act: &Active,
    ) -> Vec<(EventKind, usize, f64)> {
        let n = self.links();
        let mut out = Vec::new();
        if let Some(b) = self.bed {
            let ls = self.length_scale();
            for k in 0..=n {
                if self.movable(k) && !act.contact[k] {
                    out.push((EventKind::Landing, k, (z[k][1] - b) / ls));
                }
            }
        }
        let need_forces = act.contact.iter().any(|&c| c)
            || (self.slack.is_some() && act.slack.iter().any(|&s| !s));
        if need_forces {
            let e = self.evaluate(t, z, v, act);
            let ws = self.weight_scale();
            for k in 0..=n {
                if act.contact[k] {
                    out.push((EventKind::Liftoff, k, e.reactions[k] / ws));
                }
            }
            if self.slack.is_some() {
                for l in 0..n {
                    if !act.slack[l] {
                        out.push((EventKind::Slack, l, e.tensions[l] / ws));
                    }
                }
            }
        }
        if self.slack.is_some() {
            for l in 0..n {
                if act.slack[l] {
                    let d = sub(z[l + 1], z[l]);
                    let a2 = self.lengths[l] * self.lengths[l];
                    out.push((EventKind::Snap, l, (a2 - dot(d, d)) / a2));
                }
            }
        }
        out
    }

    pub fn kinetic_energy(&self, velocities: &[[f64; 2]]) -> f64 {
        let v = flat(velocities);
        0.5 * v.dot(&(self.mass_matrix() * &v))
    }

    /// Kinetic plus gravitational potential energy (datum y = 0).
    pub fn energy(&self, nodes: &[[f64; 2]], velocities: &[[f64; 2]]) -> f64 {
        self.kinetic_energy(velocities) + self.potential_energy(nodes)
    }

    /// Gravitational potential energy (datum y = 0).
    pub fn potential_energy(&self, nodes: &[[f64; 2]]) -> f64 {
        let g = self.gravity;
        let mut e = 0.0;
        for l in 0..self.links() {
            e += (self.masses[l] * g - self.uplift[l]) * 0.5 * (nodes[l][1] + nodes[l + 1][1]);
        }
        for (k, p) in nodes.iter().enumerate() {
            e += self.node_masses[k] * g * p[1];
        }
        e
    }

    /// Apply an impact (landing of node `index` or snap of link `index`) at t: logs its event and,
    /// with unilateral impacts, the releases it caused (module doc).
    #[allow(clippy::too_many_arguments)]
    fn impact(
        &self,
        t: f64,
        kind: EventKind,
        index: usize,
        z: &mut Nodes,
        v: &mut Nodes,
        act: &mut Active,
        totals: &mut Totals,
        log: &mut Vec<ContactEvent>,
    ) {
        let n = self.links();
        let mut restitution = match kind {
            EventKind::Snap => self.slack.unwrap_or(0.0),
            _ => 0.0,
        };
        let (was_contact, was_slack) = (act.contact.clone(), act.slack.clone());
        let snap = match kind {
            EventKind::Landing => {
                act.contact[index] = true;
                self.project_positions(z, act, None);
                None
            }
            EventKind::Snap => {
                self.project_positions(z, act, Some(index));
                let d = sub(z[index + 1], z[index]);
                let approach = dot(d, sub(v[index + 1], v[index]));
                if approach / self.lengths[index] < self.snap_plastic_speed {
                    restitution = 0.0;
                }
                if restitution == 0.0 {
                    act.slack[index] = false;
                    None
                } else {
                    Some((index, -restitution * approach))
                }
            }
            _ => unreachable!(),
        };
        // Unilateral impulses: release the most negative other one-sided impulse and solve again
        // from the same v-, until none is negative; then engage the candidate that v+ violates
        // most (a released or full-length slack link stretching, a released or at-bed node moving
        // into the bed), and so on, until neither applies (the main solver's law, module doc).
        let vmax = v
            .iter()
            .fold(0.0f64, |m, w| m.max(w[0].abs()).max(w[1].abs()));
        let tol = RELEASE_IMPULSE * vmax;
        let link_mass: f64 = self.masses.iter().sum();
        let mut released_links = vec![false; n];
        let mut released_nodes = vec![false; n + 1];
        // A gentle impact (normal speed below `snap_plastic_speed`) releases nothing (the
        // main solver's GENTLE_IMPACT): the forces release just after, if they must.
        let gentle = match kind {
            EventKind::Landing => v[index][1].abs() < self.snap_plastic_speed,
            _ => {
                let d = sub(z[index + 1], z[index]);
                (dot(d, sub(v[index + 1], v[index])) / self.lengths[index]).abs()
                    < self.snap_plastic_speed
            }
        };
        let own_link = |l: usize| kind == EventKind::Snap && l == index;
        let own_node = |k: usize| kind == EventKind::Landing && k == index;
        let cap = 4 * n + 4;
        let mut rounds = 0;
        let mut engaged = false;
        let (vp, mult) = loop {
            let (vp, mult) = self.project_velocities(t, z, v, act, snap);
            if !self.unilateral_impacts {
                break (vp, mult);
            }
            rounds += 1;
            assert!(
                rounds <= cap + 1,
                "unilateral impact at t = {t} did not settle in {cap} rounds"
            );
            let mut scale: f64 = 0.0;
            let mut worst: Option<(f64, bool, usize)> = None;
            for &(row, m) in &mult {
                // (impulse, is a link, index); rigid links (no slack) are bilateral.
                let (imp, link, i) = match row {
                    Row::Link(l) => (m * self.lengths[l], true, l),
                    Row::Bed(k) => (-m, false, k),
                    Row::End(..) => continue,
                };
                scale = scale.max(imp.abs());
                let own = if link { own_link(i) } else { own_node(i) };
                let one_sided = !link || self.slack.is_some();
                if one_sided && !own && !gentle && worst.is_none_or(|w| imp < w.0) {
                    worst = Some((imp, link, i));
                }
            }
            // Round-off is not a negative impulse: relative to the largest impulse and to the
            // momentum scale (the main solver's threshold).
            let threshold = (RELEASE_IMPULSE * scale).max(1e-12 * vmax * link_mass);
            if let Some((imp, link, i)) = worst
                && threshold > 0.0
                && imp < -threshold
            {
                if link {
                    act.slack[i] = true;
                    released_links[i] = true;
                } else {
                    act.contact[i] = false;
                    released_nodes[i] = true;
                }
                continue;
            }
            // Candidates to engage: rows released by this impact, slack links at their full
            // length (|d|^2 >= a^2 (1 - 1e-9)) and nodes at the bed (to 1e-9 a_0).
            let mut back: Option<(f64, bool, usize)> = None;
            for l in 0..n {
                let d = sub(z[l + 1], z[l]);
                let full = dot(d, d) >= self.lengths[l].powi(2) * (1.0 - 1e-9);
                let candidate = released_links[l] || (self.slack.is_some() && full);
                if act.slack[l] && !own_link(l) && candidate {
                    let rate = dot(d, sub(vp[l + 1], vp[l])) / self.lengths[l];
                    if rate > tol && back.is_none_or(|b| rate > b.0) {
                        back = Some((rate, true, l));
                    }
                }
            }
            if let Some(b) = self.bed {
                for k in 0..=n {
                    let at_bed = self.movable(k) && z[k][1] <= b + 1e-9 * self.lengths[0];
                    if !act.contact[k] && (released_nodes[k] || at_bed) {
                        let into = -vp[k][1];
                        if into > tol && back.is_none_or(|b| into > b.0) {
                            back = Some((into, false, k));
                        }
                    }
                }
            }
            engaged = back.is_some() || engaged;
            match back {
                Some((_, true, l)) => act.slack[l] = false,
                Some((_, false, k)) => act.contact[k] = true,
                None => break (vp, mult),
            }
        };
        // A row engaged by the impact holds to 1e-9 only (a slack link up to 1e-9 a^2 short of its
        // length, a node up to 1e-9 a_0 above the bed): the positions are projected onto the
        // final active set and the impulse problem solved there; the projection's change of
        // potential energy is booked.
        let mut projection_energy = 0.0;
        let (vp, mult) = if engaged {
            let pe = self.potential_energy(z);
            self.project_positions(z, act, snap.map(|s| s.0));
            projection_energy = self.potential_energy(z) - pe;
            self.project_velocities(t, z, v, act, snap)
        } else {
            (vp, mult)
        };
        let dv: Nodes = vp.iter().zip(v.iter()).map(|(a, b)| sub(*a, *b)).collect();
        let dissipated = self.kinetic_energy(&dv);
        let (ke_before, ke_after) = (self.kinetic_energy(v), self.kinetic_energy(&vp));
        let mut bed_impulses = vec![0.0; n + 1];
        let mut tension_impulses = vec![0.0; n];
        let mut support_impulse_work = 0.0;
        let mut restitution_work = 0.0;
        for (row, m) in mult {
            match row {
                Row::Link(l) => {
                    tension_impulses[l] = m * self.lengths[l];
                    if let Some((s, r)) = snap
                        && s == l
                    {
                        restitution_work = -m * r;
                    }
                }
                Row::Bed(k) => bed_impulses[k] = -m,
                Row::End(node, p) => support_impulse_work -= m * self.end_at(node, t).vel[p],
            }
        }
        *v = vp;
        totals.losses += ke_before - ke_after;
        totals.dissipated += dissipated;
        totals.impulse_work += support_impulse_work;
        totals.projection += projection_energy;
        let impulse = if kind == EventKind::Landing {
            bed_impulses[index]
        } else {
            tension_impulses[index]
        };
        log.push(ContactEvent {
            t,
            kind,
            index,
            impulse,
            ke_before,
            ke_after,
            dissipated,
            support_impulse_work,
            restitution,
            bed_impulses,
            tension_impulses,
            restitution_work,
            projection_energy,
            follow_up: false,
        });
        // What the impact released and what it closed besides its own row, at the same instant
        // (no impulse of their own: theirs are in the impact's event).
        let mut follow = Vec::new();
        for k in 0..=n {
            if was_contact[k] && !act.contact[k] {
                follow.push((EventKind::Liftoff, k));
            }
        }
        for k in 0..=n {
            if !was_contact[k] && act.contact[k] && !own_node(k) {
                follow.push((EventKind::Landing, k));
            }
        }
        for l in 0..n {
            // A snap with e > 0 leaves its link slack: neither released nor closed.
            if was_slack[l] && !act.slack[l] && !own_link(l) {
                follow.push((EventKind::Snap, l));
            }
        }
        for l in 0..n {
            if !was_slack[l] && act.slack[l] {
                follow.push((EventKind::Slack, l));
            }
        }
        for (rel, i) in follow {
            log.push(ContactEvent {
                t,
                kind: rel,
                index: i,
                impulse: 0.0,
                ke_before: ke_after,
                ke_after,
                dissipated: 0.0,
                support_impulse_work: 0.0,
                restitution: 0.0,
                bed_impulses: vec![0.0; n + 1],
                tension_impulses: vec![0.0; n],
                restitution_work: 0.0,
                projection_energy: 0.0,
                follow_up: true,
            });
        }
    }

    /// Resolve all events at the instant t (see the module doc). `crossed`: the event functions that
    /// crossed in the step just taken (their impacts apply even if the crossing is not approaching
    /// any more after an earlier simultaneous impact).
    #[allow(clippy::too_many_arguments)]
    fn resolve(
        &self,
        t: f64,
        z: &mut Nodes,
        v: &mut Nodes,
        act: &mut Active,
        crossed: &[(EventKind, usize)],
        totals: &mut Totals,
        log: &mut Vec<ContactEvent>,
    ) {
        let n = self.links();
        let cap = 10 * (2 * n + 1) + 10;
        for _ in 0..cap {
            // Impacts: the earliest estimated crossing first.
            let mut best: Option<(EventKind, usize, f64)> = None;
            let mut consider = |kind: EventKind, index: usize, ago: f64| {
                if best.is_none_or(|b| ago > b.2) {
                    best = Some((kind, index, ago));
                }
            };
            if let Some(b) = self.bed {
                let ls = self.length_scale();
                for k in 0..=n {
                    if self.movable(k) && !act.contact[k] {
                        let gap = z[k][1] - b;
                        let vy = v[k][1];
                        if gap < -EPS_GAP * ls
                            && (vy < 0.0 || crossed.contains(&(EventKind::Landing, k)))
                        {
                            consider(EventKind::Landing, k, if vy < 0.0 { gap / vy } else { 0.0 });
                        }
                    }
                }
            }
            if self.slack.is_some() {
                for l in 0..n {
                    if act.slack[l] {
                        let d = sub(z[l + 1], z[l]);
                        let a2 = self.lengths[l] * self.lengths[l];
                        let g = a2 - dot(d, d);
                        let rate = dot(d, sub(v[l + 1], v[l]));
                        if g < -EPS_STRETCH * a2
                            && (rate > 0.0 || crossed.contains(&(EventKind::Snap, l)))
                        {
                            consider(
                                EventKind::Snap,
                                l,
                                if rate > 0.0 { -g / (2.0 * rate) } else { 0.0 },
                            );
                        }
                    }
                }
            }
            if let Some((kind, index, _)) = best {
                self.impact(t, kind, index, z, v, act, totals, log);
                continue;
            }
            // Releases: the most negative force first.
            let e = self.evaluate(t, z, v, act);
            let ws = self.weight_scale();
            let mut worst: Option<(EventKind, usize, f64)> = None;
            let mut consider = |kind: EventKind, index: usize, val: f64| {
                if val < -EPS_FORCE && worst.is_none_or(|w| val < w.2) {
                    worst = Some((kind, index, val));
                }
            };
            for k in 0..=n {
                if act.contact[k] {
                    consider(EventKind::Liftoff, k, e.reactions[k] / ws);
                }
            }
            if self.slack.is_some() {
                for l in 0..n {
                    if !act.slack[l] {
                        consider(EventKind::Slack, l, e.tensions[l] / ws);
                    }
                }
            }
            let Some((kind, index, _)) = worst else {
                return;
            };
            if kind == EventKind::Liftoff {
                act.contact[index] = false;
            } else {
                act.slack[index] = true;
            }
            let ke = self.kinetic_energy(v);
            log.push(ContactEvent {
                t,
                kind,
                index,
                impulse: 0.0,
                ke_before: ke,
                ke_after: ke,
                dissipated: 0.0,
                support_impulse_work: 0.0,
                restitution: 0.0,
                bed_impulses: vec![0.0; n + 1],
                tension_impulses: vec![0.0; n],
                restitution_work: 0.0,
                projection_energy: 0.0,
                follow_up: false,
            });
        }
        panic!("event resolution at t = {t} did not settle after {cap} events");
    }

    fn sample(
        &self,
        t: f64,
        z: &[[f64; 2]],
        v: &[[f64; 2]],
        act: &Active,
        tot: &Totals,
        events: usize,
    ) -> ContactSample {
        let e = self.evaluate(t, z, v, act);
        ContactSample {
            t,
            nodes: z.to_vec(),
            velocities: v.to_vec(),
            accelerations: e.acc,
            tensions: e.tensions,
            reactions: e.reactions,
            left_support: e.left_support,
            right_support: e.right_support,
            contact: act.contact.clone(),
            slack: act.slack.clone(),
            energy: self.energy(z, v),
            kinetic: self.kinetic_energy(v),
            support_work: tot.support_work,
            impact_losses: tot.losses,
            dissipated: tot.dissipated,
            support_impulse_work: tot.impulse_work,
            projection_energy: tot.projection,
            events,
        }
    }

    /// Integrate from t0 (see the module doc). `contact` (N + 1) and `slack` (N) give the initial
    /// active set; `step` is the fixed step h; samples at each of `sample_times` (ascending, >= t0).
    /// Returns the samples and the event log.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate(
        &self,
        t0: f64,
        nodes: &[[f64; 2]],
        velocities: &[[f64; 2]],
        contact: Vec<bool>,
        slack: Vec<bool>,
        step: f64,
        sample_times: &[f64],
    ) -> (Vec<ContactSample>, Vec<ContactEvent>) {
        let n = self.links();
        let h = step;
        assert!(
            self.masses.len() == n && self.node_masses.len() == n + 1,
            "masses need N entries, node_masses N + 1"
        );
        assert!(nodes.len() == n + 1 && velocities.len() == n + 1 && h > 0.0);
        assert!(contact.len() == n + 1 && slack.len() == n);
        for k in 0..=n {
            assert!(
                !contact[k] || (self.movable(k) && self.bed.is_some()),
                "node {k} cannot be in contact"
            );
        }
        assert!(
            self.slack.is_some() || slack.iter().all(|&s| !s),
            "slack links need `slack: Some(e)`"
        );
        if let Some(e) = self.slack {
            assert!((0.0..=1.0).contains(&e), "restitution must be in [0, 1]");
        }
        let mut act = Active { contact, slack };
        let mut z = nodes.to_vec();
        let mut v = velocities.to_vec();
        self.consistent(t0, &mut z, &mut v, &act);
        if let Some(b) = self.bed {
            for k in 0..=n {
                assert!(
                    act.contact[k] || z[k][1] >= b - 1e-9 * self.length_scale(),
                    "node {k} starts below the bed"
                );
            }
        }
        for l in 0..n {
            let d = sub(z[l + 1], z[l]);
            assert!(
                dot(d, d) <= self.lengths[l].powi(2) * (1.0 + 1e-9),
                "slack link {l} starts overstretched"
            );
        }
        let mut totals = Totals::default();
        let mut log = Vec::new();
        self.resolve(t0, &mut z, &mut v, &mut act, &[], &mut totals, &mut log);
        let mut t = t0;
        let mut grid: u64 = 0;
        let mut out = Vec::with_capacity(sample_times.len());
        let max_events = self.max_events;
        for &target in sample_times {
            assert!(
                target >= t - 1e-12 * h,
                "sample times must be ascending and >= t0"
            );
            while t < target {
                while t0 + grid as f64 * h <= t + 1e-9 * h {
                    grid += 1;
                }
                let next = t0 + grid as f64 * h;
                let end = if next >= target - 1e-9 * h {
                    target
                } else {
                    next
                };
                let hh = end - t;
                let start = self.event_values(t, &z, &v, &act);
                let armed: Vec<bool> = start.iter().map(|e| e.2 >= -eps(e.0)).collect();
                let triggered = |vals: &[(EventKind, usize, f64)]| -> Vec<(EventKind, usize)> {
                    vals.iter()
                        .zip(&armed)
                        .filter(|(e, a)| **a && e.2 < -eps(e.0))
                        .map(|(e, _)| (e.0, e.1))
                        .collect()
                };
                let (zf, vf, wf) = self.step(t, hh, &z, &v, &act);
                let crossed = triggered(&self.event_values(end, &zf, &vf, &act));
                if crossed.is_empty() {
                    z = zf;
                    v = vf;
                    totals.support_work += wf;
                    t = end;
                    continue;
                }
                // Bisection on the step length: lo has no crossing, hi has one.
                let (mut lo, mut hi) = (0.0, hh);
                let mut best = (zf, vf, wf, crossed);
                while hi - lo > TIME_TOL {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    let (zm, vm, wm) = self.step(t, mid, &z, &v, &act);
                    let c = triggered(&self.event_values(t + mid, &zm, &vm, &act));
                    if c.is_empty() {
                        lo = mid;
                    } else {
                        hi = mid;
                        best = (zm, vm, wm, c);
                    }
                }
                let te = if hi == hh { end } else { t + hi };
                let (zb, vb, wb, crossed) = best;
                z = zb;
                v = vb;
                totals.support_work += wb;
                t = te;
                self.resolve(t, &mut z, &mut v, &mut act, &crossed, &mut totals, &mut log);
                assert!(
                    log.len() < max_events,
                    "more than {max_events} events by t = {t} (chattering?); last: {:?}",
                    log.last()
                );
            }
            out.push(self.sample(t, &z, &v, &act, &totals, log.len()));
        }
        (out, log)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::static_catenary;

    const G: f64 = 9.81;

    /// Sample times h, 2h, ..., t_end (every step).
    fn every_step(h: f64, t_end: f64) -> Vec<f64> {
        let n = (t_end / h).round() as usize;
        (1..=n).map(|i| h * i as f64).collect()
    }

    /// 5 links of 1 m and 1 kg, 0.5 kg at node 2, ends fixed at (0, 0) and (3.6, 0.2), released at
    /// rest from a shape whose middle three links are horizontal at y = 1; bed y = -1 (the hanging
    /// chain would reach about y = -1.7).
    fn drop_chain() -> (ContactChain, Nodes) {
        let mut c = ContactChain::new(
            vec![1.0; 5],
            vec![1.0; 5],
            G,
            End::fixed([0.0, 0.0]),
            End::fixed([3.6, 0.2]),
        );
        c.node_masses[2] = 0.5;
        c.bed = Some(-1.0);
        let z = vec![
            [0.0, 0.0],
            [0.0, 1.0],
            [1.0, 1.0],
            [2.0, 1.0],
            [3.0, 1.0],
            [3.6, 0.2],
        ];
        (c, z)
    }

    /// Duration of the fairlead's motion (s).
    const TM: f64 = 0.6;

    /// Fairlead at (8, 5) lowered with y'' = -1.5 g sin(2 pi t / TM) for t < TM, then at rest
    /// (velocity and acceleration continuous; it stops 1.5 g TM^2 / (2 pi) = 0.84 m lower).
    fn fairlead(t: f64) -> EndKinematics {
        let a = 1.5 * G;
        let w = 2.0 * std::f64::consts::PI / TM;
        let tt = t.min(TM);
        let (s, co) = (w * tt).sin_cos();
        let on = if t < TM { 1.0 } else { 0.0 };
        EndKinematics {
            pos: [8.0, 5.0 - a / w * (tt - s / w)],
            vel: [0.0, -on * a / w * (1.0 - co)],
            acc: [0.0, -on * a * s],
        }
    }

    /// 10 links of 1.2 m and 12 kg from a fixed anchor (0, 0) to the fairlead, slack links with
    /// restitution e, starting at rest in the static catenary.
    fn fairlead_chain(e: f64) -> (ContactChain, Nodes) {
        let n = 10;
        let mut c = ContactChain::new(
            vec![1.2; n],
            vec![12.0; n],
            G,
            End::fixed([0.0, 0.0]),
            End::Prescribed(Box::new(fairlead)),
        );
        c.slack = Some(e);
        let cat = static_catenary(n, 12.0, 10.0 * G, [0.0, 0.0], [8.0, 5.0]);
        (c, cat.nodes)
    }

    /// Per impact: ke_before - ke_after = dissipated - support_impulse_work - restitution_work
    /// (module doc) and dissipated >= 0. Returns the largest identity error relative to `scale` and the
    /// most negative own impulse relative to the largest (not asserted: the law never releases
    /// the impact's own row, so a slow snap whose neighbour the impact engages may push, e.g.
    /// -6e-4 N s against 14 N s in the fairlead scene with e = 0.5).
    fn impact_identity(events: &[ContactEvent], scale: f64) -> (f64, f64) {
        let mut worst: f64 = 0.0;
        let largest = events.iter().map(|e| e.impulse).fold(0.0, f64::max);
        let mut least: f64 = 0.0;
        for e in events {
            if matches!(e.kind, EventKind::Landing | EventKind::Snap) && !e.follow_up {
                let want = e.dissipated - e.support_impulse_work - e.restitution_work;
                worst = worst.max(((e.ke_before - e.ke_after) - want).abs() / scale);
                least = least.min(e.impulse / largest);
                assert!(e.dissipated >= 0.0, "{e:?}");
            } else {
                assert_eq!(e.ke_before, e.ke_after);
            }
        }
        (worst, least)
    }

    fn count(events: &[ContactEvent], kind: EventKind) -> usize {
        events.iter().filter(|e| e.kind == kind).count()
    }

    /// Self-test 1: the chain falls onto the bed, lands (plastic impacts), lifts off and lands again
    /// (3 s, h = 2.5e-4 s, sampled at every step). Bounds:
    /// * E(t) + sum of impact losses = E(0) to 1e-9 of the largest kinetic energy (71 J): the model
    ///   conserves it exactly; RK4's error is O(h^4) (1.7e-7 J at h = 5e-4 without the bed, 16x
    ///   less per halving) and the located event times (1e-13 s) cost ~ power x 1e-13 s.
    ///   Measured: 1.8e-10 (7 landings, 5 lift-offs, 79.4 J lost).
    /// * reactions >= -1e-12 of the weight while in contact (the release threshold EPS_FORCE) and
    ///   nodes never below the bed by more than 1e-9 m (landing threshold 1e-13 x chain length).
    /// * per impact the exact identity KE- - KE+ = dissipated (ends at rest) to 1e-12 of KE_max.
    #[test]
    fn drop_onto_bed_conserves_energy_plus_impact_losses() {
        let (c, z) = drop_chain();
        let b = c.bed.unwrap();
        let h = 2.5e-4;
        let zero = vec![[0.0; 2]; 6];
        let (s, ev) = c.integrate(
            0.0,
            &z,
            &zero,
            vec![false; 6],
            vec![false; 5],
            h,
            &every_step(h, 3.0),
        );
        let e0 = c.energy(&z, &zero);
        let ke_max = s.iter().map(|x| x.kinetic).fold(0.0, f64::max);
        let w = c.weight_scale();
        let (mut drift, mut min_r, mut min_gap): (f64, f64, f64) = (0.0, f64::INFINITY, 0.0);
        let mut on_bed: f64 = 0.0;
        for x in &s {
            drift =
                drift.max((x.energy + x.impact_losses - x.projection_energy - e0).abs() / ke_max);
            for k in 0..6 {
                min_gap = min_gap.min(x.nodes[k][1] - b);
                if x.contact[k] {
                    min_r = min_r.min(x.reactions[k] / w);
                    on_bed = on_bed
                        .max((x.nodes[k][1] - b).abs())
                        .max(x.velocities[k][1].abs());
                } else {
                    assert_eq!(x.reactions[k], 0.0);
                }
            }
        }
        let (identity, least) = impact_identity(&ev, ke_max);
        let losses = s.last().unwrap().impact_losses;
        for e in &ev {
            eprintln!(
                "  t {:.9} {:?} {} impulse {:.6} KE {:.6} -> {:.6}",
                e.t, e.kind, e.index, e.impulse, e.ke_before, e.ke_after
            );
        }
        eprintln!(
            "drop: {} landings, {} lift-offs, losses {losses:.6} J of KE_max {ke_max:.4} J; \
             drift {drift:e}; min R/W {min_r:e}; min y - b {min_gap:e} m; contact residual \
             {on_bed:e}; impact identity {identity:e}; least own impulse {least:e} of the largest",
            count(&ev, EventKind::Landing),
            count(&ev, EventKind::Liftoff)
        );
        assert!(count(&ev, EventKind::Landing) >= 3 && count(&ev, EventKind::Liftoff) >= 1);
        assert!(
            losses > 0.5 * ke_max,
            "the impacts should dissipate most of the energy"
        );
        assert!(drift < 1e-9, "energy drift {drift:e}");
        assert!(min_r >= -1e-12, "negative reaction {min_r:e} W");
        assert!(min_gap >= -1e-9, "node below the bed by {min_gap:e} m");
        assert!(on_bed < 1e-12, "contact nodes off the bed line: {on_bed:e}");
        assert!(identity < 1e-12, "impact identity {identity:e}");
    }

    /// Self-test 2: the fairlead is lowered with up to 1.5 g (module `fairlead`), so links near it go
    /// slack; when it decelerates they snap; it stops at TM = 0.6 s; run to 2.5 s at h = 1e-3 s.
    /// For e = 0 (plastic), e = 0.5, and e = 0 with a bed at y = -1.7 (0.29 m below the initial
    /// catenary's lowest node; the chain lands on it, and the unilateral impacts release links and
    /// lift nodes off) with R >= -1e-12 W and y >= b - 1e-9 m. (With the bed at -1.5, -1.6, -1.8
    /// or -1.9 the unilateral law chatters: two taut links on either side of a slack one snap
    /// alternately, each plastic snap releasing the other through the slack link's consistent
    /// mass, every ~1.5e-7 s with impulses ~1e-5 N s, without end; e.g. at t = 0.2664 s with the
    /// bed at -1.5. See `chatter_of_the_unilateral_law`.)
    /// * taut tensions >= -1e-9 W at every step (the release threshold is 1e-12 W);
    /// * E(t) - E(0) = W_support(t) - sum(KE- - KE+), W_support integrated with the state's RK4
    ///   stages (fourth order, like the state): 1e-9 of the largest of |W|, losses, KE (measured
    ///   5e-11, 2e-11 with the bed); after TM the fairlead is at rest, so W is constant and E + losses too;
    /// * on the steps without events, the trapezoid rule on the support power P agrees with the RK4
    ///   work within 1.5 x its error estimate sum h^3/12 |P''| (P'' by second differences; steps
    ///   with an event are left out, P jumps there); measured 1e-3 J vs estimate 6e-3 J of 445 J;
    /// * per impact KE- - KE+ = (1 - e)/(1 + e) dissipated - support impulse work to 1e-12.
    #[test]
    fn dropping_fairlead_slackens_snaps_and_balances_energy() {
        for (e, bed) in [(0.0, None), (0.5, None), (0.0, Some(-1.7))] {
            let (mut c, z) = fairlead_chain(e);
            c.bed = bed;
            let n = c.links();
            let h = 1e-3;
            let zero = vec![[0.0; 2]; n + 1];
            let mut times = vec![0.0];
            times.extend(every_step(h, 2.5));
            let (s, ev) = c.integrate(
                0.0,
                &z,
                &zero,
                vec![false; n + 1],
                vec![false; n],
                h,
                &times,
            );
            let w = c.weight_scale();
            let e0 = s[0].energy;
            let mut scale: f64 = 0.0;
            for x in &s {
                scale = scale
                    .max(x.support_work.abs())
                    .max(x.impact_losses)
                    .max(x.kinetic);
            }
            let (mut balance, mut min_t): (f64, f64) = (0.0, f64::INFINITY);
            let (mut trap, mut rk_free, mut trap_bound) = (0.0, 0.0, 0.0);
            let power = |x: &ContactSample| dot(x.right_support.unwrap(), x.velocities[n]);
            let mut w_at_tm = None;
            let (mut min_r, mut min_gap): (f64, f64) = (f64::INFINITY, f64::INFINITY);
            for (i, x) in s.iter().enumerate() {
                let residual =
                    x.energy - e0 - x.support_work + x.impact_losses - x.projection_energy;
                balance = balance.max(residual.abs() / scale);
                if let Some(b) = bed {
                    for k in 0..=n {
                        min_gap = min_gap.min(x.nodes[k][1] - b);
                        if x.contact[k] {
                            min_r = min_r.min(x.reactions[k] / w);
                        }
                    }
                }
                for l in 0..n {
                    if !x.slack[l] {
                        min_t = min_t.min(x.tensions[l] / w);
                    } else {
                        assert_eq!(x.tensions[l], 0.0);
                    }
                }
                if i > 0 && x.events == s[i - 1].events {
                    trap += 0.5 * (x.t - s[i - 1].t) * (power(x) + power(&s[i - 1]));
                    rk_free += x.support_work - s[i - 1].support_work;
                    // Local trapezoid error h^3/12 |P''|, P'' by the second difference about
                    // the step's ends (within event-free stretches).
                    for j in [i - 1, i] {
                        if j >= 1 && j + 1 < s.len() && s[j + 1].events == s[j - 1].events {
                            let p2 = (power(&s[j + 1]) - 2.0 * power(&s[j]) + power(&s[j - 1]))
                                / (h * h);
                            trap_bound += 0.5 * h * h * h / 12.0 * p2.abs();
                        }
                    }
                }
                if x.t >= TM {
                    let w_tm = *w_at_tm.get_or_insert(x.support_work);
                    assert_eq!(
                        x.support_work, w_tm,
                        "no support work after the fairlead stops"
                    );
                }
            }
            let last = s.last().unwrap();
            let trap_err = (trap - rk_free).abs();
            let (identity, least) = impact_identity(&ev, scale);
            let (slacks, snaps) = (count(&ev, EventKind::Slack), count(&ev, EventKind::Snap));
            let plastic = ev
                .iter()
                .filter(|x| x.kind == EventKind::Snap && x.restitution == 0.0)
                .count();
            let (landings, liftoffs) = (
                count(&ev, EventKind::Landing),
                count(&ev, EventKind::Liftoff),
            );
            eprintln!(
                "fairlead e = {e}, bed {bed:?}: {landings} landings, {liftoffs} lift-offs, min R/W {min_r:e}, \
                 min y - b {min_gap:e} m; {slacks} slack, {snaps} snaps ({plastic} plastic), first slack at \
                 {:.6} s; W {:.4} J, losses {:.4} J, balance {balance:e}, trapezoid vs RK4 work \
                 on event-free steps {trap_err:e} J (estimate {trap_bound:e} J), min taut T/W {min_t:e}, impact identity {identity:e}, least own impulse {least:e} of the largest; all taut at the end: {}",
                ev.iter().find(|x| x.kind == EventKind::Slack).unwrap().t,
                last.support_work,
                last.impact_losses,
                last.slack.iter().all(|&x| !x)
            );
            assert!(slacks >= 2 && snaps >= 2);
            if bed.is_some() {
                assert!(landings >= 2, "the chain should reach the bed");
                assert!(
                    min_r >= -1e-12 && min_gap >= -1e-9,
                    "R/W {min_r:e}, y - b {min_gap:e}"
                );
            }
            assert!(min_t >= -1e-9, "taut tension {min_t:e} W");
            assert!(balance < 1e-9, "energy balance {balance:e}");
            assert!(
                trap_err < 1.5 * trap_bound + 1e-9 * scale,
                "trapezoid {trap} vs RK4 {rk_free}, estimate {trap_bound:e}"
            );
            assert!(identity < 1e-12, "impact identity {identity:e}");
        }
    }

    type Make = dyn Fn() -> (ContactChain, Nodes);

    /// (kind, index, time) of each event, and the state at t_end.
    fn run(make: &Make, h: f64, t_end: f64) -> (Vec<(EventKind, usize, f64)>, ContactSample) {
        let (c, z) = make();
        let n = c.links();
        let zero = vec![[0.0; 2]; n + 1];
        let (s, ev) = c.integrate(
            0.0,
            &z,
            &zero,
            vec![false; n + 1],
            vec![false; n],
            h,
            &[t_end],
        );
        (
            ev.iter().map(|e| (e.kind, e.index, e.t)).collect(),
            s.into_iter().next().unwrap(),
        )
    }

    /// Self-test 3: step halving h = 2, 1, 0.5 ms on the drop (to 1.2 s: two landings, two
    /// lift-offs) and on the fairlead with a bed (to 1.2 s: slack, snaps, landings). The event
    /// sequences must be identical; the differences of the event times and of the state at 1.2 s
    /// between h and h/2 (d1) and between h/2 and h/4 (d2) must shrink as RK4's h^4 (each event
    /// time is a smooth function of the state, located to 1e-13 s): d2 < d1 / 8 (an observed
    /// order above 3) unless d2 is below the round-off floor (1e-11 s, 1e-11 m, 1e-10 m/s); and d2 small
    /// in absolute terms (event times 1e-7 s, positions 1e-7 m).
    #[test]
    fn step_halving_converges_at_fourth_order() {
        let with_bed = || {
            let (mut c, z) = fairlead_chain(0.0);
            c.bed = Some(-1.7);
            (c, z)
        };
        let scenes: [(&str, &Make); 2] = [("drop", &drop_chain), ("fairlead + bed", &with_bed)];
        let t_end = 1.2;
        for (name, make) in scenes {
            let runs: Vec<_> = [2e-3, 1e-3, 5e-4]
                .iter()
                .map(|&h| run(make, h, t_end))
                .collect();
            let mut dt = [0.0f64; 2];
            let mut dz = [0.0f64; 2];
            let mut dv = [0.0f64; 2];
            for j in 0..2 {
                let (a, b) = (&runs[j], &runs[j + 1]);
                assert_eq!(
                    a.0.len(),
                    b.0.len(),
                    "{name}: event counts differ: {:?} vs {:?}",
                    a.0,
                    b.0
                );
                for (x, y) in a.0.iter().zip(&b.0) {
                    assert_eq!((x.0, x.1), (y.0, y.1), "{name}: event sequences differ");
                    dt[j] = dt[j].max((x.2 - y.2).abs());
                }
                for k in 0..a.1.nodes.len() {
                    let (p, q) = (a.1.nodes[k], b.1.nodes[k]);
                    dz[j] = dz[j].max((p[0] - q[0]).hypot(p[1] - q[1]));
                    let (p, q) = (a.1.velocities[k], b.1.velocities[k]);
                    dv[j] = dv[j].max((p[0] - q[0]).hypot(p[1] - q[1]));
                }
            }
            eprintln!(
                "{name}: {} events; event times d1 {:e} d2 {:e} s; positions d1 {:e} d2 {:e} m; \
                 velocities d1 {:e} d2 {:e} m/s",
                runs[0].0.len(),
                dt[0],
                dt[1],
                dz[0],
                dz[1],
                dv[0],
                dv[1]
            );
            assert!(runs[0].0.len() >= 4);
            for (d, floor) in [(dt, 1e-11), (dz, 1e-11), (dv, 1e-10)] {
                assert!(d[1] < d[0] / 8.0 || d[1] < floor, "{name}: {d:?}");
            }
            assert!(dt[1] < 1e-7 && dz[1] < 1e-7, "{name}: {dt:?} {dz:?}");
        }
    }

    /// With no bed and no slack the model is general.rs's: same equations, same RK4 steps and
    /// projections, so positions agree to round-off (1e-9 m) and the support forces, with the same
    /// sign convention, to 1e-9 of the weight (fairlead scene, 1 s, h = 1e-3).
    #[test]
    fn without_events_agrees_with_general_reference() {
        use crate::general::GeneralChain;
        let (mut c, z) = fairlead_chain(0.0);
        c.slack = None;
        c.node_masses[4] = 30.0;
        let n = c.links();
        let mut g = GeneralChain::new(
            c.lengths.clone(),
            c.masses.clone(),
            G,
            End::fixed([0.0, 0.0]),
            End::Prescribed(Box::new(fairlead)),
        );
        g.node_masses = c.node_masses.clone();
        let h = 1e-3;
        let times: Vec<f64> = (1..=20).map(|i| 0.05 * i as f64).collect();
        let zero = vec![[0.0; 2]; n + 1];
        let (s, ev) = c.integrate(
            0.0,
            &z,
            &zero,
            vec![false; n + 1],
            vec![false; n],
            h,
            &times,
        );
        let r = g.integrate(0.0, &z, &zero, h, &times);
        assert!(ev.is_empty());
        let w = c.weight_scale();
        let (mut dz, mut df): (f64, f64) = (0.0, 0.0);
        let mut min_t = f64::INFINITY;
        for (x, y) in s.iter().zip(&r) {
            for k in 0..=n {
                dz = dz.max((x.nodes[k][0] - y.nodes[k][0]).hypot(x.nodes[k][1] - y.nodes[k][1]));
            }
            for (a, b) in [
                (x.left_support, y.left_support),
                (x.right_support, y.right_support),
            ] {
                let (a, b) = (a.unwrap(), b.unwrap());
                df = df.max((a[0] - b[0]).hypot(a[1] - b[1]) / w);
            }
            min_t = min_t.min(x.tensions.iter().cloned().fold(f64::INFINITY, f64::min));
        }
        eprintln!(
            "vs general: positions {dz:e} m, supports {df:e} W; min tension {min_t:.3} N (rigid links may compress)"
        );
        assert!(dz < 1e-9 && df < 1e-9, "{dz:e} {df:e}");
        assert!(
            min_t < 0.0,
            "the scene should compress rigid links (else slack would not be tested)"
        );
    }

    /// Self-test 4: inconsistent initial active sets are released at t0, one at a time (most
    /// negative first) until every reaction and taut tension is >= -1e-12 W.
    /// (a) two links lying on the bed (free right end), the left end jerked up at 20 m/s^2: node 1's
    /// reaction is negative at t0; (b) a hanging two-link chain whose top is lowered at 2 g from t0:
    /// the rigid chain would need compression.
    #[test]
    fn inconsistent_start_is_released() {
        let lift = |t: f64| EndKinematics {
            pos: [0.0, 10.0 * t * t],
            vel: [0.0, 20.0 * t],
            acc: [0.0, 20.0],
        };
        let mut a = ContactChain::new(
            vec![2f64.sqrt(), 1.0],
            vec![1.0, 1.0],
            G,
            End::Prescribed(Box::new(lift)),
            End::Free,
        );
        a.bed = Some(-1.0);
        let z = vec![[0.0, 0.0], [1.0, -1.0], [2.0, -1.0]];
        let zero = vec![[0.0; 2]; 3];
        let (s, ev) = a.integrate(
            0.0,
            &z,
            &zero,
            vec![false, true, true],
            vec![false; 2],
            1e-3,
            &[0.0, 0.2],
        );
        eprintln!(
            "lying chain jerked up: {:?}",
            ev.iter()
                .map(|e| (e.t, e.kind, e.index))
                .collect::<Vec<_>>()
        );
        assert!(ev[0].t == 0.0 && ev[0].kind == EventKind::Liftoff && ev[0].index == 1);
        assert!(
            s[0].reactions
                .iter()
                .all(|&r| r >= -1e-12 * a.weight_scale())
        );
        let drop = |t: f64| EndKinematics {
            pos: [0.0, -G * t * t],
            vel: [0.0, -2.0 * G * t],
            acc: [0.0, -2.0 * G],
        };
        let mut b = ContactChain::new(
            vec![1.0, 1.0],
            vec![1.0, 1.0],
            G,
            End::Prescribed(Box::new(drop)),
            End::Free,
        );
        b.slack = Some(0.0);
        let z = vec![[0.0, 0.0], [0.0, -1.0], [0.0, -2.0]];
        let (s, ev) = b.integrate(0.0, &z, &zero, vec![false; 3], vec![false; 2], 1e-3, &[0.0]);
        eprintln!(
            "hanging chain lowered at 2 g: {:?}, tensions after {:?}",
            ev.iter()
                .map(|e| (e.t, e.kind, e.index))
                .collect::<Vec<_>>(),
            s[0].tensions
        );
        assert!(!ev.is_empty() && ev.iter().all(|e| e.t == 0.0 && e.kind == EventKind::Slack));
        for l in 0..2 {
            assert!(s[0].slack[l] || s[0].tensions[l] >= -1e-12 * b.weight_scale());
        }
    }

    /// Without the gentle-impact rule the unilateral law chatters in the fairlead scene with
    /// the bed at y = -1.5: from t = 0.2376 s links 3 and 5 (1-based), with the slack link 4
    /// between them and node 4 resting, snap alternately, each plastic snap releasing the
    /// other through the slack link's consistent mass, with impulses decaying to a steady
    /// 6e-6 / 9e-7 N s and no accumulation point (3000 events by 0.2397 s). With the rule (an
    /// impact slower than `snap_plastic_speed` releases nothing, as in the main solver) the
    /// same stretch runs through with a few dozen events, like the bilateral law.
    #[test]
    fn gentle_impacts_end_the_chatter_of_the_unilateral_law() {
        let run = |unilateral: bool, gentle: f64| {
            let (mut c, z) = fairlead_chain(0.0);
            c.bed = Some(-1.5);
            c.unilateral_impacts = unilateral;
            c.snap_plastic_speed = gentle;
            c.max_events = 3000;
            let n = c.links();
            let zero = vec![[0.0; 2]; n + 1];
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                c.integrate(
                    0.0,
                    &z,
                    &zero,
                    vec![false; n + 1],
                    vec![false; n],
                    1e-3,
                    &[0.3],
                )
                .1
                .len()
            }))
        };
        let bilateral = run(false, SNAP_PLASTIC_SPEED).expect("the bilateral law runs through");
        let gentle =
            run(true, SNAP_PLASTIC_SPEED).expect("the law with gentle impacts runs through");
        let err = run(true, 0.0).expect_err("without gentle impacts the law chatters");
        let msg = err.downcast_ref::<String>().cloned().unwrap_or_default();
        eprintln!(
            "bilateral: {bilateral} events to 0.3 s; unilateral with gentle impacts: {gentle}; without: {}",
            &msg[..msg.len().min(120)]
        );
        assert!(bilateral < 50, "{bilateral}");
        assert!(gentle < 100, "{gentle}");
        assert!(msg.contains("chattering"), "{msg}");
    }
}
