//! Static equilibrium of N uniform links under self-weight between two pins (the seed's
//! initial condition, its Table 1).
//!
//! For each link the force and moment balances (13a-13c with no accelerations and no
//! loads) give a constant horizontal pin force H and
//! `tan(theta_k) = (V_1 + (k - 1/2) P) / H`, with theta_k the angle of link k and V_1 the
//! vertical pin force at node 1. Two closure equations,
//! `sum a cos(theta_k) = x_{N+1} - x_1` and `sum a sin(theta_k) = y_{N+1} - y_1`, fix
//! (H, V_1). They are solved in the scaled unknowns u = H/P, w = V_1/P (the shape does
//! not depend on P): a bracketed search along the curve that closes the vertical span,
//! which cannot fail for any N or geometry, then Newton's method in (u, w) to round-off.

use crate::model::Chain;

/// The static shape and pin forces of a chain hanging between two points.
#[derive(Clone, Debug)]
pub struct Catenary {
    /// Node positions (x_k, y_k), k = 1..N+1 (m).
    pub nodes: Vec<[f64; 2]>,
    /// Pin forces (H_k, V_k), k = 1..N+1 (N), in the seed's convention.
    pub pin_forces: Vec<[f64; 2]>,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Why no static catenary could be found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StaticsError {
    #[error(
        "the ends are {chord} m apart at t = 0, not less than the chain length {length} m: no hanging shape exists"
    )]
    ChordTooLong { chord: f64, length: f64 },
    #[error("a catenary needs gravity (gravity is 0): give explicit initial positions")]
    NoGravity,
    #[error(
        "the ends are vertically aligned at t = 0: the catenary has no horizontal force; give explicit initial positions"
    )]
    VerticallyAligned,
    #[error(
        "the ends lie on one vertical at t = 0: a chain between them has no horizontal force to hang by, and its only equilibria are folded straight along that vertical (where the equations are singular); give explicit initial positions, or move an end sideways"
    )]
    OnOneVertical,
    #[error(
        "no hanging shape with every link in tension exists for {links} links between these ends (the links are too long for the chord): give explicit initial positions or more links"
    )]
    TooSlack { links: usize },
    #[error(
        "the catenary iteration did not converge (residual {residual} m): the chain hangs almost vertically for these ends; give explicit initial positions"
    )]
    NoConvergence { residual: f64 },
    #[error(
        "no static shape of {links} links lies on the seabed between these ends: with {lying} whole links on the bed the rest would dip into it, and with one more the fairlead is out of reach (the touchdown falls inside a link); change chain.links or give explicit initial positions"
    )]
    NoWholeLinkTouchdown { links: usize, lying: usize },
}

/// Closure residual (sum a cos - dx, sum a sin - dy) and its Jacobian in (u, w).
fn closure(n: usize, a: f64, u: f64, w: f64, dx: f64, dy: f64) -> ([f64; 2], [[f64; 2]; 2]) {
    let (mut fx, mut fy) = (-dx, -dy);
    let mut jac = [[0.0; 2]; 2];
    for k in 0..n {
        let m = w + k as f64 + 0.5;
        let rho = u.hypot(m);
        let r3 = rho * rho * rho;
        fx += a * u / rho;
        fy += a * m / rho;
        jac[0][0] += a * m * m / r3;
        jac[0][1] -= a * u * m / r3;
        jac[1][0] -= a * u * m / r3;
        jac[1][1] += a * u * u / r3;
    }
    ([fx, fy], jac)
}

/// Safeguarded Newton on a monotone increasing function `f` with `f(lo) < 0 < f(hi)`:
/// a Newton step is taken when it stays inside the bracket, else the bracket is bisected.
fn monotone_root(f: impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64) -> f64 {
    let mut x = 0.5 * (lo + hi);
    for _ in 0..200 {
        let (fx, dfx) = f(x);
        if fx == 0.0 {
            return x;
        }
        if fx < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - fx / dfx;
        let next = if dfx > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - x).abs() <= 1e-16 * x.abs().max(1.0) || hi - lo <= 1e-16 * hi.abs().max(1.0) {
            return next;
        }
        x = next;
    }
    x
}

