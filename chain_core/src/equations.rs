//! What equations a scene has, behind the one trait the stepper drives ([`Equations`]).
//!
//! The stepper's loop is the same for every scene: continue the series, fill the ends' and
//! loads' series, let the equations prepare the subinterval's start, solve the M + 1 orders,
//! choose T, check the residuals, cut at events. What differs from scene to scene is here:
//!
//! | | [`SeedEquations`] (the seed's uniform chain) | [`EffectEquations`] (effects, one-sided constraints) |
//! |---|---|---|
//! | residual check at tau = 1 | [`seed_residual`]: Eqs. (14), (16), (35c) | [`crate::effects::kernel::residual`]: each link's own constants, the effects' terms |
//! | step cuts ([`Equations::cut`]) | none | before the check, a drag's relative velocity crossing zero ([`crate::effects::drag`]); after it, a landing, lift-off, slack or snap ([`crate::unilateral`]) |
//! | resets ([`Equations::reset`]) | none | at each event's next start, its impact ([`crate::kernel::Impact`]); and at the run's start ([`Equations::start`]) |
//! | re-solves ([`Equations::resolve`]) | none | after each solve, a one-sided constraint released; at the chosen length, a drag branch taken from rest |
//! | drift projection | the uniform links | each link's own length, a free end, the active set |
//!
//! The stepper holds its equations as a `Box<dyn Equations<K>>` chosen once from the model
//! ([`equations_for`]): its calls are a handful per subinterval, beside the M + 1 solves,
//! so the indirection costs nothing measurable (docs/performance.md).

use crate::block::Dim;
use crate::effects::EffectKernel;
use crate::effects::drag::DragCheck;
use crate::effects::kernel::ResidualWork;
use crate::kernel::{Kernel, KernelError, LinkConstants, SIXTH, Series, Shape};
use crate::model::ChainProps;
use crate::model::{Model, SceneError, Side};
use crate::numerics::{Residual, horner};
use crate::residual::{LinkBalance, NodeAtEnd, residual_over};
use crate::statics::{Catenary, catenary};
use crate::unilateral::{Event, EventKind, Unilateral};

/// When the equations may have a solved subinterval solved again ([`Equations::resolve`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resolve {
    /// Right after each solve, at the trial length too: solved again for as long as the
    /// equations ask (a one-sided constraint released at the start).
    AfterSolve,
    /// Once, at the subinterval's chosen length (a drag's relative velocity that starts at
    /// zero to the motion's scale takes the branch of the motion that follows).
    AtStep,
}

/// Where a solved subinterval may end early ([`Equations::cut`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cut {
    /// Before the residual check, with the series at the chosen length: the step ends at
    /// the root and the next starts from there with the length the control chooses (a
    /// drag's relative velocity changing sign).
    BeforeCheck,
    /// After the check: the step ends at the root, the event found is applied at the next
    /// start ([`Equations::reset`]), and the next step resumes the uncut length (a
    /// one-sided event).
    AfterCheck,
}

/// The equations of a scene as the stepper sees them: what it asks before and after each
/// solve, in a few general hooks (a reset at a step's start, re-solves after a solve, the
/// roots that cut a step), so that an effect with events of its own adds no method here.
/// Every method has the seed's answer as its default (nothing to do, nothing to cut),
/// except the residual check. `Send + Sync`: a stepper may run on another thread (the
/// Python package releases the GIL while it steps; batches run cases in parallel).
pub trait Equations<K: Kernel<D>, const D: usize = 2>: Send + Sync {
    /// The run's start at `t`, positions and velocities in `series`: the one-sided
    /// constraints' active set and, when the chain moves (`moving`), the velocities made
    /// consistent with it ([`Unilateral::start_impact`]).
    fn start(&mut self, _kernel: &mut K, _series: &mut Series<D>, _t: f64, _moving: bool) {}

    /// Each link's length and a free end, for the drift projection; `None`: the uniform
    /// links of the constants, both ends prescribed.
    fn geometry(&self) -> Option<(&[f64], Option<Side>)> {
        None
    }

    /// The reset at a subinterval's start `t0`, before its solve: what the last step's cut
    /// left pending applied (an impact changes the velocities and the active set).
    fn reset(
        &mut self,
        _kernel: &mut K,
        _series: &mut Series<D>,
        _t0: f64,
    ) -> Result<(), KernelError> {
        Ok(())
    }

