//! Block elimination along the chain for the per-subinterval system, for D coordinates
//! per node (the plane is D = 2, the types' default; D = 3 is a chain in space).
//!
//! Link k's 2D rows involve only the unknowns of its two nodes, so the matrix is a
//! staircase of blocks: link k's rows touch node k's and node k+1's columns. In the plane
//! they are the four equations (35a-35c, 37): the force recursion (35a, 35b), the moment
//! equation (35c) and the length constraint (37); in space, the vector force rows (35a,
//! 35b), the moment crossed with the link's direction (35c, three rows of rank two) and
//! (37) (docs/architecture.md, "Adding a dimension"). Elimination sweeps the chain from
//! node 1 to node N+1. At node k the rows at hand are the rows carried over from the
//! previous node (which involve node k's unknowns only) and link k's 2D rows (node k and
//! node k+1). Node k's unknowns are eliminated from them with partial pivoting by rows
//! inside this set of at most 3D rows; the rows not used as pivots involve node k+1's
//! unknowns only and are carried to the next node. Node 1 has D unknowns (its pin force:
//! H_1, V_1 in the plane), interior nodes 2D (the pin force, then the acceleration: H_k,
//! V_k, X_k, Y_k) and node N+1 D, so D rows are always carried and each step works on a
//! dense block of at most 3D x 4D (6 x 8 in the plane): the work is O(N) per
//! factorisation and per solve, and no block outside the staircase is ever touched.
//! Pivoting is needed: some diagonal entries are structurally zero (in the plane and,
//! more of them, in space). Marching the force recursion (35a, 35b) from one end instead
//! would be a shooting method that amplifies round-off exponentially with N
//! (docs/physics.md); this sweep eliminates with pivots chosen for size, as banded LU
//! does.
//!
//! The sizes come from the type [`Dim<D>`] through the trait [`BlockSizes`], as
//! nalgebra's dimension types carry theirs: stable Rust cannot write `[f64; 4 * D]` for a
//! const parameter D (arithmetic on const parameters in types is unstable), so each D has
//! its arrays (a block row `[f64; 4D]`, the block `[[f64; 4D]; 3D]`, a node's unknowns
//! `[f64; 2D]`, ...) named once, with literal lengths, in an implementation of the trait
//! (for D = 2 and D = 3, by one macro that writes each length from D). The code is
//! written once over those types, and each D compiles to fixed-size loops as if written
//! for it alone.
//!
//! Written by hand because no linear-algebra crate has a block-staircase (or banded) LU
//! that is also usable in `no_std` kernels, and the generated kernels of `chain_codegen`
//! repeat exactly these operations in this order (at D = 2), so generic and generated
//! results agree to the last bit. Nothing is allocated after [`BlockLu::new`].

use alloc::vec;
use alloc::vec::Vec;
use core::fmt::Debug;
use core::ops::{Index, IndexMut};

/// Rows of the plane's largest block (D = 2): 2 carried rows and a link's 4 rows
/// (`<Dim<2> as BlockSizes>::ROWS`).
pub const MAX_ROWS: usize = <Dim<2> as BlockSizes>::ROWS;
/// Columns of the plane's largest block (D = 2): an interior node's 4 unknowns and the next
/// node's 4 (`<Dim<2> as BlockSizes>::COLS`: the width of the link rows
/// `[[f64; MAX_COLS]; 4]` that the plane's kernels, the generated ones too, build).
pub const MAX_COLS: usize = <Dim<2> as BlockSizes>::COLS;

/// Unknowns of node k (zero-based) in a plane chain of N links: 2 at the ends, 4 inside
/// ([`Dim::node_width`] at D = 2).
#[inline]
pub fn node_width(k: usize, links: usize) -> usize {
    Dim::<2>::node_width(k, links)
}

/// The number of coordinates per node, D, as a type: its [`BlockSizes`] give the sizes of
/// the blocks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Dim<const D: usize>;

impl<const D: usize> Dim<D> {
    /// Unknowns of node k (zero-based) in a chain of N links: D at the ends (the pin
    /// force), 2D inside (the pin force, then the acceleration).
    #[inline]
    pub const fn node_width(k: usize, links: usize) -> usize {
        if k == 0 || k == links { D } else { 2 * D }
    }
}

