//! Static equilibrium of a chain with effects (segments, point bodies, buoyancy, a free
//! end): the initial shape of such scenes.
//!
//! Each link l carries a net vertical load W_l (weight less uplift, uniform along it; for a
//! link crossing the surface the submerged part's uplift, taken as uniform: the shape is
//! iterated until the fractions settle). With no accelerations, (35a-35c) give: the pin
//! force changes by (0, W_l) along the link, and the link lies along the force at its
//! middle, (H_l, V_l + W_l/2) (moment balance about its near node); across a node with a
//! net point load G_k the force on the next link is the one on the previous less G_k
//! ([`super::points`]).
//! * Both ends prescribed: the force (H_1, V_1) at node 1 is found by Newton's method on
//!   the closure sum a_l e_l = r_{N+1} - r_1 (finite-difference Jacobian, backtracking),
//!   from the uniform chain's catenary with the same mean weight.
//! * One free end: its pin force is its point load, so marching from the free end gives
//!   every link's direction with no unknown; the nodes follow from the fixed end.

use super::Side;
use super::buoyancy::uplift_factors;
use crate::model::ChainProps;
use crate::model::Model;
use crate::statics::{Catenary, StaticsError, catenary};

/// The net point load of each node at rest (N): force at t = 0, less weight, plus uplift.
fn node_loads(model: &Model, props: &ChainProps, nodes: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let r = props.reference_mass;
    let mut g = vec![[0.0; 2]; props.links + 1];
    for b in &model.physics.points {
        let eval = |e: &Option<crate::expr::Expr>| {
            e.as_ref()
                .map_or(0.0, |e| e.eval(&[0.0]).unwrap_or(f64::NAN))
        };
        g[b.node][0] += eval(&b.fx);
        g[b.node][1] += eval(&b.fy);
    }
    for (k, gk) in g.iter_mut().enumerate() {
        let wet = props.level.is_some_and(|level| nodes[k][1] <= level);
        let uplift = if wet { props.node_uplift[k] } else { 0.0 };
        gk[1] -= (props.node_weight[k] - uplift) * r;
    }
    g
}

/// Net downward load of each link (N) for the shape `nodes`.
fn link_loads(props: &ChainProps, nodes: &[[f64; 2]]) -> Vec<f64> {
    let r = props.reference_mass;
    (0..props.links)
        .map(|l| {
            let f = props.level.map_or(0.0, |level| {
                uplift_factors(nodes[l][1], nodes[l + 1][1], level).0
            });
            (props.weight[l] - props.uplift[l] * f) * r
        })
        .collect()
}

/// A march's result: each link's unit direction and each node's pin force.
type Marched = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// Marches from node 1's force (H, V) (what link 1 carries there, the seed's sign):
/// the link directions and every node's pin force.
fn march(props: &ChainProps, w: &[f64], g: &[[f64; 2]], start: [f64; 2]) -> Marched {
    let n = props.links;
    let mut dirs = Vec::with_capacity(n);
    let mut forces = Vec::with_capacity(n + 1);
    let [mut h, mut v] = start;
    forces.push([h, v]);
    for l in 0..n {
        let mid = [h, v + 0.5 * w[l]];
        let m = mid[0].hypot(mid[1]);
        dirs.push([mid[0] / m, mid[1] / m]);
        v += w[l];
        if l + 1 < n {
            // Force on link l+1 = force link l carries at the node less the node's load.
            h -= g[l + 1][0];
            v -= g[l + 1][1];
        }
        forces.push([h, v]);
    }
    (dirs, forces)
}

/// The static shape of `model` with its prescribed end(s) at `left`, `right` (a free end's
/// entry is ignored), and the pin forces in the seed's convention.
pub fn equilibrium(
    model: &Model,
    left: [f64; 2],
    right: [f64; 2],
) -> Result<Catenary, StaticsError> {
    let props = ChainProps::of(model);
    if props.gravity == 0.0 {
        return Err(StaticsError::NoGravity);
    }
    // Both ends prescribed: the uniform chain's catenary, the first shape and the first
    // guess of node 1's force.
    let uniform = match props.free {
        None => Some(catenary(&model.chain, left, right)?),
        Some(_) => None,
    };
    let mut nodes = first_shape(&props, uniform.as_ref(), left, right);
    let mut result = None;
    // The submerged fractions depend on the shape: iterate (one pass without water).
    for _ in 0..20 {
        let w = link_loads(&props, &nodes);
        let g = node_loads(model, &props, &nodes);
        let (dirs, forces) = directions(&props, &w, &g, uniform.as_ref(), left, right)?;
        let next = place(&props, &dirs, left, right);
        let moved = nodes
            .iter()
            .zip(&next)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max);
        nodes = next;
        result = Some(forces);
        if moved <= 1e-13 * model.chain.length || props.level.is_none() {
            break;
        }
    }
    let pin_forces = result.expect("at least one pass");
    Ok(Catenary {
        nodes,
        pin_forces,
        iterations: 0,
    })
}

/// A first shape: the uniform chain's catenary `uniform` (both ends prescribed), or a
/// vertical line down from the prescribed end.
fn first_shape(
    props: &ChainProps,
    uniform: Option<&Catenary>,
    left: [f64; 2],
    right: [f64; 2],
) -> Vec<[f64; 2]> {
    if let Some(c) = uniform {
        return c.nodes.clone();
    }
    let side = props.free;
    let start = if side == Some(Side::Left) {
        right
    } else {
        left
    };
    let mut y = start[1];
    let mut v = vec![start];
    for l in 0..props.links {
        y -= props.a[l];
        v.push([start[0], y]);
    }
    if side == Some(Side::Left) {
        v.reverse();
    }
    v
}

