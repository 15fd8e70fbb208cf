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
        "no hanging shape with every link in tension exists for {links} links between these ends (the links are too long for the chord): give explicit initial positions or more links"
    )]
    TooSlack { links: usize },
    #[error(
        "the catenary iteration did not converge (residual {residual} m): the chain hangs almost vertically for these ends; give explicit initial positions"
    )]
    NoConvergence { residual: f64 },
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
