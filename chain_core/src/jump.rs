//! The velocity jump of an impact, for every kernel that has one-sided constraints: the
//! hand-written effects kernel (`crate::effects::EffectKernel`) and generated kernels
//! with a seabed. One definition of the rounds, so that both give the same numbers to the
//! last bit; each kernel brings its own factorisation and solve ([`JumpKernel`]). `no_std`,
//! no allocation.
//!
//! The jump dv of least kinetic energy, M dv = J^T Lambda, with J (v- + dv) = 0 for the
//! taut links (the snapping one: -e J v-), dv = -v- normal to the bed at resting nodes and
//! dv = 0 at prescribed ends (`crate::effects::seabed`, `crate::effects::slack`). The rows
//! are the accelerations' with every load zero: velocity jumps in the X, Y columns,
//! impulses (over R) in the force columns, so the staircase and its elimination are the
//! accelerations' too.

use crate::block::{MAX_COLS, node_width};
use crate::effect_terms::NodeKind;
use crate::kernel::{Impact, Impulses, JumpWork, KernelError, SeriesMut};

/// What [`least_energy_jump`] needs of a kernel: the chain's layout and constants, the
/// subinterval matrix at given positions with the active set, one solve with it (4 right
/// sides per link, each node's unknowns), the kinetic energy with its inertia, and (with
/// slack links) a link's tension impulse. The rounds' other buffers are a [`JumpWork`].
pub trait JumpKernel {
    /// N.
    fn jump_links(&self) -> usize;
    /// The kind of node k.
    fn node_kind(&self, k: usize) -> NodeKind;
    /// The reference link mass R (kg).
    fn reference_mass(&self) -> f64;
    /// Link l's length a_l (m).
    fn link_length(&self, l: usize) -> f64;
    /// The seabed's height, with bed contact.
    fn bed(&self) -> Option<f64>;
    /// Whether links may go slack (then they are one-sided).
    fn slack_on(&self) -> bool;
    /// Directions and loads from the node positions in `x`, `y` (the position
    /// coefficients, M + 3 per node, of which the first), the rows with the resting nodes
    /// `contact` and the slack links `slack` exchanged, and the factorisation.
    fn factor_at(
        &mut self,
        x: &[f64],
        y: &[f64],
        contact: &[bool],
        slack: &[bool],
    ) -> Result<(), KernelError>;
    /// Link l's direction (c, s) of the last [`JumpKernel::factor_at`].
    fn dir(&self, l: usize) -> [f64; 2];
    /// Link l's rows of the last factorisation before the resting nodes' columns are
    /// exchanged (a slack link's with its stretch balance).
    fn plain_rows(&self, l: usize, slack: bool) -> [[f64; MAX_COLS]; 4];
    /// Adds a prescribed end's known velocity jump `xa` to link l's right sides (`near`:
    /// node l, else node l + 1), for a slack link as its stretch balance has it.
    fn add_prescribed_end(&self, r: &mut [f64; 4], l: usize, near: bool, xa: [f64; 2], slack: bool);
    /// Sets link l's four right sides of the next [`JumpKernel::solve_jump`].
    fn set_rhs(&mut self, l: usize, r: [f64; 4]);
    /// Solves with the right sides set; node k's unknowns are then [`JumpKernel::sol`].
    fn solve_jump(&mut self);
    /// Node k's unknowns of the last solve.
    fn sol(&self, k: usize) -> [f64; 4];
    /// Kinetic energy (J) of node velocities `vel` with the inertia of the last
    /// factorisation.
    fn kinetic_energy(&self, vel: impl Fn(usize) -> [f64; 2]) -> f64;
    /// Link l's tension impulse over R after a solve, from its stretch balance with the
    /// node velocity jumps `jump` of that solve (slack links only).
    fn tension_impulse(&self, l: usize, contact: &[bool], jump: &[[f64; 2]]) -> f64;
}

