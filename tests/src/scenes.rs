//! Test scenes shared by the self-tests and the accuracy example.
use crate::reference::{EndKinematics, ReferenceChain};

pub const N: usize = 10;
pub const L: f64 = 47.0;
pub const G: f64 = 9.81;
pub const WEIGHT: f64 = 50.0;
pub const LEFT: [f64; 2] = [0.0, 0.0];
pub const RIGHT: [f64; 2] = [35.0, 23.0];

pub fn fixed(p: [f64; 2]) -> Box<dyn Fn(f64) -> EndKinematics> {
    Box::new(move |_| EndKinematics {
        pos: p,
        vel: [0.0; 2],
        acc: [0.0; 2],
    })
}

/// Right end x = 30 + 5 cos(0.5 t), y = 20 + 3 cos(1.25 t).
pub fn moving_right(t: f64) -> EndKinematics {
    EndKinematics {
        pos: [30.0 + 5.0 * (0.5 * t).cos(), 20.0 + 3.0 * (1.25 * t).cos()],
        vel: [-2.5 * (0.5 * t).sin(), -3.75 * (1.25 * t).sin()],
        acc: [-1.25 * (0.5 * t).cos(), -4.6875 * (1.25 * t).cos()],
    }
}

pub fn chain(
    left: Box<dyn Fn(f64) -> EndKinematics>,
    right: Box<dyn Fn(f64) -> EndKinematics>,
) -> ReferenceChain {
    ReferenceChain {
        links: N,
        length: L,
        mass_per_length: WEIGHT / G,
        gravity: G,
        q: Box::new(|_| 0.0),
        p: Box::new(|_| 0.0),
        left,
        right,
    }
}

/// The statics scene (both ends fixed).
pub fn fixed_chain() -> ReferenceChain {
    chain(fixed(LEFT), fixed(RIGHT))
}

/// The moving-ends scene: left fixed at (0,0), right end moving as `moving_right`.
pub fn moving_chain() -> ReferenceChain {
    chain(fixed(LEFT), Box::new(moving_right))
}
