//! The one-sided constraints' rules, once, for every driver: the stepper's
//! [`crate::unilateral::Unilateral`] and the fixed-size [`crate::fixed::FixedLine`]. The
//! active set (resting nodes, slack links) lives in the series (`contact`, `slack`); this
//! module decides how it changes ([`crate::effects::seabed`], [`crate::effects::slack`]):
//!
//! * at a run's start, the moving nodes at the bed rest on it ([`start`]), and a moving
//!   chain's velocities are made consistent with that ([`start_impact`], one-sided);
//! * after a solve, the resting node or taut link that pulls the wrong way most is released
//!   ([`release`]), and the subinterval is solved again, until none does;
//! * in an accepted subinterval, the first event ([`first_event`]): each event function is
//!   a polynomial in tau from the series, and its first sign change is isolated by
//!   [`crate::events::first_departure`], so two close crossings are not missed:
//!
//!   | event | function | sign before |
//!   |---|---|---|
//!   | landing of node k | y_k(tau) - b | + |
//!   | lift-off of node k | R_k(tau) (bed reaction) | + |
//!   | link l goes slack | T_l(tau) (mean tension) | + |
//!   | slack link l snaps | a_l^2 - \|d_l(tau)\|^2, to degree M + 2 | + |
//!
//!   A function that starts at zero to round-off on the side it leaves (a node that has
//!   just lifted off, a link that has just gone slack) starts at zero, not below it, so it
//!   is not stopped for at tau = 0;
//! * at the next subinterval's start, that event is applied ([`apply_pending`]): a landing
//!   or a snap with its impact ([`crate::kernel::Kernel::impact`], the least-energy jump
//!   of [`crate::jump`]), a lift-off or a link going slack without one.
//!
//! What a driver keeps of the events is its own: it gets each through [`Record`]. No
//! allocation: the work space is the caller's ([`Work`], faer's scratch style), `no_std`.

use crate::kernel::JumpWork;
use crate::kernel::{
    GENTLE_IMPACT, Impact, Impulses, Kernel, KernelError, Series, SeriesMut, vertical,
};

/// What happened at an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(
    feature = "std",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum EventKind {
    /// A node reached the seabed (plastic impact).
    Landing,
    /// A resting node's reaction reached zero: it leaves the bed.
    LiftOff,
    /// A link's tension reached zero: it goes slack.
    Slack,
    /// A slack link reached its length: it snaps taut (impact).
    Snap,
}

/// Whether a moving node at height `y` rests on the bed at `bed` at the start of a run:
/// within 1e-9 of its link's length `a` above it (the static shape's lying nodes are
/// exactly on it; positions read from a file to about that).
#[inline]
pub fn rests_at_start(y: f64, bed: f64, a: f64) -> bool {
    y <= bed + 1e-9 * a
}

/// The first and last of the links that meet at node `k` (zero-based) of a chain of `n`
/// links: k - 1 and k, one link at an end.
pub fn links_at_node(k: usize, n: usize) -> (usize, usize) {
    (k.saturating_sub(1), k.min(n - 1))
}

/// The one-sided constraints of a chain: what the rules read.
#[derive(Clone, Copy, Debug)]
pub struct Constraints<'a> {
    /// The seabed's height, with bed contact.
    pub bed: Option<f64>,
    /// The snaps' restitution, with slack links.
    pub restitution: Option<f64>,
    /// Each link's length a_l (m).
    pub lengths: &'a [f64],
    /// The nodes whose motion is solved for: `moving.0..moving.1`.
    pub moving: (usize, usize),
}

/// The caller's work space for the rules: flags of the constraints released at the
/// current subinterval's start, the active set before an impact, and an event polynomial
/// (M + 3 long).
pub struct Work<'a, const D: usize = 2> {
    /// Nodes lifted off and links gone slack at the current subinterval's start (N + 1
    /// and N).
    pub fresh_nodes: &'a mut [bool],
    pub fresh_links: &'a mut [bool],
    /// The active set before an impact (N + 1 and N), to tell what it released.
    pub was_contact: &'a mut [bool],
    pub was_slack: &'a mut [bool],
    /// An event function's coefficients.
    pub poly: &'a mut [f64],
    /// The impacts' rounds ([`crate::jump::least_energy_jump`]).
    pub jump: JumpWork<'a, D>,
}