/// For a given u = H/P > 0, the w = V_1/P that closes the vertical span: the vertical
/// closure `sum a m_k / rho_k = dy` (m_k = w + k - 1/2) increases strictly with w from -L
/// to L, so it has one root for |dy| < L.
fn vertical_closure(n: usize, a: f64, u: f64, dy: f64) -> f64 {
    let g = |w: f64| {
        let (mut f, mut df) = (-dy, 0.0);
        for k in 0..n {
            let m = w + k as f64 + 0.5;
            let rho = u.hypot(m);
            f += a * m / rho;
            df += a * u * u / (rho * rho * rho);
        }
        (f, df)
    };
    let (mut lo, mut hi) = (-0.5 * n as f64 - 1.0, -0.5 * n as f64 + 1.0);
    let mut widen = 1.0;
    while g(lo).0 > 0.0 {
        lo -= widen;
        widen *= 2.0;
    }
    widen = 1.0;
    while g(hi).0 < 0.0 {
        hi += widen;
        widen *= 2.0;
    }
    monotone_root(g, lo, hi)
}

/// The (u, w) of the hanging chain: along the curve w(u) that closes the vertical span,
/// the horizontal span grows with u (a tauter chain reaches farther) towards
/// sqrt(L^2 - dy^2) > dx, so a bracketed one-dimensional root search on ln u finds it;
/// [`catenary`] then polishes it with Newton in (u, w). As u -> 0 the span tends to that
/// of the links left over by the vertical closure; when that alone exceeds dx (few, long
/// links between close ends), no equilibrium with every link in tension exists.
fn bracketed_solution(n: usize, a: f64, dx: f64, dy: f64) -> Result<(f64, f64), StaticsError> {
    let span = |ln_u: f64| {
        let u = ln_u.exp();
        let w = vertical_closure(n, a, u, dy);
        let (f, j) = closure(n, a, u, w, dx, dy);
        // Total derivative along the curve w(u), times du/d(ln u) = u.
        let d = (j[0][0] - j[0][1] * j[1][0] / j[1][1]) * u;
        (f[0], d)
    };
    let (mut lo, mut hi) = (-1.0f64, 1.0f64);
    while span(lo).0 > 0.0 {
        if lo < -600.0 {
            return Err(StaticsError::TooSlack { links: n });
        }
        lo -= 4.0;
    }
    while span(hi).0 < 0.0 {
        if hi > 600.0 {
            return Err(StaticsError::NoConvergence {
                residual: span(hi).0.abs(),
            });
        }
        hi += 4.0;
    }
    let ln_u = monotone_root(span, lo, hi);
    let u = ln_u.exp();
    Ok((u, vertical_closure(n, a, u, dy)))
}

