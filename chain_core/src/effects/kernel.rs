//! The hand-written kernel for chains with effects: segments, point bodies, a free end,
//! buoyancy and normal added mass, in any combination, for any N and M.
//!
//! # Equations of link l at order j (scaled as in [`crate::kernel`], by the reference mass R)
//! With rho = R_l / R, alpha = A_l / R (added mass), I = rho + alpha, mu_k = m_k / R (point
//! mass at node k), G_k = T^2 F_k / R - delta_{j0} T^2 w_k (point force less the point
//! body's submerged weight w_k / R), N = n n^T ([`super::added_mass`]), S = X_l + X_{l+1},
//! and the far node's force as link l sees it, H'_{l+1} = H_{l+1} + G_{l+1,x} - mu_{l+1}
//! X_{l+1} ([`super::points`]; at a free right end H_{l+1} is absent, [`super::free_end`]):
//!
//! ```text
//! (35a)  H'_{l+1} - H_l - rho S_x/2 - alpha (N S)_x/2 = -T^2 Q_l / R
//! (35b)  V'_{l+1} - V_l - rho S_y/2 - alpha (N S)_y/2 =  T^2 (P_l delta_{j0} + P_{lj}) / R
//! (35c)  sum_r [F_x,r dB_{l,j-r} - F_y,r dA_{l,j-r}] / a_l
//!          = -T^2 W_l dA_{lj} / (R a_l) - T^2 M_{lj} / (R a_l),
//!        F_x = H'_{l+1} - I (2 X_{l+1} + X_l)/6, F_y likewise
//! (37)   c_l (X_{l+1} - X_l) + s_l (Y_{l+1} - Y_l) = -(phi_{2j}/2a_l) sum (dA dA + dB dB)
//! ```
//!
//! with P_l the link's net constant vertical load (weight less uplift, [`super::buoyancy`])
//! and W_l its moment factor (P_l / 2 when fully submerged or dry). At a free left end
//! H_l = mu_l X_l - G_{l,x}. Order-0 parts of products with the directions go to the
//! matrix, the rest to the right side; the matrix is the same for every order.

use alloc::vec;
use alloc::vec::Vec;

use super::added_mass::normal_tensor;
use super::drag::{DragCheck, DragState};
use crate::effect_terms::{
    LinkCoefficients, add_prescribed as add_prescribed_terms, frozen_link, frozen_node,
};

use super::free_end::NodeKind;
use crate::block::{MAX_COLS, node_width};
use crate::kernel::{
    Dynamic, Impact, Impulses, Kernel, KernelError, LinkConstants, OrderBuffers, SIXTH, Series,
    SeriesMut, horner, phi2, quad_sum,
};
use crate::kernel::{JumpBuffers, JumpWork};
use crate::model::{ChainProps, Model};
use crate::numerics::Residual;
use crate::residual::{LinkBalance, NodeAtEnd, residual_over};

/// What the effects load each link and node with over one subinterval, from its start.
#[derive(Clone, Debug)]
struct Frozen {
    /// Net constant downward load P_l / R (m/s^2) and its moment factor W_l / R.
    vert: Vec<f64>,
    vert_moment: Vec<f64>,
    /// Added mass over R.
    alpha: Vec<f64>,
    /// Submerged fraction of each link (1 without water).
    wet: Vec<f64>,
    /// Net downward constant load of each point body over R (m/s^2).
    node_vert: Vec<f64>,
}

impl Frozen {
    fn new(n: usize) -> Self {
        Self {
            vert: vec![0.0; n],
            vert_moment: vec![0.0; n],
            alpha: vec![0.0; n],
            wet: vec![1.0; n],
            node_vert: vec![0.0; n + 1],
        }
    }

    /// The loads for node heights `y(k)` at the subinterval's start ([`super::buoyancy`]).
    fn update(&mut self, p: &ChainProps, y: impl Fn(usize) -> f64) {
        for l in 0..p.links {
            let [vert, vert_moment, alpha, wet] = frozen_link(
                p.weight[l],
                p.uplift[l],
                p.added[l],
                p.level,
                y(l),
                y(l + 1),
            );
            self.vert[l] = vert;
            self.vert_moment[l] = vert_moment;
            self.alpha[l] = alpha;
            self.wet[l] = wet;
        }
        for k in 0..=p.links {
            self.node_vert[k] = frozen_node(p.node_weight[k], p.node_uplift[k], p.level, y(k));
        }
    }
}

/// The four rows of link `l` for directions `dir` ([`crate::effect_terms::link_rows`]).
fn link_rows(p: &ChainProps, alpha: f64, l: usize, dir: [f64; 2]) -> [[f64; MAX_COLS]; 4] {
    let k = LinkCoefficients {
        rho: p.rho[l],
        alpha,
        mu_near: p.node_mass[l],
        mu_far: p.node_mass[l + 1],
    };
    crate::effect_terms::link_rows(p.kind(l), p.kind(l + 1), node_width(l, p.links), &k, dir)
}

/// Link `l`'s row (37) exchanged for its stretch balance with zero tension
/// ([`super::slack`]): c E_x + s E_y, E = H'_{l+1} + H_l - (rho/6)(X_{l+1} - X_l).
fn slack_row(p: &ChainProps, l: usize, [c, s]: [f64; 2], row: &mut [f64; MAX_COLS]) {
    let (near, far) = (p.kind(l), p.kind(l + 1));
    let w = node_width(l, p.links);
    let r6 = p.rho[l] * SIXTH;
    *row = [0.0; MAX_COLS];
    if let Some(h) = far.h_col() {
        row[w + h] = c;
        row[w + h + 1] = s;
    }
    if let Some(h) = near.h_col() {
        row[h] = c;
        row[h + 1] = s;
    }
    if let Some(x) = far.x_col() {
        let k = r6 + p.node_mass[l + 1];
        row[w + x] = -c * k;
        row[w + x + 1] = -s * k;
    }
    if let Some(x) = near.x_col() {
        // A free left end's H_l is mu X_l - G_l.
        let k = r6
            + if near == NodeKind::Free {
                p.node_mass[l]
            } else {
                0.0
            };
        row[x] = c * k;
        row[x + 1] = s * k;
    }
}

