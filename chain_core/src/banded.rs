//! Banded LU factorisation with partial pivoting, for the per-subinterval system.
//!
//! The matrix of one subinterval (Eqs. 35a-35c and 37, scaled as described in
//! [`crate::kernel`]) couples only the unknowns of the two nodes of each link, so in a
//! node-by-node ordering it is banded with a few sub- and super-diagonals. Some diagonal
//! entries are structurally zero, so the factorisation pivots by rows within the band,
//! the scheme of LAPACK's `dgbtf2`: the upper factor grows to `kl + ku` super-diagonals.
//!
//! Written by hand because nalgebra and the other pure-Rust linear-algebra crates have no
//! banded LU, LAPACK bindings need a system library, and the same routine has to be
//! unrolled later into `no_std` kernels. Work and storage are O(n kl (kl + ku)); nothing is
//! allocated after [`BandLu::new`].

/// A square band matrix and, after [`BandLu::factor`], its LU factors.
#[derive(Clone, Debug)]
pub struct BandLu {
    n: usize,
    kl: usize,
    ku: usize,
    /// Row-wise band storage: entry (i, j) lives at `i * width + (j + kl - i)`,
    /// for `i - kl <= j <= i + ku + kl`.
    ab: Vec<f64>,
    width: usize,
    pivots: Vec<usize>,
    /// Reciprocals of U's diagonal, so back-substitution multiplies instead of dividing.
    inv_diag: Vec<f64>,
    factored: bool,
}

/// The factorisation met a pivot that is zero (or not finite): the matrix is singular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Singular {
    /// Zero-based index of the elimination step that failed.
    pub step: usize,
}

