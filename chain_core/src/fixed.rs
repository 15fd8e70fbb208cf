//! A whole chain solver in fixed-size storage, for fixed-rate controllers: each tick the
//! fairlead's measured position, velocity and acceleration become the end's Taylor
//! coefficients over the tick (constant acceleration within it), the kernel solves the
//! subinterval, and the state continues to the tick's end (as [`crate::stepper`] does,
//! without expressions and without allocation). Builds without `std`.
//!
//! `X` is (N + 1)(M + 3) and `H` is (N + 1)(M + 1); generated kernels export both as
//! `X_LEN` and `H_LEN`, so `FixedChain<KernelN10M5Weight, { KernelN10M5Weight::X_LEN },
//! { KernelN10M5Weight::H_LEN }>` names the type. A chain in space takes a kernel in space
//! and D = 3 (x, y horizontal, z up): `FixedChain<SpaceKernelN10M5Weight,
//! { SpaceKernelN10M5Weight::X_LEN }, { SpaceKernelN10M5Weight::H_LEN }, 3>`, the same
//! driver over three coordinates per node.

use crate::active_set::{Constraints, EventKind, ImpactOutcome, Record, Solved, Work};
use crate::kernel::JumpWork;
use crate::kernel::{
    Kernel, KernelError, LinkConstants, OneSidedView, SeriesMut, continue_coordinate, horner,
};
use crate::numerics::{TimePolynomial, scale_orders, step_powers};

/// Position (m), velocity (m/s) and acceleration (m/s^2) of a prescribed end at a tick,
/// for nodes with D coordinates (the plane's two by default, three in space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndSample<const D: usize = 2> {
    pub pos: [f64; D],
    pub vel: [f64; D],
    pub acc: [f64; D],
}

// By hand: `Default` for `[f64; D]` is not implemented for a generic D.
impl<const D: usize> Default for EndSample<D> {
    fn default() -> Self {
        Self {
            pos: [0.0; D],
            vel: [0.0; D],
            acc: [0.0; D],
        }
    }
}

/// Solver state of one chain, all of it in this value (no heap), for nodes with D
/// coordinates (the plane by default; D = 3 with a kernel in space).
#[derive(Clone, Debug)]
pub struct FixedChain<K: Kernel<D>, const X: usize, const H: usize, const D: usize = 2> {
    kernel: K,
    constants: LinkConstants,
    step: f64,
    /// Position and scaled pin-force coefficients per coordinate, as in
    /// [`crate::kernel::Series`].
    pos: [[f64; X]; D],
    force: [[f64; H]; D],
    solved: bool,
}

impl<K: Kernel<D>, const X: usize, const H: usize, const D: usize> FixedChain<K, X, H, D> {
    /// A chain at rest or moving with `velocities`, nodes at `nodes` (N + 1 of each),
    /// stepping `step` seconds per tick. Fails with `Shape` when X, H do not fit the kernel.
    pub fn new(
        kernel: K,
        constants: LinkConstants,
        step: f64,
        nodes: &[[f64; D]],
        velocities: &[[f64; D]],
    ) -> Result<Self, KernelError> {
        let (n, m) = (kernel.links(), kernel.terms());
        if X != (n + 1) * (m + 3)
            || H != (n + 1) * (m + 1)
            || nodes.len() != n + 1
            || velocities.len() != n + 1
        {
            return Err(KernelError::Shape { links: n, terms: m });
        }
        let mut c = Self {
            kernel,
            constants,
            step,
            pos: [[0.0; X]; D],
            force: [[0.0; H]; D],
            solved: false,
        };
        let pl = m + 3;
        for k in 0..=n {
            for i in 0..D {
                c.pos[i][k * pl] = nodes[k][i];
                c.pos[i][k * pl + 1] = step * velocities[k][i];
            }
        }
        Ok(c)
    }

