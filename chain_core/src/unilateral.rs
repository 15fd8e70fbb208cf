//! The stepper's side of the one-sided constraints ([`crate::effects::seabed`],
//! [`crate::effects::slack`]): the active set (resting nodes, slack links), the search for
//! the first event inside a solved subinterval, and the events applied at the next
//! subinterval's start (a landing or a snap with its impact, a lift-off or a link going
//! slack without one).
//!
//! Each event function is a polynomial in tau from the subinterval's series, and its first
//! sign change is isolated by [`crate::events::first_sign_change`], so two close crossings
//! are not missed:
//!
//! | event | function | sign before |
//! |---|---|---|
//! | landing of node k | y_k(tau) - b | + |
//! | lift-off of node k | R_k(tau) (bed reaction) | + |
//! | link l goes slack | T_l(tau) (mean tension) | + |
//! | slack link l snaps | a_l^2 - \|d_l(tau)\|^2, to degree M + 2 | + |
//!
//! A function that starts at zero to round-off on the side it leaves (a node that has just
//! lifted off, a link that has just gone slack) starts at zero, not below it, so it is not
//! stopped for at tau = 0; for those two, whose rate and curvature are zero as well when
//! released (the multiplier has just reached zero), the first three coefficients are.

use serde::Serialize;

use crate::events::first_departure;
use crate::kernel::{GENTLE_IMPACT, Impact, Kernel, KernelError, Series};
use crate::model::ChainProps;

/// What happened at an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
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

/// One event of a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Event {
    /// Time (s).
    pub t: f64,
    pub kind: EventKind,
    /// The node (landing, lift-off) or link (slack, snap), numbered from 1 as in the files.
    pub index: usize,
    /// The impact's impulse (N s): the bed's on the landing node, or the snapping link's
    /// tension impulse; zero for events without an impact.
    pub impulse: f64,
    /// Energy the impact dissipated (J): the work of the prescribed ends' impulses less the
    /// change of kinetic energy; zero without an impact.
    pub energy_loss: f64,
    /// Work of the prescribed ends' impulses on the chain (J), with an impact.
    pub end_work: f64,
    /// Impulses of the pin forces (H_1, V_1) and (H_{N+1}, V_{N+1}) at the prescribed ends
    /// (N s, the seed's convention), with an impact.
    pub left_impulse: [f64; 2],
    pub right_impulse: [f64; 2],
    /// The impact's velocity jump along the line where it happens (m/s, zero without an
    /// impact): for a snap of link l, the larger of its two nodes' jumps along l; for a
    /// landing, the node's jump along the larger of its links. The elastic wave of that
    /// jump is what [`crate::snap_load`] turns into a peak tension.
    #[serde(default)]
    pub axial_velocity_jump: f64,
    /// The largest mean tension T (N) just before the impact of the links at it: the
    /// snapping link and its neighbours, or the landing node's links (zero without an
    /// impact).
    #[serde(default)]
    pub tension_before: f64,
}

impl Event {
    /// An event at `t` without an impact of its own (no impulse, loss or work).
    fn bare(t: f64, kind: EventKind, index: usize) -> Self {
        Self {
            t,
            kind,
            index,
            impulse: 0.0,
            energy_loss: 0.0,
            end_work: 0.0,
            left_impulse: [0.0; 2],
            right_impulse: [0.0; 2],
            axial_velocity_jump: 0.0,
            tension_before: 0.0,
        }
    }
}

/// The first and last of the links that meet at node `k` (zero-based) of a chain of `n`
/// links: k - 1 and k, one link at an end.
pub fn links_at_node(k: usize, n: usize) -> (usize, usize) {
    (k.saturating_sub(1), k.min(n - 1))
}

/// Where an impact happens along the line, for its velocity jump and the tension before it
/// ([`Event::axial_velocity_jump`], [`Event::tension_before`]): the impact's nodes (one or
/// two, zero-based), the links along which their jump is taken, and the links whose
/// tension counts.
struct ImpactSite {
    nodes: [usize; 2],
    node_count: usize,
    links: [usize; 2],
    link_count: usize,
    neighbours: core::ops::Range<usize>,
}