/// A value with all entries zero, for filling the block arrays in constants.
pub trait Zero: Copy {
    /// All entries zero.
    const ZERO: Self;
}

impl Zero for f64 {
    const ZERO: Self = 0.0;
}

impl Zero for usize {
    const ZERO: Self = 0;
}

impl<T: Zero, const N: usize> Zero for [T; N] {
    const ZERO: Self = [T::ZERO; N];
}

/// What the elimination needs of one of its fixed-size arrays (`[T; N]` for the N that
/// [`BlockSizes`] names): copies, zeros, indexing and the slice (for whole-row exchanges).
pub trait Array<T>:
    Zero + Debug + PartialEq + Index<usize, Output = T> + IndexMut<usize> + AsRef<[T]> + AsMut<[T]>
{
}

impl<T: Zero + Debug + PartialEq, const N: usize> Array<T> for [T; N] {}

mod sealed {
    /// Only this module implements [`super::BlockSizes`]: the lengths must be those of D.
    pub trait Sealed {}
}

/// The sizes of the elimination for D coordinates per node, implemented by [`Dim<D>`] for
/// D = 2 (the plane) and D = 3 (space). Each array type is `[f64; n]` (or an array of
/// them) with n the literal value of the expression in D that its comment gives.
pub trait BlockSizes: sealed::Sealed {
    /// Rows of the largest block, 3D: D carried rows and a link's 2D rows.
    const ROWS: usize;
    /// Columns of the largest block, 4D: an interior node's 2D unknowns and the next
    /// node's 2D.
    const COLS: usize;
    /// Unknowns of an interior node and rows of a link, 2D.
    const NODE: usize;
    /// One row of a block, `[f64; 4D]`.
    type Row: Array<f64>;
    /// A node's block, `[[f64; 4D]; 3D]`.
    type Block: Array<Self::Row>;
    /// A link's rows, `[[f64; 4D]; 2D]` (what [`BlockLu::set_link`] reads).
    type LinkRows: Array<Self::Row>;
    /// A node's unknowns (and one row of multipliers), `[f64; 2D]`.
    type Node: Array<f64>;
    /// The multipliers of a node's elimination, `[[f64; 2D]; 3D]`.
    type Multipliers: Array<Self::Node>;
    /// One entry per row of a block, `[f64; 3D]`: U's reciprocal diagonal, right sides.
    type Column: Array<f64>;
    /// The pivot rows of a node's elimination, `[usize; 3D]`.
    type Pivots: Array<usize>;
}

/// Implements [`BlockSizes`] for each listed D with the lengths written out from D.
macro_rules! block_sizes {
    ($($d:literal),*) => {$(
        impl sealed::Sealed for Dim<$d> {}

        impl BlockSizes for Dim<$d> {
            const ROWS: usize = 3 * $d;
            const COLS: usize = 4 * $d;
            const NODE: usize = 2 * $d;
            type Row = [f64; 4 * $d];
            type Block = [[f64; 4 * $d]; 3 * $d];
            type LinkRows = [[f64; 4 * $d]; 2 * $d];
            type Node = [f64; 2 * $d];
            type Multipliers = [[f64; 2 * $d]; 3 * $d];
            type Column = [f64; 3 * $d];
            type Pivots = [usize; 3 * $d];
        }
    )*};
}

block_sizes!(2, 3);

/// One row of a block for D coordinates per node, `[f64; 4D]`.
pub type Row<const D: usize = 2> = <Dim<D> as BlockSizes>::Row;
/// A link's 2D rows for D coordinates per node, `[[f64; 4D]; 2D]`.
pub type LinkRows<const D: usize = 2> = <Dim<D> as BlockSizes>::LinkRows;
/// A node's unknowns for D coordinates per node, `[f64; 2D]` (the ends use the first D).
pub type Node<const D: usize = 2> = <Dim<D> as BlockSizes>::Node;
/// A node's block for D coordinates per node, `[[f64; 4D]; 3D]`.
pub type Block<const D: usize = 2> = <Dim<D> as BlockSizes>::Block;
/// A node's multipliers for D coordinates per node, `[[f64; 2D]; 3D]`.
pub type Multipliers<const D: usize = 2> = <Dim<D> as BlockSizes>::Multipliers;
/// One entry per row of a block for D coordinates per node, `[f64; 3D]`.
pub type Column<const D: usize = 2> = <Dim<D> as BlockSizes>::Column;
/// A node's pivot rows for D coordinates per node, `[usize; 3D]`.
pub type Pivots<const D: usize = 2> = <Dim<D> as BlockSizes>::Pivots;