/// A resting node's Y column exchanged for its bed reaction's
/// ([`crate::effect_terms::contact_columns`]).
fn contact_columns(
    p: &ChainProps,
    l: usize,
    dir: [f64; 2],
    slack: bool,
    contact: &[bool],
    rows: &mut [[f64; MAX_COLS]; 4],
) {
    crate::effect_terms::contact_columns(
        p.kind(l),
        p.kind(l + 1),
        node_width(l, p.links),
        dir,
        slack,
        [contact[l], contact[l + 1]],
        rows,
    );
}

/// The generic kernel for chains with effects ([`crate::effects`]).
#[derive(Clone, Debug)]
pub struct EffectKernel {
    props: ChainProps,
    terms: usize,
    frozen: Frozen,
    /// The orders' buffers, as the seed's kernel has them.
    work: OrderBuffers,
    /// n n^T series of each link, `nn[l*(M+1) + r]` = (xx, xy, yy).
    nn: Vec<[f64; 3]>,
    /// Drag's series, when on.
    drag: Option<DragState>,
    /// Stretch forces E_lr of each link ([`super::slack`]): `ex[l*(M+1) + r]`; empty
    /// without one-sided constraints.
    ex: Vec<f64>,
    ey: Vec<f64>,
}

impl EffectKernel {
    /// Buffers for `props`' chain and M = `terms`; nothing is allocated after this.
    pub fn new(props: ChainProps, terms: usize) -> Self {
        let n = props.links;
        let f = terms + 1;
        Self {
            frozen: Frozen::new(n),
            work: OrderBuffers::new(n, terms),
            nn: vec![[0.0; 3]; n * f],
            drag: (!props.drag_n.is_empty()).then(|| DragState::new(&props, terms)),
            ex: vec![0.0; if props.unilateral() { n * f } else { 0 }],
            ey: vec![0.0; if props.unilateral() { n * f } else { 0 }],
            props,
            terms,
        }
    }

    /// The kernel of `model` with M = `terms`.
    pub fn for_model(model: &Model, terms: usize) -> Self {
        Self::new(ChainProps::of(model), terms)
    }

    /// The chain's properties.
    pub fn props(&self) -> &ChainProps {
        &self.props
    }

    /// Sets the directions and the frozen loads from node positions, and factorises, with
    /// the resting nodes `contact` and the slack links `slack` (empty: none).
    fn prepare(
        &mut self,
        pos: impl Fn(usize) -> [f64; 2],
        contact: &[bool],
        slack: &[bool],
    ) -> Result<(), KernelError> {
        let n = self.props.links;
        for l in 0..n {
            let (p0, p1) = (pos(l), pos(l + 1));
            let inv_a = self.props.inv_a[l];
            self.work.dirs[l] = [(p1[0] - p0[0]) * inv_a, (p1[1] - p0[1]) * inv_a];
        }
        self.frozen.update(&self.props, |k| pos(k)[1]);
        if contact.is_empty() {
            // No one-sided constraint: the rows as they are.
            for l in 0..n {
                let rows = link_rows(&self.props, self.frozen.alpha[l], l, self.work.dirs[l]);
                self.work.lu.set_link(l, &rows);
            }
        } else {
            for l in 0..n {
                let rows = self.rows(l, contact, slack).1;
                self.work.lu.set_link(l, &rows);
            }
        }
        self.work.lu.factor()?;
        Ok(())
    }

    /// Link l's rows before and after the resting nodes' columns are exchanged for their
    /// reactions (the first keeps the Y columns, whose known values go to the right side).
    fn rows(
        &self,
        l: usize,
        contact: &[bool],
        slack: &[bool],
    ) -> ([[f64; MAX_COLS]; 4], [[f64; MAX_COLS]; 4]) {
        let mut rows = link_rows(&self.props, self.frozen.alpha[l], l, self.work.dirs[l]);
        let loose = slack.get(l).copied().unwrap_or(false);
        if loose {
            slack_row(&self.props, l, self.work.dirs[l], &mut rows[3]);
        }
        let plain = rows;
        if !contact.is_empty() {
            contact_columns(&self.props, l, self.work.dirs[l], loose, contact, &mut rows);
        }
        (plain, rows)
    }

    /// Kinetic energy (J) of node velocities `vel` with the inertia of the last
    /// [`EffectKernel::prepare`]: each link's consistent mass (and its normal added mass),
    /// the point masses.
    fn kinetic_energy(&self, vel: impl Fn(usize) -> [f64; 2]) -> f64 {
        let p = &self.props;
        let e = crate::effect_terms::kinetic_energy(
            &p.rho,
            &self.frozen.alpha,
            &self.work.dirs,
            &p.node_mass,
            vel,
        );
        e * p.reference_mass
    }

    /// Adds to link l's right sides the terms of a prescribed end's known second
    /// derivatives (or velocities) `(xa, ya)`: `near` for node l, else node l+1.
    fn add_prescribed(&self, r: &mut [f64; 4], l: usize, near: bool, xa: f64, ya: f64) {
        let (rho, alpha) = (self.props.rho[l], self.frozen.alpha[l]);
        add_prescribed_terms(r, near, rho, alpha, self.work.dirs[l], xa, ya);
    }

    /// A prescribed end's known acceleration (or, in an impact, velocity jump) `xa` in link
    /// l's rows ([`Self::add_prescribed`]); for a slack link, whose row (37) is its stretch
    /// balance instead ([`super::slack`]), with the end's share of the link's consistent
    /// mass along it, -(near end) or +(far end) rho/6 d . xa, in place of row (37)'s terms.
    fn add_prescribed_end(
        &self,
        r: &mut [f64; 4],
        l: usize,
        near: bool,
        xa: [f64; 2],
        slack: bool,
    ) {
        let r3 = r[3];
        self.add_prescribed(r, l, near, xa[0], xa[1]);
        if slack {
            let [c, s] = self.work.dirs[l];
            let share = self.props.rho[l] * SIXTH * (c * xa[0] + s * xa[1]);
            r[3] = if near { r3 - share } else { r3 + share };
        }
    }