impl ImpactSite {
    /// The site of a snap of link `l` or a landing of node `k` in a chain of `n` links.
    fn of(kind: EventKind, i: usize, n: usize) -> Self {
        match kind {
            EventKind::Snap => Self {
                nodes: [i, i + 1],
                node_count: 2,
                links: [i, i],
                link_count: 1,
                neighbours: i.saturating_sub(1)..(i + 2).min(n),
            },
            _ => {
                let (first, last) = links_at_node(i, n);
                Self {
                    nodes: [i, i],
                    node_count: 1,
                    links: [first, last],
                    link_count: if first == last { 1 } else { 2 },
                    neighbours: first..last + 1,
                }
            }
        }
    }

    /// The nodes' velocities (held as T v in `series`, in m/s here).
    fn velocities(&self, series: &Series) -> [[f64; 2]; 2] {
        let (pl, inv_t) = (series.position_len(), 1.0 / series.step);
        self.nodes
            .map(|k| [series.x[k * pl + 1] * inv_t, series.y[k * pl + 1] * inv_t])
    }

    /// The largest tension T_l(1) of the neighbour links at the end of the subinterval
    /// that leads to the impact (the series still holds it, rescaled to end there).
    /// `reference_mass` R converts the series' scaled tensions to newtons (R / T^2).
    fn tension_before(&self, series: &Series, reference_mass: f64) -> f64 {
        let fl = series.force_len();
        let scale = reference_mass / (series.step * series.step);
        self.neighbours
            .clone()
            .map(|l| scale * crate::numerics::at_one(&series.tension[l * fl..(l + 1) * fl])[0])
            .fold(0.0, f64::max)
    }

    /// The largest jump from `before` to the velocities now in `series`, along the site's
    /// links: max |(v+_k - v-_k) . d_l| / |d_l|.
    fn axial_jump(&self, series: &Series, before: [[f64; 2]; 2]) -> f64 {
        let pl = series.position_len();
        let after = self.velocities(series);
        let mut jump: f64 = 0.0;
        for &l in &self.links[..self.link_count] {
            let d = [
                series.x[(l + 1) * pl] - series.x[l * pl],
                series.y[(l + 1) * pl] - series.y[l * pl],
            ];
            let len = d[0].hypot(d[1]);
            if len == 0.0 {
                continue;
            }
            for j in 0..self.node_count {
                let dv = [after[j][0] - before[j][0], after[j][1] - before[j][1]];
                jump = jump.max((dv[0] * d[0] + dv[1] * d[1]).abs() / len);
            }
        }
        jump
    }
}

/// The active set and the events of a chain with one-sided constraints.
#[derive(Clone, Debug)]
pub struct Unilateral {
    bed: Option<f64>,
    restitution: Option<f64>,
    lengths: Vec<f64>,
    /// The reference link mass R (kg), the series' force unit times T^2.
    reference_mass: f64,
    /// Nodes whose motion is solved for.
    moving: core::ops::Range<usize>,
    /// The event found at the end of the last subinterval, applied at the next start.
    pending: Option<(EventKind, usize)>,
    /// Events since the observer last took them.
    events: Vec<Event>,
    /// Event polynomial buffer.
    poly: Vec<f64>,
    /// Nodes and links released at the current subinterval's start (lift-off, slack).
    fresh_nodes: Vec<bool>,
    fresh_links: Vec<bool>,
    /// The active set before an impact, to record what it released.
    was_contact: Vec<bool>,
    was_slack: Vec<bool>,
}