/// The impact at the start of the subinterval in `s` (`crate::kernel::Kernel::impact`),
/// M + 3 position coefficients per node (`terms` = M): the velocity jump of least kinetic
/// energy (the module's docs), one-sided. A taut link whose tension impulse or a resting
/// node whose bed impulse comes out negative is released and the problem solved again
/// without it; then one released here (or a slack link at its full length, a node at the
/// bed) that the jump would stretch past its length or push into the bed is taken back;
/// until neither happens (an active-set solution of the impact's complementarity). Writes
/// the velocities after the jump into `s` (order 1 of the positions) and the active set
/// into `s.contact`, `s.slack`; `w` is the rounds' work space.
pub fn least_energy_jump<K: JumpKernel>(
    kernel: &mut K,
    s: SeriesMut<'_>,
    cause: Impact,
    terms: usize,
    mut w: JumpWork<'_>,
) -> Result<Impulses, KernelError> {
    let n = kernel.jump_links();
    let pl = terms + 3;
    let inv_t = 1.0 / s.step;
    for k in 0..=n {
        w.before[k] = [s.pos[0][k * pl + 1] * inv_t, s.pos[1][k * pl + 1] * inv_t];
    }
    let cause = Cause::of(cause);
    // The largest pre-impact velocity component: the scale of the rounds' thresholds.
    let vmax = (w.before[..=n].iter().copied())
        .chain(cause.jumps)
        .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
    let mut energy_before = 0.0;
    for round in 0..=4 * n + 4 {
        kernel.factor_at(s.pos[0], s.pos[1], s.one_sided.contact, s.one_sided.slack)?;
        if round == 0 {
            energy_before = kernel.kinetic_energy(|k| w.before[k]);
        }
        solve_round(kernel, &s, &cause, &mut w);
        // Round-off is not a negative impulse: relative to the largest impulse, and to
        // the pre-impact momentum scale.
        let (scale, worst) = most_negative_impulse(kernel, &s, &cause, w.jump);
        let threshold = (1e-9 * scale).max(1e-12 * vmax * n as f64);
        let one_sided = !cause.gentle;
        match worst {
            Some((imp, link, i)) if one_sided && threshold > 0.0 && imp < -threshold => {
                if link {
                    s.one_sided.slack[i] = true;
                    w.released_links[i] = true;
                } else {
                    s.one_sided.contact[i] = false;
                    w.released_nodes[i] = true;
                }
                continue;
            }
            _ => {}
        }
        match taken_back(kernel, &s, pl, 1e-9 * vmax, &w) {
            Some((_, true, l)) => s.one_sided.slack[l] = false,
            Some((_, false, k)) => s.one_sided.contact[k] = true,
            None => break,
        }
    }
    w.released_links.fill(false);
    w.released_nodes.fill(false);
    Ok(after_jump(kernel, s, pl, &cause, energy_before, &w))
}

/// What an impact's rounds read of its cause: a snapping link with its restitution, a
/// landing node, whether the impact is gentle (its impulses release nothing), and the
/// prescribed ends' known velocity jumps (zero but at a start from rest).
struct Cause {
    impact: Impact,
    snap: Option<(usize, f64)>,
    landing: Option<usize>,
    gentle: bool,
    jumps: [[f64; 2]; 2],
}

impl Cause {
    fn of(impact: Impact) -> Self {
        let (snap, landing, gentle) = match impact {
            Impact::Snap {
                link,
                restitution,
                gentle,
            } => (Some((link, restitution)), None, gentle),
            Impact::Landing { node, gentle } => (None, Some(node), gentle),
            // One-sided like any impact: a resting node the start would pull down lifts off.
            Impact::Start { .. } => (None, None, false),
        };
        let jumps = match impact {
            Impact::Start { left, right } => [left, right],
            _ => [[0.0; 2]; 2],
        };
        Self {
            impact,
            snap,
            landing,
            gentle,
            jumps,
        }
    }
}

