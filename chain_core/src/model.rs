//! The validated physical model: the chain, its prescribed ends and the loads on it.

use crate::effects::Physics;
use crate::expr::Expr;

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

/// Prescribed motion of one end node: x(t), y(t) as expressions in `t`.
#[derive(Clone, Debug)]
pub struct EndMotion {
    pub x: Expr,
    pub y: Expr,
}

/// Distributed loads per unit length on a set of links (the seed's q_k and p_k, Eq. 2-3):
/// `q` horizontal, positive towards +X; `p` vertical, positive downwards, in addition to
/// the self-weight. Both are uniform along each link and may vary in time.
#[derive(Clone, Debug)]
pub struct LinkLoad {
    /// Zero-based indices of the links the load acts on, ascending, without repeats.
    pub links: Vec<usize>,
    pub q: Option<Expr>,
    pub p: Option<Expr>,
}

/// The effects a scene switches on. Each one costs only when present.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Effects {
    /// Self-weight (on when the gravity is not zero).
    pub self_weight: bool,
    /// Distributed loads q, p (on when the scene lists any).
    pub distributed_loads: bool,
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
}

impl Model {
    /// Which effects this model uses.
    pub fn effects(&self) -> Effects {
        Effects {
            self_weight: self.chain.gravity != 0.0,
            distributed_loads: !self.loads.is_empty(),
        }
    }

    /// The effect set a generated kernel for this model must have, or `None` when no
    /// generated kernel can serve it (a current given as a profile U(y): generated kernels
    /// take a uniform current; a seabed or slack links: their impacts are the effects
    /// kernel's). Models with effects beyond the seed's need a kernel with
    /// `segments` (each link's own constants) set.
    pub fn effect_set(&self) -> Option<crate::effect_terms::EffectSet> {
        use crate::effects::{Current, Side};
        let p = &self.physics;
        if matches!(p.current, Some(Current::Profile(_))) || p.unilateral() {
            return None;
        }
        let e = self.effects();
        Some(crate::effect_terms::EffectSet {
            weight: e.self_weight,
            loads: e.distributed_loads,
            segments: self.has_extra_effects(),
            points: !p.points.is_empty(),
            free_left: p.free_end == Some(Side::Left),
            free_right: p.free_end == Some(Side::Right),
            buoyancy: p.water.is_some(),
            added_mass: p.added_mass.is_some(),
            drag: p.drag.is_some(),
        })
    }

    /// Whether the model needs the effects kernel ([`crate::effects::EffectKernel`]):
    /// any effect beyond the seed's self-weight and distributed loads.
    pub fn has_extra_effects(&self) -> bool {
        self.physics.any()
    }
}
