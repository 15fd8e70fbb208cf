//! The validated physical model: the chain, its prescribed ends and the loads on it.

use crate::effect_terms::NodeKind;
pub use crate::effect_terms::{EffectSet, Side};
use crate::expr::Expr;

/// An invalid scene (what [`crate::scene`] reads, and the initial state built from it): the key (dotted path, e.g. `chain.links`) and what is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct SceneError {
    pub key: String,
    pub message: String,
}

impl SceneError {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// How the initial state is made.
#[derive(Clone, Debug, PartialEq)]
pub enum InitialSpec {
    /// Static catenary between the ends at t = 0; minimum-kinetic-energy velocities.
    Catenary,
    /// Given node positions (all N + 1 nodes), and velocities or none (then the
    /// minimum-kinetic-energy velocities consistent with the ends).
    Explicit {
        nodes: Vec<[f64; 2]>,
        velocities: Option<Vec<[f64; 2]>>,
    },
    /// The same in a scene in space: positions x, y, z of every node, and velocities or
    /// none.
    ExplicitInSpace {
        nodes: Vec<[f64; 3]>,
        velocities: Option<Vec<[f64; 3]>>,
    },
}

/// N uniform, inextensible links pinned end to end (the seed's Section 2).
#[derive(Clone, Debug)]
pub struct Chain {
    /// Number of links N (N + 1 nodes).
    pub links: usize,
    /// Total length L = N a (m).
    pub length: f64,
    /// Mass per unit length rho Omega (kg/m); with segments, the chain's mean (its total
    /// mass over L), which sets the force scale.
    pub mass_per_length: f64,
    /// Gravity g (m/s^2), acting towards -Y.
    pub gravity: f64,
}

impl Chain {
    /// Link length a = L / N (m); with segments, the mean link length.
    pub fn link_length(&self) -> f64 {
        self.length / self.links as f64
    }
    /// Mass of one link R = P / g (kg), the seed's R.
    pub fn link_mass(&self) -> f64 {
        self.mass_per_length * self.link_length()
    }
    /// Weight per unit length gamma Omega (N/m).
    pub fn weight_per_length(&self) -> f64 {
        self.mass_per_length * self.gravity
    }
    /// Weight of one link P = gamma Omega a (N), Eq. (3b).
    pub fn link_weight(&self) -> f64 {
        self.link_mass() * self.gravity
    }
    /// Number of nodes N + 1.
    pub fn nodes(&self) -> usize {
        self.links + 1
    }
}

/// Prescribed motion of one end node: x(t), y(t) as expressions in `t`, and z(t) in a
/// scene in space (x and y horizontal, z up; in the plane y is up).
#[derive(Clone, Debug)]
pub struct EndMotion {
    pub x: Expr,
    pub y: Expr,
    /// The vertical in a scene in space; `None` in the plane.
    pub z: Option<Expr>,
}

/// Where coordinate i of a stepper with `dimension` coordinates comes from in a scene with
/// `scene` coordinates (2: the plane's, x and y up; 3: space's, x, y and z up):
/// `Some(Some(c))` the scene's coordinate c, `Some(None)` none (it is zero throughout),
/// `None` no such coordinate. A scene's own dimension maps each coordinate to itself; in
/// space (`dimension` 3, z up) a planar scene lies in the x-z plane: x is its x, z its y,
/// and y is zero. A scene in space has no planar stepper.
pub fn scene_coordinate(scene: usize, dimension: usize, i: usize) -> Option<Option<usize>> {
    match (scene, dimension, i) {
        (2, 2, 0 | 1) | (3, 3, 0..=2) => Some(Some(i)),
        (2, 3, 0) => Some(Some(0)),
        (2, 3, 1) => Some(None),
        (2, 3, 2) => Some(Some(1)),
        _ => None,
    }
}

impl EndMotion {
    /// Coordinate i's name and expression (x, y, then z in space); `None` beyond the
    /// scene's coordinates. A stepper of D coordinates reads them through
    /// [`scene_coordinate`] (`stepper::continuation`).
    pub fn coordinate(&self, i: usize) -> Option<(&'static str, &Expr)> {
        match i {
            0 => Some(("x", &self.x)),
            1 => Some(("y", &self.y)),
            2 => self.z.as_ref().map(|z| ("z", z)),
            _ => None,
        }
    }
}

/// Distributed loads per unit length on a set of links (the seed's q_k and p_k, Eq. 2-3):
/// `q` horizontal, positive towards +X; `p` vertical, positive downwards, in addition to
/// the self-weight. Both are uniform along each link and may vary in time. In a scene in
/// space, `q` is its `fx`, `lateral` its `fy` (towards +y) and `p` its `fz` negated.
#[derive(Clone, Debug)]
pub struct LinkLoad {
    /// Zero-based indices of the links the load acts on, ascending, without repeats.
    pub links: Vec<usize>,
    pub q: Option<Expr>,
    pub p: Option<Expr>,
    /// Towards +y, in space only.
    pub lateral: Option<Expr>,
    /// Whether the load is a scene in space's (`fx`, `fy`, `fz`).
    pub in_space: bool,
}

impl LinkLoad {
    /// Component i's name and expression, in the order of the series' load coordinates:
    /// in the plane `q`, then `p`; in space `fx`, `fy`, then `fz` (whose series is `p`,
    /// positive downwards as in the plane); `None` beyond the scene's coordinates.
    pub fn component(&self, i: usize) -> Option<(&'static str, Option<&Expr>)> {
        match (self.in_space, i) {
            (false, 0) => Some(("q", self.q.as_ref())),
            (false, 1) => Some(("p", self.p.as_ref())),
            (true, 0) => Some(("fx", self.q.as_ref())),
            (true, 1) => Some(("fy", self.lateral.as_ref())),
            (true, 2) => Some(("fz", self.p.as_ref())),
            _ => None,
        }
    }
}

/// Everything the solver needs to know about the physics of a scene.
#[derive(Clone, Debug)]
pub struct Model {
    pub chain: Chain,
    /// Node 1.
    pub left: EndMotion,
    /// Node N + 1.
    pub right: EndMotion,
    pub loads: Vec<LinkLoad>,
    /// The effects beyond the seed's model (segments, point bodies, a free end, water,
    /// added mass), each off unless the scene declares it.
    pub physics: Physics,
    /// The end a host drives through the coupling API (`[left]` or `[right]` with
    /// `coupled = true`), if any: its expressions give its motion for a whole run and its
    /// position at the start.
    pub coupled: Option<Side>,
    /// Axial stiffness EA of each link (N), when the scene gives one: the equations do not
    /// use it (links are inextensible); [`crate::snap_load`] turns impacts into
    /// elastic peak tensions with it.
    pub axial_stiffness: Option<Vec<f64>>,
}

impl Model {
    /// Coordinates per node: 3 for a scene in space (its ends have z), else 2.
    pub fn dimension(&self) -> usize {
        if self.left.z.is_some() { 3 } else { 2 }
    }

