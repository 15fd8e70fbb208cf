//! The Taylor-mode recurrences of the tape's operations: each maps input series to an
//! output series (Cauchy products, and the standard recurrences for division, exp, ln,
//! sqrt, sin/cos, tan, tanh and powers, as Taylor integrators use them). All take input
//! series of at least `w.len()` coefficients and write `w.len()` output coefficients;
//! domain checks are the caller's ([`super::tape`]).

/// `Σ_{j} a_j b_{m-1-j}` for slices of equal length `m` (a reversed dot product).
fn dot_rev(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b.iter().rev()).map(|(x, y)| x * y).sum()
}

/// `Σ_{j=1}^{k} j u_j v_{k-j}`, the weighted convolution of the derivative recurrences,
/// for an argument `u` whose coefficients above `degree` are zero (they are left out: the
/// common argument `ω t + φ` has degree 1, which makes sin, cos and exp O(K), not O(K²)).
fn weighted(u: &[f64], v: &[f64], k: usize, degree: usize) -> f64 {
    (1..=k.min(degree))
        .map(|j| j as f64 * u[j] * v[k - j])
        .sum()
}

/// Index of the last nonzero coefficient of `u` (0 for a constant).
fn degree(u: &[f64]) -> usize {
    u.iter().rposition(|&x| x != 0.0).unwrap_or(0)
}

/// Cauchy product `w = u·v`: `w_k = Σ_{j=0}^{k} u_j v_{k-j}`.
pub(super) fn cauchy(u: &[f64], v: &[f64], w: &mut [f64]) {
    for k in 0..w.len() {
        w[k] = dot_rev(&u[..=k], &v[..=k]);
    }
}

/// In-place Cauchy product `a ← a·b`: `a_k ← Σ_{j=0}^{k} a_j b_{k-j}`, for k descending
/// (so the a_j, j ≤ k, read are still the old ones).
fn cauchy_in_place(a: &mut [f64], b: &[f64]) {
    for k in (0..a.len()).rev() {
        a[k] = dot_rev(&a[..=k], &b[..=k]);
    }
}

/// In-place square `a ← a²`: `a_k ← Σ_{j=0}^{k} a_j a_{k-j}`, for k descending.
fn square_in_place(a: &mut [f64]) {
    for k in (0..a.len()).rev() {
        let (lo, _) = a.split_at(k + 1);
        a[k] = dot_rev(lo, lo);
    }
}

/// Quotient `w = u/v`: `w_k = (u_k − Σ_{j=1}^{k} v_j w_{k-j}) / v_0`. Requires `v_0 ≠ 0`.
pub(super) fn div(u: &[f64], v: &[f64], w: &mut [f64]) {
    for k in 0..w.len() {
        w[k] = (u[k] - dot_rev(&v[1..=k], &w[..k])) / v[0];
    }
}

/// Scaled reciprocal `w = c/v`: `w_0 = c/v_0`, `w_k = −(Σ_{j=1}^{k} v_j w_{k-j}) / v_0`.
/// Requires `v_0 ≠ 0`.
pub(super) fn scaled_reciprocal(c: f64, v: &[f64], w: &mut [f64]) {
    w[0] = c / v[0];
    for k in 1..w.len() {
        w[k] = -dot_rev(&v[1..=k], &w[..k]) / v[0];
    }
}

/// Integer power `w = b^m` by binary powering with truncated Cauchy products
/// (valid for any `b_0`, including 0). `b` is used as the running square and is
/// overwritten.
pub(super) fn pow_int_in_place(b: &mut [f64], mut m: u64, w: &mut [f64]) {
    w.fill(0.0);
    w[0] = 1.0;
    loop {
        if m & 1 == 1 {
            cauchy_in_place(w, b);
        }
        m >>= 1;
        if m == 0 {
            break;
        }
        square_in_place(b);
    }
}

/// Real power `w = u^p` (from `u w' = p u' w`):
/// `w_0 = u_0^p`, `w_k = (1/(k u_0)) Σ_{j=0}^{k-1} (p(k−j) − j) u_{k-j} w_j`.
/// Requires `u_0 > 0`.
pub(super) fn pow_real(u: &[f64], p: f64, w: &mut [f64]) {
    w[0] = u[0].powf(p);
    for k in 1..w.len() {
        let sum: f64 = (0..k)
            .map(|j| (p * (k - j) as f64 - j as f64) * u[k - j] * w[j])
            .sum();
        w[k] = sum / (k as f64 * u[0]);
    }
}

