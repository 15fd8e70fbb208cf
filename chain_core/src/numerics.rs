//! Leaf numerics that every layer may use: the limit on the series' orders, Horner's rule, the
//! value and derivatives of a polynomial at tau = 1, running maxima, and the residuals a step is
//! checked by. Nothing here imports from the rest of the crate. `no_std`, no allocation.

/// Largest number of series orders M accepted.
pub const MAX_TERMS: usize = 32;

/// Value at tau of the polynomial with coefficients `c` (Horner's rule): the dense output
/// of a subinterval (Eq. 22).
#[inline]
pub fn horner(c: &[f64], tau: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &cj| acc * tau + cj)
}

/// The dot product u . w of two D-vectors, summed in coordinate order (in the plane
/// u[0] w[0] + u[1] w[1], the plane's arithmetic to the last bit).
#[inline(always)]
pub fn dot<const D: usize>(u: [f64; D], w: [f64; D]) -> f64 {
    let mut s = u[0] * w[0];
    for i in 1..D {
        s += u[i] * w[i];
    }
    s
}

/// |v|: `hypot` in the plane (as the plane's events and summaries have always measured
/// it), the square root of [`dot`] otherwise.
#[cfg(feature = "std")]
#[inline]
pub fn magnitude<const D: usize>(v: [f64; D]) -> f64 {
    match v.as_slice() {
        [x, y] => x.hypot(*y),
        _ => dot(v, v).sqrt(),
    }
}

/// Raises `acc` to |v| when that is larger: the running maxima of the step rule and the
/// residual check. The series are finite there (checked after the solve), so a plain
/// comparison serves, without the NaN handling of f64::max on every dependent step.
#[inline(always)]
pub fn raise_to_magnitude(acc: &mut f64, v: f64) {
    let v = v.abs();
    if v > *acc {
        *acc = v;
    }
}

/// Value, first and second tau-derivatives of a polynomial at tau = 1: the sums of c_j,
/// j c_j and j (j - 1) c_j, accumulated independently (no Horner dependency chain).
#[inline]
pub fn at_one(c: &[f64]) -> [f64; 3] {
    let (mut p, mut d1, mut d2) = (0.0, 0.0, 0.0);
    for (j, &cj) in c.iter().enumerate() {
        let jf = j as f64;
        p += cj;
        d1 += jf * cj;
        d2 += jf * (jf - 1.0) * cj;
    }
    [p, d1, d2]
}

/// Residuals of the truncated series at tau = 1 of a subinterval, each relative to its
/// scale; what the orders j = 0..=M leave unsatisfied.
///
/// * `length`: the change over the subinterval of (|d_k|^2 - a^2) / (2 a^2) beyond its
///   inherited first two orders (d_k the vector of link k). Eq. (37) makes orders 2..=M+2
///   of |d_k|^2 vanish, so this is the truncation of the length constraint (14).
/// * `rate`: likewise for d_k . d_k' / a^2 (the constraint's time derivative, Eq. 16,
///   in tau units).
/// * `moment`: Eq. (35c) of each link evaluated with the polynomials at tau = 1, divided
///   by the force scale (largest |H|, |V|, |X|, |Y| and T^2 g, all in metres after
///   scaling). Eqs. (35a, 35b) are linear and hold for the polynomials exactly.
///
/// * `force`: Eqs. (35a, 35b) at tau = 1, for chains whose loads are not polynomials in
///   tau (added mass, drag: the effects kernel's residual check); 0 otherwise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Residual {
    pub length: f64,
    pub rate: f64,
    pub moment: f64,
    pub force: f64,
}

impl Residual {
    /// The largest of them.
    pub fn max(&self) -> f64 {
        self.length.max(self.rate).max(self.moment).max(self.force)
    }
}

/// s^j for j < `len` (at most M + 3), by running products: the factors that rescale a
/// Taylor series in tau = (t - t_p)/T to the length s T (coefficient j times s^j).
#[inline]
pub fn step_powers(s: f64, len: usize) -> [f64; MAX_TERMS + 3] {
    let mut powers = [0.0; MAX_TERMS + 3];
    let mut w = 1.0;
    for p in powers.iter_mut().take(len) {
        *p = w;
        w *= s;
    }
    powers
}

/// Multiplies each run of `stride` coefficients in `c` (one node's or link's series)
/// coefficient by coefficient by `powers` (of [`step_powers`], or `powers[2..]` for the
/// scaled forces, whose coefficient j carries T^(j+2)).
#[inline]
pub fn scale_orders(c: &mut [f64], stride: usize, powers: &[f64]) {
    for run in c.chunks_exact_mut(stride) {
        for (cj, w) in run.iter_mut().zip(powers) {
            *cj *= w;
        }
    }
}

/// A polynomial in absolute time, p(t) = sum_i c_i (t - origin)^i, of degree at most 7: the
/// path of a coupled end over one host step (a Hermite interpolant,
/// [`TimePolynomial::hermite`]), which the stepper turns into each subinterval's series.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct TimePolynomial {
    pub origin: f64,
    /// Coefficients of (t - origin)^j, j = 0 ..= 7 (a Hermite interpolant fills six; a
    /// coupled line's spanning path, seven).
    pub c: [f64; 8],
}