/// Static catenary of `chain` hanging from `left` (node 1) to `right` (node N+1).
pub fn catenary(chain: &Chain, left: [f64; 2], right: [f64; 2]) -> Result<Catenary, StaticsError> {
    let n = chain.links;
    let a = chain.link_length();
    let length = chain.length;
    let dx_signed = right[0] - left[0];
    let dy = right[1] - left[1];
    let chord = dx_signed.hypot(dy);
    if chord >= length || chord.is_nan() {
        return Err(StaticsError::ChordTooLong { chord, length });
    }
    if chain.gravity == 0.0 || chain.mass_per_length == 0.0 {
        return Err(StaticsError::NoGravity);
    }
    if dx_signed.abs() <= 1e-9 * length {
        return Err(StaticsError::VerticallyAligned);
    }
    // Solve the mirrored problem with dx > 0; H changes sign with dx.
    let dx = dx_signed.abs();
    let (mut u, mut w) = bracketed_solution(n, a, dx, dy)?;
    let tol = 1e-14 * length;
    let norm = |f: [f64; 2]| f[0].hypot(f[1]);
    let (mut f, mut jac) = closure(n, a, u, w, dx, dy);
    let mut iterations = 0;
    'newton: while norm(f) > tol {
        if iterations == 200 {
            return Err(StaticsError::NoConvergence { residual: norm(f) });
        }
        iterations += 1;
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        let du = (jac[1][1] * f[0] - jac[0][1] * f[1]) / det;
        let dw = (jac[0][0] * f[1] - jac[1][0] * f[0]) / det;
        // Backtrack until the residual decreases and H stays positive.
        let mut lambda = 1.0;
        loop {
            let (un, wn) = (u - lambda * du, w - lambda * dw);
            if un > 0.0 && un.is_finite() && wn.is_finite() {
                let (fnew, jnew) = closure(n, a, un, wn, dx, dy);
                if norm(fnew) < norm(f) {
                    u = un;
                    w = wn;
                    f = fnew;
                    jac = jnew;
                    break;
                }
            }
            lambda *= 0.5;
            if lambda < 1e-12 {
                // No further decrease: round-off floor when the residual is already tiny.
                if norm(f) <= 1e-11 * length {
                    break 'newton;
                }
                return Err(StaticsError::NoConvergence { residual: norm(f) });
            }
        }
    }
    let sign = dx_signed.signum();
    let p = chain.link_weight();
    let mut nodes = Vec::with_capacity(n + 1);
    let mut pin_forces = Vec::with_capacity(n + 1);
    nodes.push(left);
    for k in 0..n {
        let m = w + k as f64 + 0.5;
        let rho = u.hypot(m);
        let last = nodes[k];
        nodes.push([last[0] + sign * a * u / rho, last[1] + a * m / rho]);
    }
    // The closure holds to 1e-14 L; place the end exactly where it is prescribed.
    nodes[n] = right;
    for k in 0..=n {
        pin_forces.push([sign * u * p, (w + k as f64) * p]);
    }
    Ok(Catenary {
        nodes,
        pin_forces,
        iterations,
    })
}

/// The static shape and pin forces of a chain in space hanging between two points: the
/// planar catenary in the vertical plane through the ends (docs/physics.md, "Lines in
/// three dimensions: the method", Statics).
#[derive(Clone, Debug)]
pub struct CatenaryInSpace {
    /// Node positions (x_k, y_k, z_k), k = 1..N+1 (m).
    pub nodes: Vec<[f64; 3]>,
    /// Pin forces, k = 1..N+1 (N), in the seed's convention: H u + V_k e_z.
    pub pin_forces: Vec<[f64; 3]>,
    /// Newton iterations used.
    pub iterations: usize,
    /// u: the horizontal unit vector (x, y) from the left end towards the right, the
    /// plane's horizontal axis.
    pub direction: [f64; 2],
}

/// Static catenary in space of `chain` hanging from `left` (node 1) to `right` (node N+1),
/// z up. With the weight only, the force balances make the horizontal part of every pin
/// force the same vector, and each link's moment makes the link's horizontal projection
/// parallel to it: the chain lies in one vertical plane, the one through the ends. So the
/// plane's [`catenary`] over the horizontal span |r_h| and the rise, mapped by
/// (s, z) -> left_h + s u + z e_z, is the shape; the pin forces are H u + V_k e_z.
pub fn catenary_in_space(
    chain: &Chain,
    left: [f64; 3],
    right: [f64; 3],
) -> Result<CatenaryInSpace, StaticsError> {
    let (dx, dy, dz) = (right[0] - left[0], right[1] - left[1], right[2] - left[2]);
    let span = dx.hypot(dy);
    let chord = span.hypot(dz);
    if chord >= chain.length || chord.is_nan() {
        return Err(StaticsError::ChordTooLong {
            chord,
            length: chain.length,
        });
    }
    if span <= 1e-9 * chain.length {
        return Err(StaticsError::OnOneVertical);
    }
    let u = [dx / span, dy / span];
    let plane = catenary(chain, [0.0, left[2]], [span, right[2]])?;
    let n = chain.links;
    let mut nodes: Vec<[f64; 3]> = plane
        .nodes
        .iter()
        .map(|p| [left[0] + u[0] * p[0], left[1] + u[1] * p[0], p[1]])
        .collect();
    nodes[0] = left;
    nodes[n] = right;
    let pin_forces = plane
        .pin_forces
        .iter()
        .map(|f| [u[0] * f[0], u[1] * f[0], f[1]])
        .collect();
    Ok(CatenaryInSpace {
        nodes,
        pin_forces,
        iterations: plane.iterations,
        direction: u,
    })
}