impl BandLu {
    /// An `n x n` zero matrix with `kl` sub-diagonals and `ku` super-diagonals.
    pub fn new(n: usize, kl: usize, ku: usize) -> Self {
        let width = 2 * kl + ku + 1;
        Self {
            n,
            kl,
            ku,
            ab: vec![0.0; n * width],
            width,
            pivots: vec![0; n],
            inv_diag: vec![0.0; n],
            factored: false,
        }
    }

    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Sets every entry to zero (before assembling a new matrix).
    pub fn clear(&mut self) {
        self.ab.fill(0.0);
        self.factored = false;
    }

    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(j + self.kl >= i && j <= i + self.ku + self.kl && i < self.n && j < self.n);
        i * self.width + (j + self.kl - i)
    }

    /// Sets entry (i, j), which must lie inside the band (`i - kl <= j <= i + ku`).
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, value: f64) {
        debug_assert!(j <= i + self.ku, "entry ({i}, {j}) outside the band");
        let k = self.idx(i, j);
        self.ab[k] = value;
    }

    /// Entry (i, j) of the matrix before factorisation.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if j + self.kl < i || j > i + self.ku + self.kl {
            return 0.0;
        }
        self.ab[self.idx(i, j)]
    }

    /// In-place LU with row pivoting inside the band (LAPACK `dgbtf2` scheme).
    pub fn factor(&mut self) -> Result<(), Singular> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        for i in 0..n {
            let last_row = (i + kl).min(n - 1);
            // Pivot: the largest magnitude in column i among rows i..=i+kl.
            let mut p = i;
            let mut best = self.ab[self.idx(i, i)].abs();
            for r in i + 1..=last_row {
                let v = self.ab[self.idx(r, i)].abs();
                if v > best {
                    best = v;
                    p = r;
                }
            }
            if best == 0.0 || !best.is_finite() {
                self.factored = false;
                return Err(Singular { step: i });
            }
            self.pivots[i] = p;
            let last_col = (i + kl + ku).min(n - 1);
            if p != i {
                for j in i..=last_col {
                    let a = self.idx(i, j);
                    let b = self.idx(p, j);
                    self.ab.swap(a, b);
                }
            }
            let inv = 1.0 / self.ab[self.idx(i, i)];
            self.inv_diag[i] = inv;
            let w = self.width;
            // Row i's entries right of the diagonal, columns i+1..=last_col.
            let count = last_col - i;
            for r in i + 1..=last_row {
                let ri = self.idx(r, i);
                let l = self.ab[ri] * inv;
                self.ab[ri] = l;
                if l != 0.0 {
                    // Row r's column i+1 sits at offset (i + 1 + kl - r) in its row.
                    let (upper, lower) = self.ab.split_at_mut(r * w);
                    let pivot_row = &upper[i * w + kl + 1..i * w + kl + 1 + count];
                    let start = i + 1 + kl - r;
                    for (dst, &src) in lower[start..start + count].iter_mut().zip(pivot_row) {
                        *dst -= l * src;
                    }
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves `A x = b` in place with the factors of [`BandLu::factor`].
    pub fn solve(&self, b: &mut [f64]) {
        assert!(self.factored, "BandLu::solve before a successful factor");
        assert_eq!(b.len(), self.n);
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        // Forward: apply each step's interchange, then its multipliers.
        for i in 0..n {
            let p = self.pivots[i];
            if p != i {
                b.swap(i, p);
            }
            let bi = b[i];
            if bi != 0.0 {
                for r in i + 1..=(i + kl).min(n - 1) {
                    b[r] -= self.ab[self.idx(r, i)] * bi;
                }
            }
        }
        // Backward with U (kl + ku super-diagonals), row by row.
        let w = self.width;
        for i in (0..n).rev() {
            let count = (kl + ku).min(n - 1 - i);
            let row = &self.ab[i * w + kl + 1..i * w + kl + 1 + count];
            let mut s = b[i];
            for (&u, &x) in row.iter().zip(&b[i + 1..i + 1 + count]) {
                s -= u * x;
            }
            b[i] = s * self.inv_diag[i];
        }
    }

    /// Largest magnitude among the pivots divided by the smallest: a cheap indicator of
    /// how close the last factorisation came to singular (not a condition number).
    pub fn pivot_ratio(&self) -> f64 {
        let mut lo = f64::INFINITY;
        let mut hi: f64 = 0.0;
        for i in 0..self.n {
            let d = self.ab[self.idx(i, i)].abs();
            lo = lo.min(d);
            hi = hi.max(d);
        }
        hi / lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [-1, 1) (a linear congruential generator),
    /// so the test needs no extra crate.
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Random band matrices with zero diagonals (pivoting needed): the residual of the
    /// solution, computed with the original dense matrix, is at round-off (1e-12 n times the
    /// right side); partial pivoting is backward stable, so a larger residual is a bug.
    #[test]
    fn residual_at_round_off() {
        let mut seed = 7u64;
        for &(n, kl, ku) in &[(1, 0, 0), (5, 1, 1), (12, 3, 4), (40, 3, 4), (17, 5, 2)] {
            let mut band = BandLu::new(n, kl, ku);
            let mut dense = vec![vec![0.0; n]; n];
            for i in 0..n {
                for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                    let v = if i == j && i % 3 == 1 {
                        0.0
                    } else {
                        lcg(&mut seed)
                    };
                    band.set(i, j, v);
                    dense[i][j] = v;
                }
            }
            let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
            let mut x = b.clone();
            band.factor().unwrap();
            band.solve(&mut x);
            // Residual check against the original dense matrix.
            let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                let r: f64 = (0..n).map(|j| dense[i][j] * x[j]).sum::<f64>() - b[i];
                assert!(r.abs() < 1e-12 * scale * n as f64, "n={n} residual {r}");
            }
        }
    }

    #[test]
    fn singular_is_reported() {
        let mut band = BandLu::new(3, 1, 1);
        band.set(0, 0, 1.0);
        band.set(0, 1, 2.0);
        band.set(1, 0, 2.0);
        band.set(1, 1, 4.0);
        band.set(2, 2, 1.0);
        assert_eq!(band.factor(), Err(Singular { step: 1 }));
    }
}