    /// Whether the solve depends on the subinterval's length beyond the rescaling of its
    /// coefficients (the drag's branches are chosen at it): a tolerance-driven step then
    /// takes its [`Resolve::AtStep`] re-solve and its [`Cut::BeforeCheck`] cut at the
    /// length it chose.
    fn length_dependent(&self) -> bool {
        false
    }

    /// After a solve at `t0`: whether the subinterval must be solved again, `when` says
    /// at which point; the equations set in `series` what the new solve takes (an active
    /// set with a constraint released, the drag's zero threshold).
    fn resolve(&mut self, _series: &mut Series<D>, _t0: f64, _when: Resolve) -> bool {
        false
    }

    /// After the re-solve a [`Resolve::AtStep`] asked for: what the equations take again
    /// from the new series (the drag's relative velocities).
    fn resolved(&mut self, _series: &Series<D>) {}

    /// The first root in (0, 1] of the solved subinterval at which it ends (see [`Cut`]).
    fn cut(&mut self, _series: &Series<D>, _when: Cut) -> Option<f64> {
        None
    }

    /// The residuals of the solved subinterval at tau = 1 (see [`Residual`]).
    fn residual(
        &mut self,
        shape: K::Shape,
        series: &Series<D>,
        constants: &LinkConstants,
    ) -> Residual;

    /// After a subinterval is accepted: what the next one's series take from it (the
    /// drag's zero threshold, a fraction of this one's motion).
    fn accepted(&mut self, _series: &mut Series<D>) {}

    /// The one-sided constraints' state, when the chain has them.
    fn unilateral(&self) -> Option<&Unilateral<D>> {
        None
    }

    /// Takes the events recorded since the last call (none without one-sided constraints).
    fn drain_events(&mut self) -> Vec<Event<D>> {
        Vec::new()
    }

    /// A copy of the whole state (a stepper's checkpoint).
    fn clone_box(&self) -> Box<dyn Equations<K, D>>;

    /// What the equations carry from one subinterval to the next beyond the series: the
    /// one-sided event found at the last subinterval's end ([`Unilateral::pending`]).
    fn pending(&self) -> Option<(EventKind, usize)> {
        None
    }

    /// Sets what [`Equations::pending`] gives (a saved state's); false when these
    /// equations cannot hold it (no one-sided constraints).
    fn set_pending(&mut self, pending: Option<(EventKind, usize)>) -> bool {
        pending.is_none()
    }
}

/// What a scene's equations give a run to start from, before any stepper exists: the
/// static shape between the ends and the velocities consistent with the constraints
/// (the seed's Section 2.2). The part of [`Equations`] that does not need a kernel.
pub trait Start {
    /// The static shape at t = 0 between the ends at `left` and `right` (Eq. 15 holds):
    /// the catenary of the scene's chain, on the bed where it reaches it.
    fn static_shape(
        &self,
        model: &Model,
        left: [f64; 2],
        right: [f64; 2],
    ) -> Result<Catenary, SceneError>;

    /// The velocities at t = 0 at positions `nodes`, with the ends moving at `ends` (left,
    /// right): the `given` ones (made consistent with one-sided constraints), else the
    /// least kinetic energy ones that satisfy Eq. (16) (zero when the ends are at rest).
    fn start_velocities(
        &self,
        model: &Model,
        nodes: &[[f64; 2]],
        given: Option<Vec<[f64; 2]>>,
        ends: [[f64; 2]; 2],
    ) -> Result<Vec<[f64; 2]>, KernelError>;
}

/// The start of `model`'s equations ([`Start`]): the seed's or the effects', as
/// [`equations_for`] chooses them.
pub fn start_of(model: &Model) -> Box<dyn Start> {
    if model.has_extra_effects() {
        Box::new(EffectStart)
    } else {
        Box::new(SeedEquations)
    }
}

impl Start for SeedEquations {
    fn static_shape(
        &self,
        model: &Model,
        left: [f64; 2],
        right: [f64; 2],
    ) -> Result<Catenary, SceneError> {
        catenary(&model.chain, left, right)
            .map_err(|e| SceneError::new("initial.shape", e.to_string()))
    }

    /// The given velocities, else the least-energy ones: [`EffectStart`]'s rule, which
    /// for a chain without one-sided constraints is exactly that.
    fn start_velocities(
        &self,
        model: &Model,
        nodes: &[[f64; 2]],
        given: Option<Vec<[f64; 2]>>,
        ends: [[f64; 2]; 2],
    ) -> Result<Vec<[f64; 2]>, KernelError> {
        EffectStart.start_velocities(model, nodes, given, ends)
    }
}

