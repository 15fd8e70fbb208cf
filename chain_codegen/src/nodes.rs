//! The block elimination along the chain (`chain_core::block`) as emitted code: the
//! factorisation, the forward and the back substitution of every node.
//!
//! The chain repeats itself: every interior node k = 1..N-2 has node 1's structure (four
//! unknowns, six rows, an interior node after it), so its code is emitted once, as the body
//! of a loop over those nodes with each block's fixed shape, literal columns and the
//! structural zeros left out; the ends (nodes 0 and N) and the last interior node N-1
//! (whose link ends at a prescribed node) are written out. The source then grows with M,
//! not with N, and the loop's body stays in the instruction cache at every N.
//!
//! The code is written over the coordinates per node D (`Spec::dims`): in the plane (D = 2)
//! the blocks above, in space (D = 3) interior nodes of six unknowns and blocks of nine
//! rows, three carried from node to node (`chain_core::block::BlockLu::<3>`).

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::{Gen, NodePlan, lit};

/// Where one node's code goes: written out for node k (literal indices), or once as the
/// body of the loop over the interior nodes 1..N-1 (index `k`), which all have node 1's
/// structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum At {
    Node(usize),
    Loop,
}

/// The names one node's back substitution reads and writes: its unknowns, its pivot rows'
/// right sides and the next node's unknowns.
pub(crate) struct Names {
    pub u: Ident,
    pub y: TokenStream,
    pub after: Ident,
}

impl Gen {
    /// Whether the chain has interior nodes with node 1's structure (N >= 3): the loop.
    pub(crate) fn looped(&self) -> bool {
        self.n() >= 3
    }

    /// The node whose structure `at` has.
    pub(crate) fn node_of(&self, at: At) -> usize {
        match at {
            At::Node(k) => k,
            At::Loop => 1,
        }
    }

