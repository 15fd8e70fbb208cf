//! The initial state (the seed's Section 2.2): positions satisfying Eq. (15) and velocities
//! satisfying Eq. (16).

use crate::equations::start_of;
use crate::expr::{EvalError, Expr};
use crate::kernel::per_coordinate;
pub use crate::model::CONSISTENCY;
use crate::model::{EndMotion, InitialSpec, LinkTable, Model, SceneError, Side};
use crate::numerics::{dot, magnitude};
use crate::statics::Catenary;

/// A point as the errors write it: (x, y) or (x, y, z), each number as Rust writes it.
fn point<const D: usize>(p: [f64; D]) -> String {
    let parts: Vec<String> = p.iter().map(|c| format!("{c}")).collect();
    format!("({})", parts.join(", "))
}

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
    end_kinematics_of(end, t)
}

/// [`end_kinematics`] of an end with D coordinates (the plane's x, y; space's x, y, z).
pub fn end_kinematics_of<const D: usize>(
    end: &EndMotion,
    t: f64,
) -> Result<[[f64; D]; 3], EvalError> {
    let coeffs = |e: &Expr| -> Result<[f64; 3], EvalError> {
        let mut out = [0.0; 3];
        let mut work = e.work(3);
        e.taylor_in_time(t, 1.0, &mut out, &mut work)?;
        Ok(out)
    };
    let mut k = [[0.0; D]; 3];
    for i in 0..D {
        let (_, e) = end
            .coordinate(i)
            .expect("an end has each coordinate of its scene");
        let c = coeffs(e)?;
        k[0][i] = c[0];
        k[1][i] = c[1];
        k[2][i] = 2.0 * c[2];
    }
    Ok(k)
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
    if model.dimension() != 2 {
        return Err(SceneError::new(
            "left.z",
            "the scene is in space: its start is initial_state_in_space's",
        ));
    }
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
        InitialSpec::ExplicitInSpace { .. } => {
            return Err(SceneError::new(
                "initial.z",
                "only in a scene in space (ends with z)",
            ));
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

/// The initial state of a scene in space and, when it is the catenary, the static
/// solution it came from.
#[derive(Clone, Debug)]
pub struct InitialInSpace {
    pub state: State<3>,
    pub catenary: Option<crate::statics::CatenaryInSpace>,
}

/// [`initial_state`] of a scene in space (its ends have z): the static catenary in the
/// vertical plane through the ends at t = 0 ([`crate::statics::catenary_in_space`]), or
/// the explicit shape checked against Eqs. (15) and (16); the given velocities, else the
/// least-kinetic-energy ones ([`crate::space::SpaceKernel::impulse_velocities`]; zero
/// when the ends are at rest).
pub fn initial_state_in_space(
    model: &Model,
    spec: &InitialSpec,
) -> Result<InitialInSpace, SceneError> {
    if model.dimension() != 3 {
        return Err(SceneError::new(
            "left.z",
            "missing: a start in space needs a scene in space (ends with z)",
        ));
    }
    let [(left_pos, left_vel), (right_pos, right_vel)] = end_states_at_start::<3>(model)?;
    let (nodes, given, catenary) = match spec {
        InitialSpec::Catenary => {
            let c = crate::statics::catenary_in_space(&model.chain, left_pos, right_pos)
                .map_err(|e| SceneError::new("initial.shape", e.to_string()))?;
            (c.nodes.clone(), None, Some(c))
        }
        InitialSpec::ExplicitInSpace { nodes, velocities } => {
            check_explicit(
                model,
                nodes,
                velocities.as_deref(),
                [left_pos, right_pos],
                [left_vel, right_vel],
            )?;
            (nodes.clone(), velocities.clone(), None)
        }
        InitialSpec::Explicit { .. } => {
            return Err(SceneError::new(
                "initial.z",
                "missing: explicit positions in space need x, y and z",
            ));
        }
    };
    let velocities = match given {
        Some(v) => v,
        None if left_vel == [0.0; 3] && right_vel == [0.0; 3] => vec![[0.0; 3]; nodes.len()],
        None => crate::space::SpaceKernel::new(model.chain.links, 1)
            .impulse_velocities(&nodes, left_vel, right_vel)
            .map_err(|e| SceneError::new("initial", format!("no consistent velocities: {e}")))?,
    };
    Ok(InitialInSpace {
        state: State {
            t: 0.0,
            nodes,
            velocities,
        },
        catenary,
    })
}

/// A prescribed end's position and velocity.
type EndState<const D: usize = 2> = ([f64; D], [f64; D]);

/// The ends' positions and velocities at t = 0 (left, right), refused when they cannot be
/// evaluated, are not finite, or lie too far from the origin for the links' digits.
fn end_states_at_start<const D: usize>(model: &Model) -> Result<[EndState<D>; 2], SceneError> {
    let ends = |end: &EndMotion, key: &str| {
        end_kinematics_of::<D>(end, 0.0)
            .map(|[p, v, _]| (p, v))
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
        if v.iter().any(|c| !c.is_finite()) {
            return Err(SceneError::new(key, "is not finite at t = 0"));
        }
    }
    // Coordinates far from the origin keep too few digits for the links: 1e6 L away, a
    // link's length is resolved only to about 1e-10 of itself.
    let far = 1e6 * model.chain.length;
    for (key, v) in [("left", left_pos), ("right", right_pos)] {
        if v.iter().fold(0.0f64, |m, c| m.max(c.abs())) > far {
            return Err(SceneError::new(
                key,
                format!(
                    "is at {} at t = 0, more than 1e6 chain lengths from the origin: coordinates there keep too few digits for the links; move the scene's origin near the chain",
                    point(v)
                ),
            ));
        }
    }
    Ok([(left_pos, left_vel), (right_pos, right_vel)])
}

/// Explicit initial positions `nodes` (and `velocities`, if given) checked against the
/// prescribed ends at t = 0 (`ends`, `end_velocities`), Eq. (15) (each link's length) and
/// Eq. (16) (its rate), and the seabed, each to [`CONSISTENCY`].
fn check_explicit<const D: usize>(
    model: &Model,
    nodes: &[[f64; D]],
    velocities: Option<&[[f64; D]]>,
    ends: [[f64; D]; 2],
    end_velocities: [[f64; D]; 2],
) -> Result<(), SceneError> {
    let keys = if D == 3 { "x/y/z" } else { "x/y" };
    let (positions, rates) = (
        format!("initial.{keys}"),
        format!("initial.v{}", keys.replace('/', "/v")),
    );
    let n = model.chain.links;
    let tol = CONSISTENCY * model.chain.link_length();
    let lengths = LinkTable::of(model).length;
    check_ends(
        model,
        [nodes[0], nodes[n]],
        ends,
        &positions,
        "m from the prescribed end position",
        tol,
    )?;
    let diff = |p: &[[f64; D]], l: usize| per_coordinate::<f64, D>(|i| p[l + 1][i] - p[l][i]);
    for l in 0..n {
        let len = magnitude(diff(nodes, l));
        let al = lengths[l];
        if (len - al).abs() > tol {
            return Err(SceneError::new(
                &positions,
                format!("link {} is {len} m long, not a = {al} m (Eq. 15)", l + 1),
            ));
        }
    }
    if let Some(v) = velocities {
        check_ends(
            model,
            [v[0], v[n]],
            end_velocities,
            &rates,
            "m/s from the prescribed end velocity",
            tol,
        )?;
        for l in 0..n {
            let rate = dot(diff(nodes, l), diff(v, l)) / lengths[l];
            if rate.abs() > tol {
                return Err(SceneError::new(
                    &rates,
                    format!("link {} changes length at {rate} m/s (Eq. 16)", l + 1),
                ));
            }
        }
    }
    let a = model.chain.link_length();
    if let Some(bed) = model.physics.seabed
        && let Some(k) = nodes
            .iter()
            .position(|p| p[D - 1] < bed.height - CONSISTENCY * a)
    {
        let up = if D == 3 { "z" } else { "y" };
        return Err(SceneError::new(
            format!("initial.{up}"),
            format!(
                "node {} is at {up} = {} m, below the seabed at {} m",
                k + 1,
                nodes[k][D - 1],
                bed.height
            ),
        ));
    }
    Ok(())
}

/// The first and last given values (`given`: positions or velocities) against the
/// prescribed ends' (`prescribed`), a free end left out: the error names the key
/// (`prefix` of node 1 or of the last node) and the distance (`what`).
fn check_ends<const D: usize>(
    model: &Model,
    given: [[f64; D]; 2],
    prescribed: [[f64; D]; 2],
    prefix: &str,
    what: &str,
    tol: f64,
) -> Result<(), SceneError> {
    for (i, name, free) in [(0, "node 1", Side::Left), (1, "the last node", Side::Right)] {
        if model.physics.free_end == Some(free) {
            continue;
        }
        let (g, p) = (given[i], prescribed[i]);
        let d = magnitude(per_coordinate::<f64, D>(|i| g[i] - p[i]));
        if d > tol {
            let key = format!("{prefix} of {name}");
            let message = if !prefix.starts_with("initial.v") {
                format!("is {d} {what} {} at t = 0", point(p))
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
