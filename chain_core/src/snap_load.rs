//! Snap loads in newtons: the elastic peak tension an impact of the inextensible model
//! stands for (docs/physics.md, "Snap loads").
//!
//! Links here are inextensible, so an impact (a slack link snapping taut, a node landing on
//! the bed) changes velocities in an instant and its impulse is all the model gives. A real
//! line has an axial stiffness EA: the same velocity jump dv starts an elastic wave that
//! runs along the line at c = sqrt(EA / mu). Across the wave front the momentum balance of
//! the line element the front sweeps in dt, mu c dt, gives the tension jump
//!
//! ```text
//! dT = mu c dv = dv sqrt(EA mu)                                    (S1)
//! ```
//!
//! (the characteristic impedance sqrt(EA mu) of the bar, in N s/m). The peak estimate of an
//! impact is the tension just before it plus (S1), with dv the impact's velocity jump along
//! the line ([`crate::unilateral::Event::axial_velocity_jump`]) and T before it
//! ([`crate::unilateral::Event::tension_before`]):
//!
//! ```text
//! T_peak = T_before + dv sqrt(EA mu)                               (S2)
//! ```
//!
//! The estimate is the front's: it holds until reflections from the line's ends or from
//! changes of EA mu come back, and a line's damping only lowers it. Offshore recommended
//! practice for snap loads in lifting uses the same form. EA enters nothing else: the
//! motion is the inextensible model's.

use crate::model::{LinkTable, Model};
use crate::unilateral::{Event, EventKind, links_at_node};

/// The characteristic impedance sqrt(EA mu) (N s/m) of a line of axial stiffness `ea` (N)
/// and mass per length `mu` (kg/m), Eq. (S1).
pub fn impedance(ea: f64, mu: f64) -> f64 {
    (ea * mu).sqrt()
}

/// The elastic peak T_before + dv sqrt(EA mu) (N), Eq. (S2), for a line of impedance
/// `impedance` ([`impedance`]).
pub fn elastic_peak(tension_before: f64, velocity_jump: f64, impedance: f64) -> f64 {
    tension_before + velocity_jump.abs() * impedance
}

/// The impedance of each link of a model with an axial stiffness.
#[derive(Clone, Debug)]
pub struct SnapLoad {
    impedance: Vec<f64>,
}

impl SnapLoad {
    /// The links' impedances of `model`, or none when the scene gives no axial stiffness.
    pub fn of(model: &Model) -> Option<Self> {
        let ea = model.axial_stiffness.as_ref()?;
        let table = LinkTable::of(model);
        let impedance = ea
            .iter()
            .zip(table.mass.iter().zip(&table.length))
            .map(|(&ea, (&m, &a))| impedance(ea, m / a))
            .collect();
        Some(Self { impedance })
    }

    /// The elastic peak (N) of an impact `event` (a snap or a landing with an impulse),
    /// Eq. (S2), with the impedance of the snapping link or the larger of the landing
    /// node's links; none for an event without an impact.
    pub fn peak<const D: usize>(&self, event: &Event<D>) -> Option<f64> {
        if event.impulse <= 0.0 {
            return None;
        }
        let n = self.impedance.len();
        let z = match event.kind {
            EventKind::Snap => *self.impedance.get(event.index.checked_sub(1)?)?,
            EventKind::Landing => {
                let (first, last) = links_at_node(event.index.checked_sub(1)?, n);
                self.impedance[first..=last]
                    .iter()
                    .copied()
                    .fold(0.0, f64::max)
            }
            EventKind::LiftOff | EventKind::Slack => return None,
        };
        Some(elastic_peak(
            event.tension_before,
            event.axial_velocity_jump,
            z,
        ))
    }
}