/// Every link's direction and every node's pin force for the link loads `w` and node loads
/// `g`: marched from the free end's point load, or, both ends prescribed, from node 1's
/// force that closes the line onto `right` ([`solve_closure`], from the force of the
/// catenary `uniform`).
fn directions(
    props: &ChainProps,
    w: &[f64],
    g: &[[f64; 2]],
    uniform: Option<&Catenary>,
    left: [f64; 2],
    right: [f64; 2],
) -> Result<Marched, StaticsError> {
    match props.free {
        Some(Side::Right) => march_from_right(w, g),
        Some(Side::Left) => {
            // Link 1 carries -(H_1, V_1) at node 1, and at rest H_1 = -G_1.
            let start = [-g[0][0], -g[0][1]];
            let (d, f) = march(props, w, g, start);
            if d.iter().any(|e| !e[0].is_finite()) {
                return Err(StaticsError::NoConvergence { residual: 0.0 });
            }
            Ok((d, f))
        }
        None => {
            let guess = uniform.expect("both ends prescribed").pin_forces[0];
            let start = solve_closure(props, w, g, left, right, guess)?;
            Ok(march(props, w, g, start))
        }
    }
}

/// The march from a free right end back to the left: link N carries G_{N+1} at node N + 1,
/// each link lies along the force at its middle and the force changes by W_l along it; at
/// node l the force on link l - 1 is that on link l plus G_l. An error where the force at a
/// link's middle vanishes (no direction).
fn march_from_right(w: &[f64], g: &[[f64; 2]]) -> Result<Marched, StaticsError> {
    let n = w.len();
    let mut far = g[n];
    let mut dirs = vec![[0.0; 2]; n];
    let mut forces = vec![[0.0; 2]; n + 1];
    forces[n] = far;
    for l in (0..n).rev() {
        let mid = [far[0], far[1] - 0.5 * w[l]];
        let m = mid[0].hypot(mid[1]);
        if m == 0.0 {
            return Err(StaticsError::NoConvergence { residual: 0.0 });
        }
        dirs[l] = [mid[0] / m, mid[1] / m];
        let near = [far[0], far[1] - w[l]];
        forces[l] = near;
        if l > 0 {
            far = [near[0] + g[l][0], near[1] + g[l][1]];
        }
    }
    Ok((dirs, forces))
}

/// The nodes of links of length a_l along `dirs`, laid from the prescribed end (from the
/// right one when the left end is free); both ends prescribed, the last node is put at
/// `right`.
fn place(props: &ChainProps, dirs: &[[f64; 2]], left: [f64; 2], right: [f64; 2]) -> Vec<[f64; 2]> {
    let n = props.links;
    let mut next = vec![[0.0; 2]; n + 1];
    match props.free {
        Some(Side::Left) => {
            next[n] = right;
            for l in (0..n).rev() {
                next[l] = [
                    next[l + 1][0] - props.a[l] * dirs[l][0],
                    next[l + 1][1] - props.a[l] * dirs[l][1],
                ];
            }
        }
        _ => {
            next[0] = left;
            for l in 0..n {
                next[l + 1] = [
                    next[l][0] + props.a[l] * dirs[l][0],
                    next[l][1] + props.a[l] * dirs[l][1],
                ];
            }
            if props.free.is_none() {
                next[n] = right;
            }
        }
    }
    next
}

/// Newton's method on the closure for node 1's force (H, V), both ends prescribed.
fn solve_closure(
    props: &ChainProps,
    w: &[f64],
    g: &[[f64; 2]],
    left: [f64; 2],
    right: [f64; 2],
    guess: [f64; 2],
) -> Result<[f64; 2], StaticsError> {
    let target = [right[0] - left[0], right[1] - left[1]];
    let length: f64 = props.a.iter().sum();
    let residual = |f: [f64; 2]| -> [f64; 2] {
        let (dirs, _) = march(props, w, g, f);
        let mut r = [-target[0], -target[1]];
        for (l, d) in dirs.iter().enumerate() {
            r[0] += props.a[l] * d[0];
            r[1] += props.a[l] * d[1];
        }
        r
    };
    let norm = |r: [f64; 2]| r[0].hypot(r[1]);
    let scale = guess[0]
        .hypot(guess[1])
        .max(w.iter().map(|v| v.abs()).sum::<f64>());
    let mut f = guess;
    let mut r = residual(f);
    for _ in 0..200 {
        if norm(r) <= 1e-14 * length {
            return Ok(f);
        }
        let hstep = 1e-7 * scale;
        let mut jac = [[0.0; 2]; 2];
        for c in 0..2 {
            let mut fp = f;
            let mut fm = f;
            fp[c] += hstep;
            fm[c] -= hstep;
            let (rp, rm) = (residual(fp), residual(fm));
            for i in 0..2 {
                jac[i][c] = (rp[i] - rm[i]) / (2.0 * hstep);
            }
        }
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        let dh = (jac[1][1] * r[0] - jac[0][1] * r[1]) / det;
        let dv = (jac[0][0] * r[1] - jac[1][0] * r[0]) / det;
        let mut lambda = 1.0;
        loop {
            let trial = [f[0] - lambda * dh, f[1] - lambda * dv];
            let rt = residual(trial);
            if rt[0].is_finite() && rt[1].is_finite() && norm(rt) < norm(r) {
                f = trial;
                r = rt;
                break;
            }
            lambda *= 0.5;
            if lambda < 1e-12 {
                if norm(r) <= 1e-10 * length {
                    return Ok(f);
                }
                return Err(StaticsError::NoConvergence { residual: norm(r) });
            }
        }
    }
    if norm(r) <= 1e-10 * length {
        Ok(f)
    } else {
        Err(StaticsError::NoConvergence { residual: norm(r) })
    }
}