/// One round's solve with the active set in `s`: each link's right sides (the taut links'
/// rate rows -(1 + e) of their stretching rate, the prescribed ends' and the resting
/// nodes' known jumps), the solve, and each node's velocity jump from it.
fn solve_round<K: JumpKernel>(
    kernel: &mut K,
    s: &SeriesMut<'_>,
    cause: &Cause,
    w: &mut JumpWork<'_>,
) {
    let n = kernel.jump_links();
    let jumps = cause.jumps;
    for l in 0..n {
        let plain = kernel.plain_rows(l, s.one_sided.slack[l]);
        let (v0, v1) = (w.before[l], w.before[l + 1]);
        let [c, sn] = kernel.dir(l);
        let mut r = [0.0; 4];
        if !s.one_sided.slack[l] {
            let e = match cause.snap {
                Some((link, e)) if link == l => e,
                _ => 0.0,
            };
            r[3] = -(1.0 + e) * (c * (v1[0] - v0[0]) + sn * (v1[1] - v0[1]));
        }
        // A prescribed end's known jump, as its known acceleration in a solve (with a
        // slack link's stretch balance in place of its rate row).
        for (near, end, jump) in [(true, 0, jumps[0]), (false, n, jumps[1])] {
            let at_end = if near { l == 0 } else { l + 1 == n };
            if at_end && jump != [0.0; 2] && kernel.node_kind(end) == NodeKind::Prescribed {
                kernel.add_prescribed_end(&mut r, l, near, jump, s.one_sided.slack[l]);
            }
        }
        // Resting nodes' known jumps -vy- go to the right side.
        let width = node_width(l, n);
        for (k, off) in [(l, 0), (l + 1, width)] {
            if let Some(x) = kernel
                .node_kind(k)
                .x_col()
                .filter(|_| s.one_sided.contact[k])
            {
                let dy = -w.before[k][1];
                for (ri, row) in r.iter_mut().zip(&plain) {
                    *ri -= row[off + x + 1] * dy;
                }
            }
        }
        kernel.set_rhs(l, r);
    }
    kernel.solve_jump();
    for k in 0..=n {
        let u = kernel.sol(k);
        let (dx, dy) = match kernel.node_kind(k).x_col() {
            Some(x) if s.one_sided.contact[k] => (u[x], -w.before[k][1]),
            Some(x) => (u[x], u[x + 1]),
            None if k == 0 => (jumps[0][0], jumps[0][1]),
            None => (jumps[1][0], jumps[1][1]),
        };
        w.jump[k] = [dx, dy];
    }
}

/// The largest impulse of the round's solve, and the most negative among those that must
/// not pull or push the wrong way (a taut link's tension impulse, with slack links on; a
/// resting node's bed impulse; not the snapping link's or the landing node's own): its
/// value, whether it is a link's, and its index.
fn most_negative_impulse<K: JumpKernel>(
    kernel: &K,
    s: &SeriesMut<'_>,
    cause: &Cause,
    jump: &[[f64; 2]],
) -> (f64, Option<(f64, bool, usize)>) {
    let n = kernel.jump_links();
    // Links are one-sided only with slack links on.
    let slack_on = kernel.slack_on();
    let mut scale = 0.0f64;
    let mut worst: Option<(f64, bool, usize)> = None;
    for l in 0..n {
        if s.one_sided.slack[l] || !slack_on {
            continue;
        }
        let imp = kernel.tension_impulse(l, s.one_sided.contact, jump);
        scale = scale.max(imp.abs());
        if cause.snap.is_none_or(|(link, _)| link != l) && worst.is_none_or(|w| imp < w.0) {
            worst = Some((imp, true, l));
        }
    }
    for k in 0..=n {
        if let Some(x) = kernel
            .node_kind(k)
            .x_col()
            .filter(|_| s.one_sided.contact[k])
        {
            let imp = kernel.sol(k)[x + 1];
            scale = scale.max(imp.abs());
            if cause.landing != Some(k) && worst.is_none_or(|w| imp < w.0) {
                worst = Some((imp, false, k));
            }
        }
    }
    (scale, worst)
}

