//! The stepper's side of the one-sided constraints ([`crate::effects::seabed`],
//! [`crate::effects::slack`]): the active set's rules run by [`crate::active_set`] (the
//! engine a [`crate::fixed::FixedLine`] drives too), over the stepper's series, with the
//! events of a run recorded as [`Event`]s: their impulses, energies, and each impact's
//! velocity jump along the line and the tension before it.

use serde::Serialize;

use crate::active_set::{Constraints, ImpactOutcome, Record, Work};
pub use crate::active_set::{EventKind, links_at_node};
use crate::kernel::JumpBuffers;
use crate::kernel::{Kernel, KernelError, Series, SeriesMut, per_coordinate};
use crate::model::ChainProps;
use crate::numerics::{dot, magnitude};

/// One event of a run, for nodes with D coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Event<const D: usize = 2> {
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
    #[serde(with = "serde_arrays")]
    pub left_impulse: [f64; D],
    #[serde(with = "serde_arrays")]
    pub right_impulse: [f64; D],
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

impl<const D: usize> Event<D> {
    /// An event at `t` without an impact of its own (no impulse, loss or work).
    fn bare(t: f64, kind: EventKind, index: usize) -> Self {
        Self {
            t,
            kind,
            index,
            impulse: 0.0,
            energy_loss: 0.0,
            end_work: 0.0,
            left_impulse: [0.0; D],
            right_impulse: [0.0; D],
            axial_velocity_jump: 0.0,
            tension_before: 0.0,
        }
    }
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

    /// The nodes' velocities (held as T v in `s`, `pl` coefficients per node; in m/s
    /// here).
    fn velocities<const D: usize>(&self, s: &SeriesMut<'_, D>, pl: usize) -> [[f64; D]; 2] {
        let inv_t = 1.0 / s.step;
        self.nodes
            .map(|k| per_coordinate(|i| s.pos[i][k * pl + 1] * inv_t))
    }

    /// The largest tension T_l(1) of the neighbour links at the end of the subinterval
    /// that leads to the impact (the series still holds it, rescaled to end there, `fl`
    /// coefficients per link). `reference_mass` R converts the series' scaled tensions to
    /// newtons (R / T^2).
    fn tension_before<const D: usize>(
        &self,
        s: &SeriesMut<'_, D>,
        fl: usize,
        reference_mass: f64,
    ) -> f64 {
        let scale = reference_mass / (s.step * s.step);
        self.neighbours
            .clone()
            .map(|l| scale * crate::numerics::at_one(&s.one_sided.tension[l * fl..(l + 1) * fl])[0])
            .fold(0.0, f64::max)
    }

    /// The largest jump from `before` to the velocities now in `s`, along the site's
    /// links: max |(v+_k - v-_k) . d_l| / |d_l|.
    fn axial_jump<const D: usize>(
        &self,
        s: &SeriesMut<'_, D>,
        pl: usize,
        before: [[f64; D]; 2],
    ) -> f64 {
        let after = self.velocities(s, pl);
        let mut jump: f64 = 0.0;
        for &l in &self.links[..self.link_count] {
            let d: [f64; D] = per_coordinate(|i| s.pos[i][(l + 1) * pl] - s.pos[i][l * pl]);
            let len = magnitude(d);
            if len == 0.0 {
                continue;
            }
            for j in 0..self.node_count {
                let dv: [f64; D] = per_coordinate(|i| after[j][i] - before[j][i]);
                jump = jump.max(dot(dv, d).abs() / len);
            }
        }
        jump
    }
}

/// The events of a run as the engine tells them ([`Record`]), kept as [`Event`]s (indices
/// from 1, as in the files), with each impact's site measured before and after it.
struct Log<'a, const D: usize> {
    events: &'a mut Vec<Event<D>>,
    links: usize,
    reference_mass: f64,
    /// The impact's site and its nodes' velocities before it, between the two calls.
    site: Option<(ImpactSite, [[f64; D]; 2], f64)>,
}

impl<const D: usize> Log<'_, D> {
    /// The position and force coefficients per node of `s`.
    fn lens(&self, s: &SeriesMut<'_, D>) -> (usize, usize) {
        (
            s.pos[0].len() / (self.links + 1),
            s.force[0].len() / (self.links + 1),
        )
    }
}