    /// Index of node k + `offset` (or link k + `offset`).
    pub(crate) fn idx(&self, at: At, offset: isize) -> TokenStream {
        match at {
            At::Node(k) => {
                let i = lit((k as isize + offset) as usize);
                quote!(#i)
            }
            At::Loop if offset == 0 => quote!(k),
            At::Loop if offset > 0 => {
                let o = lit(offset as usize);
                quote!(k + #o)
            }
            At::Loop => {
                let o = lit((-offset) as usize);
                quote!(k - #o)
            }
        }
    }

    /// Index k * stride + add into a flat buffer.
    pub(crate) fn flat(&self, at: At, stride: usize, add: usize) -> TokenStream {
        match at {
            At::Node(k) => {
                let i = lit(k * stride + add);
                quote!(#i)
            }
            At::Loop => {
                let (s, a) = (lit(stride), lit(add));
                if add == 0 {
                    quote!(k * #s)
                } else {
                    quote!(k * #s + #a)
                }
            }
        }
    }

    /// The nodes in elimination order, with the loop in its place.
    pub(crate) fn walk(&self) -> Vec<At> {
        let n = self.n();
        let mut at = vec![At::Node(0)];
        if self.looped() {
            at.push(At::Loop);
        }
        at.push(At::Node(n - 1));
        at.push(At::Node(n));
        at
    }

    /// The loop over the interior nodes 1..N-1 around `body`, forwards or backwards.
    pub(crate) fn node_loop(&self, body: TokenStream, backwards: bool) -> TokenStream {
        let last = lit(self.n() - 1);
        if backwards {
            quote!(for k in (1..#last).rev() { #body })
        } else {
            quote!(for k in 1..#last { #body })
        }
    }

    /// The factorisation of the subinterval's matrix: link k's rows into node k's block
    /// and the elimination of node k's unknowns (`chain_core::block::eliminate`), node by
    /// node, each node's leftover rows carried into the next node's block
    /// (`chain_core::block::carry`).
    pub(crate) fn factor_fn(&self) -> TokenStream {
        let core = &self.core;
        let n = lit(self.n());
        // In space the links' directions are the kernel's own (`self.dirs`).
        let dirs = if self.s.is_in_space() {
            quote!()
        } else {
            quote!(, dirs: &[[f64; 2]; #n])
        };
        let nodes = self.walk().into_iter().map(|at| {
            let body = self.factor_body(at);
            match at {
                At::Loop => self.node_loop(body, false),
                At::Node(_) => quote!({ #body }),
            }
        });
        let doc = if self.s.is_in_space() {
            quote! {
                /// The matrix of the links' rows in space ((F) and (ML), `chain_core::space`)
                /// for their directions `self.dirs`, factorised node by node as
                /// `chain_core::block::BlockLu::<3>::factor` does.
            }
        } else {
            quote! {
                /// The matrix of Eqs. (35a-35c, 37) for the links' directions `dirs`, factorised
                /// node by node (`chain_core::kernel::factor`).
            }
        };
        quote! {
            #doc
            #[allow(unused_mut, unused_assignments)]
            fn factor(&mut self #dirs) -> Result<(), #core::kernel::KernelError> {
                #(#nodes)*
                Ok(())
            }
        }
    }

    /// One node's factorisation: its link's rows (35a-35c, 37), the elimination of its
    /// unknowns column by column ([`Gen::eliminate_column`]), its leftover rows carried
    /// into the next node's block ([`Gen::carry_rows`]).
    fn factor_body(&self, at: At) -> TokenStream {
        let k = self.node_of(at);
        let mut body = Vec::new();
        if k < self.n() {
            body.push(self.link_rows(at));
        }
        let plan = self.plan(k);
        for c in 0..self.s.width(k) {
            let general = self.eliminate_column(at, c, &plan);
            match self.link_pivot(at, c, &plan) {
                Some((condition, fast)) => body.push(quote! {
                    if #condition { #fast } else { #general }
                }),
                None => body.push(general),
            }
        }
        if k < self.n() {
            body.push(self.carry_rows(at));
        }
        quote!(#(#body)*)
    }

    /// Column c of node k's elimination with partial pivoting (`chain_core::block::eliminate`):
    /// the search over the rows that may hold its pivot, a singular block's error, the
    /// row swap, the pivot's reciprocal, and each row below that may be non-zero there
    /// eliminated with its multiplier, only in the pivot row's non-zero columns.
    fn eliminate_column(&self, at: At, c: usize, plan: &NodePlan) -> TokenStream {
        let core = &self.core;
        let kl = self.idx(at, 0);
        let node = self.idx(at, 1);
        let cl = lit(c);
        let others: Vec<usize> = plan.candidates[c]
            .iter()
            .copied()
            .filter(|&r| r != c)
            .collect();
        let search = others.iter().map(|&r| {
            let rl = lit(r);
            quote! {
                let value = self.a[#kl][#rl][#cl].abs();
                if value > best {
                    best = value;
                    p = #rl;
                }
            }
        });
        let swaps = others.iter().map(|&r| {
            let rl = lit(r);
            quote!(#rl => self.a[#kl].swap(#rl, #cl),)
        });
        let updates = plan.eliminated[c].iter().map(|&r| {
            let rl = lit(r);
            let cells = plan.upper[c].iter().map(|&j| {
                let jl = lit(j);
                quote!(self.a[#kl][#rl][#jl] -= l * self.a[#kl][#cl][#jl];)
            });
            quote! {
                let l = self.a[#kl][#rl][#cl] * inv;
                self.l[#kl][#rl][#cl] = l;
                self.a[#kl][#rl][#cl] = 0.0;
                if l != 0.0 {
                    #(#cells)*
                }
            }
        });
        quote! {
            let mut p = #cl;
            let mut best = self.a[#kl][#cl][#cl].abs();
            #(#search)*
            if best == 0.0 || !best.is_finite() {
                return Err(#core::kernel::KernelError::Singular { node: #node });
            }
            self.piv[#kl][#cl] = p;
            match p {
                #(#swaps)*
                _ => {}
            }
            let inv = 1.0 / self.a[#kl][#cl][#cl];
            self.inv[#kl][#cl] = inv;
            #(#updates)*
        }
    }

    /// The rows of node k's block left over after its elimination (in node k+1's columns)
    /// as node k+1's first rows (`chain_core::block::carry`); their coupling columns are
    /// zero.
    fn carry_rows(&self, at: At) -> TokenStream {
        let k = self.node_of(at);
        let kl = self.idx(at, 0);
        let width = self.s.width(k);
        let carried = self.s.rows(k) - width;
        let next = self.s.next(k);
        let kn = self.idx(at, 1);
        let rows = (0..carried).map(|i| {
            let il = lit(i);
            let cells = (0..4 * self.s.dims).map(|j| {
                if j < next {
                    let (r, c) = (lit(width + i), lit(width + j));
                    quote!(self.a[#kl][#r][#c])
                } else {
                    quote!(0.0)
                }
            });
            quote!(self.a[#kn][#il] = [#(#cells),*];)
        });
        quote!(#(#rows)*)
    }

    /// At an interior node, columns 0 (H_k) and 1 (V_k) (in space the D = 3 columns of
    /// F_k): when the D rows that compete with link k's own row (35a), resp. (35b) (in
    /// space the force row (F) of that coordinate), hold less than 1 in magnitude there,
    /// partial pivoting picks that row, whose entry is exactly -1 (it is as set up: nothing
    /// has touched it). The elimination is then written with the row's constants folded
    /// (reciprocal -1, so multipliers are exact negatives; a -0.5 entry subtracts exactly
    /// -(0.5 l); zero entries are left out, which changes at most the sign of a zero), in
    /// the order of `chain_core::block::eliminate`. Returns the condition and the fast
    /// branch, or `None` where this does not apply.
    fn link_pivot(&self, at: At, c: usize, plan: &NodePlan) -> Option<(TokenStream, TokenStream)> {
        let n = self.n();
        let k = self.node_of(at);
        let d = self.s.dims;
        if k == 0 || k >= n || c >= d || self.s.effects.beyond_seed() {
            return None;
        }
        // Rows at column c: the D competitors (carried rows, or rows an earlier column's
        // exchange moved there), then the link row.
        let competitors: Vec<usize> = (c..c + d).collect();
        let link_row = c + d;
        let eliminated: Vec<usize> = (c + 1..=c + d).collect();
        let mut candidates = competitors.clone();
        candidates.push(link_row);
        if plan.candidates[c] != candidates || plan.eliminated[c] != eliminated {
            return None;
        }
        let (kl, cl, ll) = (self.idx(at, 0), lit(c), lit(link_row));
        let w = self.s.width(k);
        // (35a) for c = 0: -0.5 at X_k (col D), 1 at H_{k+1} (col w), -0.5 at X_{k+1}
        // (col w + D) when node k+1 is interior; (35b) (and in space the third force row)
        // the same one column on.
        let own = lit(d + c);
        let far = lit(w + c);
        let far_x = lit(w + d + c);
        let next_interior = k + 1 < n;
        let updates = eliminated.iter().map(|&r| {
            let rl = lit(r);
            let x_next = if next_interior {
                quote!(self.a[#kl][#rl][#far_x] += 0.5 * l;)
            } else {
                quote!()
            };
            quote! {
                let l = -self.a[#kl][#rl][#cl];
                self.l[#kl][#rl][#cl] = l;
                self.a[#kl][#rl][#cl] = 0.0;
                self.a[#kl][#rl][#own] += 0.5 * l;
                self.a[#kl][#rl][#far] -= l;
                #x_next
            }
        });
        let mut condition = TokenStream::new();
        for (i, &r) in competitors.iter().enumerate() {
            let rl = lit(r);
            if i > 0 {
                condition.extend(quote!(&&));
            }
            condition.extend(quote!(self.a[#kl][#rl][#cl].abs() < 1.0));
        }
        Some((
            condition,
            quote! {
                self.piv[#kl][#cl] = #ll;
                self.a[#kl].swap(#ll, #cl);
                self.inv[#kl][#cl] = -1.0;
                #(#updates)*
            },
        ))
    }

    /// Forward substitution through one node (`chain_core::block::forward`): the carried
    /// right sides and link k's from `self.rhs`; the pivot rows' right sides go to
    /// `self.ys[k]`, the leftover ones to `carried`.
    pub(crate) fn forward_node(&self, at: At) -> TokenStream {
        let n = self.n();
        let k = self.node_of(at);
        let kl = self.idx(at, 0);
        let rows = self.s.rows(k);
        let width = self.s.width(k);
        let link = 2 * self.s.dims;
        let carried = rows - if k < n { link } else { 0 };
        let mut init: Vec<TokenStream> = (0..carried)
            .map(|i| {
                let il = lit(i);
                quote!(carried[#il])
            })
            .collect();
        if k < n {
            init.extend((0..link).map(|i| {
                let ri = self.flat(at, link, i);
                quote!(self.rhs[#ri])
            }));
        }
        let rl = lit(rows);
        let plan = self.plan(k);
        let mut steps = Vec::new();
        for c in 0..width {
            let cl = lit(c);
            let swaps = plan.candidates[c].iter().filter(|&&r| r != c).map(|&r| {
                let r = lit(r);
                quote!(#r => b.swap(#r, #cl),)
            });
            let upd = plan.eliminated[c].iter().map(|&r| {
                let r = lit(r);
                quote!(b[#r] -= self.l[#kl][#r][#cl] * bc;)
            });
            steps.push(quote! {
                match self.piv[#kl][#cl] {
                    #(#swaps)*
                    _ => {}
                }
                let bc = b[#cl];
                #(#upd)*
            });
        }
        let ys = (0..width).map(|c| {
            let c = lit(c);
            quote!(b[#c])
        });
        let pad = (width..link).map(|_| quote!(0.0));
        let store = quote!(self.ys[#kl] = [#(#ys,)* #(#pad),*];);
        let left = rows - width;
        let carry_out = (0..left).map(|i| {
            let (il, bi) = (lit(i), lit(width + i));
            quote!(carried[#il] = b[#bi];)
        });
        quote! {
            let mut b: [f64; #rl] = [#(#init),*];
            #(#steps)*
            #store
            #(#carry_out)*
        }
    }

    /// The names of node `at`'s back substitution.
    pub(crate) fn names(&self, at: At) -> Names {
        let kl = self.idx(at, 0);
        Names {
            u: format_ident!("u"),
            y: quote!(self.ys[#kl]),
            after: format_ident!("after"),
        }
    }

    /// Back substitution of one node (`chain_core::block::backward`) into its unknowns
    /// (`u<k>`, or `u` in the loop); with the seed's link-row fast paths unless the kernel
    /// has effects.
    pub(crate) fn backward_node(&self, at: At) -> TokenStream {
        let n = self.n();
        let k = self.node_of(at);
        let kl = self.idx(at, 0);
        let width = self.s.width(k);
        let names = self.names(at);
        let uk = &names.u;
        let wl = lit(width);
        let general = self.backward_rows(at, 0..width, &names);
        let body = if k < n && !self.s.effects.beyond_seed() {
            // Node 0 always, an interior node when its first two pivots were link k's
            // own rows (35a, 35b): those rows of U are constants (see `link_cells`).
            let fast = self.backward_link_rows(at, &names);
            let d = self.s.dims;
            if k == 0 {
                quote! { #fast }
            } else {
                let rest = self.backward_rows(at, d..width, &names);
                let mut own_rows = TokenStream::new();
                for c in 0..d {
                    let (cl, rl) = (lit(c), lit(d + c));
                    if c > 0 {
                        own_rows.extend(quote!(&&));
                    }
                    own_rows.extend(quote!(self.piv[#kl][#cl] == #rl));
                }
                quote! {
                    if #own_rows {
                        #rest
                        #fast
                    } else {
                        #general
                    }
                }
            }
        } else {
            general
        };
        quote! {
            let mut #uk = [0.0f64; #wl];
            #body
        }
    }

    /// Back substitution of rows `rows` of node k's U (`chain_core::block::backward`):
    /// the coupling to the next node first, row by row, then the triangular part from
    /// the last row up, each row's known unknowns from the last computed down.
    fn backward_rows(&self, at: At, rows: std::ops::Range<usize>, names: &Names) -> TokenStream {
        let k = self.node_of(at);
        let kl = self.idx(at, 0);
        let width = self.s.width(k);
        let next = self.s.next(k);
        let (uk, yk, un) = (&names.u, &names.y, &names.after);
        let plan = self.plan(k);
        let mut stmts = Vec::new();
        for c in rows.clone() {
            let cl = lit(c);
            let pc = format_ident!("p{}", c);
            let upper = &plan.upper[c];
            let coupled = (0..next)
                .filter(|j| upper.contains(&(width + j)))
                .map(|jj| {
                    let (col, jl) = (lit(width + jj), lit(jj));
                    quote!(#pc -= self.a[#kl][#cl][#col] * #un[#jl];)
                });
            stmts.push(quote! {
                let mut #pc = #yk[#cl];
                #(#coupled)*
            });
        }
        for c in rows.rev() {
            let cl = lit(c);
            let pc = format_ident!("p{}", c);
            let upper = &plan.upper[c];
            let own = (c + 1..width)
                .rev()
                .filter(|j| upper.contains(j))
                .map(|jj| {
                    let jl = lit(jj);
                    quote!(#pc -= self.a[#kl][#cl][#jl] * #uk[#jl];)
                });
            stmts.push(quote! {
                #(#own)*
                #uk[#cl] = #pc * self.inv[#kl][#cl];
            });
        }
        quote!(#(#stmts)*)
    }

    /// Back substitution of rows 0..D of node k's U when they are link k's rows (35a) and
    /// (35b) (in space its three force rows (F)) as set up (their pivots -1, so the
    /// reciprocals are -1): the constants of [`Gen::link_cells`] (in space
    /// `Gen::space_cells`) folded into [`Gen::backward_rows`]' operations, in its order.
    /// A term with a zero coefficient is left out (subtracting an exact zero changes
    /// nothing but, at most, the sign of a zero); a coefficient -0.5 subtracts exactly
    /// -(0.5 u), which is adding 0.5 u.
    fn backward_link_rows(&self, at: At, names: &Names) -> TokenStream {
        let n = self.n();
        let k = self.node_of(at);
        let d = self.s.dims;
        let (uk, yk, un) = (&names.u, &names.y, &names.after);
        // Node k+1's X, Y enter (35a, 35b) only when it is an interior node.
        let next_interior = k + 1 < n;
        let mut out = Vec::new();
        for c in 0..d {
            let pc = format_ident!("p{}", c);
            let (cl, xl) = (lit(c), lit(d + c));
            let far = if next_interior {
                quote!(#pc += 0.5 * #un[#xl];)
            } else {
                quote!()
            };
            out.push(quote! {
                let mut #pc = #yk[#cl] - #un[#cl];
                #far
            });
        }
        // Triangular part, last row first: u1 after u3, u0 after u2 (rows D..2D are done).
        for c in (0..d).rev() {
            let pc = format_ident!("p{}", c);
            let (cl, xl) = (lit(c), lit(d + c));
            let own = if k > 0 {
                quote!(#pc += 0.5 * #uk[#xl];)
            } else {
                quote!()
            };
            out.push(quote! {
                #own
                #uk[#cl] = -#pc;
            });
        }
        quote!(#(#out)*)
    }

    /// The name of the function of node `at`'s back substitution.
    fn back_name(&self, at: At) -> Ident {
        match at {
            At::Node(0) => format_ident!("back_first"),
            At::Loop => format_ident!("back_inner"),
            At::Node(k) if k == self.n() => format_ident!("back_end"),
            At::Node(_) => format_ident!("back_last"),
        }
    }

    /// The forward substitution of one order (`chain_core::block::BlockLu::solve`'s first
    /// half) from the right sides `self.rhs` (4 per link), node by node, into `self.ys`; and
    /// each node's back substitution (the second half) as a function of the next node's
    /// unknowns, which each order's sweep from the last node calls
    /// ([`Gen::backward_sweep`]). One copy of this code serves every order.
    pub(crate) fn substitution_fns(&self) -> TokenStream {
        let dl = lit(self.s.dims);
        let mut forward = vec![quote! {
            let mut carried = [0.0f64; #dl];
        }];
        for at in self.walk() {
            let f = self.forward_node(at);
            forward.push(match at {
                At::Loop => self.node_loop(f, false),
                At::Node(_) => f,
            });
        }
        let backs = self.walk().into_iter().map(|at| {
            let k = self.node_of(at);
            let name = self.back_name(at);
            let body = self.backward_node(at);
            let w = lit(self.s.width(k));
            let next = self.s.next(k);
            let index = if at == At::Loop {
                quote!(k: usize,)
            } else {
                quote!()
            };
            let after = if next > 0 {
                let nl = lit(next);
                quote!(after: &[f64; #nl])
            } else {
                quote!()
            };
            let doc = match at {
                At::Loop => {
                    " Back substitution of interior node k (1..N-1) from node k+1's unknowns."
                        .to_string()
                }
                At::Node(k) => {
                    format!(" Back substitution of node {k} from the next node's unknowns.")
                }
            };
            quote! {
                #[doc = #doc]
                #[inline(always)]
                #[allow(unused_mut, unused_variables)]
                fn #name(&self, #index #after) -> [f64; #w] {
                    #body
                    u
                }
            }
        });
        quote! {
            /// Forward substitution of one order's right sides `self.rhs` through the
            /// factorised matrix, node by node; the pivot rows' right sides into `self.ys`.
            #[allow(unused_mut, unused_assignments, unused_variables)]
            fn forward(&mut self) {
                #(#forward)*
            }
            #(#backs)*
        }
    }

    /// One order's back substitution from the last node to the first, each node's
    /// unknowns `u` (2 or 4) handed to `node(at)` as soon as they are known (with `after`,
    /// the next node's unknowns, still at hand).
    pub(crate) fn backward_sweep(&self, node: &dyn Fn(At) -> TokenStream) -> TokenStream {
        let mut walk = self.walk();
        walk.reverse();
        let mut out = Vec::new();
        for at in walk {
            let name = self.back_name(at);
            let code = node(at);
            out.push(match at {
                At::Node(k) if k == self.n() => quote! {
                    let u = self.#name();
                    #code
                    let mut after = u;
                },
                At::Loop => self.node_loop(
                    quote! {
                        let u = self.#name(k, &after);
                        #code
                        after = u;
                    },
                    true,
                ),
                At::Node(_) => quote! {
                    let u = self.#name(&after);
                    #code
                    let mut after = u;
                },
            });
        }
        quote!(#(#out)*)
    }

    /// Terms of the pivot ratio (`chain_core::block::BlockLu::pivot_ratio`) node by node.
    pub(crate) fn pivot_terms(&self) -> TokenStream {
        let out = self.walk().into_iter().map(|at| {
            let k = self.node_of(at);
            let kl = self.idx(at, 0);
            let terms = (0..self.s.width(k)).map(|c| {
                let cl = lit(c);
                quote! {
                    let r = self.inv[#kl][#cl].abs();
                    lo = lo.min(r);
                    hi = hi.max(r);
                }
            });
            let body = quote!(#(#terms)*);
            match at {
                At::Loop => self.node_loop(body, false),
                At::Node(_) => body,
            }
        });
        quote!(#(#out)*)
    }
}