/// An impact's outcome, as the event that caused it records it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImpactOutcome<const D: usize = 2> {
    /// The kernel's impulses and kinetic energies ([`crate::kernel::Impulses`]).
    pub impulses: Impulses<D>,
    /// Work of the prescribed ends' impulses on the chain (J).
    pub end_work: f64,
    /// Energy the impact dissipated (J): the ends' work less the change of kinetic energy.
    pub energy_loss: f64,
}

/// What a driver keeps of the events, told as they happen (indices zero-based).
pub trait Record<const D: usize = 2> {
    /// An event at `t` without an impact of its own: a lift-off or a link going slack,
    /// or what an impact released or closed.
    fn bare(&mut self, t: f64, kind: EventKind, index: usize);
    /// Just before the impact of the pending event `kind` at `index`: `s` holds the
    /// subinterval's start with the velocities before it.
    fn before_impact(&mut self, _s: &SeriesMut<'_, D>, _kind: EventKind, _index: usize) {}
    /// The pending event applied at `t` with its impact (a landing, a snap); `s` holds the
    /// velocities after it.
    fn impact(
        &mut self,
        t: f64,
        kind: EventKind,
        index: usize,
        outcome: &ImpactOutcome<D>,
        s: &SeriesMut<'_, D>,
    );
}

/// N, and the position and force series' lengths per node, of the series `s` of the chain
/// of `c`.
fn sizes<const D: usize>(c: &Constraints<'_>, s: &SeriesMut<'_, D>) -> (usize, usize, usize) {
    let n = c.lengths.len();
    (n, s.pos[0].len() / (n + 1), s.force[0].len() / (n + 1))
}

/// The active set at a run's start: the moving nodes at the bed ([`rests_at_start`]) rest
/// on it, set exactly there; every link is taut.
pub fn start<const D: usize>(c: &Constraints<'_>, s: &mut SeriesMut<'_, D>) {
    let (_, pl, _) = sizes(c, s);
    let up = vertical(D);
    if let Some(b) = c.bed {
        for k in c.moving.0..c.moving.1 {
            let a = c.lengths[k.min(c.lengths.len() - 1)];
            if rests_at_start(s.pos[up][k * pl], b, a) {
                s.one_sided.contact[k] = true;
                s.pos[up][k * pl] = b;
            }
        }
    }
}

/// Makes the velocities at a start consistent with the active set ([`Impact::Start`],
/// one-sided) and records at `t` what that releases or closes; the start's energy is the
/// initial state's, not an impact's loss. Velocities from [`crate::initial`] are
/// consistent already: the active set is then what it found.
pub fn start_impact<K: Kernel<D>, const D: usize>(
    kernel: &mut K,
    s: &mut SeriesMut<'_, D>,
    work: &mut Work<'_, D>,
    t: f64,
    record: &mut impl Record<D>,
) -> Result<(), KernelError> {
    work.was_contact.copy_from_slice(s.one_sided.contact);
    work.was_slack.copy_from_slice(s.one_sided.slack);
    let at_rest = [0.0; D];
    let cause = Impact::Start {
        left: at_rest,
        right: at_rest,
    };
    kernel.impact(s.reborrow(), cause, work.jump.reborrow())?;
    record_changes(s, work, t, None, record);
    Ok(())
}

/// Records at `t` what an impact changed in the active set since `work.was_contact` and
/// `work.was_slack` were taken: lift-offs, landings, snaps, then slack links, each by
/// index, as events without an impulse of their own; `own` is the impact's own event,
/// already recorded.
fn record_changes<const D: usize>(
    s: &SeriesMut<'_, D>,
    work: &Work<'_, D>,
    t: f64,
    own: Option<(EventKind, usize)>,
    record: &mut impl Record<D>,
) {
    let not_own = |kind: EventKind, i: usize| own != Some((kind, i));
    for k in 0..s.one_sided.contact.len() {
        if work.was_contact[k] && !s.one_sided.contact[k] {
            record.bare(t, EventKind::LiftOff, k);
        }
    }
    for k in 0..s.one_sided.contact.len() {
        if !work.was_contact[k] && s.one_sided.contact[k] && not_own(EventKind::Landing, k) {
            record.bare(t, EventKind::Landing, k);
        }
    }
    for l in 0..s.one_sided.slack.len() {
        if work.was_slack[l] && !s.one_sided.slack[l] && not_own(EventKind::Snap, l) {
            record.bare(t, EventKind::Snap, l);
        }
    }
    for l in 0..s.one_sided.slack.len() {
        if !work.was_slack[l] && s.one_sided.slack[l] && not_own(EventKind::Snap, l) {
            record.bare(t, EventKind::Slack, l);
        }
    }
}

/// The impact of applying `kind` at `i` to the start in `s`, with the active set changed
/// for it (a landing node set on the bed, a snapping link taut); `None` for events
/// without one (the flags of what they release are set).
fn enter_event<const D: usize>(
    c: &Constraints<'_>,
    s: &mut SeriesMut<'_, D>,
    work: &mut Work<'_, D>,
    kind: EventKind,
    i: usize,
) -> Option<Impact<D>> {
    let (_, pl, _) = sizes(c, s);
    let up = vertical(D);
    match kind {
        EventKind::Landing => {
            s.one_sided.contact[i] = true;
            s.pos[up][i * pl] = c.bed.expect("a bed for a landing");
            let speed = s.pos[up][i * pl + 1] / s.step;
            Some(Impact::Landing {
                node: i,
                gentle: speed.abs() < GENTLE_IMPACT,
            })
        }
        EventKind::LiftOff => {
            s.one_sided.contact[i] = false;
            work.fresh_nodes[i] = true;
            None
        }
        EventKind::Slack => {
            s.one_sided.slack[i] = true;
            work.fresh_links[i] = true;
            None
        }
        EventKind::Snap => {
            s.one_sided.slack[i] = false;
            // A snap that hardly stretches is plastic: with e > 0 a link pulled steadily
            // would otherwise bounce at its length without end.
            let (inv_t, a) = (1.0 / s.step, c.lengths[i]);
            let d = |c: usize, j: usize| s.pos[c][(i + 1) * pl + j] - s.pos[c][i * pl + j];
            // d . d' over the coordinates, summed from the first.
            let mut stretch = d(0, 0) * (d(0, 1) * inv_t);
            for c in 1..D {
                stretch += d(c, 0) * (d(c, 1) * inv_t);
            }
            let speed = stretch / a;
            let gentle = speed.abs() < GENTLE_IMPACT;
            let restitution = match c.restitution {
                Some(e) if !gentle => e,
                _ => 0.0,
            };
            Some(Impact::Snap {
                link: i,
                restitution,
                gentle,
            })
        }
    }
}

/// Applies the event found at the end of the last subinterval (`pending`) to the start of
/// the one in `s` (positions, velocities and the ends' series set), at time `t0`: the
/// active set changed, a landing's or a snap's impact, each event recorded (the event,
/// then a bounce's slack link, then what the impact released or closed).
#[allow(clippy::too_many_arguments)]
pub fn apply_pending<K: Kernel<D>, const D: usize>(
    c: &Constraints<'_>,
    pending: Option<(EventKind, usize)>,
    kernel: &mut K,
    s: &mut SeriesMut<'_, D>,
    work: &mut Work<'_, D>,
    t0: f64,
    record: &mut impl Record<D>,
) -> Result<(), KernelError> {
    work.fresh_nodes.fill(false);
    work.fresh_links.fill(false);
    let Some((kind, i)) = pending else {
        return Ok(());
    };
    let Some(cause) = enter_event(c, s, work, kind, i) else {
        record.bare(t0, kind, i);
        return Ok(());
    };
    let (n, pl, _) = sizes(c, s);
    let inv_t = 1.0 / s.step;
    let end_velocity = |s: &SeriesMut<'_, D>, k: usize| -> [f64; D] {
        let mut v = [0.0; D];
        for (c, vc) in v.iter_mut().enumerate() {
            *vc = s.pos[c][k * pl + 1] * inv_t;
        }
        v
    };
    let (vl, vr) = (end_velocity(s, 0), end_velocity(s, n));
    work.was_contact.copy_from_slice(s.one_sided.contact);
    work.was_slack.copy_from_slice(s.one_sided.slack);
    record.before_impact(s, kind, i);
    let out = kernel.impact(s.reborrow(), cause, work.jump.reborrow())?;
    // The supports push the chain with -(H_1, V_1) and (H_{N+1}, V_{N+1}).
    // Summed from the first coordinate: (r . vr) - l_0 vl_0 - l_1 vl_1 ...
    let mut work_done = out.right[0] * vr[0];
    for c in 1..D {
        work_done += out.right[c] * vr[c];
    }
    for c in 0..D {
        work_done -= out.left[c] * vl[c];
    }
    let outcome = ImpactOutcome {
        impulses: out,
        end_work: work_done,
        energy_loss: work_done - (out.energy_after - out.energy_before),
    };
    record.impact(t0, kind, i, &outcome, s);
    if let Impact::Snap {
        link, restitution, ..
    } = cause
        && restitution > 0.0
    {
        // Separating again: slack right after the snap.
        s.one_sided.slack[link] = true;
        record.bare(t0, EventKind::Slack, link);
    }
    // What the impact's unilateral impulses released and closed, at the same instant (its
    // impulse and loss are the first event's).
    record_changes(s, work, t0, Some((kind, i)), record);
    Ok(())
}