    /// Node k's Taylor coefficients over the tick from its sample: position, T times the
    /// velocity, T^2/2 times the acceleration (the end's motion to second order, Eq. 22),
    /// the higher orders zero.
    fn set_end(&mut self, k: usize, e: &EndSample<D>) {
        let pl = self.kernel.terms() + 3;
        let t = self.step;
        for (i, coords) in self.pos.iter_mut().enumerate() {
            let c = &mut coords[k * pl..(k + 1) * pl];
            c.fill(0.0);
            c[0] = e.pos[i];
            c[1] = t * e.vel[i];
            c[2] = 0.5 * t * t * e.acc[i];
        }
    }

    /// Advances one tick with the ends' motion at its start: the interior nodes' series
    /// continued to the tick's start (Eqs. 19, 22), the ends' from their samples, the
    /// kernel's solve of every order.
    pub fn tick(&mut self, left: &EndSample<D>, right: &EndSample<D>) -> Result<(), KernelError> {
        let n = self.kernel.links();
        let pl = self.kernel.terms() + 3;
        if self.solved {
            for k in 1..n {
                for coords in self.pos.iter_mut() {
                    continue_coordinate(&mut coords[k * pl..(k + 1) * pl]);
                }
            }
        }
        self.set_end(0, left);
        self.set_end(n, right);
        let view = SeriesMut {
            step: self.step,
            // The fixed-size kernels have no loads given in absolute time.
            t0: 0.0,
            pos: self.pos.each_mut().map(|c| c.as_mut_slice()),
            force: self.force.each_mut().map(|c| c.as_mut_slice()),
            ..SeriesMut::bare()
        };
        self.kernel.solve(&self.constants, view)?;
        self.solved = true;
        Ok(())
    }

    /// Pin force (H_k, V_k) of node k (zero-based) at local time tau of the last tick (N),
    /// in the seed's convention: the right support pushes the chain with (H_{N+1}, V_{N+1}),
    /// the left one with (-H_1, -V_1) (in space the vector F_k likewise). The series' forces
    /// are T^2 C / R with R = mu a the reference link mass (`crate::kernel`'s scaled
    /// unknowns), so C = (R / T^2) times the series summed at tau (Eq. 22).
    pub fn pin_force(&self, k: usize, tau: f64) -> [f64; D] {
        let fl = self.kernel.terms() + 1;
        let c = &self.constants;
        let scale = c.mass_per_length * c.link_length / (self.step * self.step);
        let mut f = [0.0; D];
        for (fi, s) in f.iter_mut().zip(&self.force) {
            *fi = scale * horner(&s[k * fl..(k + 1) * fl], tau);
        }
        f
    }

    /// The last tick's series: position and scaled pin-force coefficients per coordinate,
    /// in the layout of [`crate::kernel::Series`] (`pos[i][k*(M+3) + j]`,
    /// `force[i][k*(M+1) + j]`).
    pub fn coefficients(&self) -> (&[[f64; X]; D], &[[f64; H]; D]) {
        (&self.pos, &self.force)
    }

    /// Position of node k (zero-based) at local time tau of the last tick (m), the series
    /// summed at tau (Eq. 22).
    pub fn position(&self, k: usize, tau: f64) -> [f64; D] {
        let pl = self.kernel.terms() + 3;
        let mut p = [0.0; D];
        for (pi, s) in p.iter_mut().zip(&self.pos) {
            *pi = horner(&s[k * pl..(k + 1) * pl], tau);
        }
        p
    }
}

/// The one-sided constraints of a [`FixedLine`]: a seabed at `bed`, slack links with
/// `restitution` (either, both or neither), and each link's length a_l (N of them, m).
#[derive(Clone, Copy, Debug)]
pub struct OneSided<'a> {
    pub bed: Option<f64>,
    pub restitution: Option<f64>,
    pub lengths: &'a [f64],
}