/// The elimination at one node, for D coordinates per node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step<const D: usize = 2>
where
    Dim<D>: BlockSizes,
{
    /// Rows of the block: carried rows first, then the link's rows.
    pub rows: usize,
    /// Unknowns of this node (pivot columns).
    pub width: usize,
    /// Unknowns of the next node (coupling columns), 0 at the last node.
    pub next: usize,
    /// The block, at most 3D x 4D. After factorisation: rows 0..width hold U (columns
    /// 0..width) and the coupling to the next node (columns width..width+next); rows
    /// width..rows, columns width..width+next, the rows carried to the next node;
    /// eliminated entries are zero.
    pub a: Block<D>,
    /// Multipliers: `l[r][c]` eliminated column c from row r (kept apart from `a` so that
    /// a pivot exchange can swap whole rows of `a`: their eliminated columns are zero).
    pub l: Multipliers<D>,
    /// Row exchanged with row c at pivot column c.
    pub pivot: Pivots<D>,
    /// Reciprocals of U's diagonal.
    pub inv: Column<D>,
}

impl<const D: usize> Step<D>
where
    Dim<D>: BlockSizes,
{
    const EMPTY: Self = Step {
        rows: 0,
        width: 0,
        next: 0,
        a: Zero::ZERO,
        l: Zero::ZERO,
        pivot: Zero::ZERO,
        inv: Zero::ZERO,
    };
}

/// A pivot was zero (or not finite): the system is singular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Singular {
    /// Zero-based node at which elimination failed.
    pub node: usize,
}