    /// The effects this model uses, as the one effect-set type the kernels, the generator
    /// and its registry share: self-weight (gravity not zero), distributed loads (any
    /// listed), and, with any effect beyond the seed's, each link's own constants
    /// (`segments`) and the effects on (the seabed among them). Slack links and a current
    /// profile, which no generated kernel has, are in [`Model::physics`].
    pub fn effects(&self) -> EffectSet {
        let p = &self.physics;
        EffectSet {
            weight: self.chain.gravity != 0.0,
            loads: !self.loads.is_empty(),
            segments: self.has_extra_effects(),
            points: !p.points.is_empty(),
            free_left: p.free_end == Some(Side::Left),
            free_right: p.free_end == Some(Side::Right),
            buoyancy: p.water.is_some(),
            added_mass: p.added_mass.is_some(),
            drag: p.drag.is_some(),
            seabed: p.seabed.is_some(),
        }
    }

    /// The effect set a generated kernel for this model must have, or `None` when no
    /// generated kernel can serve it (a current given as a profile U(y): generated kernels
    /// take a uniform current; slack links: their stretch balances and snaps are the
    /// effects kernel's). Models with effects beyond the seed's need a kernel with
    /// `segments` (each link's own constants) set.
    pub fn effect_set(&self) -> Option<EffectSet> {
        let p = &self.physics;
        if matches!(p.current, Some(Current::Profile(_))) || p.slack.is_some() {
            return None;
        }
        Some(self.effects())
    }