/// Why a [`FixedLine`] tick failed; the line is then as it was before the tick.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TickError {
    #[error("at t = {t} s: {source}")]
    Kernel { t: f64, source: KernelError },
    #[error(
        "at t = {t} s: the series are no longer finite (the tick is too long for the series to converge: shorten it or raise the terms)"
    )]
    NonFinite { t: f64 },
    #[error(
        "at t = {t} s: more than {cuts} events in one tick (the line chatters on the bed: shorten the tick)"
    )]
    TooManyEvents { t: f64, cuts: usize },
    #[error("a sample is not finite")]
    Sample,
    #[error("the tick must be a positive number of seconds, got {0}")]
    Tick(f64),
}

/// A line with one-sided constraints (bed contact, slack links) in fixed-size storage,
/// for fixed-rate controllers: its whole state (the kernel, the series, the active set) is
/// this value, on the stack, and a tick allocates nothing. Both ends are prescribed by
/// samples (position, velocity, acceleration) at each tick; over a tick each follows the
/// quintic Hermite interpolant between its last two samples ([`TimePolynomial::hermite`],
/// as a coupled end does). The kernel solves the tick in one subinterval, or in several
/// where a one-sided event happens inside it (a node lands on the bed or lifts off, a link
/// goes slack or snaps taut): the subinterval is cut at the event and the next one takes
/// the rest of the tick. The events' rules are a run's, the same code
/// ([`crate::active_set`]): found by Bernstein isolation of their functions, applied at
/// the next start with the impacts of a landing and a snap ([`Kernel::impact`], the least
/// kinetic energy jump of [`crate::jump`]), a resting node or taut link pulling the wrong
/// way at a start released before the subinterval is solved again, a landing slower than
/// [`crate::kernel::GENTLE_IMPACT`] releasing nothing. Without step control: the tick must be short
/// enough for the series of M terms to converge (what a run's tolerance would choose), and
/// without drift projection. Kernels with drag are not for it (the drag's branch re-solves
/// are the stepper's). Slack links need a kernel that has them (the effects kernel,
/// `crate::effects::EffectKernel`; generated kernels have a seabed only).
///
/// Sizes: `X` = (N + 1)(M + 3), `H` = (N + 1)(M + 1), `NODES` = N + 1, `LINKS` = N,
/// `Q` = N (M + 1); a generated kernel names them,
/// `FixedLine<K, { K::X_LEN }, { K::H_LEN }, { K::LINKS + 1 }, { K::LINKS }, { K::LINKS * (K::TERMS + 1) }>`.
#[derive(Clone, Debug)]
pub struct FixedLine<
    K: Kernel,
    const X: usize,
    const H: usize,
    const NODES: usize,
    const LINKS: usize,
    const Q: usize,
> {
    kernel: K,
    s: LineState<X, H, NODES, LINKS, Q>,
}

/// The events of a [`FixedLine`], counted by kind: the one thing it keeps of them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EventCounts {
    pub landings: u64,
    pub lift_offs: u64,
    pub slacks: u64,
    pub snaps: u64,
}

impl Record for EventCounts {
    fn bare(&mut self, _t: f64, kind: EventKind, _index: usize) {
        let count = match kind {
            EventKind::Landing => &mut self.landings,
            EventKind::LiftOff => &mut self.lift_offs,
            EventKind::Slack => &mut self.slacks,
            EventKind::Snap => &mut self.snaps,
        };
        *count += 1;
    }

    fn impact(
        &mut self,
        t: f64,
        kind: EventKind,
        index: usize,
        _outcome: &ImpactOutcome,
        _s: &SeriesMut<'_>,
    ) {
        self.bare(t, kind, index);
    }
}

/// Everything of a [`FixedLine`] but its kernel (whose buffers each solve rewrites and
/// whose constants do not change): what a tick saves to restore on failure.
#[derive(Clone, Debug)]
struct LineState<
    const X: usize,
    const H: usize,
    const NODES: usize,
    const LINKS: usize,
    const Q: usize,