    /// Velocities of minimum kinetic energy (links, added mass and point masses) consistent
    /// with the prescribed ends' velocities and the constraints (16) at `nodes`: the
    /// velocities an impulsive start from rest produces (Kelvin's theorem). The impulse
    /// problem is the subinterval's system with the accelerations replaced by velocities,
    /// the pin forces by pin impulses and no lower-order terms. The one least-energy start
    /// of every run, the seed's chain included (with its uniform links the same numbers to
    /// the last bit as the seed's own solve gave). A free end's velocity is solved for;
    /// `left`/`right` of a free end are ignored.
    pub fn impulse_velocities(
        &mut self,
        nodes: &[[f64; 2]],
        left_velocity: [f64; 2],
        right_velocity: [f64; 2],
    ) -> Result<Vec<[f64; 2]>, KernelError> {
        let n = self.props.links;
        self.prepare(|k| nodes[k], &[], &[])?;
        self.work.rhs.fill(0.0);
        let mut first = [0.0; 4];
        if self.props.kind(0) == NodeKind::Prescribed {
            self.add_prescribed(&mut first, 0, true, left_velocity[0], left_velocity[1]);
        }
        let mut last = [0.0; 4];
        if self.props.kind(n) == NodeKind::Prescribed {
            self.add_prescribed(
                &mut last,
                n - 1,
                false,
                right_velocity[0],
                right_velocity[1],
            );
        }
        for i in 0..4 {
            self.work.rhs[i] += first[i];
            self.work.rhs[4 * (n - 1) + i] += last[i];
        }
        self.work.lu.solve(&self.work.rhs, &mut self.work.sol);
        Ok((0..=n)
            .map(|k| match self.props.kind(k) {
                NodeKind::Prescribed if k == 0 => left_velocity,
                NodeKind::Prescribed => right_velocity,
                kind => {
                    let x = kind.x_col().unwrap_or(0);
                    [self.work.sol[k][x], self.work.sol[k][x + 1]]
                }
            })
            .collect())
    }
}

impl EffectKernel {
    /// The impact at the start of the subinterval in `s` ([`Kernel::impact`]): the rounds
    /// of [`crate::jump::least_energy_jump`] on this kernel's matrix.
    fn impact_jump(
        &mut self,
        s: SeriesMut<'_>,
        cause: Impact,
        work: JumpWork<'_>,
    ) -> Result<Impulses, KernelError> {
        let (n, m) = (self.props.links, self.terms);
        if s.pos[0].len() != (n + 1) * (m + 3)
            || s.one_sided.contact.len() != n + 1
            || s.one_sided.slack.len() != n
        {
            return Err(KernelError::Shape { links: n, terms: m });
        }
        crate::jump::least_energy_jump(self, s, cause, m, work)
    }

    /// The velocities a run starts from with one-sided constraints, at `nodes`: with
    /// `given` velocities, those changed by the least kinetic energy of the change; without,
    /// the velocities of least kinetic energy with the prescribed ends' `ends` velocities;
    /// either way such that the nodes at the bed ([`super::seabed::rests_at_start`]) keep on
    /// it and the links at their length, one-sided ([`Impact::Start`]: a node the start
    /// would pull into the bed lifts off, with slack links a link it would push goes slack).
    /// The stepper's start does the same from these and changes nothing. Allocates its
    /// series (set-up only).
    pub fn start_velocities(
        &mut self,
        nodes: &[[f64; 2]],
        given: Option<&[[f64; 2]]>,
        ends: [[f64; 2]; 2],
    ) -> Result<Vec<[f64; 2]>, KernelError> {
        let n = self.props.links;
        let mut series = Series::new(n, self.terms, false).with_unilateral();
        series.step = 1.0;
        let pl = series.position_len();
        for k in 0..=n {
            series.pos[0][k * pl] = nodes[k][0];
            series.pos[1][k * pl] = nodes[k][1];
            let v = given.map_or([0.0; 2], |g| g[k]);
            series.pos[0][k * pl + 1] = v[0];
            series.pos[1][k * pl + 1] = v[1];
            if let Some(b) = self
                .props
                .bed
                .filter(|_| self.props.rests_at_start(k, nodes[k][1]))
            {
                series.one_sided.contact[k] = true;
                series.pos[1][k * pl] = b;
            }
        }
        let [left, right] = match given {
            Some(_) => [[0.0; 2]; 2],
            None => ends,
        };
        let mut work = JumpBuffers::new(n);
        self.impact_jump(series.view(), Impact::Start { left, right }, work.work())?;
        Ok((0..=n)
            .map(|k| [series.pos[0][k * pl + 1], series.pos[1][k * pl + 1]])
            .collect())
    }
}

impl crate::jump::JumpKernel for EffectKernel {
    fn jump_links(&self) -> usize {
        self.props.links
    }
    fn node_kind(&self, k: usize) -> NodeKind {
        self.props.kind(k)
    }
    fn reference_mass(&self) -> f64 {
        self.props.reference_mass
    }
    fn link_length(&self, l: usize) -> f64 {
        self.props.a[l]
    }
    fn bed(&self) -> Option<f64> {
        self.props.bed
    }
    fn slack_on(&self) -> bool {
        self.props.restitution.is_some()
    }
    fn factor_at(
        &mut self,
        x: &[f64],
        y: &[f64],
        contact: &[bool],
        slack: &[bool],
    ) -> Result<(), KernelError> {
        let pl = self.terms + 3;
        self.prepare(|k| [x[k * pl], y[k * pl]], contact, slack)
    }
    fn dir(&self, l: usize) -> [f64; 2] {
        self.work.dirs[l]
    }
    fn plain_rows(&self, l: usize, slack: bool) -> [[f64; MAX_COLS]; 4] {
        let mut rows = link_rows(&self.props, self.frozen.alpha[l], l, self.work.dirs[l]);
        if slack {
            slack_row(&self.props, l, self.work.dirs[l], &mut rows[3]);
        }
        rows
    }
    fn add_prescribed_end(
        &self,
        r: &mut [f64; 4],
        l: usize,
        near: bool,
        xa: [f64; 2],
        slack: bool,
    ) {
        EffectKernel::add_prescribed_end(self, r, l, near, xa, slack)
    }
    fn set_rhs(&mut self, l: usize, r: [f64; 4]) {
        self.work.rhs[4 * l..4 * l + 4].copy_from_slice(&r);
    }
    fn solve_jump(&mut self) {
        self.work.lu.solve(&self.work.rhs, &mut self.work.sol);
    }
    fn sol(&self, k: usize) -> [f64; 4] {
        self.work.sol[k]
    }
    fn kinetic_energy(&self, vel: impl Fn(usize) -> [f64; 2]) -> f64 {
        EffectKernel::kinetic_energy(self, vel)
    }
    /// Link l's tension impulse over R after a jump's solve, from its
    /// stretch balance ([`super::slack`]) with the velocity jumps `jump`.
    fn tension_impulse(&self, l: usize, contact: &[bool], jump: &[[f64; 2]]) -> f64 {
        let (k0, k1) = (l, l + 1);
        let near = match self.props.kind(k0) {
            NodeKind::Free => [
                self.props.node_mass[k0] * jump[k0][0],
                self.props.node_mass[k0] * jump[k0][1],
            ],
            _ => [self.work.sol[k0][0], self.work.sol[k0][1]],
        };
        let mu = self.props.node_mass[k1];
        let mut far = [-mu * jump[k1][0], -mu * jump[k1][1]];
        if let Some(h) = self.props.kind(k1).h_col() {
            far[0] += self.work.sol[k1][h];
            far[1] += self.work.sol[k1][h + 1];
        }
        if let Some(x) = self.props.kind(k1).x_col().filter(|_| contact[k1]) {
            far[1] += self.work.sol[k1][x + 1];
        }
        let r6 = self.props.rho[l] * SIXTH;
        let [c, sn] = self.work.dirs[l];
        let ex = far[0] + near[0] - r6 * (jump[k1][0] - jump[k0][0]);
        let ey = far[1] + near[1] - r6 * (jump[k1][1] - jump[k0][1]);
        0.5 * (c * ex + sn * ey)
    }
}

