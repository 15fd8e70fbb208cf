//! A whole chain solver in fixed-size storage, for fixed-rate controllers: each tick the
//! fairlead's measured position, velocity and acceleration become the end's Taylor
//! coefficients over the tick (constant acceleration within it), the kernel solves the
//! subinterval, and the state continues to the tick's end (as [`crate::stepper`] does,
//! without expressions and without allocation). Builds without `std`.
//!
//! `X` is (N + 1)(M + 3) and `H` is (N + 1)(M + 1); generated kernels export both as
//! `X_LEN` and `H_LEN`, so `FixedChain<KernelN10M5Weight, { KernelN10M5Weight::X_LEN },
//! { KernelN10M5Weight::H_LEN }>` names the type.

use crate::events::first_departure;
use crate::kernel::{
    GENTLE_IMPACT, Impact, Kernel, KernelError, LinkConstants, SeriesMut, continue_coordinate,
    horner,
};
use crate::numerics::{TimePolynomial, scale_orders, step_powers};

/// Position (m), velocity (m/s) and acceleration (m/s^2) of a prescribed end at a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EndSample {
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    pub acc: [f64; 2],
}

/// Solver state of one chain, all of it in this value (no heap).
#[derive(Clone, Debug)]
pub struct FixedChain<K: Kernel, const X: usize, const H: usize> {
    kernel: K,
    constants: LinkConstants,
    step: f64,
    x: [f64; X],
    y: [f64; X],
    h: [f64; H],
    v: [f64; H],
    solved: bool,
}

impl<K: Kernel, const X: usize, const H: usize> FixedChain<K, X, H> {
    /// A chain at rest or moving with `velocities`, nodes at `nodes` (N + 1 of each),
    /// stepping `step` seconds per tick. Fails with `Shape` when X, H do not fit the kernel.
    pub fn new(
        kernel: K,
        constants: LinkConstants,
        step: f64,
        nodes: &[[f64; 2]],
        velocities: &[[f64; 2]],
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
            x: [0.0; X],
            y: [0.0; X],
            h: [0.0; H],
            v: [0.0; H],
            solved: false,
        };
        let pl = m + 3;
        for k in 0..=n {
            c.x[k * pl] = nodes[k][0];
            c.y[k * pl] = nodes[k][1];
            c.x[k * pl + 1] = step * velocities[k][0];
            c.y[k * pl + 1] = step * velocities[k][1];
        }
        Ok(c)
    }

    fn set_end(&mut self, k: usize, e: &EndSample) {
        let pl = self.kernel.terms() + 3;
        let t = self.step;
        for (coords, i) in [(&mut self.x, 0), (&mut self.y, 1)] {
            let c = &mut coords[k * pl..(k + 1) * pl];
            c.fill(0.0);
            c[0] = e.pos[i];
            c[1] = t * e.vel[i];
            c[2] = 0.5 * t * t * e.acc[i];
        }
    }

    /// Advances one tick with the ends' motion at its start.
    pub fn tick(&mut self, left: &EndSample, right: &EndSample) -> Result<(), KernelError> {
        let n = self.kernel.links();
        let pl = self.kernel.terms() + 3;
        if self.solved {
            for k in 1..n {
                continue_coordinate(&mut self.x[k * pl..(k + 1) * pl]);
                continue_coordinate(&mut self.y[k * pl..(k + 1) * pl]);
            }
        }
        self.set_end(0, left);
        self.set_end(n, right);
        let view = SeriesMut {
            step: self.step,
            // The fixed-size kernels have no loads given in absolute time.
            t0: 0.0,
            x: &mut self.x,
            y: &mut self.y,
            h: &mut self.h,
            v: &mut self.v,
            q: &[],
            p: &[],
            gx: &[],
            gy: &[],
            signs: &mut [],
            drag_zero: 0.0,
            contact: &mut [],
            slack: &mut [],
            reaction: &mut [],
            tension: &mut [],
        };
        self.kernel.solve(&self.constants, view)?;
        self.solved = true;
        Ok(())
    }

    /// Pin force (H_k, V_k) of node k (zero-based) at local time tau of the last tick (N),
    /// in the seed's convention: the right support pushes the chain with (H_{N+1}, V_{N+1}),
    /// the left one with (-H_1, -V_1).
    pub fn pin_force(&self, k: usize, tau: f64) -> [f64; 2] {
        let fl = self.kernel.terms() + 1;
        let c = &self.constants;
        let scale = c.mass_per_length * c.link_length / (self.step * self.step);
        let ev = |s: &[f64]| horner(&s[k * fl..(k + 1) * fl], tau);
        [scale * ev(&self.h), scale * ev(&self.v)]
    }

    /// Position of node k (zero-based) at local time tau of the last tick (m).
    pub fn position(&self, k: usize, tau: f64) -> [f64; 2] {
        let pl = self.kernel.terms() + 3;
        let ev = |s: &[f64]| horner(&s[k * pl..(k + 1) * pl], tau);
        [ev(&self.x), ev(&self.y)]
    }
}