impl Unilateral {
    /// The constraints of `props`' chain, for series of M = `terms`.
    pub fn new(props: &ChainProps, moving: core::ops::Range<usize>, terms: usize) -> Self {
        Self {
            bed: props.bed,
            restitution: props.restitution,
            lengths: props.a.clone(),
            reference_mass: props.reference_mass,
            moving,
            pending: None,
            events: Vec::with_capacity(64),
            poly: vec![0.0; terms + 3],
            fresh_nodes: vec![false; props.links + 1],
            fresh_links: vec![false; props.links],
            was_contact: vec![false; props.links + 1],
            was_slack: vec![false; props.links],
        }
    }

    /// The active set at the start: the moving nodes at the bed
    /// ([`crate::effects::seabed::rests_at_start`]) rest on it, set exactly there; every
    /// link is taut. The stepper then makes the velocities consistent with it
    /// ([`crate::kernel::Impact::Start`]), which may release some.
    pub fn start(&self, series: &mut Series) {
        let pl = series.position_len();
        if let Some(b) = self.bed {
            for k in self.moving.clone() {
                let a = self.lengths[k.min(self.lengths.len() - 1)];
                if crate::effects::seabed::rests_at_start(series.y[k * pl], b, a) {
                    series.contact[k] = true;
                    series.y[k * pl] = b;
                }
            }
        }
    }

    /// Makes the velocities at the start consistent with the active set
    /// ([`Impact::Start`], one-sided) and logs at `t0` what that releases or closes (lift-
    /// offs, slack links; landings and snaps); the start's energy is the initial state's, not
    /// an impact's loss. Velocities from [`crate::initial::initial_state`] are consistent
    /// already: the active set is then what it found.
    pub fn start_impact<K: Kernel>(
        &mut self,
        kernel: &mut K,
        series: &mut Series,
        t0: f64,
    ) -> Result<(), KernelError> {
        self.was_contact.copy_from_slice(&series.contact);
        self.was_slack.copy_from_slice(&series.slack);
        let at_rest = [0.0; 2];
        kernel.impact(
            series.view(),
            Impact::Start {
                left: at_rest,
                right: at_rest,
            },
        )?;
        self.log_changes(series, t0, None);
        Ok(())
    }

    /// Logs at `t` what an impact changed in the active set since `was_contact` and
    /// `was_slack` were taken: lift-offs, landings, snaps, then slack links, each by index,
    /// as events without an impulse of their own; `own` is the impact's own event, already
    /// logged.
    fn log_changes(&mut self, series: &Series, t: f64, own: Option<(EventKind, usize)>) {
        let not_own = |kind: EventKind, i: usize| own != Some((kind, i));
        for k in 0..series.contact.len() {
            if self.was_contact[k] && !series.contact[k] {
                self.events.push(Event::bare(t, EventKind::LiftOff, k + 1));
            }
        }
        for k in 0..series.contact.len() {
            if !self.was_contact[k] && series.contact[k] && not_own(EventKind::Landing, k) {
                self.events.push(Event::bare(t, EventKind::Landing, k + 1));
            }
        }
        for l in 0..series.slack.len() {
            if self.was_slack[l] && !series.slack[l] && not_own(EventKind::Snap, l) {
                self.events.push(Event::bare(t, EventKind::Snap, l + 1));
            }
        }
        for l in 0..series.slack.len() {
            if !self.was_slack[l] && series.slack[l] && not_own(EventKind::Snap, l) {
                self.events.push(Event::bare(t, EventKind::Slack, l + 1));
            }
        }
    }

