//! Events inside a subinterval: where a quantity given by its polynomial in tau (a node's
//! relative velocity for the drag, and the building block for heights above a seabed or
//! link tensions) first changes sign, so that the stepper can end the subinterval there.
//!
//! Comparing signs at the ends of a subinterval would miss a pair of close crossings;
//! [`first_sign_change`] isolates them with the polynomial's Bernstein coefficients.
//! `no_std`, no allocation.

use crate::numerics::horner;

/// First tau in (`from`, 1] where the polynomial with coefficients `c` (in tau) changes
/// sign, if any. The polynomial's Bernstein coefficients on an interval bound it (their
/// signs change at least as often as the polynomial's on the interval), so intervals with
/// coefficients of one sign are cleared and the others halved (de Casteljau), left first:
/// no pair of close crossings is missed down to a width of 2^-40. Tangencies (a root of
/// even multiplicity) do not change the branch and are not reported. Written by hand: the
/// degree is at most M + 1 and this runs on every subinterval without allocating. A
/// polynomial positive on all of [0, 1] by its coefficients alone is cleared at once.
pub fn first_sign_change(c: &[f64], from: f64) -> Option<f64> {
    let d = c.len() - 1;
    if cleared(c) {
        return None;
    }
    // Bernstein coefficients on [0, 1]: b_k = sum_{i<=k} C(k,i)/C(d,i) c_i.
    let mut b = [0.0; MAX_DEGREE + 1];
    let mut row = [0.0; MAX_DEGREE + 1];
    for k in 0..=d {
        ratio_row(d, k, &mut row);
        b[k] = bernstein_coefficient(&row[..=k], c);
    }
    search(&b[..=d], 0.0, 1.0, from, c, 0)
}

/// The first tau in (0, 1] where a one-sided constraint's function (a node's height above
/// the bed, a reaction, a tension, a slack link's a^2 - |d|^2), given by its coefficients
/// in tau in `poly` (changed), changes sign. A constraint released at the subinterval's
/// start (`fresh`) leaves with its function, rate and curvature at zero to round-off, so
/// its first three coefficients are taken not below zero (else only the first): not below
/// zero, or it would be stopped for at once.
pub fn first_departure(poly: &mut [f64], fresh: bool) -> Option<f64> {
    let clamped = if fresh { 3 } else { 1 };
    for c in poly.iter_mut().take(clamped) {
        *c = c.max(0.0);
    }
    first_sign_change(poly, 0.0)
}

/// Whether `c` has no sign change on [0, 1] to look for, before any Bernstein form: a
/// constant polynomial, or one whose constant term dominates the rest (then c(tau) >=
/// c_0 - sum |c_j| > 0 on all of [0, 1]). Most of the event and crossing functions a
/// subinterval checks are far from zero, and this clears them at the cost of a sum.
fn cleared(c: &[f64]) -> bool {
    let rest: f64 = c[1..].iter().map(|x| x.abs()).sum();
    c.iter().skip(1).all(|&x| x == 0.0) || c[0] > rest
}

/// The factors C(k, i) / C(d, i), i = 0..=k, of row k of the power basis's change to the
/// Bernstein basis of degree d, into `out[..=k]`.
fn ratio_row(d: usize, k: usize, out: &mut [f64]) {
    let mut ck_i = 1.0; // C(k, i)
    let mut cd_i = 1.0; // C(d, i)
    for i in 0..=k {
        if i > 0 {
            ck_i *= (k + 1 - i) as f64 / i as f64;
            cd_i *= (d + 1 - i) as f64 / i as f64;
        }
        out[i] = ck_i / cd_i;
    }
}

/// b_k = sum_i ratio_i c_i, summed in order.
fn bernstein_coefficient(ratios: &[f64], c: &[f64]) -> f64 {
    let mut s = 0.0;
    for (r, ci) in ratios.iter().zip(c) {
        s += r * ci;
    }
    s
}

