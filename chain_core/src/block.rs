//! Block elimination along the chain for the per-subinterval system.
//!
//! The four equations of link k (35a-35c, 37) involve only the unknowns of its two nodes,
//! so the matrix is a staircase of blocks: link k's rows touch node k's and node k+1's
//! columns. Elimination sweeps the chain from node 1 to node N+1. At node k the rows at
//! hand are the rows carried over from the previous node (which involve node k's unknowns
//! only) and link k's four rows (node k and node k+1). Node k's unknowns are eliminated
//! from them with partial pivoting by rows inside this set of at most 6 rows; the rows
//! not used as pivots involve node k+1's unknowns only and are carried to the next node.
//! Node 1 has 2 unknowns (H_1, V_1), interior nodes 4 (H_k, V_k, X_k, Y_k) and node N+1 2,
//! so 2 rows are always carried and each step works on a dense block of at most 6 x 8:
//! the work is O(N) per factorisation and per solve, and no block outside the staircase
//! is ever touched. Pivoting is needed: some diagonal entries are structurally zero.
//! Marching the force recursion (35a, 35b) from one end instead would be a shooting method
//! that amplifies round-off exponentially with N (docs/physics.md); this sweep eliminates
//! with pivots chosen for size, as banded LU does.
//!
//! Written by hand because no linear-algebra crate has a block-staircase (or banded) LU
//! that is also usable in `no_std` kernels, and the generated kernels of `chain_codegen`
//! repeat exactly these operations in this order, so generic and generated results agree
//! to the last bit. Nothing is allocated after [`BlockLu::new`].

use alloc::vec;
use alloc::vec::Vec;

/// Rows of the largest block: 2 carried rows and a link's 4 rows.
pub const MAX_ROWS: usize = 6;
/// Columns of the largest block: an interior node's 4 unknowns and the next node's 4.
pub const MAX_COLS: usize = 8;

/// Unknowns of node k (zero-based) in a chain of N links: 2 at the ends, 4 inside.
#[inline]
pub fn node_width(k: usize, links: usize) -> usize {
    if k == 0 || k == links { 2 } else { 4 }
}

/// The elimination at one node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Rows of the block: carried rows first, then the link's rows.
    pub rows: usize,
    /// Unknowns of this node (pivot columns).
    pub width: usize,
    /// Unknowns of the next node (coupling columns), 0 at the last node.
    pub next: usize,
    /// The block. After factorisation: rows 0..width hold U (columns 0..width) and the
    /// coupling to the next node (columns width..width+next); rows width..rows, columns
    /// width..width+next, the rows carried to the next node; eliminated entries are zero.
    pub a: [[f64; MAX_COLS]; MAX_ROWS],
    /// Multipliers: `l[r][c]` eliminated column c from row r (kept apart from `a` so that
    /// a pivot exchange can swap whole rows of `a`: their eliminated columns are zero).
    pub l: [[f64; 4]; MAX_ROWS],
    /// Row exchanged with row c at pivot column c.
    pub pivot: [usize; MAX_ROWS],
    /// Reciprocals of U's diagonal.
    pub inv: [f64; MAX_ROWS],
}

impl Step {
    const EMPTY: Step = Step {
        rows: 0,
        width: 0,
        next: 0,
        a: [[0.0; MAX_COLS]; MAX_ROWS],
        l: [[0.0; 4]; MAX_ROWS],
        pivot: [0; MAX_ROWS],
        inv: [0.0; MAX_ROWS],
    };
}

/// A pivot was zero (or not finite): the system is singular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Singular {
    /// Zero-based node at which elimination failed.
    pub node: usize,
}

