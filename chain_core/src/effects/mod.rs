//! Effects beyond the seed's model: each one a part that a scene switches on and that adds
//! its terms to the subinterval's equations (35a-35c, 37) and nothing else.
//!
//! | effect | module | enters |
//! |---|---|---|
//! | segments (links of different length and mass) | [`segments`] | each link's a_l and mass R_l |
//! | point masses and point forces at nodes | [`points`] | the node's inertia; loads G_k(t) |
//! | a free end | [`free_end`] | the end node's unknowns (X, Y instead of H, V) |
//! | buoyancy (still water) | [`buoyancy`] | each link's vertical load P and its moment (25a, 25d) |
//! | normal added mass | [`added_mass`] | each link's inertia |
//! | Morison drag in a current | [`drag`] | each link's loads Q, P and moment M (25b-25d), order by order |
//! | a flat seabed (one-sided contact, plastic landing) | [`seabed`] | a resting node's Y unknown, exchanged for its bed reaction |
//! | slack links (tension only, snaps) | [`slack`] | a slack link's constraint row (37), exchanged for its stretch balance |
//!
//! # One factorisation per subinterval
//! Every effect here is linear in the accelerations or independent of them, so the matrix
//! of each order j stays the same for j = 0..=M (docs/physics.md, "One matrix for every
//! order") and one factorisation still serves all orders:
//! * segments and point masses change constant coefficients of the matrix;
//! * the added mass of link l, -(A_l / a_l) n (n . r''(s)), has the configuration's normal
//!   n(t): its order-0 part n_0 n_0^T multiplies the unknown accelerations of order j
//!   (matrix entries from the subinterval's starting directions, as the c_k, s_k already
//!   are), and the products of n n^T's higher orders with lower-order accelerations move
//!   to the right side (Cauchy products like 34a-34d);
//! * buoyancy and point forces are loads known before the solve;
//! * drag depends on the velocities, but its order j needs positions up to order j + 1
//!   only, which are known when order j is solved: it is explicit, on the right side;
//! * a free end exchanges the end's two pin-force unknowns for its two accelerations (the
//!   end's pin force is then the point load minus the point mass's inertia), which keeps
//!   the staircase of [`crate::block`] unchanged.
//!
//! Effects that would break the property, and are therefore not among these: an added
//! mass or a drag linear in the accelerations through a coefficient that itself depends
//! on the order-j unknowns (none of the laws here). One-sided constraints (the seabed, slack
//! links) change which unknowns and rows the system has only at events, where the stepper
//! ends a subinterval ([`crate::events`]); inside a subinterval the set is fixed.
//!
//! The seed's examples (no effect beyond self-weight and distributed loads) keep running
//! [`crate::kernel::GenericKernel`] and the generated kernels, untouched; a scene with
//! any effect here runs [`EffectKernel`].

pub mod added_mass;
pub mod buoyancy;
pub mod drag;
pub mod free_end;
pub mod kernel;
pub mod points;
pub mod seabed;
pub mod segments;
pub mod slack;
pub mod statics;

pub use drag::{Current, Drag};
pub use free_end::{NodeKind, Side};
pub use kernel::EffectKernel;
pub use points::PointBody;
pub use seabed::Seabed;
pub use segments::Segment;
pub use slack::Slack;

/// Still water: its surface height and density. With water the links below the surface
/// carry their submerged weight ([`buoyancy`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Water {
    /// Height of the still water surface (m, the Y of the scene).
    pub level: f64,
    /// Density (kg/m^3).
    pub density: f64,
}

/// Normal added mass per unit length Ca rho_w A (A the displaced area per unit length of
/// the segment), on the links below the surface ([`added_mass`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AddedMass {
    /// Added-mass coefficient Ca (1 for a cylinder in potential flow).
    pub coefficient: f64,
}

/// The effects a model uses beyond the seed's, with their data; all off by default.
#[derive(Clone, Debug, Default)]
pub struct Physics {
    /// Segments from node 1 to node N+1; empty: the uniform chain of [`crate::model::Chain`].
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
    /// A flat seabed the nodes rest on ([`seabed`]).
    pub seabed: Option<Seabed>,
    /// Links that go slack under compression and snap taut ([`slack`]).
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
}

impl LinkTable {
    /// The table of `model`'s chain.
    pub fn of(model: &crate::model::Model) -> Self {
        let c = &model.chain;
        if model.physics.segments.is_empty() {
            let a = c.link_length();
            return Self {
                length: vec![a; c.links],
                mass: vec![c.link_mass(); c.links],
                displacement: vec![model.physics.displacement; c.links],
                diameter: vec![model.physics.diameter; c.links],
            };
        }
        let mut t = Self {
            length: Vec::with_capacity(c.links),
            mass: Vec::with_capacity(c.links),
            displacement: Vec::with_capacity(c.links),
            diameter: Vec::with_capacity(c.links),
        };
        for s in &model.physics.segments {
            let a = s.link_length();
            for _ in 0..s.links {
                t.length.push(a);
                t.mass.push(s.mass_per_length * a);
                t.displacement.push(s.displacement);
                t.diameter.push(s.diameter);
            }
        }
        t
    }
}