/// [`first_sign_change`] for many polynomials of one degree: the basis change's factors
/// computed once (by the same operations, so the results are the same to the last bit).
/// The drag's crossing search converts four polynomials per link per subinterval.
#[derive(Clone, Debug)]
pub struct SignChanges {
    degree: usize,
    /// Row k's factors at `ratios[k * (degree + 1)..][..=k]`.
    ratios: alloc::vec::Vec<f64>,
}

impl SignChanges {
    /// For polynomials of degree `degree` (at most 35).
    pub fn new(degree: usize) -> Self {
        let n = degree + 1;
        let mut ratios = alloc::vec![0.0; n * n];
        for k in 0..=degree {
            ratio_row(degree, k, &mut ratios[k * n..(k + 1) * n]);
        }
        Self { degree, ratios }
    }

    /// [`first_sign_change`] of `c`, a polynomial of this degree (another degree is
    /// converted the slow way).
    pub fn first(&self, c: &[f64], from: f64) -> Option<f64> {
        let d = c.len() - 1;
        if d != self.degree {
            return first_sign_change(c, from);
        }
        if cleared(c) {
            return None;
        }
        let n = d + 1;
        let mut b = [0.0; MAX_DEGREE + 1];
        for k in 0..=d {
            b[k] = bernstein_coefficient(&self.ratios[k * n..k * n + k + 1], c);
        }
        search(&b[..=d], 0.0, 1.0, from, c, 0)
    }
}

/// Subdivision search on [lo, hi] with Bernstein coefficients `b`.
fn search(b: &[f64], lo: f64, hi: f64, from: f64, c: &[f64], depth: u32) -> Option<f64> {
    if hi <= from {
        return None;
    }
    let positive = b.iter().all(|&x| x > 0.0);
    let negative = b.iter().all(|&x| x < 0.0);
    if positive || negative {
        return None;
    }
    let start = lo.max(from);
    let (fa, fb) = (horner(c, start), horner(c, hi));
    // One sign change of the control polygon: at most one root on [lo, hi] (the Bernstein
    // form's variation bounds the roots'), and with the ends' signs differing exactly one,
    // so bisection finds it without subdividing further: the same dyadic midpoints the
    // subdivision would halve to, for a fraction of the work.
    let changes = b
        .windows(2)
        .filter(|w| (w[0] < 0.0) != (w[1] < 0.0))
        .count();
    if changes == 1 && fa * fb < 0.0 {
        return Some(bisect(c, start, hi));
    }
    if depth >= 40 || hi - lo < 1e-12 {
        // Resolved: a crossing here if the ends' signs differ.
        if fa * fb < 0.0 || (fb == 0.0 && fa != 0.0) {
            return Some(bisect(c, start, hi));
        }
        // Round-off can hide the polynomial's sign this close to a cluster of roots (it is
        // flat there); the control polygon still changes sign an odd number of times: a
        // crossing, taken at the interval's start (stopping a little early only costs a
        // subinterval, missing it would cost the event).
        return (changes % 2 == 1).then_some(start);
    }
    // De Casteljau at the midpoint.
    let d = b.len() - 1;
    let mut left = [0.0; MAX_DEGREE + 1];
    let mut right = [0.0; MAX_DEGREE + 1];
    let mut work = [0.0; MAX_DEGREE + 1];
    work[..=d].copy_from_slice(b);
    for r in 0..=d {
        left[r] = work[0];
        right[d - r] = work[d - r];
        for i in 0..d - r {
            work[i] = 0.5 * (work[i] + work[i + 1]);
        }
    }
    let mid = 0.5 * (lo + hi);
    search(&left[..=d], lo, mid, from, c, depth + 1)
        .or_else(|| search(&right[..=d], mid, hi, from, c, depth + 1))
}