> {
    /// The reference link mass R (kg): the series' forces are R / T^2 times newtons.
    reference_mass: f64,
    bed: Option<f64>,
    restitution: Option<f64>,
    lengths: [f64; LINKS],
    tick: f64,
    /// Time at the end of the last tick (s), and the samples there.
    t: f64,
    samples: [EndSample; 2],
    /// The last subinterval's series, its length, and whether it is solved.
    step: f64,
    /// Position and scaled pin-force coefficients per coordinate, as in
    /// [`crate::kernel::Series`].
    pos: [[f64; X]; 2],
    force: [[f64; H]; 2],
    reaction: [f64; H],
    tension: [f64; Q],
    contact: [bool; NODES],
    slack: [bool; LINKS],
    solved: bool,
    /// The active-set engine's work space ([`Work`]): the nodes and links released at the
    /// current subinterval's start, the active set before an impact.
    fresh_nodes: [bool; NODES],
    fresh_links: [bool; LINKS],
    was_contact: [bool; NODES],
    was_slack: [bool; LINKS],
    /// The impacts' rounds ([`crate::kernel::JumpWork`]): node velocities before an impact,
    /// its jumps, what it released.
    before: [[f64; 2]; NODES],
    jump: [[f64; 2]; NODES],
    released_nodes: [bool; NODES],
    released_links: [bool; LINKS],
    /// An event function's coefficients.
    poly: [f64; crate::numerics::MAX_TERMS + 3],
    /// The event found at the end of the last subinterval, applied at the next one's start.
    pending: Option<(EventKind, usize)>,
    counts: EventCounts,
    subintervals: u64,
}

impl<const X: usize, const H: usize, const NODES: usize, const LINKS: usize, const Q: usize>
    LineState<X, H, NODES, LINKS, Q>
{
    /// The engine's view of the line at `t0`: its constraints, the series as a kernel
    /// takes them (with the active set and multipliers when it has one-sided constraints),
    /// the work space, and the event counts.
    fn parts(&mut self, t0: f64) -> (Constraints<'_>, SeriesMut<'_>, Work<'_>, &mut EventCounts) {
        let one_sided = self.bed.is_some() || self.restitution.is_some();
        let c = Constraints {
            bed: self.bed,
            restitution: self.restitution,
            lengths: &self.lengths,
            moving: (1, LINKS),
        };
        let s = SeriesMut {
            step: self.step,
            t0,
            pos: self.pos.each_mut().map(|c| c.as_mut_slice()),
            force: self.force.each_mut().map(|c| c.as_mut_slice()),
            one_sided: if one_sided {
                OneSidedView {
                    contact: &mut self.contact,
                    slack: &mut self.slack,
                    reaction: &mut self.reaction,
                    tension: &mut self.tension,
                }
            } else {
                OneSidedView::empty()
            },
            ..SeriesMut::bare()
        };
        let work = Work {
            fresh_nodes: &mut self.fresh_nodes,
            fresh_links: &mut self.fresh_links,
            was_contact: &mut self.was_contact,
            was_slack: &mut self.was_slack,
            poly: &mut self.poly,
            jump: JumpWork {
                before: &mut self.before,
                jump: &mut self.jump,
                released_nodes: &mut self.released_nodes,
                released_links: &mut self.released_links,
            },
        };
        (c, s, work, &mut self.counts)
    }
}

impl<
    K: Kernel,
    const X: usize,
    const H: usize,
    const NODES: usize,
    const LINKS: usize,
    const Q: usize,
