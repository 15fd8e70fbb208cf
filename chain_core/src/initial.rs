//! The initial state (the seed's Section 2.2): positions satisfying Eq. (15) and velocities
//! satisfying Eq. (16).

use crate::effects::EffectKernel;
use crate::expr::{EvalError, Expr};
use crate::kernel::GenericKernel;
use crate::model::{EndMotion, InitialSpec, LinkTable, Model, SceneError, Side};
use crate::statics::{Catenary, catenary};

/// Positions and velocities of every node at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub t: f64,
    pub nodes: Vec<[f64; 2]>,
    pub velocities: Vec<[f64; 2]>,
}

/// Position and velocity of a prescribed end at time t, from its Taylor coefficients.
pub fn end_state(end: &EndMotion, t: f64) -> Result<([f64; 2], [f64; 2]), EvalError> {
    let [pos, vel, _] = end_kinematics(end, t)?;
    Ok((pos, vel))
}

/// Position, velocity and acceleration of a prescribed end at time t: its Taylor
/// coefficients f, f' and f''/2 at t.
pub fn end_kinematics(end: &EndMotion, t: f64) -> Result<[[f64; 2]; 3], EvalError> {
    let coeffs = |e: &Expr| -> Result<[f64; 3], EvalError> {
        let mut out = [0.0; 3];
        let mut work = e.work(3);
        e.taylor_in_time(t, 1.0, &mut out, &mut work)?;
        Ok(out)
    };
    let x = coeffs(&end.x)?;
    let y = coeffs(&end.y)?;
    Ok([[x[0], y[0]], [x[1], y[1]], [2.0 * x[2], 2.0 * y[2]]])
}

/// The initial state and, when it is the catenary, the static solution it came from.
#[derive(Clone, Debug)]
pub struct Initial {
    pub state: State,
    pub catenary: Option<Catenary>,
}

/// Relative tolerance of Eqs. (15) and (16) for given initial data: 1e-9 a (m), and
/// 1e-9 a per second for the rate of change of a link's length.
pub const CONSISTENCY: f64 = 1e-9;