/// Exponential `w = e^u` (from `w' = u' w`):
/// `w_0 = e^{u_0}`, `w_k = (1/k) Σ_{j=1}^{k} j u_j w_{k-j}`.
pub(super) fn exp(u: &[f64], w: &mut [f64]) {
    w[0] = u[0].exp();
    let deg = degree(&u[..w.len()]);
    for k in 1..w.len() {
        w[k] = weighted(u, w, k, deg) / k as f64;
    }
}

/// Logarithm `w = ln u` (from `u w' = u'`):
/// `w_0 = ln u_0`, `w_k = (u_k − (1/k) Σ_{j=1}^{k-1} j w_j u_{k-j}) / u_0`. Requires `u_0 > 0`.
pub(super) fn ln(u: &[f64], w: &mut [f64]) {
    w[0] = u[0].ln();
    for k in 1..w.len() {
        let sum: f64 = (1..k).map(|j| j as f64 * w[j] * u[k - j]).sum();
        w[k] = (u[k] - sum / k as f64) / u[0];
    }
}

/// Square root `w = √u` (from `w² = u`):
/// `w_0 = √u_0`, `w_k = (u_k − Σ_{j=1}^{k-1} w_j w_{k-j}) / (2 w_0)`. Requires `u_0 > 0`.
pub(super) fn sqrt(u: &[f64], w: &mut [f64]) {
    w[0] = u[0].sqrt();
    for k in 1..w.len() {
        w[k] = (u[k] - dot_rev(&w[1..k], &w[1..k])) / (2.0 * w[0]);
    }
}

/// Sine and cosine together (from `s' = u' c`, `c' = −u' s`):
/// `s_0 = sin u_0`, `c_0 = cos u_0`,
/// `s_k = (1/k) Σ_{j=1}^{k} j u_j c_{k-j}`, `c_k = −(1/k) Σ_{j=1}^{k} j u_j s_{k-j}`.
pub(super) fn sin_cos(u: &[f64], s: &mut [f64], c: &mut [f64]) {
    (s[0], c[0]) = u[0].sin_cos();
    let deg = degree(&u[..s.len()]);
    if deg <= 1 {
        // The common argument w t + phi: one term per order, s_k = (u_1/k) c_{k-1} and
        // c_k = -(u_1/k) s_{k-1}, with the quotients u_1/k off the recurrence's chain.
        let u1 = if deg == 1 { u[1] } else { 0.0 };
        for k in 1..s.len() {
            let r = u1 / k as f64;
            s[k] = r * c[k - 1];
            c[k] = -(r * s[k - 1]);
        }
        return;
    }
    for k in 1..s.len() {
        s[k] = weighted(u, c, k, deg) / k as f64;
        c[k] = -weighted(u, s, k, deg) / k as f64;
    }
}

/// Tangent `t = tan u` with `v = 1 + t²` (from `t' = v u'`):
/// `t_0 = tan u_0`, `v_0 = 1 + t_0²`, `t_k = (1/k) Σ_{j=1}^{k} j u_j v_{k-j}`,
/// `v_k = Σ_{j=0}^{k} t_j t_{k-j}` (k ≥ 1).
pub(super) fn tan(u: &[f64], t: &mut [f64], v: &mut [f64]) {
    t[0] = u[0].tan();
    v[0] = 1.0 + t[0] * t[0];
    let deg = degree(&u[..t.len()]);
    for k in 1..t.len() {
        t[k] = weighted(u, v, k, deg) / k as f64;
        v[k] = dot_rev(&t[..=k], &t[..=k]);
    }
}

/// Hyperbolic tangent `t = tanh u` with `v = 1 − t²` (from `t' = v u'`):
/// `t_0 = tanh u_0`, `v_0 = 1 − t_0²`, `t_k = (1/k) Σ_{j=1}^{k} j u_j v_{k-j}`,
/// `v_k = −Σ_{j=0}^{k} t_j t_{k-j}` (k ≥ 1).
pub(super) fn tanh(u: &[f64], t: &mut [f64], v: &mut [f64]) {
    t[0] = u[0].tanh();
    v[0] = 1.0 - t[0] * t[0];
    let deg = degree(&u[..t.len()]);
    for k in 1..t.len() {
        t[k] = weighted(u, v, k, deg) / k as f64;
        v[k] = -dot_rev(&t[..=k], &t[..=k]);
    }
}