    /// The kernel `catalogue` made for this model's links, `terms` orders and effects, with
    /// the chain's constants when its effects go beyond the seed's; `None` when none fits
    /// (or the model's effects are not a set kernels are made for, [`Model::effect_set`]).
    pub fn kernel_from<C: crate::effect_terms::KernelCatalogue>(
        &self,
        catalogue: &C,
        terms: usize,
    ) -> Option<C::Kernel> {
        let set = self.effect_set()?;
        let props = self.has_extra_effects().then(|| ChainProps::of(self));
        let params = props.as_ref().map(ChainProps::params);
        catalogue.find(self.chain.links, terms, set, params.as_ref())
    }

    /// Whether the model needs the effects kernel ([`crate::effects::EffectKernel`]):
    /// any effect beyond the seed's self-weight and distributed loads.
    pub fn has_extra_effects(&self) -> bool {
        self.physics.any()
    }
}

// The effects beyond the seed's, as a scene declares them: their data here, their
// equations in `crate::effects`.

/// A point body at a node.
#[derive(Clone, Debug)]
pub struct PointBody {
    /// Zero-based node (an interior node or a free end).
    pub node: usize,
    /// Mass (kg); its weight acts with the chain's gravity.
    pub mass: f64,
    /// Displaced volume (m^3): buoyancy rho_w g V while the node is under water.
    pub volume: f64,
    /// Applied force components (N, towards +X and +Y) as expressions in t.
    pub fx: Option<Expr>,
    pub fy: Option<Expr>,
}

impl PointBody {
    /// The applied force's component i, its name and expression (`fx`, then `fy`); `None`
    /// beyond the plane's two.
    pub fn force(&self, i: usize) -> Option<(&'static str, Option<&Expr>)> {
        match i {
            0 => Some(("fx", self.fx.as_ref())),
            1 => Some(("fy", self.fy.as_ref())),
            _ => None,
        }
    }
}

/// A run of identical links.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Number of links in the segment.
    pub links: usize,
    /// Total length of the segment (m).
    pub length: f64,
    /// Mass per unit length (kg/m).
    pub mass_per_length: f64,
    /// Displaced volume per unit length (m^3/m), for buoyancy and added mass.
    pub displacement: f64,
    /// Hydrodynamic diameter (m), for drag.
    pub diameter: f64,
    /// The segment's own drag and added mass coefficients, in place of the chain's.
    pub drag_normal: Option<f64>,
    pub drag_tangential: Option<f64>,
    pub added_mass: Option<f64>,
}

impl Segment {
    /// Length of each of its links (m).
    pub fn link_length(&self) -> f64 {
        self.length / self.links as f64
    }
}

/// Slack links and the restitution of their snaps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slack {
    /// Coefficient of restitution e in [0, 1] of a snap (0: plastic).
    pub restitution: f64,
}

/// The seabed: the horizontal line y = `height`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seabed {
    /// Height of the bottom (m, the Y of the scene).
    pub height: f64,
}

pub use crate::active_set::rests_at_start;

/// Relative tolerance of Eqs. (15) and (16) for given initial data: 1e-9 a (m), and
/// 1e-9 a per second for the rate of change of a link's length.
pub const CONSISTENCY: f64 = 1e-9;