/// Builds the initial state at t = 0.
pub fn initial_state(model: &Model, spec: &InitialSpec) -> Result<Initial, SceneError> {
    let t = 0.0;
    let n = model.chain.links;
    let a = model.chain.link_length();
    let ends = |end: &EndMotion, key: &str| {
        end_state(end, t)
            .map_err(|e| SceneError::new(key, format!("cannot be evaluated at t = 0: {e}")))
    };
    let (left_pos, left_vel) = ends(&model.left, "left")?;
    let (right_pos, right_vel) = ends(&model.right, "right")?;
    for (key, v) in [
        ("left", left_pos),
        ("left", left_vel),
        ("right", right_pos),
        ("right", right_vel),
    ] {
        if !v[0].is_finite() || !v[1].is_finite() {
            return Err(SceneError::new(key, "is not finite at t = 0"));
        }
    }
    // Coordinates far from the origin keep too few digits for the links: 1e6 L away, a
    // link's length is resolved only to about 1e-10 of itself.
    let far = 1e6 * model.chain.length;
    for (key, v) in [("left", left_pos), ("right", right_pos)] {
        if v[0].abs().max(v[1].abs()) > far {
            return Err(SceneError::new(
                key,
                format!(
                    "is at ({}, {}) at t = 0, more than 1e6 chain lengths from the origin: coordinates there keep too few digits for the links; move the scene's origin near the chain",
                    v[0], v[1]
                ),
            ));
        }
    }
    let mut kernel = GenericKernel::new(n, 1);
    let effects = model.has_extra_effects();
    let lengths = LinkTable::of(model).length;
    let (nodes, given_velocities, cat) = match spec {
        InitialSpec::Catenary => {
            let c = if effects {
                crate::effects::statics::equilibrium(model, left_pos, right_pos)
            } else {
                catenary(&model.chain, left_pos, right_pos)
            }
            .map_err(|e| SceneError::new("initial.shape", e.to_string()));
            match model.physics.seabed {
                Some(bed) => {
                    let below =
                        |c: &Catenary| c.nodes.iter().any(|p| p[1] < bed.height - CONSISTENCY * a);
                    match c {
                        Ok(c) if !below(&c) => (c.nodes.clone(), None, Some(c)),
                        _ => {
                            let c = on_the_bed(model, bed.height, left_pos, right_pos)?;
                            (c.nodes.clone(), None, Some(c))
                        }
                    }
                }
                None => {
                    let c = c?;
                    (c.nodes.clone(), None, Some(c))
                }
            }
        }
        InitialSpec::Explicit { nodes, velocities } => {
            let tol = CONSISTENCY * a;
            for (key, given, prescribed, free) in [
                ("initial.x/y of node 1", nodes[0], left_pos, Side::Left),
                (
                    "initial.x/y of the last node",
                    nodes[n],
                    right_pos,
                    Side::Right,
                ),
            ] {
                if model.physics.free_end == Some(free) {
                    continue;
                }
                let d = (given[0] - prescribed[0]).hypot(given[1] - prescribed[1]);
                if d > tol {
                    return Err(SceneError::new(
                        key,
                        format!(
                            "is {d} m from the prescribed end position ({}, {}) at t = 0",
                            prescribed[0], prescribed[1]
                        ),
                    ));
                }
            }
            for l in 0..n {
                let len = (nodes[l + 1][0] - nodes[l][0]).hypot(nodes[l + 1][1] - nodes[l][1]);
                let al = lengths[l];
                if (len - al).abs() > tol {
                    return Err(SceneError::new(
                        "initial.x/y",
                        format!("link {} is {len} m long, not a = {al} m (Eq. 15)", l + 1),
                    ));
                }
            }
            if let Some(v) = velocities {
                for (key, given, prescribed, free) in [
                    ("initial.vx/vy of node 1", v[0], left_vel, Side::Left),
                    (
                        "initial.vx/vy of the last node",
                        v[n],
                        right_vel,
                        Side::Right,
                    ),
                ] {
                    if model.physics.free_end == Some(free) {
                        continue;
                    }
                    let d = (given[0] - prescribed[0]).hypot(given[1] - prescribed[1]);
                    if d > tol {
                        return Err(SceneError::new(
                            key,
                            format!("differs by {d} m/s from the prescribed end velocity at t = 0"),
                        ));
                    }
                }
                for l in 0..n {
                    let d = [nodes[l + 1][0] - nodes[l][0], nodes[l + 1][1] - nodes[l][1]];
                    let dv = [v[l + 1][0] - v[l][0], v[l + 1][1] - v[l][1]];
                    let rate = (d[0] * dv[0] + d[1] * dv[1]) / lengths[l];
                    if rate.abs() > tol {
                        return Err(SceneError::new(
                            "initial.vx/vy",
                            format!("link {} changes length at {rate} m/s (Eq. 16)", l + 1),
                        ));
                    }
                }
            }
            if let Some(bed) = model.physics.seabed
                && let Some(k) = nodes
                    .iter()
                    .position(|p| p[1] < bed.height - CONSISTENCY * a)
            {
                return Err(SceneError::new(
                    "initial.y",
                    format!(
                        "node {} is at y = {} m, below the seabed at {} m",
                        k + 1,
                        nodes[k][1],
                        bed.height
                    ),
                ));
            }
            (nodes.clone(), velocities.clone(), None)
        }
    };
    let no_consistent = |e: crate::kernel::KernelError| {
        SceneError::new("initial", format!("no consistent velocities: {e}"))
    };
    let one_sided = model.physics.unilateral();
    let velocities = match given_velocities {
        // Given velocities with one-sided constraints: made consistent with them too (the
        // resting nodes and the taut links), one-sided, as the stepper starts.
        Some(v) if one_sided && v.iter().any(|v| *v != [0.0; 2]) => {
            EffectKernel::for_model(model, 1)
                .start_velocities(&nodes, Some(&v), [left_vel, right_vel])
                .map_err(no_consistent)?
        }
        Some(v) => v,
        None if left_vel == [0.0; 2] && right_vel == [0.0; 2] => vec![[0.0; 2]; n + 1],
        // With one-sided constraints the least-energy start is solved with them, from
        // rest: a link the start would push is released by its own impulse.
        None if one_sided => EffectKernel::for_model(model, 1)
            .start_velocities(&nodes, None, [left_vel, right_vel])
            .map_err(no_consistent)?,
        None if effects => EffectKernel::for_model(model, 1)
            .impulse_velocities(&nodes, left_vel, right_vel)
            .map_err(no_consistent)?,
        None => kernel
            .impulse_velocities(a, &nodes, left_vel, right_vel)
            .map_err(no_consistent)?,
    };
    Ok(Initial {
        state: State {
            t,
            nodes,
            velocities,
        },
        catenary: cat,
    })
}

