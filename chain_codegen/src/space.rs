//! Kernels in space (D = 3): the arithmetic of `chain_core::space::SpaceKernel` and of its
//! elimination `chain_core::block::BlockLu::<3>` for one N and M, in the loop form of the
//! plane's kernels.
//!
//! The equations are the module docs' of `chain_core::space`: per link the vector force
//! rows (F) and the moment about node k crossed with the link's actual direction e, with
//! the length constraint (37) in its axial slot (ML). The unknowns are node by node (node 1
//! F, interior nodes F and alpha, node N+1 F), so node blocks are 6 unknowns wide (3 at the
//! ends), link blocks 6 rows, 3 rows carried from node to node. What the plane's kernels
//! have is here in three coordinates: fixed-size arrays, every order's Cauchy products (the
//! moment's sigma_j and the constraint's Q_j) written out at their fixed lengths, phi_{2j}
//! (Eq. 27) folded, each link's rows with their structural zeros left out of the symbolic
//! elimination (`nodes`, over the pattern of `chain_core::space::link_rows`), the interior
//! nodes' code once as a loop, the link-row fast paths of the force rows (their pivots are
//! exactly -1 whenever the carried rows hold less than 1 there). The operations are
//! `SpaceKernel`'s and `BlockLu::<3>`'s in their order; what is left out are products with
//! a structural zero, so both give the same numbers (up to the sign of an exact zero).
//!
//! What later orders reuse is computed link by link as each order's back substitution
//! reaches it (its effective force G_{lj}, its differences Delta_{l,j+2} and its right
//! sides of order j + 1), as in the plane: the same values, computed sooner.

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::nodes::At;
use super::{Gen, lit, phi2};

/// The names of the series' arrays, one per coordinate: positions, pin forces, loads.
const POS: [&str; 3] = ["x", "y", "z"];
const FORCE: [&str; 3] = ["fx", "fy", "fz"];
const LOAD: [&str; 3] = ["lx", "ly", "lz"];

fn ident(name: &str) -> Ident {
    format_ident!("{}", name)
}

/// The sign of coordinate i's load towards +x, +y, +z (`chain_core::space`'s `LOAD_SIGN`:
/// the series hold the vertical load positive downwards, like the weight).
fn load_sign(i: usize) -> TokenStream {
    if i == 2 { quote!(-1.0) } else { quote!(1.0) }
}

/// e_i e_m and Pi_im = delta_im - e_i e_m of the link at hand, by name (one each for the
/// pair {i, m}: the products commute exactly).
fn ee(i: usize, m: usize) -> Ident {
    format_ident!("e{}{}", i.min(m), i.max(m))
}

fn pi(i: usize, m: usize) -> Ident {
    format_ident!("p{}{}", i.min(m), i.max(m))
}

impl Gen {
    /// The kernel in space: its struct, the inherent impl (sizes, `new`, the factorisation,
    /// the substitutions, the orders), `Default` and `chain_core::kernel::Kernel<3>`.
    pub(crate) fn space_kernel(&self) -> TokenStream {
        let core = &self.core;
        let ty = self.kernel_type();
        let (nl, ml) = (lit(self.n()), lit(self.m()));
        let kernel_struct = self.space_struct();
        let constants = self.kernel_constants();
        let new = self.space_new();
        let factor_fn = self.factor_fn();
        let substitution_fns = self.substitution_fns();
        let orders = (0..=self.m()).map(|j| self.space_order(j));
        let common = self.kernel_common();
        let solve = self.space_solve();
        quote! {
            #kernel_struct

            // The loops over links and nodes index several arrays with one index.
            #[allow(clippy::needless_range_loop)]
            impl #ty {
                #constants
                #new
                #factor_fn
                #substitution_fns
                #(#orders)*
            }

            impl Default for #ty {
                fn default() -> Self {
                    Self::new()
                }
            }