/// Drag coefficients of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drag {
    /// Normal coefficient C_n (on the diameter).
    pub normal: f64,
    /// Tangential coefficient C_t (on the perimeter pi d).
    pub tangential: f64,
}

/// The current U(y, t) (m/s towards +X).
#[derive(Clone, Debug)]
pub enum Current {
    Uniform(f64),
    /// An expression in `y` and `t`: a profile over depth, a current that ramps up or turns.
    Profile(Expr),
}

/// Still water: its surface height and density. With water the links below the surface
/// carry their submerged weight ([`crate::effects::buoyancy`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Water {
    /// Height of the still water surface (m, the Y of the scene).
    pub level: f64,
    /// Density (kg/m^3).
    pub density: f64,
}

/// Normal added mass per unit length Ca rho_w A (A the displaced area per unit length of
/// the segment), on the links below the surface ([`crate::effects::added_mass`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AddedMass {
    /// Added-mass coefficient Ca (1 for a cylinder in potential flow).
    pub coefficient: f64,
}

/// The effects a model uses beyond the seed's, with their data; all off by default.
#[derive(Clone, Debug, Default)]
pub struct Physics {
    /// Segments from node 1 to node N+1; empty: the uniform chain of [`Chain`].
    pub segments: Vec<Segment>,
    /// Displaced volume per unit length (m^3/m) of the uniform chain (segments carry their
    /// own); used by buoyancy and added mass.
    pub displacement: f64,
    /// Hydrodynamic diameter (m) of the uniform chain (segments carry their own); used by
    /// drag.
    pub diameter: f64,
    pub points: Vec<PointBody>,
    pub free_end: Option<Side>,
    pub water: Option<Water>,
    pub added_mass: Option<AddedMass>,
    pub drag: Option<Drag>,
    /// The current, with drag (none: still water).
    pub current: Option<Current>,
    /// A flat seabed the nodes rest on ([`crate::effects::seabed`]).
    pub seabed: Option<Seabed>,
    /// Links that go slack under compression and snap taut ([`crate::effects::slack`]).
    pub slack: Option<Slack>,
}

impl Physics {
    /// Whether any effect is on.
    pub fn any(&self) -> bool {
        !self.segments.is_empty()
            || !self.points.is_empty()
            || self.free_end.is_some()
            || self.water.is_some()
            || self.added_mass.is_some()
            || self.drag.is_some()
            || self.unilateral()
    }

    /// Whether a one-sided constraint is on (a seabed or slack links): the stepper then
    /// looks for its events and applies impacts.
    pub fn unilateral(&self) -> bool {
        self.seabed.is_some() || self.slack.is_some()
    }

    /// Names of the effects on, for summaries.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if !self.segments.is_empty() {
            v.push("segments");
        }
        if !self.points.is_empty() {
            v.push("points");
        }
        if self.free_end.is_some() {
            v.push("free_end");
        }
        if self.water.is_some() {
            v.push("buoyancy");
        }
        if self.added_mass.is_some() {
            v.push("added_mass");
        }
        if self.drag.is_some() {
            v.push("drag");
        }
        if self.current.is_some() {
            v.push("current");
        }
        if self.seabed.is_some() {
            v.push("seabed");
        }
        if self.slack.is_some() {
            v.push("slack");
        }
        v
    }
}

/// Per-link properties, resolved from the uniform chain or its segments.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkTable {
    /// Length a_l of each link (m).
    pub length: Vec<f64>,
    /// Mass R_l of each link (kg).
    pub mass: Vec<f64>,
    /// Displaced volume per unit length of each link (m^3/m).
    pub displacement: Vec<f64>,
    /// Hydrodynamic diameter of each link (m).
    pub diameter: Vec<f64>,
    /// Normal and tangential drag coefficients and the added mass coefficient of each
    /// link (zero where the effect is off): the chain's, or its segment's own.
    pub drag_normal: Vec<f64>,
    pub drag_tangential: Vec<f64>,
    pub added_mass: Vec<f64>,
}