/// The sign change of `c` between `lo` and `hi` to round-off, by bisection.
fn bisect(c: &[f64], mut lo: f64, mut hi: f64) -> f64 {
    let flo = horner(c, lo);
    // Until the bracket is two adjacent numbers (at most about 1100 halvings from [0, 1]).
    for _ in 0..1100 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let fm = horner(c, mid);
        if (fm > 0.0) == (flo > 0.0) && fm != 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// Largest degree handled: the position polynomials' degree M + 2 for the largest M.
const MAX_DEGREE: usize = 32 + 3;

#[cfg(test)]
mod tests {
    use super::*;

    /// The table of [`SignChanges`] gives [`first_sign_change`]'s answer to the last bit:
    /// 2000 polynomials of degree 9 with roots inside, near and outside [0, 1] (from a
    /// fixed linear congruential sequence), and one of another degree.
    #[test]
    fn sign_changes_table_matches_the_direct_conversion() {
        let table = SignChanges::new(9);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut found = 0;
        for _ in 0..2000 {
            let c: Vec<f64> = (0..10).map(|j| next() / (1 + j) as f64).collect();
            let direct = first_sign_change(&c, 0.0);
            assert_eq!(
                table.first(&c, 0.0).map(f64::to_bits),
                direct.map(f64::to_bits),
                "{c:?}"
            );
            found += usize::from(direct.is_some());
        }
        assert!(found > 100, "too few crossings to compare: {found}");
        let short = [0.5, -1.0, 0.1];
        assert_eq!(table.first(&short, 0.0), first_sign_change(&short, 0.0));
    }

    /// Sign changes: a simple root, a close pair (both inside (0, 1): the first is found
    /// though the ends have the same sign) and a tangency (not reported).
    #[test]
    fn sign_changes_are_isolated() {
        // (tau - 0.3)
        let r = first_sign_change(&[-0.3, 1.0], 0.0).unwrap();
        assert!((r - 0.3).abs() < 1e-12);
        // (tau - 0.5)(tau - 0.5001) = tau^2 - 1.0001 tau + 0.25005
        let r = first_sign_change(&[0.25005, -1.0001, 1.0], 0.0).unwrap();
        assert!((r - 0.5).abs() < 1e-9, "{r}");
        // (tau - 0.5)^2 + 0: tangency
        assert!(first_sign_change(&[0.25, -1.0, 1.0], 0.0).is_none());
        // No root in (0.6, 1] for (tau - 0.3)
        assert!(first_sign_change(&[-0.3, 1.0], 0.6).is_none());
    }

    /// Three roots 1e-4 apart inside the subinterval (an odd number: the ends' signs
    /// differ, but the first crossing is the first root; the cluster is ill-conditioned, its
    /// roots are only defined to about eps^(1/3), so the bound is 1e-5 and never past the
    /// first root by more), and a degree-12 polynomial with twelve roots in (0, 1): the
    /// first is found each time, to 1e-9.
    #[test]
    fn the_first_of_many_crossings_is_found() {
        // Coefficients of prod (tau - r_i), ascending.
        let from_roots = |roots: &[f64]| {
            let mut c = vec![1.0];
            for &r in roots {
                let mut next = vec![0.0; c.len() + 1];
                for (i, &ci) in c.iter().enumerate() {
                    next[i + 1] += ci;
                    next[i] -= r * ci;
                }
                c = next;
            }
            c
        };
        let c = from_roots(&[0.4, 0.4001, 0.4002]);
        let r = first_sign_change(&c, 0.0).unwrap();
        assert!((r - 0.4).abs() < 1e-5, "{r}");
        let roots: Vec<f64> = (0..12).map(|i| 0.05 + 0.075 * i as f64).collect();
        let c = from_roots(&roots);
        let r = first_sign_change(&c, 0.0).unwrap();
        assert!((r - 0.05).abs() < 1e-9, "{r}");
        let r = first_sign_change(&c, 0.06).unwrap();
        assert!((r - 0.125).abs() < 1e-9, "{r}");
    }
}