/// The series of a [`FixedLine`] as a kernel takes them (with a bed, the active set and
/// multipliers too).
#[allow(clippy::too_many_arguments)]
fn line_view<'a>(
    step: f64,
    t0: f64,
    bed: bool,
    [x, y]: [&'a mut [f64]; 2],
    [h, v, reaction]: [&'a mut [f64]; 3],
    tension: &'a mut [f64],
    contact: &'a mut [bool],
    slack: &'a mut [bool],
) -> SeriesMut<'a> {
    SeriesMut {
        step,
        t0,
        x,
        y,
        h,
        v,
        q: &[],
        p: &[],
        gx: &[],
        gy: &[],
        signs: &mut [],
        drag_zero: 0.0,
        contact: if bed { contact } else { &mut [] },
        slack: if bed { slack } else { &mut [] },
        reaction: if bed { reaction } else { &mut [] },
        tension: if bed { tension } else { &mut [] },
    }
}

macro_rules! view {
    ($line:expr, $t0:expr) => {
        line_view(
            $line.step,
            $t0,
            $line.bed.is_some(),
            [&mut $line.x, &mut $line.y],
            [&mut $line.h, &mut $line.v, &mut $line.reaction],
            &mut $line.tension,
            &mut $line.contact,
            &mut $line.slack,
        )
    };
}

/// A one-sided event of a [`FixedLine`]: node k (zero-based) lands on the bed or lifts off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BedEvent {
    Landing(usize),
    LiftOff(usize),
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