impl Kernel for EffectKernel {
    type Shape = Dynamic;
    fn shape(&self) -> Dynamic {
        Dynamic {
            links: self.props.links,
            terms: self.terms,
        }
    }
    fn links(&self) -> usize {
        self.props.links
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

    fn impact(
        &mut self,
        s: SeriesMut<'_>,
        cause: Impact,
        work: JumpWork<'_>,
    ) -> Result<Impulses, KernelError> {
        self.impact_jump(s, cause, work)
    }

    fn solve(&mut self, c: &LinkConstants, s: SeriesMut<'_>) -> Result<(), KernelError> {
        self.solve_terms(c, s, self.terms).map(|_| ())
    }

    fn solve_terms(
        &mut self,
        _c: &LinkConstants,
        s: SeriesMut<'_>,
        terms: usize,
    ) -> Result<usize, KernelError> {
        let m = terms.min(self.terms);
        // Compiled twice: without one-sided constraints the loops carry none of their code.
        if s.one_sided.contact.is_empty() {
            self.solve_orders::<false>(s, m)?;
        } else {
            self.solve_orders::<true>(s, m)?;
        }
        Ok(m)
    }
}

impl EffectKernel {
    /// The `terms` + 1 solves of a subinterval ([`Kernel::solve_terms`]; M + 1 for
    /// [`Kernel::solve`]), with one-sided constraints when `UNILATERAL`: the shapes
    /// checked, the matrix of the subinterval's start factorised, then for each order j
    /// the right sides of every link (each effect's terms from its module), one
    /// substitution, the nodes' unknowns and the links' forces.
    fn solve_orders<const UNILATERAL: bool>(
        &mut self,
        mut s: SeriesMut<'_>,
        terms: usize,
    ) -> Result<(), KernelError> {
        let (n, m) = (self.props.links, self.terms);
        self.check_shape::<UNILATERAL>(&s)?;
        let pl = m + 3;
        self.prepare(
            |k| [s.pos[0][k * pl], s.pos[1][k * pl]],
            s.one_sided.contact,
            s.one_sided.slack,
        )?;
        let c = OrderConstants {
            t2: s.step * s.step,
            inv_r: 1.0 / self.props.reference_mass,
            inv_t: 1.0 / s.step,
            loads: !s.load[0].is_empty(),
            forces: !s.points[0].is_empty(),
            added: self.frozen.alpha.iter().any(|&a| a != 0.0),
        };
        self.start_orders(&s);
        for j in 0..=terms {
            if let Some(d) = &mut self.drag {
                d.relative_velocities(
                    self.props.current.as_ref(),
                    &*s.pos[0],
                    &*s.pos[1],
                    j,
                    c.inv_t,
                )?;
            }
            for l in 0..n {
                let r = self.link_right_sides::<UNILATERAL>(&s, &c, l, j)?;
                self.work.rhs[4 * l..4 * l + 4].copy_from_slice(&r);
            }
            self.work.lu.solve(&self.work.rhs, &mut self.work.sol);
            let inv_phi = 1.0 / phi2(j);
            for k in 0..=n {
                self.node_unknowns::<UNILATERAL>(&mut s, &c, k, j, inv_phi);
            }
            for l in 0..n {
                self.link_forces::<UNILATERAL>(&mut s, &c, l, j);
            }
        }
        if let Some(d) = &self.drag {
            // The branches used, for the residual check and the crossing search.
            d.record_signs(s.drag.signs);
        }
        Ok(())
    }

