//! The stepper, the one-sided constraints' driver and the run loop at D = 3, before any
//! kernel in space exists. A planar scene placed in the x-z plane of space
//! (`chain_core::model::scene_coordinate`), stepped by `Stepper<_, 3>` with
//! `Unilateral<3>` and run by `run::run` at D = 3, is solved through the planar kernels:
//! each solve and each impact is copied into a planar series and back (`InSpace`). The
//! run must give the planar run's numbers to the last bit, with y zero throughout: the
//! known series per coordinate, continuation, step control, the drift projection, the
//! events on the vertical coordinate, the impacts, the dense output and the rows are then
//! what they are in the plane. Two lengths the run measures with `hypot` in the plane (an
//! impact's axial velocity jump, and a slack chain's link-length error) are a square root
//! of a sum of squares at D = 3, so they agree to a few units in the last place instead.

use chain_core::effects::EffectKernel;
use chain_core::effects::kernel::{ResidualWork, residual as effect_residual};
use chain_core::equations::{Cut, Equations, Resolve, seed_residual};
use chain_core::initial::{State, initial_state};
use chain_core::kernel::{
    GenericKernel, Impact, Impulses, JumpBuffers, JumpWork, Kernel, KernelError, LinkConstants,
    Series, SeriesMut,
};
use chain_core::model::{ChainProps, Model, Side};
use chain_core::numerics::Residual;
use chain_core::run::{Observer, Report, Row, RunOptions, run};
use chain_core::scene::{Scene, parse_scene};
use chain_core::stepper::Stepper;
use chain_core::unilateral::{Event, Unilateral};

/// Where the plane's coordinates sit in space: x is x, the plane's y (up) is z.
const IN_SPACE: [usize; 2] = [0, 2];

fn space(v: [f64; 2]) -> [f64; 3] {
    [v[0], 0.0, v[1]]
}

fn plane(v: [f64; 3]) -> [f64; 2] {
    assert_eq!(v[1], 0.0, "a planar scene leaves its plane");
    [v[0], v[2]]
}