/// The start of the equations with effects ([`EffectEquations`]): it needs none of their
/// run's state.
#[derive(Clone, Copy, Debug, Default)]
pub struct EffectStart;

impl Start for EffectStart {
    /// The equilibrium with the effects ([`crate::effects::statics::equilibrium`]); with a
    /// seabed that shape where it stays above the bed, else the shape lying on it
    /// ([`crate::effects::bed_statics::static_shape_on_bed`]).
    fn static_shape(
        &self,
        model: &Model,
        left: [f64; 2],
        right: [f64; 2],
    ) -> Result<Catenary, SceneError> {
        let c = crate::effects::statics::equilibrium(model, left, right)
            .map_err(|e| SceneError::new("initial.shape", e.to_string()));
        let Some(bed) = model.physics.seabed else {
            return c;
        };
        let a = model.chain.link_length();
        let below = |c: &Catenary| {
            c.nodes
                .iter()
                .any(|p| p[1] < bed.height - crate::model::CONSISTENCY * a)
        };
        match c {
            Ok(c) if !below(&c) => Ok(c),
            _ => crate::effects::bed_statics::static_shape_on_bed(model, bed.height, left, right),
        }
    }

    /// With one-sided constraints, given velocities that move are made consistent with
    /// them too (the resting nodes and the taut links), one-sided, as the stepper starts,
    /// and the least-energy start is solved with them, from rest (a link the start would
    /// push is released by its own impulse); without, the effects kernel's least-energy
    /// velocities.
    fn start_velocities(
        &self,
        model: &Model,
        nodes: &[[f64; 2]],
        given: Option<Vec<[f64; 2]>>,
        [left, right]: [[f64; 2]; 2],
    ) -> Result<Vec<[f64; 2]>, KernelError> {
        let n = model.chain.links;
        let one_sided = model.physics.unilateral();
        match given {
            Some(v) if one_sided && v.iter().any(|v| *v != [0.0; 2]) => {
                EffectKernel::for_model(model, 1).start_velocities(nodes, Some(&v), [left, right])
            }
            Some(v) => Ok(v),
            None if left == [0.0; 2] && right == [0.0; 2] => Ok(vec![[0.0; 2]; n + 1]),
            None if one_sided => {
                EffectKernel::for_model(model, 1).start_velocities(nodes, None, [left, right])
            }
            None => EffectKernel::for_model(model, 1).impulse_velocities(nodes, left, right),
        }
    }
}

/// The seed's equations: N uniform links under self-weight and distributed loads, both
/// ends prescribed (Eqs. 35a-35c, 37).
#[derive(Clone, Copy, Debug, Default)]
pub struct SeedEquations;

impl<K: Kernel> Equations<K> for SeedEquations {
    fn residual(&mut self, shape: K::Shape, series: &Series, c: &LinkConstants) -> Residual {
        seed_residual(shape, series, c)
    }

    fn clone_box(&self) -> Box<dyn Equations<K>> {
        Box::new(*self)
    }
}

/// The equations of a chain with effects beyond the seed's: each link's own constants,
/// water, added mass, drag, point bodies, a free end, and the one-sided constraints (a
/// seabed, slack links) when the scene has them.
#[derive(Clone, Debug)]
pub struct EffectEquations {
    props: ChainProps,
    work: ResidualWork,
    unilateral: Option<Unilateral>,
}

impl EffectEquations {
    /// The equations of `model`, whose moving nodes are `moving`, for series of M = `terms`.
    pub fn new(model: &Model, moving: core::ops::Range<usize>, terms: usize) -> Self {
        let props = ChainProps::of(model);
        let work = ResidualWork::new(&props, terms);
        let unilateral = props
            .unilateral()
            .then(|| Unilateral::new(&props, moving, terms));
        Self {
            props,
            work,
            unilateral,
        }
    }

    fn drag(&mut self) -> Option<&mut DragCheck> {
        self.work.drag.as_mut()
    }
}

impl<K: Kernel> Equations<K> for EffectEquations {
    fn start(&mut self, kernel: &mut K, series: &mut Series, t: f64, moving: bool) {
        let Some(u) = &mut self.unilateral else {
            return;
        };
        u.start(series);
        // Velocities consistent with the one-sided constraints (the impulse problem of an
        // impact, one-sided, its energy not counted: it is the initial state's). From
        // `initial::initial_state` they already are, and nothing changes. A kernel without
        // impacts has no one-sided constraints to start.
        if moving {
            let _ = u.start_impact(kernel, series, t);
        }
    }