/// The continuous catenary of a cable partly lying on a flat, frictionless seabed: the
/// closed form the N-link seabed statics converge to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeabedCatenary {
    /// Horizontal force H (N), the same along the cable (no friction on the bottom).
    pub horizontal: f64,
    /// Vertical force at the fairlead (N): the suspended length's weight.
    pub vertical: f64,
    /// Length lying on the seabed (m) and suspended length (m).
    pub lying: f64,
    pub suspended: f64,
    /// Horizontal span of the suspended part (m).
    pub suspended_span: f64,
}

/// The root of `f`, increasing in c > 0 and negative at `lo`: `hi` doubled until `f(hi)`
/// is not negative (an error past 1e30 `length`), then bisection on ln c to 1e-15 of c.
fn root_on_log(
    f: impl Fn(f64) -> f64,
    mut lo: f64,
    mut hi: f64,
    length: f64,
) -> Result<f64, StaticsError> {
    while f(hi) < 0.0 {
        hi *= 2.0;
        if hi > 1e30 * length {
            return Err(StaticsError::NoConvergence {
                residual: f(hi).abs(),
            });
        }
    }
    for _ in 0..300 {
        let mid = (lo * hi).sqrt();
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// The continuous inextensible catenary between two points (no seabed): its horizontal
/// force and the vertical forces along its tangent at both ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContinuousCatenary {
    /// Horizontal force H (N), the same along the cable.
    pub horizontal: f64,
    /// The vertical component of the tension at end A (the lower x) and at end B (N),
    /// along the cable from A to B: H sinh(m - a) at A (negative where the cable leaves A
    /// downwards) and H sinh(m + a) at B.
    pub vertical_a: f64,
    pub vertical_b: f64,
}

/// The continuous inextensible catenary of `length` and `weight` per unit length (N/m)
/// from end A to end B, `span` > 0 away horizontally and `height` above (negative: below).
///
/// With c = H / w, the cable is y = c cosh((x - x0) / c) + const; writing a = span / (2 c)
/// and m = (span / 2 - x0) / c, the two closures are length = 2 c sinh(a) cosh(m) and
/// height = 2 c sinh(a) sinh(m), so tanh(m) = height / length and 2 c sinh(a) =
/// sqrt(length^2 - height^2), whose left side falls with c from infinity to span: c by
/// bisection on ln c to round-off. An error when the cable cannot reach
/// (sqrt(span^2 + height^2) >= length).
pub fn continuous_catenary(
    length: f64,
    weight: f64,
    span: f64,
    height: f64,
) -> Result<ContinuousCatenary, StaticsError> {
    let chord = span.hypot(height);
    if chord >= length || chord.is_nan() || span.is_nan() || span <= 0.0 {
        return Err(StaticsError::ChordTooLong { chord, length });
    }
    if weight <= 0.0 || weight.is_nan() {
        return Err(StaticsError::NoGravity);
    }
    let reach = (length * length - height * height).sqrt();
    // 2 c sinh(span / 2c) - reach: decreasing in c, positive at small c.
    let closure = |c: f64| 2.0 * c * (0.5 * span / c).sinh() - reach;
    let (mut lo, mut hi) = (span / 1400.0, span);
    // sinh overflows at very small c: start where the closure is finite.
    while closure(lo) < 0.0 || !closure(lo).is_finite() {
        lo *= 1.5;
        hi = hi.max(lo);
    }
    let c = root_on_log(|c| -closure(c), lo, hi, length)?;
    let a = 0.5 * span / c;
    let m = (height / length).atanh();
    let h = c * weight;
    Ok(ContinuousCatenary {
        horizontal: h,
        vertical_a: h * (m - a).sinh(),
        vertical_b: h * (m + a).sinh(),
    })
}

/// The continuous seabed catenary of a cable of `length` and `weight` per unit length
/// (N/m) from an anchor on the seabed to a fairlead `span` away horizontally and `height`
/// above the bed, in still equilibrium with no friction on the bottom.
///
/// The suspended part leaves the bed tangentially (the touchdown point carries no vertical
/// force), so with c = H / w: height = c (cosh(x_s / c) - 1), suspended length
/// l_s = c sinh(x_s / c) = sqrt(height^2 + 2 c height), and span = (length - l_s) + x_s.
/// The span closure is monotone in c and is solved by bisection on ln c to round-off. An
/// error when the cable cannot reach the fairlead (sqrt(span^2 + height^2) >= length) or
/// when it is long enough to reach it with no tension (span + height <= length, where the
/// lying part is slack and H = 0).
pub fn seabed_catenary(
    length: f64,
    weight: f64,
    span: f64,
    height: f64,
) -> Result<SeabedCatenary, StaticsError> {
    let chord = span.hypot(height);
    // NaN-explicit: a NaN chord or weight is refused too.
    if chord >= length || chord.is_nan() {
        return Err(StaticsError::ChordTooLong { chord, length });
    }
    if span + height <= length {
        return Err(StaticsError::TooSlack { links: 0 });
    }
    if weight <= 0.0 || weight.is_nan() {
        return Err(StaticsError::NoGravity);
    }
    // span(c) - span: increasing in c (a tauter cable lies less and reaches farther).
    let closure = |c: f64| {
        let ls = (height * height + 2.0 * c * height).sqrt();
        let xs = c * (ls / c).asinh();
        (length - ls) + xs - span
    };
    let c = root_on_log(closure, 1e-12 * length, 1.0 * length, length)?;
    let suspended = (height * height + 2.0 * c * height).sqrt();
    Ok(SeabedCatenary {
        horizontal: c * weight,
        vertical: suspended * weight,
        lying: length - suspended,
        suspended,
        suspended_span: c * (suspended / c).asinh(),
    })
}

/// The static shape of N uniform links from an anchor on a flat, frictionless seabed to a
/// fairlead above it, with the links near the anchor lying on the bottom.
#[derive(Clone, Debug)]
pub struct SeabedStatics {
    /// Node positions (m) and pin forces (N, the seed's convention; at a node on the bed,
    /// the force on the link after it).
    pub nodes: Vec<[f64; 2]>,
    pub pin_forces: Vec<[f64; 2]>,
    /// The touchdown node (zero-based): nodes 0..=touchdown lie on the bed.
    pub touchdown: usize,
    /// The bed's upward reaction at each node (N), zero off the bed.
    pub reactions: Vec<f64>,
}

/// Statics of `chain` from `anchor` (on the bed, which is at the anchor's height) to
/// `fairlead` (above the bed, farther along +x), with seabed contact and no friction.
///
/// With k links lying on the bed (nodes 0..=k on it), equilibrium of the lying links gives
/// a constant H and vertical pin forces -P/2 on each lying link (each bed node carries one
/// link's weight P); the suspended links k..N-1 form the discrete catenary of
/// [`catenary`] between the touchdown node and the fairlead, with H and the vertical force
/// V_k on link k at node k. Contact is one-sided: link k must not point into the bed
/// (V_k + P/2 >= 0) and the bed must push, not pull, at node k (reaction P/2 - V_k >= 0).
/// V_k grows with k (a shorter suspended part between the same points is tauter), so the
/// touchdown is the smallest k with V_k >= -P/2, found by bisection.
pub fn seabed_statics(
    chain: &Chain,
    anchor: [f64; 2],
    fairlead: [f64; 2],
) -> Result<SeabedStatics, StaticsError> {
    let n = chain.links;
    let p = chain.link_weight();
    if chain.gravity == 0.0 {
        return Err(StaticsError::NoGravity);
    }
    // With nothing on the bed: the whole chain's catenary (its errors are the scene's).
    let full = catenary(chain, anchor, fairlead)?;
    if full.pin_forces[0][1] >= -0.5 * p {
        // The hanging chain clears the bed.
        return Ok(SeabedStatics {
            nodes: full.nodes,
            pin_forces: full.pin_forces,
            touchdown: 0,
            reactions: vec![0.0; n + 1],
        });
    }
    let (lo, k) = touchdown(chain, anchor, fairlead)?;
    let c =
        suspended_part(chain, anchor, fairlead, k).ok_or(StaticsError::NoWholeLinkTouchdown {
            links: n,
            lying: lo,
        })?;
    let vk = c.pin_forces[0][1];
    if vk > 0.5 * p {
        // No integer touchdown with the bed pushing: the discrete chain would have to
        // lift node k; report it rather than a shape that pulls on the bed.
        return Err(StaticsError::NoConvergence {
            residual: vk - 0.5 * p,
        });
    }
    Ok(lying_then_suspended(chain, anchor, k, c))
}

/// The suspended part of `chain` with its first `k` links lying on the bed along +x from
/// `anchor`: the discrete catenary of the other N - k links from the touchdown node to
/// `fairlead`, if it exists (and has at least two links).
fn suspended_part(
    chain: &Chain,
    anchor: [f64; 2],
    fairlead: [f64; 2],
    k: usize,
) -> Option<Catenary> {
    let n = chain.links;
    let a = chain.link_length();
    let sub = Chain {
        links: n - k,
        length: (n - k) as f64 * a,
        ..chain.clone()
    };
    if sub.links < 2 {
        return None;
    }
    catenary(&sub, [anchor[0] + k as f64 * a, anchor[1]], fairlead).ok()
}

/// The touchdown search: the smallest k with V_k >= -P/2 (V_k the vertical force on link k
/// at the touchdown node of [`suspended_part`]; beyond reach counts as taut, V_k large),
/// by bisection on V_k's growth with k, from V_0 < -P/2. Returns the bracket's lower end
/// (a k with V_k < -P/2) and the touchdown; an error when even N - 2 lying links leave
/// the line too slack.
fn touchdown(
    chain: &Chain,
    anchor: [f64; 2],
    fairlead: [f64; 2],
) -> Result<(usize, usize), StaticsError> {
    let n = chain.links;
    let p = chain.link_weight();
    let v_k = |k: usize| {
        suspended_part(chain, anchor, fairlead, k).map_or(f64::INFINITY, |c| c.pin_forces[0][1])
    };
    // Smallest k with V_k >= -P/2 (V_0 < -P/2 here).
    let (mut lo, mut hi) = (0usize, n - 2);
    if v_k(hi) < -0.5 * p {
        return Err(StaticsError::TooSlack { links: n });
    }
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if v_k(mid) >= -0.5 * p {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok((lo, hi))
}

/// The whole line with its first `k` links lying on the bed from `anchor`, then the
/// suspended catenary `c`: each lying link carries (H, -P/2) at its near node, each lying
/// interior node rests with reaction P and the touchdown node with P/2 - V_k.
fn lying_then_suspended(chain: &Chain, anchor: [f64; 2], k: usize, c: Catenary) -> SeabedStatics {
    let n = chain.links;
    let a = chain.link_length();
    let p = chain.link_weight();
    let [h, vk] = c.pin_forces[0];
    let mut nodes = Vec::with_capacity(n + 1);
    let mut pin_forces = Vec::with_capacity(n + 1);
    let mut reactions = vec![0.0; n + 1];
    for i in 0..k {
        nodes.push([anchor[0] + i as f64 * a, anchor[1]]);
        pin_forces.push([h, -0.5 * p]);
        if i > 0 {
            reactions[i] = p;
        }
    }
    nodes.extend_from_slice(&c.nodes);
    pin_forces.extend_from_slice(&c.pin_forces);
    if k > 0 {
        reactions[k] = 0.5 * p - vk;
    }
    SeabedStatics {
        nodes,
        pin_forces,
        touchdown: k,
        reactions,
    }
}

#[cfg(test)]
mod seabed_tests {
    use super::*;

    /// The reference case of the issue on unilateral contact: 500 m of 800 N/m from an
    /// anchor to a fairlead 400 m away and 200 m up: H about 96.64 kN, V about 237.75 kN,
    /// about 202.8 m on the bottom (bounds: the quoted digits). The closure holds to
    /// 1e-9 m, and the solution satisfies the catenary's own height equation.
    #[test]
    fn reference_seabed_catenary() {
        let s = seabed_catenary(500.0, 800.0, 400.0, 200.0).unwrap();
        assert!((s.horizontal - 96_640.0).abs() < 10.0, "{s:?}");
        assert!((s.vertical - 237_750.0).abs() < 10.0, "{s:?}");
        assert!((s.lying - 202.8).abs() < 0.05, "{s:?}");
        let c = s.horizontal / 800.0;
        assert!((s.lying + s.suspended_span - 400.0).abs() < 1e-9);
        assert!((c * ((s.suspended_span / c).cosh() - 1.0) - 200.0).abs() < 1e-9);
        assert!((c * (s.suspended_span / c).sinh() - s.suspended).abs() < 1e-9);
    }

    /// N links on the seabed converge to the continuous closed form as N grows (the
    /// reference case): the fairlead's forces and the lying length, with observed orders
    /// printed. Bounds: the force errors fall at every doubling and are below 1e-3 at
    /// N = 640; the lying length (a whole number of links) is within one link of the limit. The shape is an equilibrium: every link of length a,
    /// the bed nodes on the bed, the reactions non-negative.
    #[test]
    fn seabed_statics_converge_to_the_closed_form() {
        let exact = seabed_catenary(500.0, 800.0, 400.0, 200.0).unwrap();
        let mut last = [f64::INFINITY; 3];
        for n in [10usize, 20, 40, 80, 160, 320, 640] {
            let chain = Chain {
                links: n,
                length: 500.0,
                mass_per_length: 800.0 / 9.81,
                gravity: 9.81,
            };
            let s = seabed_statics(&chain, [0.0, 0.0], [400.0, 200.0]).unwrap();
            let a = chain.link_length();
            for w in s.nodes.windows(2) {
                let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                assert!((len - a).abs() < 1e-9 * a);
            }
            assert!(s.reactions.iter().all(|&r| r >= 0.0));
            assert!(s.nodes.iter().all(|p| p[1] >= -1e-9));
            let f = s.pin_forces[n];
            let lying = s.touchdown as f64 * a;
            let err = [
                (f[0] - exact.horizontal).abs() / exact.horizontal,
                (f[1] - exact.vertical).abs() / exact.vertical,
                (lying - exact.lying).abs() / 500.0,
            ];
            println!(
                "N = {n:3}: H {:.2} N (rel. {:.2e}), V {:.2} N ({:.2e}), lying {lying:.3} m ({:.2e}); orders {:.2} {:.2} {:.2}",
                f[0],
                err[0],
                f[1],
                err[1],
                err[2],
                (last[0] / err[0]).log2(),
                (last[1] / err[1]).log2(),
                (last[2] / err[2]).log2()
            );
            for i in 0..2 {
                assert!(err[i] < last[i], "N = {n}: {err:?} after {last:?}");
            }
            // The lying length is a whole number of links: within one link of the limit.
            assert!((lying - exact.lying).abs() <= a, "N = {n}: lying {lying}");
            last = err;
        }
        assert!(last[0] < 1e-3 && last[1] < 1e-3, "{last:?}");
    }

    /// Beyond reach and too slack are refused.
    #[test]
    fn impossible_seabed_catenaries_are_refused() {
        assert!(seabed_catenary(300.0, 800.0, 400.0, 200.0).is_err());
        assert!(seabed_catenary(700.0, 800.0, 400.0, 200.0).is_err());
    }
}