/// What a planar series holds, borrowed from a series in space.
struct SpaceParts<'a> {
    step: f64,
    t0: f64,
    pos: [&'a [f64]; 3],
    force: [&'a [f64]; 3],
    load: [&'a [f64]; 3],
    points: [&'a [f64]; 3],
    signs: &'a [f64],
    zero: f64,
    contact: &'a [bool],
    slack: &'a [bool],
    reaction: &'a [f64],
    tension: &'a [f64],
}

impl<'a> SpaceParts<'a> {
    fn of_series(s: &'a Series<3>) -> Self {
        let o = &s.one_sided;
        Self {
            step: s.step,
            t0: s.t0,
            pos: s.pos.each_ref().map(|v| v.as_slice()),
            force: s.force.each_ref().map(|v| v.as_slice()),
            load: s.load.each_ref().map(|v| v.as_slice()),
            points: s.points.force.each_ref().map(|v| v.as_slice()),
            signs: &s.drag.signs,
            zero: s.drag.zero,
            contact: &o.contact,
            slack: &o.slack,
            reaction: &o.reaction,
            tension: &o.tension,
        }
    }

    fn of_view(s: &'a SeriesMut<'_, 3>) -> Self {
        let o = &s.one_sided;
        Self {
            step: s.step,
            t0: s.t0,
            pos: s.pos.each_ref().map(|v| &**v),
            force: s.force.each_ref().map(|v| &**v),
            load: s.load,
            points: s.points,
            signs: s.drag.signs,
            zero: s.drag.zero,
            contact: o.contact,
            slack: o.slack,
            reaction: o.reaction,
            tension: o.tension,
        }
    }

    /// Copies into the planar series `p` of the same sizes; the out-of-plane coordinate
    /// must be zero.
    fn copy_into_plane(&self, p: &mut Series<2>) {
        p.step = self.step;
        p.t0 = self.t0;
        for (c, &i) in IN_SPACE.iter().enumerate() {
            p.pos[c].copy_from_slice(self.pos[i]);
            p.force[c].copy_from_slice(self.force[i]);
            p.load[c].copy_from_slice(self.load[i]);
            p.points.force[c].copy_from_slice(self.points[i]);
        }
        let out_of_plane = [self.pos[1], self.force[1], self.load[1], self.points[1]];
        assert!(
            out_of_plane.iter().all(|v| v.iter().all(|&c| c == 0.0)),
            "a planar scene leaves its plane"
        );
        p.drag.signs.copy_from_slice(self.signs);
        p.drag.zero = self.zero;
        let o = &mut p.one_sided;
        o.contact.copy_from_slice(self.contact);
        o.slack.copy_from_slice(self.slack);
        o.reaction.copy_from_slice(self.reaction);
        o.tension.copy_from_slice(self.tension);
    }
}

/// What a planar solve or impact wrote, back into the series in space.
fn from_plane(p: &Series<2>, s: &mut SeriesMut<'_, 3>) {
    for (c, &i) in IN_SPACE.iter().enumerate() {
        s.pos[i].copy_from_slice(&p.pos[c]);
        s.force[i].copy_from_slice(&p.force[c]);
    }
    s.drag.signs.copy_from_slice(&p.drag.signs);
    let o = &mut s.one_sided;
    o.contact.copy_from_slice(&p.one_sided.contact);
    o.slack.copy_from_slice(&p.one_sided.slack);
    o.reaction.copy_from_slice(&p.one_sided.reaction);
    o.tension.copy_from_slice(&p.one_sided.tension);
}

/// A planar series with the buffers `model`'s effects need, as the stepper makes its own.
fn planar_series(model: &Model, terms: usize) -> Series<2> {
    let physics = &model.physics;
    let mut s = Series::<2>::new(model.chain.links, terms, model.effects().loads);
    if physics
        .points
        .iter()
        .any(|b| b.fx.is_some() || b.fy.is_some())
    {
        s = s.with_node_forces();
    }
    if physics.drag.is_some() {
        s = s.with_drag_signs();
    }
    if physics.unilateral() {
        s = s.with_unilateral();
    }
    s
}

/// A planar kernel in the x-z plane of space: a `Kernel<3>` that copies each series into
/// a planar one, has the planar kernel solve it (or take the impact) and copies back.
struct InSpace<K> {
    plane: K,
    series: Series<2>,
    jump: JumpBuffers<2>,
}

impl<K: Kernel<2>> InSpace<K> {
    fn new(plane: K, model: &Model) -> Self {
        Self {
            series: planar_series(model, plane.terms()),
            jump: JumpBuffers::new(plane.links()),
            plane,
        }
    }
}

impl<K: Kernel<2>> Kernel<3> for InSpace<K> {
    type Shape = K::Shape;
    fn shape(&self) -> K::Shape {
        self.plane.shape()
    }
    fn links(&self) -> usize {
        self.plane.links()
    }
    fn terms(&self) -> usize {
        self.plane.terms()
    }
    fn engine(&self) -> &str {
        self.plane.engine()
    }
    fn pivot_ratio(&self) -> f64 {
        self.plane.pivot_ratio()
    }

    fn solve(&mut self, c: &LinkConstants, mut s: SeriesMut<'_, 3>) -> Result<(), KernelError> {
        SpaceParts::of_view(&s).copy_into_plane(&mut self.series);
        self.plane.solve(c, self.series.view())?;
        from_plane(&self.series, &mut s);
        Ok(())
    }

    fn impact(
        &mut self,
        mut s: SeriesMut<'_, 3>,
        cause: Impact<3>,
        work: JumpWork<'_, 3>,
    ) -> Result<Impulses<3>, KernelError> {
        SpaceParts::of_view(&s).copy_into_plane(&mut self.series);
        let cause = match cause {
            Impact::Landing { node, gentle } => Impact::Landing { node, gentle },
            Impact::Snap {
                link,
                restitution,
                gentle,
            } => Impact::Snap {
                link,
                restitution,
                gentle,
            },
            Impact::Start { left, right } => Impact::Start {
                left: plane(left),
                right: plane(right),
            },
        };
        let mut jump = self.jump.work();
        let out = self
            .plane
            .impact(self.series.view(), cause, jump.reborrow())?;
        from_plane(&self.series, &mut s);
        for (to, from) in work.before.iter_mut().zip(jump.before.iter()) {
            *to = space(*from);
        }
        for (to, from) in work.jump.iter_mut().zip(jump.jump.iter()) {
            *to = space(*from);
        }
        work.released_nodes.copy_from_slice(jump.released_nodes);
        work.released_links.copy_from_slice(jump.released_links);
        Ok(Impulses {
            left: space(out.left),
            right: space(out.right),
            impulse: out.impulse,
            energy_before: out.energy_before,
            energy_after: out.energy_after,
        })
    }
}

/// The equations of a planar scene in space: the one-sided constraints' `Unilateral<3>`
/// (when the scene has them) and the planar residual check on the planar copy, the seed's
/// or the effects' as `equations::equations_for` chooses. No drag (its hooks are the
/// planar equations' own and are not exercised here).
#[derive(Clone)]
struct InSpaceEquations {
    effects: Option<(ChainProps, ResidualWork)>,
    unilateral: Option<Unilateral<3>>,
    plane: Series<2>,
}

impl InSpaceEquations {
    fn new(model: &Model, moving: core::ops::Range<usize>, terms: usize) -> Self {
        assert!(model.physics.drag.is_none(), "drag is not exercised here");
        let props = ChainProps::of(model);
        let unilateral = props
            .unilateral()
            .then(|| Unilateral::new(&props, moving, terms));
        let effects = model.has_extra_effects().then(|| {
            let work = ResidualWork::new(&props, terms);
            (props, work)
        });
        Self {
            effects,
            unilateral,
            plane: planar_series(model, terms),
        }
    }
}

impl<K: Kernel<3>> Equations<K, 3> for InSpaceEquations {
    fn start(&mut self, kernel: &mut K, series: &mut Series<3>, t: f64, moving: bool) {
        if let Some(u) = &mut self.unilateral {
            u.start(series);
            if moving {
                let _ = u.start_impact(kernel, series, t);
            }
        }
    }

    fn geometry(&self) -> Option<(&[f64], Option<Side>)> {
        self.effects.as_ref().map(|(p, _)| (p.a.as_slice(), p.free))
    }

    fn reset(
        &mut self,
        kernel: &mut K,
        series: &mut Series<3>,
        t0: f64,
    ) -> Result<(), KernelError> {
        match &mut self.unilateral {
            Some(u) => u.apply_pending(kernel, series, t0),
            None => Ok(()),
        }
    }

    fn resolve(&mut self, series: &mut Series<3>, t0: f64, when: Resolve) -> bool {
        when == Resolve::AfterSolve
            && self
                .unilateral
                .as_mut()
                .is_some_and(|u| u.release(series, t0))
    }

    fn cut(&mut self, series: &Series<3>, when: Cut) -> Option<f64> {
        match when {
            Cut::AfterCheck => self.unilateral.as_mut().and_then(|u| u.first_event(series)),
            Cut::BeforeCheck => None,
        }
    }

    fn residual(&mut self, shape: K::Shape, series: &Series<3>, c: &LinkConstants) -> Residual {
        SpaceParts::of_series(series).copy_into_plane(&mut self.plane);
        match &mut self.effects {
            Some((props, work)) => effect_residual(props, &self.plane, work),
            None => seed_residual(shape, &self.plane, c),
        }
    }

    fn unilateral(&self) -> Option<&Unilateral<3>> {
        self.unilateral.as_ref()
    }

    fn drain_events(&mut self) -> Vec<Event<3>> {
        match &mut self.unilateral {
            Some(u) => u.drain_events().collect(),
            None => Vec::new(),
        }
    }

    fn clone_box(&self) -> Box<dyn Equations<K, 3>> {
        Box::new(self.clone())
    }

    fn pending(&self) -> Option<(chain_core::unilateral::EventKind, usize)> {
        self.unilateral.as_ref().and_then(|u| u.pending())
    }

    fn set_pending(&mut self, pending: Option<(chain_core::unilateral::EventKind, usize)>) -> bool {
        match &mut self.unilateral {
            Some(u) => {
                u.set_pending(pending);
                true
            }
            None => pending.is_none(),
        }
    }
}

/// One recorded row: t, positions, pin forces, reactions, tensions, contact, slack.
type RecordedRow<const D: usize> = (
    f64,
    Vec<[f64; D]>,
    Vec<[f64; D]>,
    Vec<f64>,
    Vec<f64>,
    Vec<bool>,
    Vec<bool>,
);

/// Every row and event a run hands its observer, at D coordinates.
struct Recorded<const D: usize> {
    rows: Vec<RecordedRow<D>>,
    events: Vec<Event<D>>,
}

impl<const D: usize> Recorded<D> {
    fn new() -> Self {
        Self {
            rows: Vec::new(),
            events: Vec::new(),
        }
    }
}

impl<const D: usize> Observer<D> for Recorded<D> {
    fn row(&mut self, r: &Row<'_, D>) -> Result<(), String> {
        self.rows.push((
            r.t,
            r.nodes.to_vec(),
            r.forces.to_vec(),
            r.reactions.to_vec(),
            r.tensions.to_vec(),
            r.contact.to_vec(),
            r.slack.to_vec(),
        ));
        Ok(())
    }
    fn events(&mut self, events: &[Event<D>]) -> Result<(), String> {
        self.events.extend_from_slice(events);
        Ok(())
    }
}

fn scene(name: &str) -> Scene {
    let path = format!("{}/../scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    parse_scene(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `a` and `b` within `ulps` units in the last place of the larger.
fn close(a: f64, b: f64, ulps: f64) -> bool {
    (a - b).abs() <= ulps * f64::EPSILON * a.abs().max(b.abs())
}

/// Runs `name` for `duration` s in the plane with `kernel()` and in space with the same
/// kernel in the x-z plane; the two runs' reports and recordings.
fn both_runs<K: Kernel<2> + 'static>(
    name: &str,
    duration: f64,
    kernel: impl Fn(&Model, usize) -> K,
) -> ((Report<2>, Recorded<2>), (Report<3>, Recorded<3>)) {
    let scene = scene(name);
    let (model, solver) = (&scene.model, &scene.solver);
    let init = initial_state(model, &scene.initial).unwrap_or_else(|e| panic!("{name}: {e}"));
    let opts = RunOptions {
        duration,
        interval: scene.output.interval,
    };
    let mut in_plane =
        Stepper::with_settings(model, kernel(model, solver.terms), &init.state, solver);
    let mut planar = Recorded::<2>::new();
    let planar_report = run(model, &mut in_plane, opts, &mut planar);

    let state = State::<3> {
        t: init.state.t,
        nodes: init.state.nodes.iter().copied().map(space).collect(),
        velocities: init.state.velocities.iter().copied().map(space).collect(),
    };
    let kernel = InSpace::new(kernel(model, solver.terms), model);
    let mut in_space =
        Stepper::with_equations(model, kernel, &state, solver.stepping, |moving, m| {
            Box::new(InSpaceEquations::new(model, moving, m))
        })
        .with_projection(solver.projection);
    let mut spatial = Recorded::<3>::new();
    let spatial_report = run(model, &mut in_space, opts, &mut spatial);
    ((planar_report, planar), (spatial_report, spatial))
}

/// The space run's rows, events and counts against the plane's: bitwise, but for the two
/// lengths measured by `hypot` in the plane (module docs), within 4 ulps.
fn assert_same(
    name: &str,
    plane_run: &(Report<2>, Recorded<2>),
    space_run: &(Report<3>, Recorded<3>),
) {
    let ((pr, p), (sr, s)) = (plane_run, space_run);
    assert!(
        pr.completed && sr.completed,
        "{name}: {:?} / {:?}",
        pr.error,
        sr.error
    );
    assert_eq!(pr.steps, sr.steps, "{name}: the steps differ");
    assert_eq!(pr.subintervals, sr.subintervals, "{name}");
    assert_eq!(p.rows.len(), s.rows.len(), "{name}: rows");
    for (a, b) in p.rows.iter().zip(&s.rows) {
        let lift = |v: &[[f64; 2]]| v.iter().copied().map(space).collect::<Vec<_>>();
        assert_eq!(a.0, b.0, "{name}: time");
        assert_eq!(lift(&a.1), b.1, "{name}: positions at t = {}", a.0);
        assert_eq!(lift(&a.2), b.2, "{name}: pin forces at t = {}", a.0);
        assert_eq!(
            (&a.3, &a.4, &a.5, &a.6),
            (&b.3, &b.4, &b.5, &b.6),
            "{name}: t = {}",
            a.0
        );
    }
    assert_eq!(p.events.len(), s.events.len(), "{name}: events");
    for (a, b) in p.events.iter().zip(&s.events) {
        let same = (a.t, a.kind, a.index, a.impulse, a.energy_loss, a.end_work)
            == (b.t, b.kind, b.index, b.impulse, b.energy_loss, b.end_work)
            && (space(a.left_impulse), space(a.right_impulse)) == (b.left_impulse, b.right_impulse)
            && a.tension_before == b.tension_before;
        assert!(same, "{name}: {a:?} / {b:?}");
        assert!(
            close(a.axial_velocity_jump, b.axial_velocity_jump, 4.0),
            "{name}: {a:?} / {b:?}"
        );
    }
    assert!(
        close(pr.max_link_length_error, sr.max_link_length_error, 4.0),
        "{name}"
    );
}

#[test]
fn the_seed_chain_in_space_is_the_plane_s() {
    let runs = both_runs("example1.toml", 10.0, |m, terms| {
        GenericKernel::new(m.chain.links, terms)
    });
    assert_same("example1", &runs.0, &runs.1);
    assert_eq!(
        runs.0.1.rows.len(),
        101,
        "example1: 10 s of rows every 0.1 s"
    );
}

#[test]
fn slack_links_and_the_seabed_in_space_are_the_plane_s() {
    for (name, duration) in [("example2_slack.toml", 4.0), ("mooring_seabed.toml", 30.0)] {
        let runs = both_runs(name, duration, EffectKernel::for_model);
        assert_same(name, &runs.0, &runs.1);
        // The events are what this exercises: the scenes have them in this time.
        assert!(
            runs.0.1.events.len() >= 2,
            "{name}: {} events",
            runs.0.1.events.len()
        );
    }
}