    /// Applies the event found at the end of the last subinterval to the start of the one
    /// in `series` (positions, velocities and the ends' series set), at time `t0`.
    pub fn apply_pending<K: Kernel>(
        &mut self,
        kernel: &mut K,
        series: &mut Series,
        t0: f64,
    ) -> Result<(), KernelError> {
        self.fresh_nodes.fill(false);
        self.fresh_links.fill(false);
        let Some((kind, i)) = self.pending.take() else {
            return Ok(());
        };
        let pl = series.position_len();
        let mut event = Event::bare(t0, kind, i + 1);
        let impact = match kind {
            EventKind::Landing => {
                series.contact[i] = true;
                series.y[i * pl] = self.bed.expect("a bed for a landing");
                let speed = series.y[i * pl + 1] / series.step;
                Some(Impact::Landing {
                    node: i,
                    gentle: speed.abs() < GENTLE_IMPACT,
                })
            }
            EventKind::LiftOff => {
                series.contact[i] = false;
                self.fresh_nodes[i] = true;
                None
            }
            EventKind::Slack => {
                series.slack[i] = true;
                self.fresh_links[i] = true;
                None
            }
            EventKind::Snap => {
                series.slack[i] = false;
                // A snap that hardly stretches is plastic: with e > 0 a link pulled
                // steadily would otherwise bounce at its length without end.
                let (inv_t, a) = (1.0 / series.step, self.lengths[i]);
                let d = [
                    series.x[(i + 1) * pl] - series.x[i * pl],
                    series.y[(i + 1) * pl] - series.y[i * pl],
                ];
                let dv = [
                    (series.x[(i + 1) * pl + 1] - series.x[i * pl + 1]) * inv_t,
                    (series.y[(i + 1) * pl + 1] - series.y[i * pl + 1]) * inv_t,
                ];
                let speed = (d[0] * dv[0] + d[1] * dv[1]) / a;
                let gentle = speed.abs() < GENTLE_IMPACT;
                let restitution = match self.restitution {
                    Some(e) if !gentle => e,
                    _ => 0.0,
                };
                Some(Impact::Snap {
                    link: i,
                    restitution,
                    gentle,
                })
            }
        };
        let mut bounced = None;
        if let Some(cause) = impact {
            let n = series.links;
            let inv_t = 1.0 / series.step;
            let end_velocity =
                |s: &Series, k: usize| [s.x[k * pl + 1] * inv_t, s.y[k * pl + 1] * inv_t];
            let (vl, vr) = (end_velocity(series, 0), end_velocity(series, n));
            self.was_contact.copy_from_slice(&series.contact);
            self.was_slack.copy_from_slice(&series.slack);
            let site = ImpactSite::of(kind, i, n);
            let before = site.velocities(series);
            event.tension_before = site.tension_before(series, self.reference_mass);
            let out = kernel.impact(series.view(), cause)?;
            event.axial_velocity_jump = site.axial_jump(series, before);
            // The supports push the chain with -(H_1, V_1) and (H_{N+1}, V_{N+1}).
            let work = out.right[0] * vr[0] + out.right[1] * vr[1]
                - out.left[0] * vl[0]
                - out.left[1] * vl[1];
            event.impulse = out.impulse;
            event.energy_loss = work - (out.energy_after - out.energy_before);
            event.end_work = work;
            event.left_impulse = out.left;
            event.right_impulse = out.right;
            if let Impact::Snap {
                link, restitution, ..
            } = cause
                && restitution > 0.0
            {
                // Separating again: slack right after the snap.
                series.slack[link] = true;
                bounced = Some(link);
            }
        }
        self.events.push(event);
        if let Some(link) = bounced {
            self.events
                .push(Event::bare(event.t, EventKind::Slack, link + 1));
        }
        if impact.is_some() {
            // What the impact's unilateral impulses released and closed, at the same
            // instant (its impulse and loss are the first event's).
            self.log_changes(series, event.t, Some((kind, i)));
        }
        Ok(())
    }