> FixedLine<K, X, H, NODES, LINKS, Q>
{
    /// A line at time `t` with nodes at `nodes` moving with `velocities` (N + 1 of each,
    /// m and m/s), the nodes `resting` on the bed (with a bed), its one-sided constraints
    /// `one_sided`, the ends at `ends` (left, right), ticking `tick` seconds;
    /// `reference_mass` is the kernel's R (the chain's mass over N). Fails with `Shape`
    /// when the sizes do not fit the kernel, with [`TickError::Tick`] for a tick that is
    /// not a positive number of seconds.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        kernel: K,
        reference_mass: f64,
        one_sided: OneSided<'_>,
        tick: f64,
        t: f64,
        nodes: &[[f64; 2]],
        velocities: &[[f64; 2]],
        resting: &[bool],
        ends: [EndSample; 2],
    ) -> Result<Self, TickError> {
        let (n, m) = (kernel.links(), kernel.terms());
        if !tick.is_finite() || tick <= 0.0 {
            return Err(TickError::Tick(tick));
        }
        let shape = TickError::Kernel {
            t,
            source: KernelError::Shape { links: n, terms: m },
        };
        if X != (n + 1) * (m + 3)
            || H != (n + 1) * (m + 1)
            || NODES != n + 1
            || LINKS != n
            || Q != n * (m + 1)
            || nodes.len() != n + 1
            || velocities.len() != n + 1
            || resting.len() != n + 1
            || one_sided.lengths.len() != n
        {
            return Err(shape);
        }
        let mut line = Self {
            kernel,
            s: Self::state(reference_mass, &one_sided, tick, t, ends),
        };
        line.s.place(m + 3, nodes, velocities, resting);
        // A moving line's velocities made consistent with the active set, one-sided (a
        // node the start pulls up lifts off), as a run starts (`crate::equations`); from
        // `crate::initial::initial_state` they are already, and only the active set may
        // change.
        let moving = velocities.iter().any(|v| v[0] != 0.0 || v[1] != 0.0);
        if (one_sided.bed.is_some() || one_sided.restitution.is_some()) && moving {
            let (_, mut s, mut work, counts) = line.s.parts(t);
            crate::active_set::start_impact(&mut line.kernel, &mut s, &mut work, t, counts)
                .map_err(|source| TickError::Kernel { t, source })?;
        }
        Ok(line)
    }

    /// The state of a new line, at rest at the origin.
    fn state(
        reference_mass: f64,
        one_sided: &OneSided<'_>,
        tick: f64,
        t: f64,
        ends: [EndSample; 2],
    ) -> LineState<X, H, NODES, LINKS, Q> {
        let mut lengths = [0.0; LINKS];
        lengths.copy_from_slice(one_sided.lengths);
        LineState {
            reference_mass,
            bed: one_sided.bed,
            restitution: one_sided.restitution,
            lengths,
            tick,
            t,
            samples: ends,
            step: tick,
            pos: [[0.0; X]; 2],
            force: [[0.0; H]; 2],
            reaction: [0.0; H],
            tension: [0.0; Q],
            contact: [false; NODES],
            slack: [false; LINKS],
            solved: false,
            fresh_nodes: [false; NODES],
            fresh_links: [false; LINKS],
            was_contact: [false; NODES],
            was_slack: [false; LINKS],
            before: [[0.0; 2]; NODES],
            jump: [[0.0; 2]; NODES],
            released_nodes: [false; NODES],
            released_links: [false; LINKS],
            poly: [0.0; crate::numerics::MAX_TERMS + 3],
            pending: None,
            counts: EventCounts::default(),
            subintervals: 0,
        }
    }

    /// Advances one tick to the ends' samples `left` and `right` at its end. On an error
    /// the line is as it was.
    pub fn tick(&mut self, left: &EndSample, right: &EndSample) -> Result<(), TickError> {
        let finite = |e: &EndSample| {
            e.pos
                .iter()
                .chain(&e.vel)
                .chain(&e.acc)
                .all(|v| v.is_finite())
        };
        if !finite(left) || !finite(right) {
            return Err(TickError::Sample);
        }
        // A failed tick leaves the line as it was: the state is saved (a copy on the
        // stack, nothing allocated) and put back; the kernel's buffers are rewritten by
        // each solve and its constants do not change.
        let saved = self.s.clone();
        let result = self.advance(left, right);
        if result.is_err() {
            self.s = saved;
        }
        result
    }

    /// The tick to the samples `left` and `right`: one subinterval after another from the
    /// last tick's end, each cut at the first event inside it, until one reaches the
    /// tick's end.
    fn advance(&mut self, left: &EndSample, right: &EndSample) -> Result<(), TickError> {
        let n = LINKS;
        let m = self.kernel.terms();
        let (pl, fl) = (m + 3, m + 1);
        let (t_start, t_end) = (self.s.t, self.s.t + self.s.tick);
        let paths = [(&self.s.samples[0], left), (&self.s.samples[1], right)].map(|(a, b)| {
            [0, 1].map(|i| {
                TimePolynomial::hermite(
                    t_start,
                    t_end,
                    [a.pos[i], a.vel[i], a.acc[i]],
                    [b.pos[i], b.vel[i], b.acc[i]],
                    true,
                )
            })
        });
        let max_cuts = 4 * n + 8;
        let mut t0 = t_start;
        for cut in 0..=max_cuts {
            if cut == max_cuts {
                return Err(TickError::TooManyEvents {
                    t: t0,
                    cuts: max_cuts,
                });
            }
            let step = t_end - t0;
            self.s.continue_to(step, pl);
            for (k, path) in [(0, &paths[0]), (n, &paths[1])] {
                path[0].taylor_in_time(t0, step, &mut self.s.pos[0][k * pl..(k + 1) * pl]);
                path[1].taylor_in_time(t0, step, &mut self.s.pos[1][k * pl..(k + 1) * pl]);
            }
            match self.subinterval(t0)? {
                Some(tau) if tau < 1.0 => {
                    // Cut at the event (one 1e-9 of the subinterval on at the very start).
                    let s = tau.max(1e-9);
                    self.rescale(s, pl, fl);
                    t0 += step * s;
                }
                _ => break,
            }
        }
        self.s.t = t_end;
        self.s.samples = [*left, *right];
        Ok(())
    }

    /// One subinterval from `t0`, its ends' series set: the pending event applied, the
    /// solve, the releases (each solved again), and the first event inside it found
    /// (pending for the next start). Its tau, if any.
    fn subinterval(&mut self, t0: f64) -> Result<Option<f64>, TickError> {
        let kernel_error = |source| TickError::Kernel { t: t0, source };
        let pending = self.s.pending.take();
        {
            let (c, mut s, mut work, counts) = self.s.parts(t0);
            crate::active_set::apply_pending(
                &c,
                pending,
                &mut self.kernel,
                &mut s,
                &mut work,
                t0,
                counts,
            )
            .map_err(kernel_error)?;
        }
        self.solve(t0)?;
        // Release what the solve says pulls the wrong way, one at a time, and solve again.
        loop {
            let (c, mut s, mut work, counts) = self.s.parts(t0);
            if !crate::active_set::release(&c, &mut s, &mut work, t0, counts) {
                break;
            }
            self.solve(t0)?;
        }
        self.s.solved = true;
        self.s.subintervals += 1;
        let (c, s, mut work, _) = self.s.parts(t0);
        let first = crate::active_set::first_event(&c, Solved::from(&s), &mut work);
        self.s.pending = first.map(|(_, kind, i)| (kind, i));
        Ok(first.map(|(tau, _, _)| tau))
    }

    /// The last subinterval's series to `s` times its length (position coefficient j times
    /// s^j, force coefficient j times s^(j+2), as the stepper's rescale).
    fn rescale(&mut self, s: f64, pl: usize, fl: usize) {
        let powers = step_powers(s, pl);
        let powers = &powers[..pl];
        let [x, y] = &mut self.s.pos;
        for c in [&mut x[..], y] {
            scale_orders(c, pl, powers);
        }
        let [h, v] = &mut self.s.force;
        for c in [&mut h[..], v, &mut self.s.reaction, &mut self.s.tension] {
            scale_orders(c, fl, &powers[2..]);
        }
        self.s.step *= s;
    }

    /// The kernel's solve of the subinterval at `t0`, and the check that its series are
    /// finite.
    fn solve(&mut self, t0: f64) -> Result<(), TickError> {
        let constants = LinkConstants {
            link_length: 0.0,
            mass_per_length: 0.0,
            gravity: 0.0,
        };
        let (_, s, _, _) = self.s.parts(t0);
        self.kernel
            .solve(&constants, s)
            .map_err(|source| TickError::Kernel { t: t0, source })?;
        let finite = [
            &self.s.pos[0][..],
            &self.s.pos[1],
            &self.s.force[0],
            &self.s.force[1],
            &self.s.reaction,
            &self.s.tension,
        ]
        .iter()
        .all(|s| s.iter().all(|v| v.is_finite()));
        if finite {
            Ok(())
        } else {
            Err(TickError::NonFinite { t: t0 })
        }
    }

    /// Time at the end of the last tick (s).
    pub fn time(&self) -> f64 {
        self.s.t
    }

    /// Pin force (H_k, V_k) of node k (zero-based) at the end of the last tick (N), in the
    /// seed's convention: the right support pushes the chain with (H_{N+1}, V_{N+1}), the
    /// left one with (-H_1, -V_1).
    pub fn pin_force(&self, k: usize) -> [f64; 2] {
        let fl = self.kernel.terms() + 1;
        let scale = self.s.reference_mass / (self.s.step * self.s.step);
        let sum = |s: &[f64]| s[k * fl..(k + 1) * fl].iter().sum::<f64>();
        [scale * sum(&self.s.force[0]), scale * sum(&self.s.force[1])]
    }

    /// Position of node k at the end of the last tick (m).
    pub fn position(&self, k: usize) -> [f64; 2] {
        let pl = self.kernel.terms() + 3;
        let sum = |s: &[f64]| s[k * pl..(k + 1) * pl].iter().sum::<f64>();
        [sum(&self.s.pos[0]), sum(&self.s.pos[1])]
    }

    /// Whether node k rests on the bed (at the last subinterval's start).
    pub fn resting(&self, k: usize) -> bool {
        self.s.contact[k]
    }

    /// Whether link l is slack (at the last subinterval's start).
    pub fn is_slack(&self, l: usize) -> bool {
        self.s.slack[l]
    }

    /// Landings and lift-offs so far, and the subintervals solved.
    pub fn counts(&self) -> [u64; 3] {
        [
            self.s.counts.landings,
            self.s.counts.lift_offs,
            self.s.subintervals,
        ]
    }

    /// Every kind of event so far.
    pub fn events(&self) -> EventCounts {
        self.s.counts
    }
}