impl LinkTable {
    /// The table of `model`'s chain.
    pub fn of(model: &Model) -> Self {
        let c = &model.chain;
        let p = &model.physics;
        let (cn, ct) = p.drag.map_or((0.0, 0.0), |d| (d.normal, d.tangential));
        let ca = p.added_mass.map_or(0.0, |m| m.coefficient);
        if p.segments.is_empty() {
            let a = c.link_length();
            return Self {
                length: vec![a; c.links],
                mass: vec![c.link_mass(); c.links],
                displacement: vec![p.displacement; c.links],
                diameter: vec![p.diameter; c.links],
                drag_normal: vec![cn; c.links],
                drag_tangential: vec![ct; c.links],
                added_mass: vec![ca; c.links],
            };
        }
        let mut t = Self {
            length: Vec::with_capacity(c.links),
            mass: Vec::with_capacity(c.links),
            displacement: Vec::with_capacity(c.links),
            diameter: Vec::with_capacity(c.links),
            drag_normal: Vec::with_capacity(c.links),
            drag_tangential: Vec::with_capacity(c.links),
            added_mass: Vec::with_capacity(c.links),
        };
        for s in &p.segments {
            let a = s.link_length();
            for _ in 0..s.links {
                t.length.push(a);
                t.mass.push(s.mass_per_length * a);
                t.displacement.push(s.displacement);
                t.diameter.push(s.diameter);
                // A segment's own coefficient applies only with its effect on (the scene
                // checks it).
                t.drag_normal.push(s.drag_normal.unwrap_or(cn));
                t.drag_tangential.push(s.drag_tangential.unwrap_or(ct));
                t.added_mass.push(s.added_mass.unwrap_or(ca));
            }
        }
        t
    }
}

/// The chain's constant properties, per link and per node, relative to the reference link
/// mass R (the chain's total mass over N).
#[derive(Clone, Debug)]
pub struct ChainProps {
    pub links: usize,
    /// Link lengths a_l (m) and their reciprocals.
    pub a: Vec<f64>,
    pub inv_a: Vec<f64>,
    /// R_l / R.
    pub rho: Vec<f64>,
    /// Weight g R_l / R of each link (m/s^2), and its full submerged uplift (zero without
    /// water): rho_w g A_l a_l / R.
    pub weight: Vec<f64>,
    pub uplift: Vec<f64>,
    /// Normal added mass of each link when fully submerged, over R.
    pub added: Vec<f64>,
    /// Point mass over R at each node, its weight g m_k / R and its full uplift
    /// rho_w g V_k / R (m/s^2).
    pub node_mass: Vec<f64>,
    pub node_weight: Vec<f64>,
    pub node_uplift: Vec<f64>,
    pub free: Option<Side>,
    /// Still water level, when there is water.
    pub level: Option<f64>,
    /// Drag coefficients per unit length of each link when fully submerged:
    /// c_n = rho_w d C_n / 2 and c_t = rho_w pi d C_t / 2 ([`crate::effects::drag`]); empty without drag.
    pub drag_n: Vec<f64>,
    pub drag_t: Vec<f64>,
    /// The current, with drag.
    pub current: Option<Current>,
    /// Reference link mass R (kg).
    pub reference_mass: f64,
    pub gravity: f64,
    /// The seabed's height, with bed contact ([`crate::effects::seabed`]).
    pub bed: Option<f64>,
    /// The snaps' restitution, with slack links ([`crate::effects::slack`]).
    pub restitution: Option<f64>,
}

