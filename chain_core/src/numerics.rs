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