    /// Whether the series have this kernel's sizes (and, with `UNILATERAL`, the active set
    /// and multipliers theirs).
    fn check_shape<const UNILATERAL: bool>(&self, s: &SeriesMut<'_>) -> Result<(), KernelError> {
        let (n, m) = (self.props.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let loads = !s.load[0].is_empty();
        let forces = !s.points[0].is_empty();
        if s.pos[0].len() != (n + 1) * pl
            || s.pos[1].len() != (n + 1) * pl
            || s.force[0].len() != (n + 1) * fl
            || s.force[1].len() != (n + 1) * fl
            || (loads && (s.load[0].len() != n * fl || s.load[1].len() != n * fl))
            || (forces && (s.points[0].len() != (n + 1) * fl || s.points[1].len() != (n + 1) * fl))
            || (self.drag.is_some() && s.drag.signs.len() != 4 * n)
        {
            return Err(KernelError::Shape { links: n, terms: m });
        }
        if UNILATERAL
            && (s.one_sided.contact.len() != n + 1
                || s.one_sided.slack.len() != n
                || s.one_sided.reaction.len() != (n + 1) * fl
                || s.one_sided.tension.len() != n * fl
                || self.ex.len() != n * fl)
        {
            return Err(KernelError::Shape { links: n, terms: m });
        }
        Ok(())
    }

    /// What every order reads before the first is solved: a prescribed end's scaled
    /// accelerations of every order (phi_{2j} times its position coefficient j + 2), each
    /// link's vector of orders 0 and 1, and the drag's series of t.
    fn start_orders(&mut self, s: &SeriesMut<'_>) {
        let (n, m) = (self.props.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        for k in [0, n] {
            if self.props.kind(k) == NodeKind::Prescribed {
                for j in 0..=m {
                    self.work.ax[k * fl + j] = phi2(j) * s.pos[0][k * pl + j + 2];
                    self.work.ay[k * fl + j] = phi2(j) * s.pos[1][k * pl + j + 2];
                }
            }
        }
        for l in 0..n {
            for i in 0..2 {
                self.work.da[l * pl + i] = s.pos[0][(l + 1) * pl + i] - s.pos[0][l * pl + i];
                self.work.db[l * pl + i] = s.pos[1][(l + 1) * pl + i] - s.pos[1][l * pl + i];
            }
        }
        if let Some(d) = &mut self.drag {
            d.start(s.t0, s.step);
        }
    }

    /// The point load G_kj of node k at order j (scaled): force less submerged weight
    /// ([`super::points::point_load`]).
    #[inline]
    fn node_load(&self, s: &SeriesMut<'_>, c: &OrderConstants, k: usize, j: usize) -> [f64; 2] {
        let fl = self.terms + 1;
        super::points::point_load(
            c.forces
                .then(|| [s.points[0][k * fl + j], s.points[1][k * fl + j]]),
            self.frozen.node_vert[k],
            j,
            c.t2,
            c.inv_r,
        )
    }

    /// The four right sides of link l at order j (35a, 35b, 35c, and 37 or a slack link's
    /// stretch balance): the frozen vertical load and its moment (buoyancy), the lower
    /// orders' Cauchy product of the moment equation, the distributed loads, the point
    /// loads, the added mass's known part, the drag, the prescribed ends' known terms.
    #[inline]
    fn link_right_sides<const UNILATERAL: bool>(
        &mut self,
        s: &SeriesMut<'_>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) -> Result<[f64; 4], KernelError> {
        let (n, m) = (self.props.links, self.terms);
        let (pl, fl) = (m + 3, m + 1);
        let loose = UNILATERAL && s.one_sided.slack[l];
        let inv_a = self.props.inv_a[l];
        if c.added {
            let da = &self.work.da[l * pl..(l + 1) * pl];
            let db = &self.work.db[l * pl..(l + 1) * pl];
            self.nn[l * fl + j] = normal_tensor(j, da, db, inv_a * inv_a);
        }
        let mut r = self.frozen_and_cauchy(c.t2, l, j);
        if c.loads {
            self.add_distributed_loads(&mut r, s, c, l, j);
        }
        self.add_point_loads(&mut r, s, c, l, j);
        self.add_added_mass(&mut r, l, j);
        self.add_drag(&mut r, s, c, l, j)?;
        r[3] = if loose {
            self.stretch_balance_known(s, c, l, j)
        } else {
            let da = &self.work.da[l * pl..(l + 1) * pl];
            let db = &self.work.db[l * pl..(l + 1) * pl];
            quad_sum(j, da, db) * (-phi2(j) * 0.5 * inv_a)
        };
        if l == 0 && self.props.kind(0) == NodeKind::Prescribed {
            self.add_prescribed_end(&mut r, l, true, [self.work.ax[j], self.work.ay[j]], loose);
        }
        if l + 1 == n && self.props.kind(n) == NodeKind::Prescribed {
            let xa = [self.work.ax[n * fl + j], self.work.ay[n * fl + j]];
            self.add_prescribed_end(&mut r, l, false, xa, loose);
        }
        Ok(r)
    }

    /// Link l's right sides of (35a-35c) at order j before the loads: the frozen vertical
    /// load T^2 P_l / R of (35b) at order 0, its moment -T^2 W_l dA_{lj} / (R a_l) and the
    /// lower orders' Cauchy product -sum_{r<j} [F_x,r dB_{l,j-r} - F_y,r dA_{l,j-r}] / a_l
    /// of (35c); row (37)'s side is left at zero.
    #[inline(always)]
    fn frozen_and_cauchy(&self, t2: f64, l: usize, j: usize) -> [f64; 4] {
        let (pl, fl) = (self.terms + 3, self.terms + 1);
        let inv_a = self.props.inv_a[l];
        let da = &self.work.da[l * pl..(l + 1) * pl];
        let db = &self.work.db[l * pl..(l + 1) * pl];
        let rb = if j == 0 {
            t2 * self.frozen.vert[l]
        } else {
            0.0
        };
        let mut rc = -t2 * self.frozen.vert_moment[l] * da[j] * inv_a;
        let mut cauchy = 0.0;
        for r in 0..j {
            cauchy += self.work.fx[l * fl + r] * db[j - r] - self.work.fy[l * fl + r] * da[j - r];
        }
        rc -= cauchy * inv_a;
        [0.0, rb, rc, 0.0]
    }

    /// The distributed loads of link l at order j in (35a-35c): -T^2 Q_lj a_l / R,
    /// T^2 P_lj a_l / R and their moment -T^2 M_lj / (R a_l), M_lj = (a_l/2) sum_r (Q_r
    /// dB_{l,j-r} + P_r dA_{l,j-r}) (34e-34f).
    #[inline(always)]
    fn add_distributed_loads(
        &self,
        r: &mut [f64; 4],
        s: &SeriesMut<'_>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) {
        let (pl, fl) = (self.terms + 3, self.terms + 1);
        let (t2, inv_r, a) = (c.t2, c.inv_r, self.props.a[l]);
        let da = &self.work.da[l * pl..(l + 1) * pl];
        let db = &self.work.db[l * pl..(l + 1) * pl];
        let q = &s.load[0][l * fl..(l + 1) * fl];
        let p = &s.load[1][l * fl..(l + 1) * fl];
        r[0] -= t2 * q[j] * a * inv_r;
        r[1] += t2 * p[j] * a * inv_r;
        let mut moment = 0.0;
        for i in 0..=j {
            moment += q[i] * db[j - i] + p[i] * da[j - i];
        }
        r[2] -= t2 * moment * 0.5 * inv_r;
    }

    /// The point loads G of order j in link l's rows (35a-35c): the far node's (interior
    /// or free) in H'_{l+1} and its moment, and a free near end's, H_l = mu_l X_l - G_l.
    #[inline(always)]
    fn add_point_loads(
        &self,
        r: &mut [f64; 4],
        s: &SeriesMut<'_>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) {
        let (k0, k1) = (l, l + 1);
        let [cl, sl] = self.work.dirs[l];
        if self.props.kind(k1).moves() {
            let [gx, gy] = self.node_load(s, c, k1, j);
            r[0] -= gx;
            r[1] -= gy;
            r[2] -= sl * gx - cl * gy;
        }
        if self.props.kind(k0) == NodeKind::Free {
            let [gx, gy] = self.node_load(s, c, k0, j);
            r[0] -= gx;
            r[1] -= gy;
        }
    }

    /// The added mass's known part in (35a, 35b) at order j: alpha (N S)/2 with n n^T of
    /// orders r >= 1 times the known S_{j-r} ([`super::added_mass::known_part`]).
    #[inline(always)]
    fn add_added_mass(&self, r: &mut [f64; 4], l: usize, j: usize) {
        let fl = self.terms + 1;
        let (k0, k1) = (l, l + 1);
        let alpha = self.frozen.alpha[l];
        if alpha != 0.0 {
            let [sx, sy] = super::added_mass::known_part(
                &self.nn[l * fl..(l + 1) * fl],
                [
                    &self.work.ax[k0 * fl..(k0 + 1) * fl],
                    &self.work.ay[k0 * fl..(k0 + 1) * fl],
                ],
                [
                    &self.work.ax[k1 * fl..(k1 + 1) * fl],
                    &self.work.ay[k1 * fl..(k1 + 1) * fl],
                ],
                j,
            );
            r[0] += 0.5 * alpha * sx;
            r[1] += 0.5 * alpha * sy;
        }
    }

    /// The drag on link l at order j, explicit, in (35a-35c) ([`super::drag`]): its force
    /// -T^2 (f_x, f_y) / R and moment -T^2 m / (R a_l).
    #[inline(always)]
    fn add_drag(
        &mut self,
        r: &mut [f64; 4],
        s: &SeriesMut<'_>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) -> Result<(), KernelError> {
        let pl = self.terms + 3;
        let (t2, inv_r) = (c.t2, c.inv_r);
        let (a, inv_a) = (self.props.a[l], self.props.inv_a[l]);
        let da = &self.work.da[l * pl..(l + 1) * pl];
        let db = &self.work.db[l * pl..(l + 1) * pl];
        if let Some(d) = &mut self.drag {
            let wet = self.frozen.wet[l];
            let (cn, ct) = (self.props.drag_n[l] * wet, self.props.drag_t[l] * wet);
            if cn != 0.0 || ct != 0.0 {
                let [fx, fy, mo] = d.link_order(l, j, s.drag.zero, (da, db, inv_a), (cn, ct, a))?;
                r[0] -= t2 * fx * inv_r;
                r[1] -= t2 * fy * inv_r;
                r[2] -= t2 * mo * inv_r * inv_a;
            }
        }
        Ok(())
    }

    /// A slack link's right side in place of (37) at order j: its stretch balance with
    /// zero tension ([`super::slack`]), the lower orders of E . d, the vertical load's
    /// shares and the point loads of the far node and of a free near end.
    #[inline(always)]
    fn stretch_balance_known(
        &self,
        s: &SeriesMut<'_>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) -> f64 {
        let (pl, fl) = (self.terms + 3, self.terms + 1);
        let (k0, k1) = (l, l + 1);
        let [cl, sl] = self.work.dirs[l];
        let da = &self.work.da[l * pl..(l + 1) * pl];
        let db = &self.work.db[l * pl..(l + 1) * pl];
        let mut rd = super::slack::stretch_balance_known(
            [
                &self.ex[l * fl..(l + 1) * fl],
                &self.ey[l * fl..(l + 1) * fl],
            ],
            [da, db],
            j,
            c.t2 * (self.frozen.vert[l] - 2.0 * self.frozen.vert_moment[l]),
        ) * self.props.inv_a[l];
        if self.props.kind(k1).moves() {
            let [gx, gy] = self.node_load(s, c, k1, j);
            rd -= cl * gx + sl * gy;
        }
        if self.props.kind(k0) == NodeKind::Free {
            let [gx, gy] = self.node_load(s, c, k0, j);
            rd += cl * gx + sl * gy;
        }
        rd
    }

    /// Node k's unknowns of order j from the solution: its accelerations (a resting node's
    /// Y column holds its bed reaction), its pin force (a free end's from its balance).
    #[inline]
    fn node_unknowns<const UNILATERAL: bool>(
        &mut self,
        s: &mut SeriesMut<'_>,
        c: &OrderConstants,
        k: usize,
        j: usize,
        inv_phi: f64,
    ) {
        let (pl, fl) = (self.terms + 3, self.terms + 1);
        let contact = |k: usize| UNILATERAL && s.one_sided.contact[k];
        let u = self.work.sol[k];
        let kind = self.props.kind(k);
        // The bed's reaction of a resting node, in its Y column.
        let mut bed = 0.0;
        if let Some(x) = kind.x_col() {
            let (xa, mut ya) = (u[x], u[x + 1]);
            if contact(k) {
                bed = ya;
                ya = 0.0;
            }
            self.work.ax[k * fl + j] = xa;
            self.work.ay[k * fl + j] = ya;
            s.pos[0][k * pl + j + 2] = xa * inv_phi;
            s.pos[1][k * pl + j + 2] = ya * inv_phi;
        }
        if UNILATERAL {
            s.one_sided.reaction[k * fl + j] = bed;
        }
        match kind {
            NodeKind::Free => {
                // The end's pin force from its own balance (free_end).
                let [gx, gy] = self.node_load(s, c, k, j);
                let [h, v] = super::free_end::pin_force(
                    [gx, gy + bed],
                    self.props.node_mass[k],
                    [self.work.ax[k * fl + j], self.work.ay[k * fl + j]],
                    k == 0,
                );
                s.force[0][k * fl + j] = h;
                s.force[1][k * fl + j] = v;
            }
            _ => {
                s.force[0][k * fl + j] = u[0];
                s.force[1][k * fl + j] = u[1];
            }
        }
    }

    /// Link l's effective far forces F of order j (35c), its vector's order j + 2 and, with
    /// one-sided constraints, its stretch force and mean tension ([`super::slack`]).
    #[inline]
    fn link_forces<const UNILATERAL: bool>(
        &mut self,
        s: &mut SeriesMut<'_>,
        c: &OrderConstants,
        l: usize,
        j: usize,
    ) {
        let (pl, fl) = (self.terms + 3, self.terms + 1);
        let t2 = c.t2;
        let (k0, k1) = (l, l + 1);
        let inertia = self.props.rho[l] + self.frozen.alpha[l];
        // H'_{l+1}: the far node's force as link l sees it.
        let (mut hx, mut hy) = (s.force[0][k1 * fl + j], s.force[1][k1 * fl + j]);
        if self.props.kind(k1) == NodeKind::Interior {
            let [gx, gy] = self.node_load(s, c, k1, j);
            let mu = self.props.node_mass[k1];
            hx += gx - mu * self.work.ax[k1 * fl + j];
            hy += gy - mu * self.work.ay[k1 * fl + j];
            if UNILATERAL {
                hy += s.one_sided.reaction[k1 * fl + j];
            }
        }
        self.work.fx[l * fl + j] =
            hx - inertia * (2.0 * self.work.ax[k1 * fl + j] + self.work.ax[k0 * fl + j]) * SIXTH;
        self.work.fy[l * fl + j] =
            hy - inertia * (2.0 * self.work.ay[k1 * fl + j] + self.work.ay[k0 * fl + j]) * SIXTH;
        let i = j + 2;
        self.work.da[l * pl + i] = s.pos[0][k1 * pl + i] - s.pos[0][k0 * pl + i];
        self.work.db[l * pl + i] = s.pos[1][k1 * pl + i] - s.pos[1][k0 * pl + i];
        if UNILATERAL {
            // The stretch force E_lj and the mean tension's order j (slack).
            let r6 = self.props.rho[l] * SIXTH;
            let ex = hx + s.force[0][k0 * fl + j]
                - r6 * (self.work.ax[k1 * fl + j] - self.work.ax[k0 * fl + j]);
            let ey = hy + s.force[1][k0 * fl + j]
                - r6 * (self.work.ay[k1 * fl + j] - self.work.ay[k0 * fl + j]);
            self.ex[l * fl + j] = ex;
            self.ey[l * fl + j] = ey;
            let e = super::slack::stretch_projection(
                [
                    &self.ex[l * fl..(l + 1) * fl],
                    &self.ey[l * fl..(l + 1) * fl],
                ],
                [&self.work.da[l * pl..], &self.work.db[l * pl..]],
                j,
                t2 * (self.frozen.vert[l] - 2.0 * self.frozen.vert_moment[l]),
            );
            s.one_sided.tension[l * fl + j] = 0.5 * e * self.props.inv_a[l];
        }
    }
}

/// The constants of one subinterval's orders: T^2, 1/R, 1/T, and which of the series'
/// optional parts are present.
struct OrderConstants {
    t2: f64,
    inv_r: f64,
    inv_t: f64,
    loads: bool,
    forces: bool,
    added: bool,
}

/// Buffers of [`residual`], allocated once: the frozen loads and the drag's check.
#[derive(Clone, Debug)]
pub struct ResidualWork {
    frozen: Frozen,
    /// The drag's buffers, when the chain has drag.
    pub drag: Option<DragCheck>,
}

impl ResidualWork {
    pub fn new(props: &ChainProps, terms: usize) -> Self {
        Self {
            frozen: Frozen::new(props.links),
            drag: (!props.drag_n.is_empty())
                .then(|| DragCheck::new(props.current.as_ref(), props.links, terms)),
        }
    }
}

/// The residuals of a solved subinterval at tau = 1 for a chain with effects: as
/// [`crate::stepper::residual`] (length, rate, moment), with each link's own length and
/// the effects' terms in the moment equation (35c) as this module's docs write it, and
/// (35a, 35b) as `force`. With drag, the drag at tau = 1 is the closed form of
/// [`super::drag`] at that instant's relative velocities and signs, not the series: what
/// the truncated series or a wrong branch miss shows here. The frozen loads are taken,
/// like the kernel's, at the subinterval's start.
pub fn residual(props: &ChainProps, series: &Series, work: &mut ResidualWork) -> Residual {
    let ResidualWork { frozen, drag } = work;
    frozen.update(props, |k| series.pos[1][k * series.position_len()]);
    let mut balance = EffectBalance {
        end: AtEnd::new(props, series, frozen),
        drag: drag.as_mut(),
    };
    let shape = Dynamic {
        links: series.links,
        terms: series.terms,
    };
    residual_over(shape, series, &mut balance)
}

/// The effects' link balance at tau = 1 ([`LinkBalance`]): [`AtEnd`]'s balances and, with
/// drag, the drag's closed form.
struct EffectBalance<'a> {
    end: AtEnd<'a>,
    drag: Option<&'a mut DragCheck>,
}

impl LinkBalance for EffectBalance<'_> {
    #[inline(always)]
    fn scale_floor(&self) -> f64 {
        self.end.t2 * self.end.props.gravity
    }