/// The constraint the round's jump would violate most, to be taken back (the
/// complementarity's other half), beyond `tol` (m/s): among those released by this impact
/// and the slack links at their full length and nodes at the bed (a zero gap the impact
/// may close), the slack link stretched fastest or the node pushed into the bed fastest.
fn taken_back<K: JumpKernel>(
    kernel: &K,
    s: &SeriesMut<'_>,
    pl: usize,
    tol: f64,
    w: &JumpWork<'_>,
) -> Option<(f64, bool, usize)> {
    let n = kernel.jump_links();
    let slack_on = kernel.slack_on();
    let mut back: Option<(f64, bool, usize)> = None;
    let gap_closed = |l: usize| {
        let d = [
            s.pos[0][(l + 1) * pl] - s.pos[0][l * pl],
            s.pos[1][(l + 1) * pl] - s.pos[1][l * pl],
        ];
        let a = kernel.link_length(l);
        d[0] * d[0] + d[1] * d[1] >= a * a * (1.0 - 1e-9)
    };
    let bed = kernel.bed();
    let a0 = kernel.link_length(0);
    let at_bed = |k: usize| {
        bed.is_some_and(|b| kernel.node_kind(k).moves() && s.pos[1][k * pl] <= b + 1e-9 * a0)
    };
    for l in 0..n {
        if s.one_sided.slack[l] && (w.released_links[l] || (slack_on && gap_closed(l))) {
            let [c, sn] = kernel.dir(l);
            let (v0, v1) = (w.before[l], w.before[l + 1]);
            let (j0, j1) = (w.jump[l], w.jump[l + 1]);
            let rate = c * (v1[0] + j1[0] - v0[0] - j0[0]) + sn * (v1[1] + j1[1] - v0[1] - j0[1]);
            if rate > tol && back.is_none_or(|b| rate > b.0) {
                back = Some((rate, true, l));
            }
        }
    }
    for k in 0..=n {
        if !s.one_sided.contact[k] && (w.released_nodes[k] || at_bed(k)) {
            let vy = w.before[k][1] + w.jump[k][1];
            if -vy > tol && back.is_none_or(|b| -vy > b.0) {
                back = Some((-vy, false, k));
            }
        }
    }
    back
}

/// The velocities after the jump written into `s` (a resting node's vertical one zero),
/// and the impact's impulses: the prescribed ends' pin-force impulses, the snapping link's
/// tension impulse or the landing node's bed impulse (N s), the kinetic energy before and
/// after.
fn after_jump<K: JumpKernel>(
    kernel: &K,
    s: SeriesMut<'_>,
    pl: usize,
    cause: &Cause,
    energy_before: f64,
    w: &JumpWork<'_>,
) -> Impulses {
    let n = kernel.jump_links();
    let rm = kernel.reference_mass();
    let inv_t = 1.0 / s.step;
    let mut out = Impulses::default();
    for k in 0..=n {
        let (v, dv) = (w.before[k], w.jump[k]);
        s.pos[0][k * pl + 1] = (v[0] + dv[0]) * s.step;
        s.pos[1][k * pl + 1] = if s.one_sided.contact[k] {
            0.0
        } else {
            (v[1] + dv[1]) * s.step
        };
    }
    if kernel.node_kind(0) == NodeKind::Prescribed {
        let u = kernel.sol(0);
        out.left = [u[0] * rm, u[1] * rm];
    }
    if kernel.node_kind(n) == NodeKind::Prescribed {
        let u = kernel.sol(n);
        out.right = [u[0] * rm, u[1] * rm];
    }
    out.impulse = match cause.impact {
        Impact::Snap { link, .. } => kernel.tension_impulse(link, s.one_sided.contact, w.jump) * rm,
        Impact::Landing { node, .. } => match kernel.node_kind(node).x_col() {
            Some(x) if s.one_sided.contact[node] => kernel.sol(node)[x + 1] * rm,
            _ => 0.0,
        },
        Impact::Start { .. } => 0.0,
    };
    out.energy_before = energy_before;
    out.energy_after =
        kernel.kinetic_energy(|k| [s.pos[0][k * pl + 1] * inv_t, s.pos[1][k * pl + 1] * inv_t]);
    out
}