impl<const D: usize> Record<D> for Log<'_, D> {
    fn bare(&mut self, t: f64, kind: EventKind, index: usize) {
        self.events.push(Event::bare(t, kind, index + 1));
    }

    fn before_impact(&mut self, s: &SeriesMut<'_, D>, kind: EventKind, index: usize) {
        let (pl, fl) = self.lens(s);
        let site = ImpactSite::of(kind, index, self.links);
        let before = site.velocities(s, pl);
        let tension = site.tension_before(s, fl, self.reference_mass);
        self.site = Some((site, before, tension));
    }

    fn impact(
        &mut self,
        t: f64,
        kind: EventKind,
        index: usize,
        outcome: &ImpactOutcome<D>,
        s: &SeriesMut<'_, D>,
    ) {
        let mut event = Event::bare(t, kind, index + 1);
        if let Some((site, before, tension)) = self.site.take() {
            event.tension_before = tension;
            event.axial_velocity_jump = site.axial_jump(s, self.lens(s).0, before);
        }
        let out = &outcome.impulses;
        event.impulse = out.impulse;
        event.energy_loss = outcome.energy_loss;
        event.end_work = outcome.end_work;
        event.left_impulse = out.left;
        event.right_impulse = out.right;
        self.events.push(event);
    }
}

/// The active set and the events of a chain with one-sided constraints, for nodes with D
/// coordinates.
#[derive(Clone, Debug)]
pub struct Unilateral<const D: usize = 2> {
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
    events: Vec<Event<D>>,
    /// The engine's work space ([`Work`]): an event polynomial, the nodes and links
    /// released at the current subinterval's start (lift-off, slack), and the active set
    /// before an impact, the impacts' rounds.
    poly: Vec<f64>,
    fresh_nodes: Vec<bool>,
    fresh_links: Vec<bool>,
    was_contact: Vec<bool>,
    was_slack: Vec<bool>,
    jump: JumpBuffers<D>,
}

impl<const D: usize> Unilateral<D> {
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
            jump: JumpBuffers::new(props.links),
        }
    }

    /// The engine's view of the constraints, its work space and the events' log.
    fn parts(&mut self) -> (Constraints<'_>, Work<'_, D>, Log<'_, D>) {
        (
            Constraints {
                bed: self.bed,
                restitution: self.restitution,
                lengths: &self.lengths,
                moving: (self.moving.start, self.moving.end),
            },
            Work {
                fresh_nodes: &mut self.fresh_nodes,
                fresh_links: &mut self.fresh_links,
                was_contact: &mut self.was_contact,
                was_slack: &mut self.was_slack,
                poly: &mut self.poly,
                jump: self.jump.work(),
            },
            Log {
                events: &mut self.events,
                links: self.lengths.len(),
                reference_mass: self.reference_mass,
                site: None,
            },
        )
    }

    /// The active set at the start ([`crate::active_set::start`]): the moving nodes at the
    /// bed rest on it, every link is taut. The stepper then makes the velocities
    /// consistent with it ([`crate::kernel::Impact::Start`]), which may release some.
    pub fn start(&mut self, series: &mut Series<D>) {
        let (c, _, _) = self.parts();
        crate::active_set::start(&c, &mut series.view());
    }

    /// Makes the velocities at the start consistent with the active set and logs at `t0`
    /// what that releases or closes ([`crate::active_set::start_impact`]).
    pub fn start_impact<K: Kernel<D>>(
        &mut self,
        kernel: &mut K,
        series: &mut Series<D>,
        t0: f64,
    ) -> Result<(), KernelError> {
        let (_, mut work, mut log) = self.parts();
        crate::active_set::start_impact(kernel, &mut series.view(), &mut work, t0, &mut log)
    }

    /// Applies the event found at the end of the last subinterval to the start of the one
    /// in `series` (positions, velocities and the ends' series set), at time `t0`
    /// ([`crate::active_set::apply_pending`]).
    pub fn apply_pending<K: Kernel<D>>(
        &mut self,
        kernel: &mut K,
        series: &mut Series<D>,
        t0: f64,
    ) -> Result<(), KernelError> {
        let pending = self.pending.take();
        let (c, mut work, mut log) = self.parts();
        crate::active_set::apply_pending(
            &c,
            pending,
            kernel,
            &mut series.view(),
            &mut work,
            t0,
            &mut log,
        )
    }

    /// After a solve at `t0`: releases the resting node or taut link that pulls the wrong
    /// way most, logged at `t0`; whether one was ([`crate::active_set::release`]).
    pub fn release(&mut self, series: &mut Series<D>, t0: f64) -> bool {
        let (c, mut work, mut log) = self.parts();
        crate::active_set::release(&c, &mut series.view(), &mut work, t0, &mut log)
    }

    /// The first event in (0, 1] of the solved subinterval in `series`, if any, which is
    /// then applied at the next subinterval's start ([`crate::active_set::first_event`]).
    pub fn first_event(&mut self, series: &Series<D>) -> Option<f64> {
        let (c, mut work, _) = self.parts();
        let (tau, kind, i) = crate::active_set::first_event(&c, series.into(), &mut work)?;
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

    /// Takes the events recorded since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event<D>> {
        self.events.drain(..)
    }
}
