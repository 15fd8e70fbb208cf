//! The solver's settings, as a scene's `[solver]` section gives them: a leaf that the scene
//! writes and the stepper reads, so that neither depends on the other for them.

/// Step settings (a scene's `[solver]` section).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SolverSettings {
    pub terms: usize,
    pub stepping: Stepping,
    /// Drift control at each subinterval start ([`crate::stepper::Projector`]).
    pub projection: bool,
}

/// How each subinterval's length T is chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Stepping {
    /// The same T (s) for every subinterval.
    Fixed { step: f64 },
    /// T chosen per subinterval for a local error `tolerance` (relative: positions to the
    /// link length a, pin forces to the chain's force scale), at most `max_step` (s).
    Adaptive { tolerance: f64, max_step: f64 },
}