            #[allow(clippy::needless_range_loop)]
            impl #core::kernel::Kernel<3> for #ty {
                type Shape = #core::kernel::Fixed<#nl, #ml>;
                #common
                #solve
            }
        }
    }

    /// The struct's doc comment: sizes, effects, units and the pin forces' convention.
    fn space_doc(&self) -> String {
        let names = self.s.effects.names();
        let effects = if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        };
        format!(
            " Generated kernel in space for N = {} links and M = {} terms (effects: {effects}). It implements the arithmetic of `chain_core::space::SpaceKernel` (and of its elimination, `chain_core::block::BlockLu::<3>`) for these sizes only; positions are in metres (x, y horizontal, z up), pin forces F in the kernel's scaled units (T^2 C / R, see `chain_core::space`), and link k carries +F_{{k+1}} at node k+1 and -F_k at node k.",
            self.n(),
            self.m()
        )
    }

    /// The struct: every node's block, multipliers, pivots and pivots' reciprocals of the
    /// elimination (`chain_core::block::Step::<3>`), the links' directions and reciprocal
    /// lengths, the orders' scaled accelerations alpha, link differences Delta and
    /// effective forces G (3-vectors), one order's right sides.
    fn space_struct(&self) -> TokenStream {
        let ty = self.kernel_type();
        let doc = self.space_doc();
        let (nl, nn) = (lit(self.n()), lit(self.n() + 1));
        let (fl, pl) = (lit(self.fl()), lit(self.pl()));
        let rhs_len = lit(6 * self.n());
        quote! {
            #[doc = #doc]
            #[derive(Clone, Debug)]
            pub struct #ty {
                /// Block of each node after elimination (`chain_core::block::Step::<3>::a`).
                a: [[[f64; 12]; 9]; #nn],
                /// Multipliers of each node's elimination.
                l: [[[f64; 6]; 9]; #nn],
                /// Pivot row chosen at each column of each node.
                piv: [[usize; 6]; #nn],
                /// Reciprocals of U's diagonal.
                inv: [[f64; 6]; #nn],
                /// Each link's direction e at the subinterval's start, and 1/l with l its
                /// actual length there.
                dirs: [[f64; 3]; #nl],
                inv_len: [f64; #nl],
                /// The scaled accelerations alpha_{kr} of every node (Eq. 28), the ends'
                /// from their motion.
                acc: [[[f64; 3]; #fl]; #nn],
                /// Link differences Delta_{lr} of the orders known so far.
                diff: [[[f64; 3]; #pl]; #nl],
                /// Effective forces G_{lr} = u_r + kappa_r of each link.
                eff: [[[f64; 3]; #fl]; #nl],
                /// One order's right sides (6 per link) and the pivot rows' right sides of
                /// each node after the forward substitution (`chain_core::block::BlockLu::solve`).
                rhs: [f64; #rhs_len],
                ys: [[f64; 6]; #nn],
            }
        }
    }

    /// `new`: every buffer zeroed.
    fn space_new(&self) -> TokenStream {
        let (nl, nn) = (lit(self.n()), lit(self.n() + 1));
        let (fl, pl) = (lit(self.fl()), lit(self.pl()));
        let rhs_len = lit(6 * self.n());
        quote! {
            /// A kernel with zeroed buffers; it allocates nothing, ever.
            pub const fn new() -> Self {
                Self {
                    a: [[[0.0; 12]; 9]; #nn],
                    l: [[[0.0; 6]; 9]; #nn],
                    piv: [[0; 6]; #nn],
                    inv: [[0.0; 6]; #nn],
                    dirs: [[0.0; 3]; #nl],
                    inv_len: [0.0; #nl],
                    acc: [[[0.0; 3]; #fl]; #nn],
                    diff: [[[0.0; 3]; #pl]; #nl],
                    eff: [[[0.0; 3]; #fl]; #nl],
                    rhs: [0.0; #rhs_len],
                    ys: [[0.0; 6]; #nn],
                }
            }
        }
    }

    /// The entries of link l's six rows (`chain_core::space::link_rows`: (F), the vector form
    /// of (35a, 35b), and (ML), (35c) crossed with e with (37) in its axial slot) that are not
    /// structurally zero, as expressions of e e^T and Pi = I - e e^T (the names of
    /// [`ee`] and [`pi`]): (F) -1 at F_l, +1 at F_{l+1}, -1/2 at each interior node's
    /// alpha; (ML) Pi at F_{l+1}, -Pi/6 - e e^T at alpha_l, -Pi/3 + e e^T at alpha_{l+1}.
    fn space_cells(&self, l: usize) -> Vec<Vec<Option<TokenStream>>> {
        let n = self.n();
        let w = self.s.width(l);
        let mut cells: Vec<Vec<Option<TokenStream>>> =
            (0..6).map(|_| (0..12).map(|_| None).collect()).collect();
        for i in 0..3 {
            cells[i][i] = Some(quote!(-1.0));
            cells[i][w + i] = Some(quote!(1.0));
            if l > 0 {
                cells[i][3 + i] = Some(quote!(-0.5));
            }
            if l + 1 < n {
                cells[i][w + 3 + i] = Some(quote!(-0.5));
            }
            for m in 0..3 {
                let (e, p) = (ee(i, m), pi(i, m));
                cells[3 + i][w + m] = Some(quote!(#p));
                if l > 0 {
                    cells[3 + i][3 + m] = Some(quote!(-#p * (1.0 / 6.0) - #e));
                }
                if l + 1 < n {
                    cells[3 + i][w + 3 + m] = Some(quote!(-#p * (1.0 / 3.0) + #e));
                }
            }
        }
        cells
    }

    /// Non-zero structure of link l's rows in space: the entries [`Gen::space_cells`] fills
    /// (the pattern of `chain_core::space::link_rows` at a direction with no zero
    /// component, as a test of this crate checks).
    pub(crate) fn space_pattern(&self, l: usize) -> Vec<Vec<bool>> {
        self.space_cells(l)
            .iter()
            .map(|row| row.iter().map(Option::is_some).collect())
            .collect()
    }

    /// Link k's six rows into node k's block (after the three rows carried into it), from
    /// its direction `self.dirs[k]`: e e^T and Pi first, as `chain_core::space::link_rows`
    /// forms them.
    pub(crate) fn space_link_rows(&self, at: At) -> TokenStream {
        let l = self.node_of(at);
        let carried = if l == 0 { 0 } else { 3 };
        let k = self.idx(at, 0);
        let mut products = Vec::new();
        for i in 0..3 {
            for m in i..3 {
                let (e, p) = (ee(i, m), pi(i, m));
                let (il, ml) = (lit(i), lit(m));
                let projector = if i == m {
                    quote!(1.0 - #e)
                } else {
                    quote!(-#e)
                };
                products.push(quote! {
                    let #e = e[#il] * e[#ml];
                    let #p = #projector;
                });
            }
        }
        let rows = self.space_cells(l).into_iter().enumerate().map(|(r, row)| {
            let ri = lit(carried + r);
            let cells = row.into_iter().map(|c| c.unwrap_or_else(|| quote!(0.0)));
            quote!(self.a[#k][#ri] = [#(#cells),*];)
        });
        quote! {
            let e = self.dirs[#k];
            #(#products)*
            #(#rows)*
        }
    }

    /// Arguments and parameters for the load series, when the effect is on.
    fn space_load_args(&self) -> (TokenStream, TokenStream) {
        if self.s.effects.loads {
            let q = lit(self.n() * self.fl());
            let names: Vec<Ident> = LOAD.iter().map(|n| ident(n)).collect();
            (quote!(#(#names,)*), quote!(#(#names: &[f64; #q],)*))
        } else {
            (quote!(), quote!())
        }
    }

    /// `Kernel::<3>::solve` and `solve_terms`: the series' buffers as fixed-size arrays
    /// (an error naming the kernel's shape for any other length), then the subinterval's
    /// start ([`Gen::space_start`]) and the orders 0..=`terms`.
    fn space_solve(&self) -> TokenStream {
        let core = &self.core;
        let shape = self.shape_error();
        let xlen = lit((self.n() + 1) * self.pl());
        let hlen = lit((self.n() + 1) * self.fl());
        let ml = lit(self.m());
        let pos: Vec<Ident> = POS.iter().map(|n| ident(n)).collect();
        let force: Vec<Ident> = FORCE.iter().map(|n| ident(n)).collect();
        let loads = if self.s.effects.loads {
            let q = lit(self.n() * self.fl());
            let names: Vec<Ident> = LOAD.iter().map(|n| ident(n)).collect();
            quote! {
                let [#(#names),*] = s.load;
                #(let #names: &[f64; #q] = #names.try_into().map_err(|_| shape)?;)*
            }
        } else {
            quote!()
        };
        let start = self.space_start();
        let (load_args, _) = self.space_load_args();
        let order_calls = (0..=self.m()).map(|j| {
            let f = format_ident!("order_{}", j);
            let call = quote!(self.#f(x, y, z, fx, fy, fz, #load_args t2, gravity, inv_mu););
            if j == 0 {
                call
            } else {
                let jl = lit(j);
                quote!(if terms >= #jl { #call })
            }
        });
        quote! {
            fn solve(
                &mut self,
                c: &#core::kernel::LinkConstants,
                s: #core::kernel::SeriesMut<'_, 3>,
            ) -> Result<(), #core::kernel::KernelError> {
                self.solve_terms(c, s, #ml).map(|_| ())
            }
            fn solve_terms(
                &mut self,
                c: &#core::kernel::LinkConstants,
                s: #core::kernel::SeriesMut<'_, 3>,
                terms: usize,
            ) -> Result<usize, #core::kernel::KernelError> {
                #shape
                let [#(#pos),*] = s.pos;
                let [#(#force),*] = s.force;
                #(let #pos: &mut [f64; #xlen] = #pos.try_into().map_err(|_| shape)?;)*
                #(let #force: &mut [f64; #hlen] = #force.try_into().map_err(|_| shape)?;)*
                #loads
                #start
                #(#order_calls)*
                Ok(terms.min(#ml))
            }
        }
    }

    /// The subinterval's start (`SpaceKernel::solve_terms` before its orders): T^2, g and
    /// 1/mu; each link's direction and reciprocal actual length at the start and the
    /// matrix they give, factorised; the prescribed ends' alpha of every order (Eq. 28);
    /// the links' differences of orders 0 and 1; order 0's right sides link by link.
    fn space_start(&self) -> TokenStream {
        let core = &self.core;
        let (n, nl, pl) = (self.n(), lit(self.n()), lit(self.pl()));
        let fl = lit(self.fl());
        let (load_args, _) = self.space_load_args();
        let ends = [0, n].map(|k| {
            let (kl, base) = (lit(k), lit(k * self.pl() + 2));
            quote! {
                for j in 0..#fl {
                    // phi_{2j} (Eq. 27).
                    let ph = ((j + 1) * (j + 2)) as f64;
                    self.acc[#kl][j] = [ph * x[#base + j], ph * y[#base + j], ph * z[#base + j]];
                }
            }
        });
        quote! {
            let t2 = s.step * s.step;
            let gravity = c.gravity;
            let inv_mu = 1.0 / c.mass_per_length;
            for l in 0..#nl {
                let (e, inv) = #core::space::link_direction(
                    [x[l * #pl], y[l * #pl], z[l * #pl]],
                    [x[(l + 1) * #pl], y[(l + 1) * #pl], z[(l + 1) * #pl]],
                );
                self.dirs[l] = e;
                self.inv_len[l] = inv;
            }
            self.factor()?;
            #(#ends)*
            for l in 0..#nl {
                for r in 0..2 {
                    self.diff[l][r] = [
                        x[(l + 1) * #pl + r] - x[l * #pl + r],
                        y[(l + 1) * #pl + r] - y[l * #pl + r],
                        z[(l + 1) * #pl + r] - z[l * #pl + r],
                    ];
                }
            }
            for l in 0..#nl {
                self.rhs_0(l, #load_args t2, gravity, inv_mu);
            }
        }
    }

    /// Order j in space: link l's right sides ([`Gen::space_rhs_fn`]) and the order's
    /// solve ([`Gen::space_order_fn`]).
    fn space_order(&self, j: usize) -> TokenStream {
        let rhs = self.space_rhs_fn(j);
        let solve = self.space_order_fn(j);
        quote! {
            #rhs
            #solve
        }
    }

    /// kappa_j of link `l` (`SpaceKernel::known_effective`), the known part of the effective
    /// force G = u + kappa of (ML), the moment d x G = 0 being the vector form of (35c):
    /// -(T^2 g / 2) e_z at order 0 and the load's share T^2 f_{lj} / (2 mu) at node l + 1.
    fn space_kappa(&self, j: usize) -> TokenStream {
        let weight = if j == 0 {
            quote!(kappa[2] = -0.5 * t2 * gravity;)
        } else {
            quote!()
        };
        let loads = if self.s.effects.loads {
            let (fll, jl) = (lit(self.fl()), lit(j));
            let terms = (0..3).map(|i| {
                let (il, q, sign) = (lit(i), ident(LOAD[i]), load_sign(i));
                quote!(kappa[#il] += 0.5 * t2 * inv_mu * #sign * #q[l * #fll + #jl];)
            });
            quote!(#(#terms)*)
        } else {
            quote!()
        };
        quote! {
            let mut kappa = [0.0f64; 3];
            #weight
            #loads
        }
    }

    /// `rhs_j`: link l's six right sides at order j into `self.rhs` (the terms of
    /// [`Gen::space_rhs`]).
    fn space_rhs_fn(&self, j: usize) -> TokenStream {
        let (_, load_params) = self.space_load_args();
        let f = format_ident!("rhs_{}", j);
        let body = self.space_rhs(j);
        let doc = format!(
            " Link l's six right sides at order j = {j} into `self.rhs` (`chain_core::space`, (F) and (ML)): the weight and the loads in (F); in (ML) the moment's known Cauchy products (e x sigma_j) / l, the effective force's known part -Pi kappa_j, the constraint's -e (phi_{{2j}} / 2l) Q_j (37); at the end links the prescribed ends' alpha."
        );
        quote! {
            #[doc = #doc]
            #[inline(always)]
            #[allow(clippy::too_many_arguments, unused_variables, unused_mut, clippy::eq_op, clippy::identity_op, clippy::erasing_op, clippy::neg_multiply)]
            fn #f(&mut self, l: usize, #load_params t2: f64, gravity: f64, inv_mu: f64) {
                #body
            }
        }
    }

    /// Link l's right sides at order j, term by term in `SpaceKernel::link_right_sides`'
    /// order: (F) T^2 g e_z at order 0, less T^2 f_{lj} / mu; sigma_j =
    /// sum_{r=1}^{j} Delta_r x G_{j-r} (34a-34d in vector form) and e x sigma_j; kappa_j;
    /// Q_j = sum_{r=1}^{j+1} Delta_r . Delta_{j+2-r} (37) with lambda = -(phi_{2j} / 2l) Q_j;
    /// (ML) (e x sigma)/l - (kappa - e (e.kappa)) + lambda e; the prescribed ends' alpha.
    fn space_rhs(&self, j: usize) -> TokenStream {
        let core = &self.core;
        let (fll, jl) = (lit(self.fl()), lit(j));
        let weight = if j == 0 {
            quote!(r[2] = t2 * gravity;)
        } else {
            quote!()
        };
        let loads = if self.s.effects.loads {
            let terms = (0..3).map(|i| {
                let (il, q, sign) = (lit(i), ident(LOAD[i]), load_sign(i));
                quote!(r[#il] -= t2 * inv_mu * #sign * #q[l * #fll + #jl];)
            });
            quote!(#(#terms)*)
        } else {
            quote!()
        };
        let sigma = (1..=j).map(|q| {
            let (ql, gl) = (lit(q), lit(j - q));
            quote! {
                let c = #core::space::cross(self.diff[l][#ql], self.eff[l][#gl]);
                sigma[0] += c[0];
                sigma[1] += c[1];
                sigma[2] += c[2];
            }
        });
        let quad = (1..=j + 1).flat_map(|r| {
            (0..3).map(move |c| {
                let (rl, sl, cl) = (lit(r), lit(j + 2 - r), lit(c));
                quote!(quad += self.diff[l][#rl][#cl] * self.diff[l][#sl][#cl];)
            })
        });
        let kappa = self.space_kappa(j);
        let ph = phi2(j);
        let ends = self.space_end_terms(j);
        quote! {
            let e = self.dirs[l];
            let inv_l = self.inv_len[l];
            let mut r = [0.0f64; 6];
            #weight
            #loads
            let mut sigma = [0.0f64; 3];
            #(#sigma)*
            let es = #core::space::cross(e, sigma);
            #kappa
            let ek = #core::numerics::dot(e, kappa);
            let mut quad = 0.0f64;
            #(#quad)*
            let lambda = -#ph * 0.5 * inv_l * quad;
            for i in 0..3 {
                r[3 + i] = es[i] * inv_l - (kappa[i] - ek * e[i]) + lambda * e[i];
            }
            #ends
            for i in 0..6 {
                self.rhs[6 * l + i] = r[i];
            }
        }
    }

    /// The prescribed ends' alpha of order j (Eq. 28) moved to the right sides (F) and (ML)
    /// of the first link and of the last (`chain_core::space`'s `add_left_end`,
    /// `add_right_end`): minus their columns of the link rows times alpha.
    fn space_end_terms(&self, j: usize) -> TokenStream {
        let core = &self.core;
        let (jl, nl, last) = (lit(j), lit(self.n()), lit(self.n() - 1));
        quote! {
            if l == 0 {
                let v = self.acc[0][#jl];
                let ev = #core::numerics::dot(e, v);
                for i in 0..3 {
                    r[i] += 0.5 * v[i];
                    r[3 + i] += (v[i] - ev * e[i]) * (1.0 / 6.0) + ev * e[i];
                }
            }
            if l == #last {
                let v = self.acc[#nl][#jl];
                let ev = #core::numerics::dot(e, v);
                for i in 0..3 {
                    r[i] += 0.5 * v[i];
                    r[3 + i] += (v[i] - ev * e[i]) * (1.0 / 3.0) - ev * e[i];
                }
            }
        }
    }

    /// `order_j`: the linear system of order j for F_{kj} and alpha_{kj} from its right
    /// sides in `self.rhs`: the forward substitution, then the back substitution from the
    /// last node, each node's new coefficients ([`Gen::space_node`]) as it reaches them.
    fn space_order_fn(&self, j: usize) -> TokenStream {
        let f = format_ident!("order_{}", j);
        let (_, load_params) = self.space_load_args();
        let sweep = self.backward_sweep(&|at| self.space_node(at, j));
        let xlen = lit((self.n() + 1) * self.pl());
        let hlen = lit((self.n() + 1) * self.fl());
        let doc = format!(
            " Order j = {j}: the linear system for F_{{k{j}}} and alpha_{{k{j}}} from its right sides in `self.rhs`; the right sides of order j + 1 are computed link by link as the back substitution reaches them."
        );
        quote! {
            #[doc = #doc]
            #[allow(clippy::too_many_arguments, unused_variables, unused_mut, clippy::eq_op, clippy::identity_op, clippy::erasing_op, clippy::neg_multiply)]
            fn #f(
                &mut self,
                x: &mut [f64; #xlen],
                y: &mut [f64; #xlen],
                z: &mut [f64; #xlen],
                fx: &mut [f64; #hlen],
                fy: &mut [f64; #hlen],
                fz: &mut [f64; #hlen],
                #load_params
                t2: f64,
                gravity: f64,
                inv_mu: f64,
            ) {
                self.forward();
                #sweep
            }
        }
    }

    /// Node k's new coefficients of order j as soon as the back substitution has its
    /// unknowns `u` (`SpaceKernel::node_unknowns`): its pin force F_{kj}; at an interior
    /// node its alpha_{kj} and the positions' coefficients A_{k,j+2} = alpha / phi_{2j}
    /// (Eq. 28); then link k's ([`Gen::space_link_reuse`]).
    fn space_node(&self, at: At, j: usize) -> TokenStream {
        let n = self.n();
        let k = self.node_of(at);
        let (hi, kl) = (self.flat(at, self.fl(), j), self.idx(at, 0));
        let (jl, ph) = (lit(j), phi2(j));
        let forces = (0..3).map(|i| {
            let (f, il) = (ident(FORCE[i]), lit(i));
            quote!(#f[#hi] = u[#il];)
        });
        let mut s = quote!(#(#forces)*);
        if k > 0 && k < n {
            let xi2 = self.flat(at, self.pl(), j + 2);
            let pos = (0..3).map(|i| {
                let (x, ul) = (ident(POS[i]), lit(3 + i));
                quote!(#x[#xi2] = u[#ul] * (1.0 / #ph);)
            });
            s.extend(quote! {
                self.acc[#kl][#jl] = [u[3], u[4], u[5]];
                #(#pos)*
            });
        }
        if k < n {
            s.extend(self.space_link_reuse(at, j));
        }
        s
    }

    /// For link k, once nodes k and k+1 are known at order j (`SpaceKernel::link_forces`):
    /// its effective force G_{kj} = F_{k+1,j} - (2 alpha_{k+1,j} + alpha_{kj})/6 + kappa_j
    /// (the factor of the moment's Cauchy products, 34a-34d in vector form), its
    /// differences Delta_{k,j+2}, and its right sides of order j + 1.
    fn space_link_reuse(&self, at: At, j: usize) -> TokenStream {
        let kl = self.idx(at, 0);
        let (jl, j2) = (lit(j), lit(j + 2));
        let (pll, fll) = (lit(self.pl()), lit(self.fl()));
        let (load_args, _) = self.space_load_args();
        let kappa = self.space_kappa(j);
        let g = (0..3).map(|i| {
            let (f, il) = (ident(FORCE[i]), lit(i));
            quote! {
                #f[(l + 1) * #fll + #jl]
                    - (2.0 * self.acc[l + 1][#jl][#il] + self.acc[l][#jl][#il]) * (1.0 / 6.0)
                    + kappa[#il]
            }
        });
        let d = POS.iter().map(|x| {
            let x = ident(x);
            quote!(#x[(l + 1) * #pll + #j2] - #x[l * #pll + #j2])
        });
        let next_rhs = if j < self.m() {
            let f = format_ident!("rhs_{}", j + 1);
            quote!(self.#f(l, #load_args t2, gravity, inv_mu);)
        } else {
            quote!()
        };
        quote! {
            let l = #kl;
            #kappa
            self.eff[l][#jl] = [#(#g),*];
            self.diff[l][#j2] = [#(#d),*];
            #next_rhs
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{EffectSet, Spec};

    /// The cells the generator emits for each link are the non-zero entries of
    /// `chain_core::space::link_rows` at a direction with no zero component and no entry
    /// that vanishes there (e_i^2 = 1/4 would zero -Pi_ii/3 + e_i^2), for the first link,
    /// an interior one and the last: the symbolic elimination's pattern is the kernel's.
    #[test]
    fn cells_are_the_space_kernels_non_zero_entries() {
        let n = 4;
        let weight = EffectSet {
            weight: true,
            ..EffectSet::default()
        };
        let g = Gen {
            s: Spec::in_space(n, 2, weight).unwrap(),
            core: quote!(::chain_core),
        };
        let e = [0.48, 0.6, 0.64];
        for l in [0, 1, n - 1] {
            let rows = chain_core::space::link_rows(l, n, e);
            let pattern = g.space_pattern(l);
            for r in 0..6 {
                for c in 0..12 {
                    assert_eq!(
                        pattern[r][c],
                        rows[r][c] != 0.0,
                        "link {l}, row {r}, col {c}"
                    );
                }
            }
        }
    }
}