    fn geometry(&self) -> Option<(&[f64], Option<Side>)> {
        Some((&self.props.a, self.props.free))
    }

    fn reset(&mut self, kernel: &mut K, series: &mut Series, t0: f64) -> Result<(), KernelError> {
        match &mut self.unilateral {
            Some(u) => u.apply_pending(kernel, series, t0),
            None => Ok(()),
        }
    }

    fn length_dependent(&self) -> bool {
        self.work.drag.is_some()
    }

    fn resolve(&mut self, series: &mut Series, t0: f64, when: Resolve) -> bool {
        match when {
            Resolve::AfterSolve => self
                .unilateral
                .as_mut()
                .is_some_and(|u| u.release(series, t0)),
            Resolve::AtStep => {
                let props = &self.props;
                let zero = self
                    .work
                    .drag
                    .as_mut()
                    .and_then(|check| check.resolve_threshold(props, series));
                if let Some(zero) = zero {
                    series.drag.zero = zero;
                }
                zero.is_some()
            }
        }
    }

    fn resolved(&mut self, series: &Series) {
        let current = self.props.current.clone();
        if let Some(check) = self.drag() {
            check.velocities(current.as_ref(), series);
        }
    }

    fn cut(&mut self, series: &Series, when: Cut) -> Option<f64> {
        match when {
            Cut::BeforeCheck => {
                let props = &self.props;
                self.work
                    .drag
                    .as_mut()
                    .and_then(|check| check.first_crossing(props, series))
            }
            Cut::AfterCheck => self.unilateral.as_mut().and_then(|u| u.first_event(series)),
        }
    }

    fn residual(&mut self, _shape: K::Shape, series: &Series, _c: &LinkConstants) -> Residual {
        crate::effects::kernel::residual(&self.props, series, &mut self.work)
    }

    fn accepted(&mut self, series: &mut Series) {
        if let Some(check) = &self.work.drag {
            // The next subinterval's threshold: this one's motion.
            series.drag.zero = crate::effect_terms::ZERO_SPEED * check.motion_scale();
        }
    }

    fn unilateral(&self) -> Option<&Unilateral> {
        self.unilateral.as_ref()
    }

    fn drain_events(&mut self) -> Vec<Event> {
        match &mut self.unilateral {
            Some(u) => u.drain_events().collect(),
            None => Vec::new(),
        }
    }

    fn clone_box(&self) -> Box<dyn Equations<K>> {
        Box::new(self.clone())
    }

    fn pending(&self) -> Option<(EventKind, usize)> {
        self.unilateral.as_ref().and_then(|u| u.pending())
    }

    fn set_pending(&mut self, pending: Option<(EventKind, usize)>) -> bool {
        match &mut self.unilateral {
            Some(u) => {
                u.set_pending(pending);
                true
            }
            None => pending.is_none(),
        }
    }
}

/// The equations of `model` for a stepper whose kernel is `K`: the seed's when the model
/// has no effect beyond self-weight and distributed loads, else the effects'. The one place
/// the choice is made.
pub fn equations_for<K: Kernel>(
    model: &Model,
    moving: core::ops::Range<usize>,
    terms: usize,
) -> Box<dyn Equations<K>> {
    if model.has_extra_effects() {
        Box::new(EffectEquations::new(model, moving, terms))
    } else {
        Box::new(SeedEquations)
    }
}

/// The equations a stepper of D coordinates takes from a model, implemented on
/// [`Dim<D>`] for each dimension that has equations (the plane's: [`equations_for`]).
/// The stepper asks for `Dim<D>: EquationsOf<D>`, so a new dimension brings its
/// equations here and the stepper stays as it is.
pub trait EquationsOf<const D: usize> {
    /// The equations of `model`, whose moving nodes are `moving`, for series of M = `terms`.
    fn equations<K: Kernel<D>>(
        model: &Model,
        moving: core::ops::Range<usize>,
        terms: usize,
    ) -> Box<dyn Equations<K, D>>;
}

impl EquationsOf<2> for Dim<2> {
    fn equations<K: Kernel>(
        model: &Model,
        moving: core::ops::Range<usize>,
        terms: usize,
    ) -> Box<dyn Equations<K>> {
        equations_for(model, moving, terms)
    }
}