    #[inline(always)]
    fn inv_length_squared(&self, l: usize) -> f64 {
        let inv_a = self.end.props.inv_a[l];
        inv_a * inv_a
    }

    #[inline(always)]
    fn balance(&mut self, l: usize, left: &NodeAtEnd, right: &NodeAtEnd) -> [f64; 3] {
        let mut balance = self.end.link_balance(l, left, right);
        if let Some(check) = self.drag.as_deref_mut() {
            self.end.add_drag(check, &mut balance, l, left, right);
        }
        balance
    }

    fn checks_force(&self) -> bool {
        self.drag.is_some() || self.end.frozen.alpha.iter().any(|&a| a != 0.0)
    }
}

/// What the residual's steps read: the chain, the solved series, the frozen loads and the
/// subinterval's constants T^2, 1/R, 1/T and the time at tau = 1.
struct AtEnd<'a> {
    props: &'a ChainProps,
    series: &'a Series,
    frozen: &'a Frozen,
    t2: f64,
    inv_r: f64,
    inv_t: f64,
    t_end: f64,
    fl: usize,
    loads: bool,
    forces: bool,
}

impl<'a> AtEnd<'a> {
    #[inline(always)]
    fn new(props: &'a ChainProps, series: &'a Series, frozen: &'a Frozen) -> Self {
        let t = series.step;
        Self {
            props,
            series,
            frozen,
            t2: t * t,
            inv_r: 1.0 / props.reference_mass,
            inv_t: 1.0 / t,
            t_end: series.t0 + t,
            fl: series.force_len(),
            loads: !series.load[0].is_empty(),
            forces: !series.points.force[0].is_empty(),
        }
    }