impl ChainProps {
    /// The properties of `model`'s chain and effects.
    pub fn of(model: &Model) -> Self {
        let c = &model.chain;
        let n = c.links;
        let g = c.gravity;
        let table = LinkTable::of(model);
        let r = c.link_mass();
        let inv_r = 1.0 / r;
        let p: &Physics = &model.physics;
        let density = p.water.map_or(0.0, |w| w.density);
        let mut node_mass = vec![0.0; n + 1];
        let mut node_weight = vec![0.0; n + 1];
        let mut node_uplift = vec![0.0; n + 1];
        for b in &p.points {
            node_mass[b.node] += b.mass * inv_r;
            node_weight[b.node] += g * b.mass * inv_r;
            node_uplift[b.node] += density * g * b.volume * inv_r;
        }
        Self {
            links: n,
            a: table.length.clone(),
            inv_a: table.length.iter().map(|a| 1.0 / a).collect(),
            rho: table.mass.iter().map(|m| m * inv_r).collect(),
            weight: table.mass.iter().map(|m| g * m * inv_r).collect(),
            uplift: (0..n)
                .map(|l| density * g * table.displacement[l] * table.length[l] * inv_r)
                .collect(),
            added: (0..n)
                .map(|l| {
                    table.added_mass[l] * density * table.displacement[l] * table.length[l] * inv_r
                })
                .collect(),
            node_mass,
            node_weight,
            node_uplift,
            drag_n: match p.drag {
                Some(_) => (0..n)
                    .map(|l| 0.5 * density * table.diameter[l] * table.drag_normal[l])
                    .collect(),
                None => Vec::new(),
            },
            drag_t: match p.drag {
                Some(_) => (0..n)
                    .map(|l| {
                        0.5 * density
                            * core::f64::consts::PI
                            * table.diameter[l]
                            * table.drag_tangential[l]
                    })
                    .collect(),
                None => Vec::new(),
            },
            current: p.current.clone(),
            free: p.free_end,
            level: p.water.map(|w| w.level),
            reference_mass: r,
            gravity: g,
            bed: p.seabed.map(|b| b.height),
            restitution: p.slack.map(|s| s.restitution),
        }
    }

    /// The one-sided constraints as a fixed-size line takes them
    /// ([`crate::fixed::FixedLine::new`]).
    pub fn one_sided(&self) -> crate::fixed::OneSided<'_> {
        crate::fixed::OneSided {
            bed: self.bed,
            restitution: self.restitution,
            lengths: &self.a,
        }
    }

    /// Whether a one-sided constraint is on.
    pub fn unilateral(&self) -> bool {
        self.bed.is_some() || self.restitution.is_some()
    }

    /// The constants as generated kernels for effect sets take them
    /// ([`crate::effect_terms::EffectParams`]).
    pub fn params(&self) -> crate::effect_terms::EffectParams<'_> {
        crate::effect_terms::EffectParams {
            a: &self.a,
            rho: &self.rho,
            weight: &self.weight,
            uplift: &self.uplift,
            added: &self.added,
            drag_n: &self.drag_n,
            drag_t: &self.drag_t,
            node_mass: &self.node_mass,
            node_weight: &self.node_weight,
            node_uplift: &self.node_uplift,
            level: self.level,
            reference_mass: self.reference_mass,
            gravity: self.gravity,
            current: match &self.current {
                None => Some(0.0),
                Some(Current::Uniform(u)) => Some(*u),
                Some(Current::Profile(_)) => None,
            },
            bed: self.bed,
        }
    }

    /// The kind of node k.
    #[inline]
    pub fn kind(&self, k: usize) -> NodeKind {
        NodeKind::of(k, self.links, self.free)
    }

    /// Whether node k, at height `y`, rests on the bed at a run's start: a moving node
    /// within [`rests_at_start`]'s distance of a bed.
    pub fn rests_at_start(&self, k: usize, y: f64) -> bool {
        let a = self.a[k.min(self.links - 1)];
        self.bed
            .is_some_and(|b| self.kind(k).moves() && rests_at_start(y, b, a))
    }
}