/// After a solve at `t0`: the resting node or taut link that pulls the wrong way most (the
/// most negative reaction or tension at the start) is released and recorded. Whether one
/// was (the subinterval must then be solved again). One at a time: releasing one changes
/// the others' multipliers, as in an active-set method.
pub fn release<const D: usize>(
    c: &Constraints<'_>,
    s: &mut SeriesMut<'_, D>,
    work: &mut Work<'_, D>,
    t0: f64,
    record: &mut impl Record<D>,
) -> bool {
    let (_, _, fl) = sizes(c, s);
    let mut worst: Option<(f64, EventKind, usize)> = None;
    let mut consider = |v: f64, kind: EventKind, i: usize| {
        if v < 0.0 && worst.is_none_or(|(w, _, _)| v < w) {
            worst = Some((v, kind, i));
        }
    };
    for k in 0..s.one_sided.contact.len() {
        if s.one_sided.contact[k] {
            consider(s.one_sided.reaction[k * fl], EventKind::LiftOff, k);
        }
    }
    if c.restitution.is_some() {
        for l in 0..s.one_sided.slack.len() {
            if !s.one_sided.slack[l] {
                consider(s.one_sided.tension[l * fl], EventKind::Slack, l);
            }
        }
    }
    let Some((_, kind, i)) = worst else {
        return false;
    };
    match kind {
        EventKind::LiftOff => {
            s.one_sided.contact[i] = false;
            work.fresh_nodes[i] = true;
        }
        _ => {
            s.one_sided.slack[i] = true;
            work.fresh_links[i] = true;
        }
    }
    record.bare(t0, kind, i);
    true
}