/// The static shape with part of the chain lying on the seabed at `bed`.
///
/// A uniform chain without point bodies (in water, fully submerged, with its submerged
/// weight, or dry) anchored on the bed at the left end with the fairlead above it to the
/// right keeps [`crate::statics::seabed_statics`] (the shipped scenes' starts, unchanged to
/// the bit). Every other line with both ends prescribed on or above the bed (segments, point
/// bodies, the anchor on either side, both ends on the bed), and that case when
/// `seabed_statics` finds no shape, is solved by
/// [`crate::effects::bed_statics::bed_equilibrium`]; a free end and a line crossing the
/// water surface are refused.
fn on_the_bed(
    model: &Model,
    bed: f64,
    left: [f64; 2],
    right: [f64; 2],
) -> Result<Catenary, SceneError> {
    let p = &model.physics;
    let a = model.chain.link_length();
    let uniform = p.segments.is_empty() && p.points.is_empty() && p.free_end.is_none();
    let anchored_left =
        (left[1] - bed).abs() <= CONSISTENCY * a && right[1] > bed && right[0] > left[0];
    let submerged_or_dry = p.water.is_none_or(|w| w.level >= right[1]);
    if uniform && anchored_left && submerged_or_dry {
        let mut chain = model.chain.clone();
        if let Some(w) = p.water {
            // The submerged weight.
            chain.gravity *= 1.0 - w.density * p.displacement / chain.mass_per_length;
        }
        match crate::statics::seabed_statics(&chain, left, right) {
            Ok(s) => {
                let mut nodes = s.nodes;
                for q in nodes.iter_mut().take(s.touchdown + 1) {
                    q[1] = bed;
                }
                return Ok(Catenary {
                    nodes,
                    pin_forces: s.pin_forces,
                    iterations: 0,
                });
            }
            Err(old) => {
                return crate::effects::bed_statics::bed_equilibrium(model, bed, left, right)
                    .map(|s| s.catenary())
                    .map_err(|_| SceneError::new("initial.shape", old.to_string()));
            }
        }
    }
    crate::effects::bed_statics::bed_equilibrium(model, bed, left, right)
        .map(|s| s.catenary())
        .map_err(|e| {
            SceneError::new(
                "initial.shape",
                format!(
                    "the hanging shape at t = 0 reaches below the seabed, and the static shape on the bed {e}; give [initial] shape = \"explicit\" positions"
                ),
            )
        })
}

/// What a fixed-size line ([`crate::fixed::FixedLine`]) of `model` starts from: the
/// initial state, the nodes resting on the bed (as a run's start marks them,
/// `ChainProps::rests_at_start`), the chain's constants for a kernel for
/// effects (`props.params()`, `props.reference_mass`) and the ends' kinematics at t = 0.
#[derive(Clone, Debug)]
pub struct FixedStart {
    pub state: State,
    pub resting: Vec<bool>,
    pub props: crate::model::ChainProps,
    pub ends: [crate::fixed::EndSample; 2],
}

/// The start of a fixed-size line of `model` ([`FixedStart`]), from [`initial_state`].
pub fn fixed_start(model: &Model, spec: &InitialSpec) -> Result<FixedStart, SceneError> {
    let init = initial_state(model, spec)?;
    let n = model.chain.links;
    let props = crate::model::ChainProps::of(model);
    let resting = (0..=n)
        .map(|k| props.rests_at_start(k, init.state.nodes[k][1]))
        .collect();
    let sample = |end: &EndMotion, key: &str| {
        end_kinematics(end, 0.0)
            .map(|[pos, vel, acc]| crate::fixed::EndSample { pos, vel, acc })
            .map_err(|e| SceneError::new(key, format!("cannot be evaluated at t = 0: {e}")))
    };
    let ends = [sample(&model.left, "left")?, sample(&model.right, "right")?];
    Ok(FixedStart {
        state: init.state,
        resting,
        props,
        ends,
    })
}