impl EquationsOf<3> for Dim<3> {
    /// The seed's equations in space ([`SpaceSeedEquations`]): a scene in space has no
    /// effect beyond self-weight and distributed loads (the scene reader refuses the
    /// others in space, naming the key).
    fn equations<K: Kernel<3>>(
        _model: &Model,
        _moving: core::ops::Range<usize>,
        _terms: usize,
    ) -> Box<dyn Equations<K, 3>> {
        Box::new(SpaceSeedEquations)
    }
}

/// The seed's equations in space: N uniform ball-jointed links under self-weight and
/// distributed loads, both ends prescribed ([`crate::space`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct SpaceSeedEquations;

impl<K: Kernel<3>> Equations<K, 3> for SpaceSeedEquations {
    fn residual(&mut self, shape: K::Shape, series: &Series<3>, c: &LinkConstants) -> Residual {
        crate::space::space_residual(shape, series, c)
    }

    fn clone_box(&self) -> Box<dyn Equations<K, 3>> {
        Box::new(*self)
    }
}

/// The seed's residuals of a solved subinterval at tau = 1 (see [`Residual`]): the
/// skeleton's length (14) and rate (16) checks ([`residual_over`]) with the seed's moment
/// equation (35c, divided by R a) against the chain's force scale ([`SeedBalance`]).
#[inline]
pub fn seed_residual<S: Shape>(shape: S, series: &Series, c: &LinkConstants) -> Residual {
    residual_over(shape, series, &mut SeedBalance::new(shape, series, c))
}

/// The seed's link balance at tau = 1 ([`LinkBalance`]): the moment equation (35c) over
/// R a, with the weight's moment and the distributed loads' (Eq. 10b), one link length
/// for the whole chain.
pub struct SeedBalance<'a> {
    series: &'a Series,
    fl: usize,
    loads: bool,
    t2_g: f64,
    inv_a: f64,
    inv_a2: f64,
    weight_moment: f64,
    load_moment: f64,
}

impl<'a> SeedBalance<'a> {
    /// The constants of `series`'s subinterval, once per check. Reciprocals once:
    /// divisions in the loop would cost more than the rest of it.
    #[inline(always)]
    pub fn new<S: Shape>(shape: S, series: &'a Series, c: &LinkConstants) -> Self {
        let (a, t) = (c.link_length, series.step);
        let loads = !series.load[0].is_empty();
        let inv_a = 1.0 / a;
        Self {
            series,
            fl: shape.force_len(),
            loads,
            t2_g: t * t * c.gravity,
            inv_a,
            inv_a2: 1.0 / (a * a),
            weight_moment: 0.5 * t * t * c.gravity * inv_a,
            load_moment: if loads {
                0.5 * t * t * inv_a / c.mass_per_length
            } else {
                0.0
            },
        }
    }
}

impl LinkBalance for SeedBalance<'_> {
    #[inline(always)]
    fn scale_floor(&self) -> f64 {
        self.t2_g
    }

    #[inline(always)]
    fn inv_length_squared(&self, _l: usize) -> f64 {
        self.inv_a2
    }

    /// (35c) at tau = 1: (d_y F_x - d_x F_y) / a + T^2 g d_x / (2a) + the loads' moment,
    /// with F = H_{k+1} - (2 X_{k+1} + X_k) / 6.
    #[inline(always)]
    fn balance(&mut self, k: usize, left: &NodeAtEnd, right: &NodeAtEnd) -> [f64; 3] {
        let d = left.link_to(right);
        let (ra, la) = (right.acceleration(), left.acceleration());
        let fx = right.force[0] - (2.0 * ra[0] + la[0]) * SIXTH;
        let fy = right.force[1] - (2.0 * ra[1] + la[1]) * SIXTH;
        let mut moment = (d[1] * fx - d[0] * fy) * self.inv_a + self.weight_moment * d[0];
        if self.loads {
            let fl = self.fl;
            let q = horner(&self.series.load[0][k * fl..(k + 1) * fl], 1.0);
            let p = horner(&self.series.load[1][k * fl..(k + 1) * fl], 1.0);
            moment += self.load_moment * (q * d[1] + p * d[0]);
        }
        [0.0, 0.0, moment]
    }

    #[inline(always)]
    fn checks_force(&self) -> bool {
        false
    }
}