    /// The point load G_k of node k at tau = 1 (scaled): force less submerged weight.
    #[inline(always)]
    fn node_load(&self, k: usize) -> [f64; 2] {
        let (t2, fl) = (self.t2, self.fl);
        let (mut gx, mut gy) = (0.0, -t2 * self.frozen.node_vert[k]);
        if self.forces {
            gx += t2 * horner(&self.series.points.force[0][k * fl..(k + 1) * fl], 1.0) * self.inv_r;
            gy += t2 * horner(&self.series.points.force[1][k * fl..(k + 1) * fl], 1.0) * self.inv_r;
        }
        [gx, gy]
    }

    /// The far node's force as link l sees it at tau = 1: H'_{l+1} = H_{l+1} + G_{l+1} -
    /// mu_{l+1} X_{l+1} at an interior node (with a resting node's bed reaction), else
    /// H_{l+1}.
    #[inline(always)]
    fn far_force(&self, l: usize, right: &NodeAtEnd) -> [f64; 2] {
        let (props, series) = (self.props, self.series);
        let k1 = l + 1;
        let (mut hx, mut hy) = (right.force[0], right.force[1]);
        if props.kind(k1) == NodeKind::Interior {
            let [gx, gy] = self.node_load(k1);
            let mu = props.node_mass[k1];
            let [ax, ay] = right.acceleration();
            hx += gx - mu * ax;
            hy += gy - mu * ay;
            if !series.one_sided.reaction.is_empty() {
                let fl = self.fl;
                hy += series.one_sided.reaction[k1 * fl..(k1 + 1) * fl]
                    .iter()
                    .sum::<f64>();
            }
        }
        [hx, hy]
    }