/// A line with one-sided bed contact in fixed-size storage, for fixed-rate controllers: its
/// whole state (the kernel, the series, the active set) is this value, on the stack, and a
/// tick allocates nothing. Both ends are prescribed by samples (position, velocity,
/// acceleration) at each tick; over a tick each follows the quintic Hermite interpolant
/// between its last two samples ([`TimePolynomial::hermite`], as a coupled end does). The
/// kernel solves the tick in one subinterval, or in several where a node lands on the bed
/// or lifts off inside it: the subinterval is cut at the event (Bernstein isolation,
/// [`crate::events::first_sign_change`], of each moving node's height above the bed or
/// its bed reaction), the landing's impact is the kernel's ([`Kernel::impact`], the least
/// kinetic energy jump of [`crate::jump`]), and the next subinterval takes the rest of the
/// tick. These are the rules of a run's one-sided constraints (`crate::unilateral`): a
/// resting node whose reaction is negative at a subinterval's start lifts off before it
/// is solved again, a node just lifted off is not stopped for at once, a landing slower
/// than [`GENTLE_IMPACT`] releases nothing. Without step control: the tick must be short
/// enough for the series of M terms to converge (what a run's tolerance would choose), and
/// without drift projection. Kernels with drag are not for it (the drag's branch re-solves
/// are the stepper's).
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
    tick: f64,
    /// Time at the end of the last tick (s), and the samples there.
    t: f64,
    samples: [EndSample; 2],
    /// The last subinterval's series, its length, and whether it is solved.
    step: f64,
    x: [f64; X],
    y: [f64; X],
    h: [f64; H],
    v: [f64; H],
    reaction: [f64; H],
    tension: [f64; Q],
    contact: [bool; NODES],
    slack: [bool; LINKS],
    solved: bool,
    /// Nodes lifted off at the current subinterval's start, and the event found at the
    /// end of the last subinterval (applied at the next one's start).
    fresh: [bool; NODES],
    pending: Option<BedEvent>,
    landings: u64,
    lift_offs: u64,
    subintervals: u64,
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
    /// m and m/s), the nodes `resting` on the bed at height `bed` (with a bed), the ends
    /// at `ends` (left, right), ticking `tick` seconds; `reference_mass` is the kernel's R
    /// (the chain's mass over N). Fails with `Shape` when the sizes do not fit the kernel,
    /// with [`TickError::Tick`] for a tick that is not a positive number of seconds.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        kernel: K,
        reference_mass: f64,
        bed: Option<f64>,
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
        {
            return Err(shape);
        }
        let s = LineState {
            reference_mass,
            bed,
            tick,
            t,
            samples: ends,
            step: tick,
            x: [0.0; X],
            y: [0.0; X],
            h: [0.0; H],
            v: [0.0; H],
            reaction: [0.0; H],
            tension: [0.0; Q],
            contact: [false; NODES],
            slack: [false; LINKS],
            solved: false,
            fresh: [false; NODES],
            pending: None,
            landings: 0,
            lift_offs: 0,
            subintervals: 0,
        };
        let mut line = Self { kernel, s };
        let pl = m + 3;
        for k in 0..=n {
            line.s.x[k * pl] = nodes[k][0];
            line.s.y[k * pl] = nodes[k][1];
            line.s.x[k * pl + 1] = tick * velocities[k][0];
            line.s.y[k * pl + 1] = tick * velocities[k][1];
            if let Some(b) = bed.filter(|_| resting[k] && k > 0 && k < n) {
                line.s.contact[k] = true;
                line.s.y[k * pl] = b;
            }
        }
        // A moving line's velocities made consistent with the resting nodes, one-sided (a
        // node the start pulls up lifts off), as a run starts (`crate::problem`); from
        // `crate::initial::initial_state` they are already, and only the active set may
        // change.
        let moving = velocities.iter().any(|v| v[0] != 0.0 || v[1] != 0.0);
        if bed.is_some() && moving {
            let before = line.s.contact;
            let cause = Impact::Start {
                left: [0.0; 2],
                right: [0.0; 2],
            };
            line.kernel
                .impact(view!(line.s, t), cause)
                .map_err(|source| TickError::Kernel { t, source })?;
            for k in 0..NODES {
                if before[k] && !line.s.contact[k] {
                    line.s.lift_offs += 1;
                }
            }
        }
        Ok(line)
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
            // The moving nodes' start from the last subinterval's end (Eqs. 19, 22), its
            // velocity coefficient rescaled to this subinterval's length.
            let ratio = step / self.s.step;
            for k in 1..n {
                for c in [&mut self.s.x, &mut self.s.y] {
                    let node = &mut c[k * pl..(k + 1) * pl];
                    if self.s.solved {
                        continue_coordinate(node);
                    }
                    node[1] *= ratio;
                    node[2..].fill(0.0);
                }
            }
            self.s.step = step;
            for (k, path) in [(0, &paths[0]), (n, &paths[1])] {
                path[0].taylor_in_time(t0, step, &mut self.s.x[k * pl..(k + 1) * pl]);
                path[1].taylor_in_time(t0, step, &mut self.s.y[k * pl..(k + 1) * pl]);
            }
            self.s.fresh = [false; NODES];
            self.apply_pending(t0)?;
            self.solve(t0)?;
            // Release a resting node the solve pulls down, one at a time, and solve again.
            while let Some(k) = self.most_negative_reaction() {
                self.s.contact[k] = false;
                self.s.fresh[k] = true;
                self.s.lift_offs += 1;
                self.solve(t0)?;
            }
            self.s.solved = true;
            self.s.subintervals += 1;
            match self.first_event(pl, fl) {
                Some((tau, event)) if tau < 1.0 => {
                    // Cut at the event (one 1e-9 of the subinterval on at the very start).
                    let s = tau.max(1e-9);
                    self.rescale(s, pl, fl);
                    self.s.pending = Some(event);
                    t0 += step * s;
                }
                Some((_, event)) => {
                    self.s.pending = Some(event);
                    break;
                }
                None => break,
            }
        }
        self.s.t = t_end;
        self.s.samples = [*left, *right];
        Ok(())
    }

    /// The last subinterval's series to `s` times its length (position coefficient j times
    /// s^j, force coefficient j times s^(j+2), as the stepper's rescale).
    fn rescale(&mut self, s: f64, pl: usize, fl: usize) {
        let powers = step_powers(s, pl);
        let powers = &powers[..pl];
        for c in [&mut self.s.x[..], &mut self.s.y] {
            scale_orders(c, pl, powers);
        }
        for c in [
            &mut self.s.h[..],
            &mut self.s.v,
            &mut self.s.reaction,
            &mut self.s.tension,
        ] {
            scale_orders(c, fl, &powers[2..]);
        }
        self.s.step *= s;
    }

    /// The event found at the end of the last subinterval, at this one's start: a landing
    /// node set on the bed with its impact, a lifting node released.
    fn apply_pending(&mut self, t0: f64) -> Result<(), TickError> {
        let pl = self.kernel.terms() + 3;
        match self.s.pending.take() {
            Some(BedEvent::Landing(k)) => {
                let Some(b) = self.s.bed else { return Ok(()) };
                self.s.contact[k] = true;
                self.s.y[k * pl] = b;
                let speed = self.s.y[k * pl + 1] / self.s.step;
                let cause = Impact::Landing {
                    node: k,
                    gentle: speed.abs() < GENTLE_IMPACT,
                };
                self.kernel
                    .impact(view!(self.s, t0), cause)
                    .map_err(|source| TickError::Kernel { t: t0, source })?;
                self.s.landings += 1;
            }
            Some(BedEvent::LiftOff(k)) => {
                self.s.contact[k] = false;
                self.s.fresh[k] = true;
                self.s.lift_offs += 1;
            }
            None => {}
        }
        Ok(())
    }

    fn solve(&mut self, t0: f64) -> Result<(), TickError> {
        let constants = LinkConstants {
            link_length: 0.0,
            mass_per_length: 0.0,
            gravity: 0.0,
        };
        self.kernel
            .solve(&constants, view!(self.s, t0))
            .map_err(|source| TickError::Kernel { t: t0, source })?;
        let finite = [
            &self.s.x[..],
            &self.s.y,
            &self.s.h,
            &self.s.v,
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

    /// The resting node with the most negative bed reaction at the subinterval's start.
    fn most_negative_reaction(&self) -> Option<usize> {
        let fl = self.kernel.terms() + 1;
        let mut worst: Option<(f64, usize)> = None;
        for k in 0..NODES {
            let r = self.s.reaction[k * fl];
            if self.s.contact[k] && r < 0.0 && worst.is_none_or(|(w, _)| r < w) {
                worst = Some((r, k));
            }
        }
        worst.map(|(_, k)| k)
    }

    /// The first landing or lift-off in (0, 1] of the solved subinterval.
    fn first_event(&self, pl: usize, fl: usize) -> Option<(f64, BedEvent)> {
        let b = self.s.bed?;
        let mut first: Option<(f64, BedEvent)> = None;
        let mut poly = [0.0; crate::numerics::MAX_TERMS + 3];
        for k in 1..LINKS {
            let (p, event, fresh) = if self.s.contact[k] {
                let p = &mut poly[..fl];
                p.copy_from_slice(&self.s.reaction[k * fl..(k + 1) * fl]);
                (p, BedEvent::LiftOff(k), false)
            } else {
                let p = &mut poly[..pl];
                p.copy_from_slice(&self.s.y[k * pl..(k + 1) * pl]);
                p[0] -= b;
                (p, BedEvent::Landing(k), self.s.fresh[k])
            };
            if let Some(tau) = first_departure(p, fresh)
                && first.is_none_or(|(f, _)| tau < f)
            {
                first = Some((tau, event));
            }
        }
        first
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
        [scale * sum(&self.s.h), scale * sum(&self.s.v)]
    }

    /// Position of node k at the end of the last tick (m).
    pub fn position(&self, k: usize) -> [f64; 2] {
        let pl = self.kernel.terms() + 3;
        let sum = |s: &[f64]| s[k * pl..(k + 1) * pl].iter().sum::<f64>();
        [sum(&self.s.x), sum(&self.s.y)]
    }

    /// Whether node k rests on the bed (at the last subinterval's start).
    pub fn resting(&self, k: usize) -> bool {
        self.s.contact[k]
    }

    /// Landings and lift-offs so far, and the subintervals solved.
    pub fn counts(&self) -> [u64; 3] {
        [self.s.landings, self.s.lift_offs, self.s.subintervals]
    }
}