/// What [`first_event`] reads of a solved subinterval: positions of nodes with D
/// coordinates (the last one vertical), multipliers, the active set.
#[derive(Clone, Copy, Debug)]
pub struct Solved<'a, const D: usize = 2> {
    pub pos: [&'a [f64]; D],
    pub reaction: &'a [f64],
    pub tension: &'a [f64],
    pub contact: &'a [bool],
    pub slack: &'a [bool],
}

impl<'a, const D: usize> From<&'a Series<D>> for Solved<'a, D> {
    fn from(s: &'a Series<D>) -> Self {
        Self {
            pos: s.pos.each_ref().map(|c| c.as_slice()),
            reaction: &s.one_sided.reaction,
            tension: &s.one_sided.tension,
            contact: &s.one_sided.contact,
            slack: &s.one_sided.slack,
        }
    }
}

impl<'a, const D: usize> From<&'a SeriesMut<'_, D>> for Solved<'a, D> {
    fn from(s: &'a SeriesMut<'_, D>) -> Self {
        Self {
            pos: s.pos.each_ref().map(|c| &**c),
            reaction: s.one_sided.reaction,
            tension: s.one_sided.tension,
            contact: s.one_sided.contact,
            slack: s.one_sided.slack,
        }
    }
}

/// The first event in (0, 1] of the solved subinterval `s`, if any: its tau, kind and
/// index (the caller applies it at the next start, [`apply_pending`]).
pub fn first_event<const D: usize>(
    c: &Constraints<'_>,
    s: Solved<'_, D>,
    work: &mut Work<'_, D>,
) -> Option<(f64, EventKind, usize)> {
    let n = c.lengths.len();
    // M + 3 position and M + 1 force coefficients per node.
    let pl = s.pos[0].len() / (n + 1);
    let fl = pl - 2;
    let mut first: Option<(f64, EventKind, usize)> = None;
    let (fresh_nodes, fresh_links) = (&*work.fresh_nodes, &*work.fresh_links);
    let mut consider = |poly: &mut [f64], kind: EventKind, i: usize| {
        // A constraint released at this start (a node lifted off, a link gone slack).
        let fresh = match kind {
            EventKind::Landing => fresh_nodes[i],
            EventKind::Snap => fresh_links[i],
            _ => false,
        };
        if let Some(tau) = crate::events::first_departure(poly, fresh)
            && first.is_none_or(|(f, _, _)| tau < f)
        {
            first = Some((tau, kind, i));
        }
    };
    if let Some(b) = c.bed {
        for k in c.moving.0..c.moving.1 {
            if s.contact[k] {
                let p = &mut work.poly[..fl];
                p.copy_from_slice(&s.reaction[k * fl..(k + 1) * fl]);
                consider(p, EventKind::LiftOff, k);
            } else {
                let p = &mut work.poly[..pl];
                p.copy_from_slice(&s.pos[vertical(D)][k * pl..(k + 1) * pl]);
                p[0] -= b;
                consider(p, EventKind::Landing, k);
            }
        }
    }
    if c.restitution.is_some() {
        for l in 0..n {
            if s.slack[l] {
                let p = &mut work.poly[..pl];
                snap_function(s, pl, l, c.lengths[l], p);
                consider(p, EventKind::Snap, l);
            } else {
                let p = &mut work.poly[..fl];
                p.copy_from_slice(&s.tension[l * fl..(l + 1) * fl]);
                consider(p, EventKind::Slack, l);
            }
        }
    }
    first
}

/// A slack link's snap function a^2 - |d_l(tau)|^2 to the series' degree, into `p`.
fn snap_function<const D: usize>(s: Solved<'_, D>, pl: usize, l: usize, a: f64, p: &mut [f64]) {
    // Coordinate c's difference d_l of order i.
    let d = |c: usize, i: usize| s.pos[c][(l + 1) * pl + i] - s.pos[c][l * pl + i];
    for (j, pj) in p.iter_mut().enumerate() {
        let mut sq = 0.0;
        for i in 0..=j {
            let mut term = d(0, i) * d(0, j - i);
            for c in 1..D {
                term += d(c, i) * d(c, j - i);
            }
            sq += term;
        }
        *pj = -sq;
    }
    p[0] += a * a;
}