    /// Link l's balances at tau = 1 without the drag: (35a, 35b) as H'_{l+1} - H_l -
    /// rho S/2 - alpha (N S)/2 + T^2 (Q, -P)/R, and the moment equation (35c) over R a_l,
    /// with the frozen vertical load, its moment and the distributed loads.
    #[inline(always)]
    fn link_balance(&self, l: usize, left: &NodeAtEnd, right: &NodeAtEnd) -> [f64; 3] {
        let (props, series, frozen) = (self.props, self.series, self.frozen);
        let (t2, inv_r, fl) = (self.t2, self.inv_r, self.fl);
        let (a, inv_a) = (props.a[l], props.inv_a[l]);
        let d = left.link_to(right);
        let [hx, hy] = self.far_force(l, right);
        // The near node's force as link l sees it: -(H_l, V_l) (for a free left end, the
        // series already hold mu X - G).
        let [h0, v0] = left.force;
        let (ra, la) = (right.acceleration(), left.acceleration());
        let rho = props.rho[l];
        let alpha = frozen.alpha[l];
        let inertia = rho + alpha;
        let fx = hx - inertia * (2.0 * ra[0] + la[0]) * SIXTH;
        let fy = hy - inertia * (2.0 * ra[1] + la[1]) * SIXTH;
        let mut moment =
            (d[1] * fx - d[0] * fy) * inv_a + t2 * frozen.vert_moment[l] * d[0] * inv_a;
        let sx = la[0] + ra[0];
        let sy = la[1] + ra[1];
        let (c, sn) = (d[0] * inv_a, d[1] * inv_a);
        let (nxx, nxy, nyy) = (sn * sn, -c * sn, c * c);
        let mut fa = hx - h0 - 0.5 * rho * sx - 0.5 * alpha * (nxx * sx + nxy * sy);
        let mut fb =
            hy - v0 - 0.5 * rho * sy - 0.5 * alpha * (nxy * sx + nyy * sy) - t2 * frozen.vert[l];
        if self.loads {
            let q = horner(&series.load[0][l * fl..(l + 1) * fl], 1.0);
            let p = horner(&series.load[1][l * fl..(l + 1) * fl], 1.0);
            moment += 0.5 * t2 * inv_r * (q * d[1] + p * d[0]);
            fa += t2 * q * a * inv_r;
            fb -= t2 * p * a * inv_r;
        }
        [fa, fb, moment]
    }

    /// The drag's increments of link l's balances (35a, 35b) and moment (35c) at tau = 1,
    /// in closed form at that instant's relative velocities
    /// ([`DragCheck::link_at_end`]).
    #[inline(always)]
    fn add_drag(
        &self,
        check: &mut DragCheck,
        balance: &mut [f64; 3],
        l: usize,
        left: &NodeAtEnd,
        right: &NodeAtEnd,
    ) {
        let props = self.props;
        let (a, inv_a) = (props.a[l], props.inv_a[l]);
        let wet = self.frozen.wet[l];
        let (cn, ct) = (props.drag_n[l] * wet, props.drag_t[l] * wet);
        if cn != 0.0 || ct != 0.0 {
            let d = left.link_to(right);
            let (x, y) = (0, 1);
            let [dfa, dfb, dm] = check.link_at_end(
                props.current.as_ref(),
                self.t_end,
                [
                    [left.at_one[x][1], left.at_one[y][0], left.at_one[y][1]],
                    [right.at_one[x][1], right.at_one[y][0], right.at_one[y][1]],
                ],
                [d[0] * inv_a, d[1] * inv_a],
                (cn, ct, a, inv_a),
                (self.t2, self.inv_r, self.inv_t),
            );
            balance[0] += dfa;
            balance[1] += dfb;
            balance[2] += dm;
        }
    }
}