/// Partial-pivoting elimination of the first `width` columns of one step's block (node
/// k's unknowns from its carried rows and link k's rows: 35a-35c, 37 in the plane).
/// Exposed so the generated kernels and this generic path share one definition of the
/// arithmetic (they call it with the same arguments in the same order).
#[inline]
pub fn eliminate<const D: usize>(step: &mut Step<D>, node: usize) -> Result<(), Singular>
where
    Dim<D>: BlockSizes,
{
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
            step.a.as_mut().swap(p, c);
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
pub fn carry<const D: usize>(prev: &Step<D>, step: &mut Step<D>)
where
    Dim<D>: BlockSizes,
{
    let c = prev.rows - prev.width;
    for i in 0..c {
        step.a[i] = Zero::ZERO;
        for j in 0..prev.next {
            step.a[i][j] = prev.a[prev.width + i][prev.width + j];
        }
    }
}

/// Forward substitution through one step: `b` holds the carried right sides followed by
/// the link's; on return `b[..width]` are the pivot rows' and `b[width..rows]` the carried.
#[inline]
pub fn forward<const D: usize>(step: &Step<D>, b: &mut Column<D>)
where
    Dim<D>: BlockSizes,
{
    for c in 0..step.width {
        let p = step.pivot[c];
        if p != c {
            b.as_mut().swap(p, c);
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
pub fn backward<const D: usize>(step: &Step<D>, y: &[f64], after: &[f64], x: &mut [f64])
where
    Dim<D>: BlockSizes,
{
    let mut partial: Node<D> = Zero::ZERO;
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

/// The factorised system of one subinterval: one [`Step`] per node, for D coordinates per
/// node.
#[derive(Clone, Debug)]
pub struct BlockLu<const D: usize = 2>
where
    Dim<D>: BlockSizes,
{
    links: usize,
    steps: Vec<Step<D>>,
    /// Pivot rows' right sides, 2D per node.
    y: Vec<Node<D>>,
}

impl<const D: usize> BlockLu<D>
where
    Dim<D>: BlockSizes,
{
    /// Storage for a chain of `links` links.
    pub fn new(links: usize) -> Self {
        let mut steps = vec![Step::EMPTY; links + 1];
        for (k, s) in steps.iter_mut().enumerate() {
            s.width = Dim::<D>::node_width(k, links);
            s.next = if k < links {
                Dim::<D>::node_width(k + 1, links)
            } else {
                0
            };
            // Node 1: link 1's 2D rows; inside: D carried rows and 2D link rows; node
            // N+1: D carried rows.
            s.rows = if k == 0 {
                <Dim<D> as BlockSizes>::NODE
            } else if k < links {
                <Dim<D> as BlockSizes>::ROWS
            } else {
                D
            };
        }
        Self {
            links,
            steps,
            y: vec![Zero::ZERO; links + 1],
        }
    }

    /// Number of links.
    pub fn links(&self) -> usize {
        self.links
    }

    /// Sets link `l`'s 2D rows (35a-35c, 37 in the plane; columns: node l's unknowns, then
    /// node l+1's), before [`BlockLu::factor`].
    pub fn set_link(&mut self, l: usize, rows: &LinkRows<D>) {
        let carried = if l == 0 { 0 } else { D };
        // Element copies: `copy_from_slice` with a run-time offset becomes a `memcpy` call,
        // measurable at this size (here and in `solve`).
        let a = &mut self.steps[l].a;
        for (i, row) in rows.as_ref().iter().enumerate() {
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

    /// Solves with the right sides `rhs` (2D per link, link-major, in the rows' order) and
    /// writes node k's unknowns to `x[k]` (D or 2D of them).
    // Element loops, not `copy_from_slice`: run-time lengths make that a `memcpy` call.
    #[allow(clippy::manual_memcpy)]
    pub fn solve(&mut self, rhs: &[f64], x: &mut [Node<D>]) {
        let n = self.links;
        let link = <Dim<D> as BlockSizes>::NODE;
        let mut b: Column<D> = Zero::ZERO;
        let mut carried = [0.0; D];
        for k in 0..=n {
            let step = &self.steps[k];
            let (rows, width) = (step.rows, step.width);
            let c = rows - if k < n { link } else { 0 };
            for i in 0..c {
                b[i] = carried[i];
            }
            if k < n {
                for i in 0..link {
                    b[c + i] = rhs[link * k + i];
                }
            }
            forward(step, &mut b);
            for i in 0..width {
                self.y[k][i] = b[i];
            }
            for i in 0..rows - width {
                carried[i] = b[width + i];
            }
        }
        let mut after: Node<D> = Zero::ZERO;
        for k in (0..=n).rev() {
            let step = &self.steps[k];
            let mut xk: Node<D> = Zero::ZERO;
            backward(
                step,
                self.y[k].as_ref(),
                &after.as_ref()[..step.next],
                xk.as_mut(),
            );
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [-1, 1) (also the kernel's tests').
    pub(crate) fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Column of node k's first unknown in the node-by-node ordering.
    pub(crate) fn offset<const D: usize>(k: usize, n: usize) -> usize {
        (0..k).map(|i| Dim::<D>::node_width(i, n)).sum()
    }

    /// Link rows with the staircase's structure: entries in [-1, 1) in node l's and node
    /// l+1's columns (a quarter of them zero, so that natural pivots are often zero) and
    /// zero past them.
    fn random_links<const D: usize>(n: usize, seed: &mut u64) -> Vec<LinkRows<D>>
    where
        Dim<D>: BlockSizes,
    {
        (0..n)
            .map(|l| {
                let w = Dim::<D>::node_width(l, n) + Dim::<D>::node_width(l + 1, n);
                let mut rows: LinkRows<D> = Zero::ZERO;
                for r in 0..2 * D {
                    for c in 0..w {
                        let v = lcg(seed);
                        rows[r][c] = if lcg(seed) < -0.5 { 0.0 } else { v };
                    }
                }
                rows
            })
            .collect()
    }

    /// The dense 2DN x 2DN matrix of the link rows, link l's rows at 2D l.
    fn dense<const D: usize>(links: &[LinkRows<D>]) -> Vec<Vec<f64>>
    where
        Dim<D>: BlockSizes,
    {
        let n = links.len();
        let size = 2 * D * n;
        let mut m = vec![vec![0.0; size]; size];
        for (l, rows) in links.iter().enumerate() {
            let w0 = Dim::<D>::node_width(l, n);
            let w1 = Dim::<D>::node_width(l + 1, n);
            for r in 0..2 * D {
                for c in 0..w0 + w1 {
                    let col = if c < w0 {
                        offset::<D>(l, n) + c
                    } else {
                        offset::<D>(l + 1, n) + c - w0
                    };
                    m[2 * D * l + r][col] = rows[r][c];
                }
            }
        }
        m
    }

    fn factored<const D: usize>(links: &[LinkRows<D>]) -> Result<BlockLu<D>, Singular>
    where
        Dim<D>: BlockSizes,
    {
        let mut lu = BlockLu::<D>::new(links.len());
        for (l, rows) in links.iter().enumerate() {
            lu.set_link(l, rows);
        }
        lu.factor().map(|()| lu)
    }

    /// Factors and solves random staircase systems of D coordinates per node for N = 2, 3,
    /// 5, 17, 60 and checks each one's normwise backward error ||b - A x|| / (||A|| ||x|| +
    /// ||b||) (infinity norms; A the dense matrix of the same link rows, b - A x its dense
    /// product) against 4D epsilon, and that partial pivoting exchanged rows somewhere.
    fn check_round_off<const D: usize>(seed: &mut u64)
    where
        Dim<D>: BlockSizes,
    {
        for &n in &[2usize, 3, 5, 17, 60] {
            let links = random_links::<D>(n, seed);
            let mut lu = factored::<D>(&links).unwrap();
            let exchanged = lu
                .steps
                .iter()
                .any(|s| (0..s.width).any(|c| s.pivot[c] != c));
            assert!(exchanged, "D = {D}, N = {n}: no row exchange");
            let m = dense::<D>(&links);
            let size = 2 * D * n;
            let rhs: Vec<f64> = (0..size).map(|_| lcg(seed)).collect();
            let mut x: Vec<Node<D>> = vec![Zero::ZERO; n + 1];
            lu.solve(&rhs, &mut x);
            let flat: Vec<f64> = (0..=n)
                .flat_map(|k| x[k].as_ref()[..Dim::<D>::node_width(k, n)].to_vec())
                .collect();
            let norm = |v: &[f64]| v.iter().fold(0.0f64, |a, e| a.max(e.abs()));
            let row_sum = |row: &Vec<f64>| row.iter().map(|e| e.abs()).sum::<f64>();
            let norm_a = m.iter().map(row_sum).fold(0.0, f64::max);
            let r: Vec<f64> = (0..size)
                .map(|i| (0..size).map(|j| m[i][j] * flat[j]).sum::<f64>() - rhs[i])
                .collect();
            let eta = norm(&r) / (norm_a * norm(&flat) + norm(&rhs));
            let bound = 4.0 * D as f64 * f64::EPSILON;
            assert!(eta < bound, "D = {D}, N = {n}: backward error {eta:e}");
        }
    }

    /// The block elimination solves random staircase systems to round-off, in the plane
    /// and in space: the normwise backward error is below 4D epsilon (about epsilon / 3
    /// here). Partial pivoting is backward stable, with a bound of a small multiple of
    /// epsilon times the growth of the entries and the length of the inner products; here
    /// an entry is updated at most 2D times at a node, a residual's row has at most 4D
    /// terms and the growth is small for these blocks, so more would be a bug.
    #[test]
    fn staircase_solve_has_round_off_backward_error() {
        let mut seed = 7u64;
        check_round_off::<2>(&mut seed);
        check_round_off::<3>(&mut seed);
    }

    /// A column of node k's unknowns that no row involves makes the system singular, and
    /// the elimination reports it at node k, for each node of a chain in space (the ends
    /// included).
    #[test]
    fn zero_column_is_singular_at_its_node() {
        let n = 4;
        let mut seed = 3u64;
        for k in 0..=n {
            let mut links = random_links::<3>(n, &mut seed);
            let last = Dim::<3>::node_width(k, n) - 1;
            if k > 0 {
                let w = Dim::<3>::node_width(k - 1, n);
                links[k - 1].iter_mut().for_each(|row| row[w + last] = 0.0);
            }
            if k < n {
                links[k].iter_mut().for_each(|row| row[last] = 0.0);
            }
            assert_eq!(factored::<3>(&links).err(), Some(Singular { node: k }));
        }
    }
}