    /// After a solve at `t0`: the resting node or taut link that pulls the wrong way most
    /// (the most negative reaction or tension) is released (recorded as an event at `t0`).
    /// Whether one was (the subinterval must then be solved again). One at a time: releasing
    /// one changes the others' multipliers, as in an active-set method.
    pub fn release(&mut self, series: &mut Series, t0: f64) -> bool {
        let fl = series.force_len();
        let mut worst: Option<(f64, EventKind, usize)> = None;
        let mut consider = |v: f64, kind: EventKind, i: usize| {
            if v < 0.0 && worst.is_none_or(|(w, _, _)| v < w) {
                worst = Some((v, kind, i));
            }
        };
        for k in 0..series.contact.len() {
            if series.contact[k] {
                consider(series.reaction[k * fl], EventKind::LiftOff, k);
            }
        }
        if self.restitution.is_some() {
            for l in 0..series.slack.len() {
                if !series.slack[l] {
                    consider(series.tension[l * fl], EventKind::Slack, l);
                }
            }
        }
        let Some((_, kind, i)) = worst else {
            return false;
        };
        match kind {
            EventKind::LiftOff => {
                series.contact[i] = false;
                self.fresh_nodes[i] = true;
            }
            _ => {
                series.slack[i] = true;
                self.fresh_links[i] = true;
            }
        }
        self.events.push(Event::bare(t0, kind, i + 1));
        true
    }

    /// The first event in (0, 1] of the solved subinterval in `series`, if any, which is
    /// then applied at the next subinterval's start.
    pub fn first_event(&mut self, series: &Series) -> Option<f64> {
        let (pl, fl) = (series.position_len(), series.force_len());
        let mut first: Option<(f64, EventKind, usize)> = None;
        let (fresh_nodes, fresh_links) = (&self.fresh_nodes, &self.fresh_links);
        let mut consider = |poly: &mut [f64], kind: EventKind, i: usize| {
            // A constraint released at this start (a node lifted off, a link gone slack).
            let fresh = match kind {
                EventKind::Landing => fresh_nodes[i],
                EventKind::Snap => fresh_links[i],
                _ => false,
            };
            if let Some(tau) = first_departure(poly, fresh)
                && first.is_none_or(|(f, _, _)| tau < f)
            {
                first = Some((tau, kind, i));
            }
        };
        if let Some(b) = self.bed {
            for k in self.moving.clone() {
                if series.contact[k] {
                    let p = &mut self.poly[..fl];
                    p.copy_from_slice(&series.reaction[k * fl..(k + 1) * fl]);
                    consider(p, EventKind::LiftOff, k);
                } else {
                    let p = &mut self.poly[..pl];
                    p.copy_from_slice(&series.y[k * pl..(k + 1) * pl]);
                    p[0] -= b;
                    consider(p, EventKind::Landing, k);
                }
            }
        }
        if self.restitution.is_some() {
            for l in 0..series.links {
                if series.slack[l] {
                    // a^2 - |d|^2 to the series' degree.
                    let p = &mut self.poly[..pl];
                    let (x0, x1) = (&series.x[l * pl..], &series.x[(l + 1) * pl..]);
                    let (y0, y1) = (&series.y[l * pl..], &series.y[(l + 1) * pl..]);
                    for (j, pj) in p.iter_mut().enumerate() {
                        let mut sq = 0.0;
                        for i in 0..=j {
                            sq += (x1[i] - x0[i]) * (x1[j - i] - x0[j - i])
                                + (y1[i] - y0[i]) * (y1[j - i] - y0[j - i]);
                        }
                        *pj = -sq;
                    }
                    p[0] += self.lengths[l] * self.lengths[l];
                    consider(p, EventKind::Snap, l);
                } else {
                    let p = &mut self.poly[..fl];
                    p.copy_from_slice(&series.tension[l * fl..(l + 1) * fl]);
                    consider(p, EventKind::Slack, l);
                }
            }
        }
        let (tau, kind, i) = first?;
        self.pending = Some((kind, i));
        Some(tau)
    }

    /// The event found at the end of the last subinterval, to be applied at the next start:
    /// the one piece of the active set's bookkeeping a subinterval hands to the next.
    pub fn pending(&self) -> Option<(EventKind, usize)> {
        self.pending
    }

    /// Sets the pending event (a saved state's).
    pub fn set_pending(&mut self, pending: Option<(EventKind, usize)>) {
        self.pending = pending;
    }

    /// Drops a pending event (the subinterval it was found in is being recomputed).
    pub fn clear_pending(&mut self) {
        self.pending = None;
    }

    /// Takes the events recorded since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event> {
        self.events.drain(..)
    }
}
