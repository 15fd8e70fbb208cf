//! The initial state (the seed's Section 2.2): positions satisfying Eq. (15) and velocities
//! satisfying Eq. (16).

use crate::equations::start_of;
use crate::expr::{EvalError, Expr};
pub use crate::model::CONSISTENCY;
use crate::model::{EndMotion, InitialSpec, LinkTable, Model, SceneError, Side};
use crate::statics::Catenary;

/// Positions and velocities of every node at one time, for nodes with D coordinates (the
/// plane: D = 2, x horizontal and y up).
#[derive(Clone, Debug, PartialEq)]
pub struct State<const D: usize = 2> {
    pub t: f64,
    pub nodes: Vec<[f64; D]>,
    pub velocities: Vec<[f64; D]>,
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

/// Builds the initial state at t = 0: the ends' positions and velocities, then the
/// shape (the static one the scene's equations give, [`crate::equations::Start::static_shape`], or the
/// explicit one checked against Eqs. 15 and 16) and the velocities they make consistent
/// ([`crate::equations::Start::start_velocities`]).
pub fn initial_state(model: &Model, spec: &InitialSpec) -> Result<Initial, SceneError> {
    let t = 0.0;
    let [(left_pos, left_vel), (right_pos, right_vel)] = end_states_at_start(model)?;
    let start = start_of(model);
    let (nodes, given_velocities, cat) = match spec {
        InitialSpec::Catenary => {
            let c = start.static_shape(model, left_pos, right_pos)?;
            (c.nodes.clone(), None, Some(c))
        }
        InitialSpec::Explicit { nodes, velocities } => {
            check_explicit(
                model,
                nodes,
                velocities.as_deref(),
                [left_pos, right_pos],
                [left_vel, right_vel],
            )?;
            (nodes.clone(), velocities.clone(), None)
        }
    };
    let velocities = start
        .start_velocities(model, &nodes, given_velocities, [left_vel, right_vel])
        .map_err(|e| SceneError::new("initial", format!("no consistent velocities: {e}")))?;
    Ok(Initial {
        state: State {
            t,
            nodes,
            velocities,
        },
        catenary: cat,
    })
}

/// A prescribed end's position and velocity.
type EndState = ([f64; 2], [f64; 2]);

/// The ends' positions and velocities at t = 0 (left, right), refused when they cannot be
/// evaluated, are not finite, or lie too far from the origin for the links' digits.
fn end_states_at_start(model: &Model) -> Result<[EndState; 2], SceneError> {
    let ends = |end: &EndMotion, key: &str| {
        end_state(end, 0.0)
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
    Ok([(left_pos, left_vel), (right_pos, right_vel)])
}

/// Explicit initial positions `nodes` (and `velocities`, if given) checked against the
/// prescribed ends at t = 0 (`ends`, `end_velocities`), Eq. (15) (each link's length) and
/// Eq. (16) (its rate), and the seabed, each to [`CONSISTENCY`].
fn check_explicit(
    model: &Model,
    nodes: &[[f64; 2]],
    velocities: Option<&[[f64; 2]]>,
    ends: [[f64; 2]; 2],
    end_velocities: [[f64; 2]; 2],
) -> Result<(), SceneError> {
    let n = model.chain.links;
    let tol = CONSISTENCY * model.chain.link_length();
    let lengths = LinkTable::of(model).length;
    check_ends(
        model,
        [nodes[0], nodes[n]],
        ends,
        "initial.x/y",
        "m from the prescribed end position",
        tol,
    )?;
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
        check_ends(
            model,
            [v[0], v[n]],
            end_velocities,
            "initial.vx/vy",
            "m/s from the prescribed end velocity",
            tol,
        )?;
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
    let a = model.chain.link_length();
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
    Ok(())
}

/// The first and last given values (`given`: positions or velocities) against the
/// prescribed ends' (`prescribed`), a free end left out: the error names the key
/// (`prefix` of node 1 or of the last node) and the distance (`what`).
fn check_ends(
    model: &Model,
    given: [[f64; 2]; 2],
    prescribed: [[f64; 2]; 2],
    prefix: &str,
    what: &str,
    tol: f64,
) -> Result<(), SceneError> {
    for (i, name, free) in [(0, "node 1", Side::Left), (1, "the last node", Side::Right)] {
        if model.physics.free_end == Some(free) {
            continue;
        }
        let (g, p) = (given[i], prescribed[i]);
        let d = (g[0] - p[0]).hypot(g[1] - p[1]);
        if d > tol {
            let key = format!("{prefix} of {name}");
            let message = if prefix == "initial.x/y" {
                format!("is {d} {what} ({}, {}) at t = 0", p[0], p[1])
            } else {
                format!("differs by {d} {what} at t = 0")
            };
            return Err(SceneError::new(&key, message));
        }
    }
    Ok(())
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