impl TimePolynomial {
    /// The constant `v`.
    pub const fn constant(v: f64) -> Self {
        Self {
            origin: 0.0,
            c: [v, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        }
    }

    /// The Hermite interpolant on [t0, t1] through `(p, v)` at t0 and t1 (cubic), or, with
    /// accelerations `(p, v, a)` at both, the quintic one. Its first and second derivatives
    /// at t0 are v0 (and a0), so consecutive steps join with continuous velocities.
    pub fn hermite(t0: f64, t1: f64, start: [f64; 3], end: [f64; 3], quintic: bool) -> Self {
        let h = t1 - t0;
        let [p0, v0, a0] = start;
        let [p1, v1, a1] = end;
        let mut c = [p0, v0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        if quintic {
            // The cubic, quartic and quintic coefficients meeting p1, v1, a1 at s = h.
            let dp = p1 - p0 - v0 * h - 0.5 * a0 * h * h;
            let dv = v1 - v0 - a0 * h;
            let da = a1 - a0;
            c[2] = 0.5 * a0;
            c[3] = (10.0 * dp - 4.0 * dv * h + 0.5 * da * h * h) / (h * h * h);
            c[4] = (-15.0 * dp + 7.0 * dv * h - da * h * h) / (h * h * h * h);
            c[5] = (6.0 * dp - 3.0 * dv * h + 0.5 * da * h * h) / (h * h * h * h * h);
        } else {
            let slope = (p1 - p0) / h;
            c[2] = (3.0 * slope - 2.0 * v0 - v1) / h;
            c[3] = (v0 + v1 - 2.0 * slope) / (h * h);
        }
        Self { origin: t0, c }
    }

    /// Value, first and second derivatives at `t`.
    pub fn at(&self, t: f64) -> [f64; 3] {
        let s = t - self.origin;
        let (mut p, mut d1, mut d2) = (0.0, 0.0, 0.0);
        for i in (0..8).rev() {
            d2 = d2 * s + 2.0 * d1;
            d1 = d1 * s + p;
            p = p * s + self.c[i];
        }
        [p, d1, d2]
    }

    /// The coefficients of p(t0 + step tau) in tau into `out` (zero past degree 7): a
    /// Taylor shift to t0 (repeated synthetic division, from the highest coefficient that
    /// is not zero), then coefficient j times step^j.
    pub fn taylor_in_time(&self, t0: f64, step: f64, out: &mut [f64]) {
        let d = t0 - self.origin;
        let mut b = self.c;
        // At least degree 5, as the loops always ran for the Hermite interpolants.
        let top = b.iter().rposition(|&c| c != 0.0).unwrap_or(0).max(5);
        for i in 0..top {
            for j in (i..top).rev() {
                b[j] += d * b[j + 1];
            }
        }
        let mut w = 1.0;
        for (j, o) in out.iter_mut().enumerate() {
            *o = if j < 8 { b[j] * w } else { 0.0 };
            w *= step;
        }
    }
}

/// FNV-1a, 64 bits, of `text`: the fingerprint of a coupled line's state and the id of a
/// batch's case. Written by hand: a stable hash of a short text, where a hashing crate
/// would add a dependency for ten lines (and the ids must not change between versions of
/// one).
pub fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interpolants meet their end conditions (bound 1e-12: a few roundings of values
    /// of order one), and the Taylor coefficients at any t0 reproduce the polynomial.
    #[test]
    fn hermite_meets_its_ends_and_shifts_exactly() {
        let (t0, t1) = (2.0, 2.25);
        let start = [1.5, -0.3, 0.8];
        let end = [1.6, 0.4, -1.1];
        for quintic in [false, true] {
            let p = TimePolynomial::hermite(t0, t1, start, end, quintic);
            let [a, b] = [p.at(t0), p.at(t1)];
            let n = if quintic { 3 } else { 2 };
            for i in 0..n {
                assert!((a[i] - start[i]).abs() < 1e-12, "{quintic} start {i}");
                assert!((b[i] - end[i]).abs() < 1e-12, "{quintic} end {i}");
            }
            let (tp, step) = (2.1, 0.07);
            let mut out = [0.0; 8];
            p.taylor_in_time(tp, step, &mut out);
            for tau in [0.0, 0.3, 1.0] {
                let series = horner(&out, tau);
                let direct = p.at(tp + step * tau)[0];
                assert!((series - direct).abs() < 1e-12, "{quintic} tau {tau}");
            }
            assert_eq!(out[6..], [0.0, 0.0]);
            let mut longer = [0.0; 10];
            p.taylor_in_time(tp, step, &mut longer);
            assert_eq!(longer[6..], [0.0; 4]);
        }
        // A cubic is its own cubic Hermite interpolant (exact up to round-off).
        let cubic = |t: f64| {
            [
                1.0 + t * (0.5 + t * (-0.2 + 0.1 * t)),
                0.5 + t * (-0.4 + 0.3 * t),
                -0.4 + 0.6 * t,
            ]
        };
        let p = TimePolynomial::hermite(t0, t1, cubic(t0), cubic(t1), false);
        assert!((p.at(2.1)[0] - cubic(2.1)[0]).abs() < 1e-12);
    }
}