impl<const X: usize, const H: usize, const NODES: usize, const LINKS: usize, const Q: usize>
    LineState<X, H, NODES, LINKS, Q>
{
    /// The nodes at `nodes` moving with `velocities` (velocities held as T v), those
    /// `resting` on the bed (interior nodes, with a bed) set exactly on it.
    fn place(&mut self, pl: usize, nodes: &[[f64; 2]], velocities: &[[f64; 2]], resting: &[bool]) {
        let n = LINKS;
        for k in 0..=n {
            self.pos[0][k * pl] = nodes[k][0];
            self.pos[1][k * pl] = nodes[k][1];
            self.pos[0][k * pl + 1] = self.tick * velocities[k][0];
            self.pos[1][k * pl + 1] = self.tick * velocities[k][1];
            if let Some(b) = self.bed.filter(|_| resting[k] && k > 0 && k < n) {
                self.contact[k] = true;
                self.pos[1][k * pl] = b;
            }
        }
    }

    /// The moving nodes' start from the last subinterval's end (Eqs. 19, 22), their
    /// velocity coefficients rescaled to the next subinterval's length `step`.
    fn continue_to(&mut self, step: f64, pl: usize) {
        let ratio = step / self.step;
        for k in 1..LINKS {
            for c in &mut self.pos {
                let node = &mut c[k * pl..(k + 1) * pl];
                if self.solved {
                    continue_coordinate(node);
                }
                node[1] *= ratio;
                node[2..].fill(0.0);
            }
        }
        self.step = step;
    }
}