/// Partial-pivoting elimination of the first `width` columns of one step's block.
/// Exposed so the generated kernels and this generic path share one definition of the
/// arithmetic (they call it with the same arguments in the same order).
#[inline]
pub fn eliminate(step: &mut Step, node: usize) -> Result<(), Singular> {
    let cols = step.width + step.next;
    for c in 0..step.width {
        let mut p = c;
        let mut best = step.a[c][c].abs();
        for r in c + 1..step.rows {
            let v = step.a[r][c].abs();
            if v > best {
                best = v;
                p = r;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return Err(Singular { node });
        }
        step.pivot[c] = p;
        if p != c {
            // Whole rows: their columns before c are already zero. The multipliers of
            // earlier columns (in `l`) stay with the rows they were computed for, as the
            // sequential forward pass expects.
            step.a.swap(p, c);
        }
        let inv = 1.0 / step.a[c][c];
        step.inv[c] = inv;
        for r in c + 1..step.rows {
            let l = step.a[r][c] * inv;
            step.l[r][c] = l;
            step.a[r][c] = 0.0;
            if l != 0.0 {
                for j in c + 1..cols {
                    step.a[r][j] -= l * step.a[c][j];
                }
            }
        }
    }
    Ok(())
}

/// Copies the rows left over by `prev` (in the next node's columns) into the first rows of
/// `step`; their coupling columns are zero (carried rows involve this node only).
#[inline]
pub fn carry(prev: &Step, step: &mut Step) {
    let c = prev.rows - prev.width;
    for i in 0..c {
        step.a[i] = [0.0; MAX_COLS];
        for j in 0..prev.next {
            step.a[i][j] = prev.a[prev.width + i][prev.width + j];
        }
    }
}

/// Forward substitution through one step: `b` holds the carried right sides followed by
/// the link's; on return `b[..width]` are the pivot rows' and `b[width..rows]` the carried.
#[inline]
pub fn forward(step: &Step, b: &mut [f64; MAX_ROWS]) {
    for c in 0..step.width {
        let p = step.pivot[c];
        if p != c {
            b.swap(p, c);
        }
        let bc = b[c];
        for r in c + 1..step.rows {
            b[r] -= step.l[r][c] * bc;
        }
    }
}

/// Back substitution through one step: node unknowns `x` from the pivot rows' right sides
/// `y` and the next node's unknowns `after`.
///
/// The order of the operations shortens the chain of dependent ones, which bounds the
/// solve's speed: the coupling to the next node is subtracted first, for every row at
/// once (the rows are independent there); then the triangular part, each row subtracting
/// its known unknowns from the last computed down, so that the one just computed, x[c+1],
/// enters last.
#[inline]
pub fn backward(step: &Step, y: &[f64], after: &[f64], x: &mut [f64]) {
    let mut partial = [0.0; 4];
    for c in 0..step.width {
        let mut s = y[c];
        for j in 0..step.next {
            s -= step.a[c][step.width + j] * after[j];
        }
        partial[c] = s;
    }
    for c in (0..step.width).rev() {
        let mut s = partial[c];
        for j in (c + 1..step.width).rev() {
            s -= step.a[c][j] * x[j];
        }
        x[c] = s * step.inv[c];
    }
}

/// The factorised system of one subinterval: one [`Step`] per node.
#[derive(Clone, Debug)]
pub struct BlockLu {
    links: usize,
    steps: Vec<Step>,
    /// Pivot rows' right sides, 4 per node.
    y: Vec<[f64; 4]>,
}

impl BlockLu {
    /// Storage for a chain of `links` links.
    pub fn new(links: usize) -> Self {
        let mut steps = vec![Step::EMPTY; links + 1];
        for (k, s) in steps.iter_mut().enumerate() {
            s.width = node_width(k, links);
            s.next = if k < links {
                node_width(k + 1, links)
            } else {
                0
            };
            s.rows = if k == 0 {
                4
            } else if k < links {
                6
            } else {
                2
            };
        }
        Self {
            links,
            steps,
            y: vec![[0.0; 4]; links + 1],
        }
    }

    /// Number of links.
    pub fn links(&self) -> usize {
        self.links
    }

    /// Sets link `l`'s four rows (columns: node l's unknowns, then node l+1's), before
    /// [`BlockLu::factor`].
    pub fn set_link(&mut self, l: usize, rows: &[[f64; MAX_COLS]; 4]) {
        let carried = if l == 0 { 0 } else { 2 };
        // Element copies: `copy_from_slice` with a run-time offset becomes a `memcpy` call,
        // measurable at this size (here and in `solve`).
        let a = &mut self.steps[l].a;
        for (i, row) in rows.iter().enumerate() {
            a[carried + i] = *row;
        }
    }

    /// Eliminates node by node. Link rows must have been filled for every link.
    pub fn factor(&mut self) -> Result<(), Singular> {
        for k in 0..=self.links {
            if k > 0 {
                let (before, after) = self.steps.split_at_mut(k);
                carry(&before[k - 1], &mut after[0]);
            }
            eliminate(&mut self.steps[k], k)?;
        }
        Ok(())
    }

    /// Solves with the right sides `rhs` (4 per link, link-major, in the rows' order) and
    /// writes node k's unknowns to `x[k]` (2 or 4 of them).
    // Element loops, not `copy_from_slice`: run-time lengths make that a `memcpy` call.
    #[allow(clippy::manual_memcpy)]
    pub fn solve(&mut self, rhs: &[f64], x: &mut [[f64; 4]]) {
        let n = self.links;
        let mut b = [0.0; MAX_ROWS];
        let mut carried = [0.0; 2];
        for k in 0..=n {
            let step = &self.steps[k];
            let c = step.rows - if k < n { 4 } else { 0 };
            for i in 0..c {
                b[i] = carried[i];
            }
            if k < n {
                for i in 0..4 {
                    b[c + i] = rhs[4 * k + i];
                }
            }
            forward(step, &mut b);
            for i in 0..step.width {
                self.y[k][i] = b[i];
            }
            for i in 0..step.rows - step.width {
                carried[i] = b[step.width + i];
            }
        }
        let mut after = [0.0; 4];
        for k in (0..=n).rev() {
            let step = &self.steps[k];
            let mut xk = [0.0; 4];
            backward(step, &self.y[k], &after[..step.next], &mut xk);
            x[k] = xk;
            after = xk;
        }
    }

    /// Largest pivot magnitude over the smallest, from the last factorisation: a cheap
    /// indicator of how close the system came to singular (not a condition number). From
    /// the pivots' reciprocals, which the factorisation keeps: max |1/p| / min |1/p|.
    pub fn pivot_ratio(&self) -> f64 {
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for s in &self.steps {
            for c in 0..s.width {
                let r = s.inv[c].abs();
                lo = lo.min(r);
                hi = hi.max(r);
            }
        }
        hi / lo
    }
}
