//! Generator of fixed-size kernels for the chain's power-series method.
//!
//! For a [`Spec`] (links N, terms M, effects) it emits the Rust source of a kernel that
//! implements `chain_core::kernel::Kernel` for exactly that N and M: fixed-size arrays,
//! every order's Cauchy products (Eqs. 34a-34f) written out with their fixed lengths, the
//! constants phi_{2j} (Eq. 27) folded, the block elimination along the chain
//! (`chain_core::block`) written out node by node with each block's fixed shape, so no
//! block outside the chain's staircase is touched, and every index a literal into a
//! fixed-size array. The emitted code repeats the generic kernel's floating-point
//! operations in the same order, so both give the same numbers.
//!
//! One generator serves the proc-macro (`chain_macros`) and `cargo xtask gen`: a
//! proc-macro crate can export only macros, so the generator is this ordinary library.

use std::fmt;

mod effects;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

/// Largest number of orders M (the runtime accepts the same range).
pub const MAX_TERMS: usize = 32;
/// Largest number of links a kernel is generated for (the code grows like N M^2).
pub const MAX_LINKS: usize = 200;

/// The effects a kernel contains code for (one definition with the runtime's, which
/// looks kernels up by it).
pub use chain_core::effect_terms::EffectSet;

/// What to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Spec {
    pub links: usize,
    pub terms: usize,
    pub effects: EffectSet,
}

/// A spec outside what the generator supports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SpecError {
    Links(usize),
    Terms(usize),
    UnknownEffect(String),
    /// Effects that cannot go together.
    Combination(&'static str),
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SpecError::Links(n) => write!(f, "links must be in 2..={MAX_LINKS}, got {n}"),
            SpecError::Terms(m) => write!(f, "terms must be in 1..={MAX_TERMS}, got {m}"),
            SpecError::UnknownEffect(e) => {
                write!(
                    f,
                    "unknown effect `{e}`: expected one of {}",
                    EffectSet::NAMES.join(", ")
                )
            }
            SpecError::Combination(why) => write!(f, "effects {why}"),
        }
    }
}

impl std::error::Error for SpecError {}

impl Spec {
    /// A checked spec.
    pub fn new(links: usize, terms: usize, effects: EffectSet) -> Result<Self, SpecError> {
        if !(2..=MAX_LINKS).contains(&links) {
            return Err(SpecError::Links(links));
        }
        if !(1..=MAX_TERMS).contains(&terms) {
            return Err(SpecError::Terms(terms));
        }
        let mut effects = effects;
        if effects.beyond_seed() {
            // A kernel with effects always takes each link's length and mass (segments).
            effects.segments = true;
        }
        if effects.drag && !effects.buoyancy {
            return Err(SpecError::Combination(
                "drag needs buoyancy (the water's density)",
            ));
        }
        if effects.free_left && effects.free_right {
            return Err(SpecError::Combination(
                "free_left and free_right: at most one end is free",
            ));
        }
        Ok(Self {
            links,
            terms,
            effects,
        })
    }

    /// Module name of the kernel, e.g. `n10_m5_weight`.
    pub fn module_name(&self) -> String {
        let mut s = format!("n{}_m{}", self.links, self.terms);
        for e in self.effects.names() {
            s.push('_');
            s.push_str(e);
        }
        s
    }

    /// Type name of the kernel, e.g. `KernelN10M5Weight`.
    pub fn type_name(&self) -> String {
        let mut s = format!("KernelN{}M{}", self.links, self.terms);
        for e in self.effects.names() {
            for part in e.split('_') {
                let mut c = part.chars();
                if let Some(first) = c.next() {
                    s.push(first.to_ascii_uppercase());
                    s.extend(c);
                }
            }
        }
        s
    }

    /// Unknowns of node k: 2 at the ends, 4 inside (as `chain_core::block::node_width`).
    fn width(&self, k: usize) -> usize {
        if k == 0 || k == self.links { 2 } else { 4 }
    }

    /// Rows of node k's block: carried rows and the link's rows.
    fn rows(&self, k: usize) -> usize {
        if k == 0 {
            4
        } else if k < self.links {
            6
        } else {
            2
        }
    }

    /// Unknowns of node k + 1 (0 after the last node).
    fn next(&self, k: usize) -> usize {
        if k < self.links { self.width(k + 1) } else { 0 }
    }
}

fn lit(v: usize) -> Literal {
    Literal::usize_unsuffixed(v)
}

/// phi_{2j} = (j + 1)(j + 2) (Eq. 27), as a floating-point literal.
fn phi2(j: usize) -> Literal {
    Literal::f64_suffixed(((j + 1) * (j + 2)) as f64)
}

/// The tokens of the kernel for `spec`. `core` is the path of the runtime crate
/// (`::chain_core` normally).
pub fn kernel_tokens(spec: &Spec, core: &TokenStream) -> TokenStream {
    let g = Gen {
        s: *spec,
        core: core.clone(),
    };
    if spec.effects.beyond_seed() {
        g.effect_kernel()
    } else {
        g.kernel()
    }
}

/// The formatted source file of the kernel for `spec`, with a header naming `command`.
pub fn kernel_file(spec: &Spec, command: &str) -> String {
    let body = kernel_tokens(spec, &quote!(::chain_core));
    // Checked-in generated files keep the generator's formatting: rustfmt leaves them.
    let tokens = quote! {
        #![cfg_attr(rustfmt, rustfmt::skip)]
        #![allow(clippy::match_single_binding, clippy::single_match)]
        #body
    };
    let file: syn::File = match syn::parse2(tokens) {
        Ok(f) => f,
        Err(e) => panic!("the generator emitted invalid Rust: {e}"),
    };
    let effects = spec.effects.names();
    let effects = if effects.is_empty() {
        "none".to_string()
    } else {
        effects.join(", ")
    };
    let header = Header {
        command,
        links: spec.links,
        terms: spec.terms,
        effects,
    };
    render_text("kernel_header", KERNEL_HEADER, &header) + &prettyplease::unparse(&file)
}

/// The header of a generated kernel file (`templates/kernel_header.txt`).
const KERNEL_HEADER: &str = include_str!("../templates/kernel_header.txt");

/// What [`KERNEL_HEADER`] says.
#[derive(serde::Serialize)]
struct Header<'a> {
    command: &'a str,
    links: usize,
    terms: usize,
    effects: String,
}

/// Renders one of the generator's text templates (tinytemplate, values written as they
/// are: no HTML escaping). The templates are constants of this crate, covered by its tests,
/// so a failure is a bug here, not bad input.
pub fn render_text<C: serde::Serialize>(
    name: &'static str,
    template: &'static str,
    context: &C,
) -> String {
    let mut tt = tinytemplate::TinyTemplate::new();
    tt.set_default_formatter(&tinytemplate::format_unescaped);
    if let Err(e) = tt.add_template(name, template) {
        panic!("template {name}: {e}");
    }
    match tt.render(name, context) {
        Ok(text) => text,
        Err(e) => panic!("template {name}: {e}"),
    }
}

struct Gen {
    s: Spec,
    core: TokenStream,
}

/// What can be non-zero in one node's elimination, whatever the pivots turn out to be
/// (a conservative symbolic pass over the block's structure). Skipping what is always
/// zero leaves every computed value unchanged: the generic path's operations on those
/// entries add or subtract exact zeros.
struct NodePlan {
    /// Rows that may hold the pivot of each column (the column's own row first).
    candidates: Vec<Vec<usize>>,
    /// Rows eliminated (non-zero multiplier possible) at each column.
    eliminated: Vec<Vec<usize>>,
    /// Columns after the diagonal where each pivot row may be non-zero (U's pattern).
    upper: Vec<Vec<usize>>,
}

impl Gen {
    fn n(&self) -> usize {
        self.s.links
    }
    fn m(&self) -> usize {
        self.s.terms
    }
    /// Position coefficients per node, M + 3.
    fn pl(&self) -> usize {
        self.s.terms + 3
    }
    /// Force coefficients per node, M + 1.
    fn fl(&self) -> usize {
        self.s.terms + 1
    }

    fn kernel(&self) -> TokenStream {
        let core = &self.core;
        let ty = format_ident!("{}", self.s.type_name());
        let n = self.n();
        let m = self.m();
        let nn = lit(n + 1);
        let fl = lit(self.fl());
        let xlen = lit((n + 1) * self.pl());
        let hlen = lit((n + 1) * self.fl());
        let qlen = lit(n * self.fl());
        let name = format!("generated {}", self.s.module_name());
        let nlit = lit(n);
        let nl = lit(n);
        let pl = lit(self.pl());
        let mlit = lit(m);
        let doc = format!(
            " Generated kernel for N = {n} links and M = {m} terms (effects: {}). It implements the generic kernel's arithmetic for these sizes only; positions are in metres, forces in the kernel's scaled units (T^2 C / R, see `chain_core::kernel`), and the pin-force convention is the seed's: link k carries +(H_{{k+1}}, V_{{k+1}}) at node k+1 and -(H_k, V_k) at node k.",
            if self.s.effects.names().is_empty() {
                "none".to_string()
            } else {
                self.s.effects.names().join(", ")
            }
        );
        let factor_fns: Vec<TokenStream> = (0..=n).map(|k| self.factor_node(k)).collect();
        let factor_calls = self.factor_calls();
        let common = self.kernel_common(&name);
        let order_fns: Vec<TokenStream> = (0..=m).map(|j| self.order(j)).collect();
        let (load_args, load_params) = self.load_args();
        let order_calls: Vec<TokenStream> = (0..=m)
            .map(|j| {
                let f = format_ident!("order_{}", j);
                quote!(self.#f(x, y, h, v, #load_args &dirs, a, t2, gravity, mu);)
            })
            .collect();
        let _ = load_params;
        let loads_check = if self.s.effects.loads {
            quote! {
                let q: &[f64; #qlen] = s.q.try_into().map_err(|_| shape)?;
                let p: &[f64; #qlen] = s.p.try_into().map_err(|_| shape)?;
            }
        } else {
            quote!()
        };
        let dirs: Vec<TokenStream> = (0..n)
            .map(|l| {
                let (i0, i1) = (lit(l * self.pl()), lit((l + 1) * self.pl()));
                let li = lit(l);
                quote!(dirs[#li] = [(x[#i1] - x[#i0]) * inv_a, (y[#i1] - y[#i0]) * inv_a];)
            })
            .collect();
        let first_diffs: Vec<TokenStream> = (0..n)
            .flat_map(|l| {
                (0..2).map(move |i| {
                    let (ll, il, i1, i0) = (
                        lit(l),
                        lit(i),
                        lit((l + 1) * self.pl() + i),
                        lit(l * self.pl() + i),
                    );
                    quote! {
                        self.da[#ll][#il] = x[#i1] - x[#i0];
                        self.db[#ll][#il] = y[#i1] - y[#i0];
                    }
                })
            })
            .collect();
        let end_acc = self.end_accelerations();
        quote! {
            #[doc = #doc]
            #[derive(Clone, Debug)]
            pub struct #ty {
                /// Block of each node after elimination (`chain_core::block::Step::a`).
                a: [[[f64; 8]; 6]; #nn],
                /// Multipliers of each node's elimination.
                l: [[[f64; 4]; 6]; #nn],
                /// Pivot row chosen at each column of each node.
                piv: [[usize; 4]; #nn],
                /// Reciprocals of U's diagonal.
                inv: [[f64; 4]; #nn],
                /// Second-derivative coefficients X_{kr}, Y_{kr} of every node.
                ax: [[f64; #fl]; #nn],
                ay: [[f64; #fl]; #nn],
                /// Link differences dA_{li}, dB_{li} of the orders known so far.
                da: [[f64; #pl]; #nl],
                db: [[f64; #pl]; #nl],
                /// Effective forces Fx_{lr}, Fy_{lr} at each link's far node.
                fx: [[f64; #fl]; #nl],
                fy: [[f64; #fl]; #nl],
            }

            impl #ty {
                /// Number of links N.
                pub const LINKS: usize = #nlit;
                /// Number of orders M.
                pub const TERMS: usize = #mlit;
                /// Length of each position-coefficient buffer, (N + 1)(M + 3).
                pub const X_LEN: usize = #xlen;
                /// Length of each force-coefficient buffer, (N + 1)(M + 1).
                pub const H_LEN: usize = #hlen;

                /// A kernel with zeroed buffers; it allocates nothing, ever.
                pub const fn new() -> Self {
                    Self {
                        a: [[[0.0; 8]; 6]; #nn],
                        l: [[[0.0; 4]; 6]; #nn],
                        piv: [[0; 4]; #nn],
                        inv: [[0.0; 4]; #nn],
                        ax: [[0.0; #fl]; #nn],
                        ay: [[0.0; #fl]; #nn],
                        da: [[0.0; #pl]; #nl],
                        db: [[0.0; #pl]; #nl],
                        fx: [[0.0; #fl]; #nl],
                        fy: [[0.0; #fl]; #nl],
                    }
                }

                #(#factor_fns)*
                #(#order_fns)*
            }

            impl Default for #ty {
                fn default() -> Self {
                    Self::new()
                }
            }

            impl #core::kernel::Kernel for #ty {
                type Shape = #core::kernel::Fixed<#nlit, #mlit>;
                #common
                fn solve(
                    &mut self,
                    c: &#core::kernel::LinkConstants,
                    s: #core::kernel::SeriesMut<'_>,
                ) -> Result<(), #core::kernel::KernelError> {
                    let shape = #core::kernel::KernelError::Shape { links: #nlit, terms: #mlit };
                    let x: &mut [f64; #xlen] = s.x.try_into().map_err(|_| shape)?;
                    let y: &mut [f64; #xlen] = s.y.try_into().map_err(|_| shape)?;
                    let h: &mut [f64; #hlen] = s.h.try_into().map_err(|_| shape)?;
                    let v: &mut [f64; #hlen] = s.v.try_into().map_err(|_| shape)?;
                    #loads_check
                    let a = c.link_length;
                    let inv_a = 1.0 / a;
                    let t2 = s.step * s.step;
                    let gravity = c.gravity;
                    let mu = c.mass_per_length;
                    let mut dirs = [[0.0f64; 2]; #nlit];
                    #(#dirs)*
                    #(#factor_calls)*
                    #(#end_acc)*
                    #(#first_diffs)*
                    #(#order_calls)*
                    Ok(())
                }
            }
        }
    }

    /// The prescribed ends' second-derivative coefficients X, Y of every order (Eq. 28).
    fn end_accelerations(&self) -> Vec<TokenStream> {
        let (n, m) = (self.n(), self.m());
        [0, n]
            .iter()
            .filter(|&&k| self.node_kind(k) == chain_core::effect_terms::NodeKind::Prescribed)
            .flat_map(|&k| {
                (0..=m).map(move |j| {
                    let (kl, jl, xi, ph) = (lit(k), lit(j), lit(k * self.pl() + j + 2), phi2(j));
                    quote! {
                        self.ax[#kl][#jl] = #ph * x[#xi];
                        self.ay[#kl][#jl] = #ph * y[#xi];
                    }
                })
            })
            .collect()
    }

    /// The calls of the node factorisations, in order.
    fn factor_calls(&self) -> Vec<TokenStream> {
        (0..=self.n())
            .map(|k| {
                let f = format_ident!("factor_node_{}", k);
                quote!(self.#f(&dirs)?;)
            })
            .collect()
    }

    /// The `Kernel` methods every generated kernel has alike: sizes, name and the pivot
    /// ratio (`chain_core::block::BlockLu::pivot_ratio`: every pivot's reciprocal).
    fn kernel_common(&self, name: &str) -> TokenStream {
        let core = &self.core;
        let (nl, ml) = (lit(self.n()), lit(self.m()));
        let pivot_terms = (0..=self.n()).flat_map(|k| {
            (0..self.s.width(k)).map(move |c| {
                let (kl, cl) = (lit(k), lit(c));
                quote! {
                    let r = self.inv[#kl][#cl].abs();
                    lo = lo.min(r);
                    hi = hi.max(r);
                }
            })
        });
        quote! {
            fn shape(&self) -> Self::Shape {
                #core::kernel::Fixed
            }
            fn links(&self) -> usize {
                #nl
            }
            fn terms(&self) -> usize {
                #ml
            }
            fn engine(&self) -> &str {
                #name
            }
            fn pivot_ratio(&self) -> f64 {
                let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
                #(#pivot_terms)*
                hi / lo
            }
        }
    }

    /// Arguments and parameters for the load series, when the effect is on.
    fn load_args(&self) -> (TokenStream, TokenStream) {
        if self.s.effects.loads {
            let qlen = lit(self.n() * self.fl());
            (quote!(q, p,), quote!(q: &[f64; #qlen], p: &[f64; #qlen],))
        } else {
            (quote!(), quote!())
        }
    }

    /// Non-zero structure of link l's rows: the entries [`Gen::link_cells`] fills.
    fn link_pattern(&self, l: usize) -> [[bool; 8]; 4] {
        if self.s.effects.beyond_seed() {
            return self.effect_pattern(l);
        }
        let cells = self.link_cells(l);
        let mut p = [[false; 8]; 4];
        for (r, row) in cells.iter().enumerate() {
            for (j, cell) in row.iter().enumerate() {
                p[r][j] = cell.is_some();
            }
        }
        p
    }

    /// The symbolic elimination of node k's block (`chain_core::block::eliminate`).
    fn plan(&self, k: usize) -> NodePlan {
        let rows = self.s.rows(k);
        let width = self.s.width(k);
        let cols = width + self.s.next(k);
        let carried = if k == 0 { 0 } else { 2 };
        let mut pat = vec![[false; 8]; rows];
        for row in pat.iter_mut().take(carried) {
            for cell in row.iter_mut().take(width) {
                *cell = true;
            }
        }
        if k < self.n() {
            for (r, row) in self.link_pattern(k).iter().enumerate() {
                pat[carried + r] = *row;
            }
        }
        let mut plan = NodePlan {
            candidates: Vec::new(),
            eliminated: Vec::new(),
            upper: Vec::new(),
        };
        for c in 0..width {
            let mut cand = vec![c];
            cand.extend((c + 1..rows).filter(|&r| pat[r][c]));
            // Any candidate may become the pivot row: each of them may then hold what
            // any other held.
            let mut union = [false; 8];
            for &r in &cand {
                for j in 0..8 {
                    union[j] |= pat[r][j];
                }
            }
            for &r in &cand {
                pat[r] = union;
            }
            let pivot: Vec<usize> = (c + 1..cols).filter(|&j| pat[c][j]).collect();
            let elim: Vec<usize> = (c + 1..rows).filter(|&r| pat[r][c]).collect();
            for &r in &elim {
                for &j in &pivot {
                    pat[r][j] = true;
                }
                pat[r][c] = false;
            }
            plan.upper.push(pivot);
            plan.candidates.push(cand);
            plan.eliminated.push(elim);
        }
        plan
    }

    /// The entries of link l's rows (`chain_core::kernel::link_block`) that are not
    /// structurally zero, as expressions of the link's direction cosines (c, s).
    fn link_cells(&self, l: usize) -> Vec<Vec<Option<TokenStream>>> {
        let n = self.n();
        let w = self.s.width(l);
        let mut cells: Vec<Vec<Option<TokenStream>>> =
            (0..4).map(|_| (0..8).map(|_| None).collect()).collect();
        cells[0][0] = Some(quote!(-1.0));
        cells[0][w] = Some(quote!(1.0));
        cells[1][1] = Some(quote!(-1.0));
        cells[1][w + 1] = Some(quote!(1.0));
        cells[2][w] = Some(quote!(s));
        cells[2][w + 1] = Some(quote!(-c));
        if l > 0 {
            cells[0][2] = Some(quote!(-0.5));
            cells[1][3] = Some(quote!(-0.5));
            cells[2][2] = Some(quote!(-s * (1.0 / 6.0)));
            cells[2][3] = Some(quote!(c * (1.0 / 6.0)));
            cells[3][2] = Some(quote!(-c));
            cells[3][3] = Some(quote!(-s));
        }
        if l + 1 < n {
            cells[0][w + 2] = Some(quote!(-0.5));
            cells[1][w + 3] = Some(quote!(-0.5));
            cells[2][w + 2] = Some(quote!(-s * (1.0 / 3.0)));
            cells[2][w + 3] = Some(quote!(c * (1.0 / 3.0)));
            cells[3][w + 2] = Some(quote!(c));
            cells[3][w + 3] = Some(quote!(s));
        }
        cells
    }

    /// Link l's rows into node l's block.
    fn link_rows(&self, l: usize) -> TokenStream {
        if self.s.effects.beyond_seed() {
            return self.effect_link_rows(l);
        }
        let carried = if l == 0 { 0 } else { 2 };
        let k = lit(l);
        let cells: Vec<Vec<TokenStream>> = self
            .link_cells(l)
            .into_iter()
            .map(|row| {
                row.into_iter()
                    .map(|c| c.unwrap_or_else(|| quote!(0.0)))
                    .collect()
            })
            .collect();
        let rows = cells.iter().enumerate().map(|(r, row)| {
            let ri = lit(carried + r);
            quote!(self.a[#k][#ri] = [#(#row),*];)
        });
        quote! {
            let [c, s] = dirs[#k];
            #(#rows)*
        }
    }

    /// Carry of node k - 1's leftover rows, link k's rows and the elimination at node k
    /// (`chain_core::block::{carry, eliminate}`).
    fn factor_node(&self, k: usize) -> TokenStream {
        let core = &self.core;
        let f = format_ident!("factor_node_{}", k);
        let kl = lit(k);
        let mut body = Vec::new();
        if k > 0 {
            let prev = k - 1;
            let pw = self.s.width(prev);
            let carried = self.s.rows(prev) - pw;
            let pl = lit(prev);
            for i in 0..carried {
                let il = lit(i);
                let cells = (0..8).map(|j| {
                    if j < self.s.next(prev) {
                        let (r, c) = (lit(pw + i), lit(pw + j));
                        quote!(self.a[#pl][#r][#c])
                    } else {
                        quote!(0.0)
                    }
                });
                body.push(quote!(self.a[#kl][#il] = [#(#cells),*];));
            }
        }
        if k < self.n() {
            body.push(self.link_rows(k));
        }
        let width = self.s.width(k);
        let node = lit(k + 1);
        let plan = self.plan(k);
        for c in 0..width {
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
            let general = quote! {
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
            };
            match self.link_pivot(k, c, &plan) {
                Some((condition, fast)) => body.push(quote! {
                    if #condition { #fast } else { #general }
                }),
                None => body.push(general),
            }
        }
        let n = lit(self.n());
        let doc = format!(
            " Node {k}: carried rows, link {k}'s rows and elimination of the node's unknowns."
        );
        quote! {
            #[doc = #doc]
            #[allow(unused_mut, unused_assignments)]
            fn #f(&mut self, dirs: &[[f64; 2]; #n]) -> Result<(), #core::kernel::KernelError> {
                let _ = dirs;
                #(#body)*
                Ok(())
            }
        }
    }

    /// Back substitution of rows `rows` of node k's U (`chain_core::block::backward`):
    /// the coupling to the next node first, row by row, then the triangular part from
    /// the last row up, each row's known unknowns from the last computed down.
    fn backward_rows(&self, k: usize, rows: std::ops::Range<usize>) -> TokenStream {
        let kl = lit(k);
        let width = self.s.width(k);
        let next = self.s.next(k);
        let (uk, yk, un) = (
            format_ident!("u{}", k),
            format_ident!("y{}", k),
            format_ident!("u{}", k + 1),
        );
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

    /// Back substitution of rows 0 and 1 of node k's U when they are link k's rows (35a)
    /// and (35b) as set up (their pivots -1, so the reciprocals are -1): the constants of
    /// [`Gen::link_cells`] folded into [`Gen::backward_rows`]' operations, in its order.
    /// A term with a zero coefficient is left out (subtracting an exact zero changes
    /// nothing but, at most, the sign of a zero); a coefficient -0.5 subtracts exactly
    /// -(0.5 u), which is adding 0.5 u.
    fn backward_link_rows(&self, k: usize) -> TokenStream {
        let n = self.n();
        let (uk, yk, un) = (
            format_ident!("u{}", k),
            format_ident!("y{}", k),
            format_ident!("u{}", k + 1),
        );
        // Node k+1's X, Y enter (35a, 35b) only when it is an interior node.
        let next_interior = k + 1 < n;
        let mut out = Vec::new();
        for (c, x) in [(0usize, 2usize), (1, 3)] {
            let pc = format_ident!("p{}", c);
            let (cl, xl) = (lit(c), lit(x));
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
        // Triangular part, last row first: u1 after u3, u0 after u2 (rows 2 and 3 are done).
        for (c, x) in [(1usize, 3usize), (0, 2)] {
            let pc = format_ident!("p{}", c);
            let (cl, xl) = (lit(c), lit(x));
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

    /// At an interior node k, columns 0 (H_k) and 1 (V_k): when both rows that compete
    /// with link k's own row (35a), resp. (35b), hold less than 1 in magnitude there, partial
    /// pivoting picks that row, whose entry is exactly -1 (it is as set up: nothing has
    /// touched it). The elimination is then written with the row's constants folded
    /// (reciprocal -1, so multipliers are exact negatives; a -0.5 entry subtracts exactly
    /// -(0.5 l); zero entries are left out, which changes at most the sign of a zero), in
    /// the order of `chain_core::block::eliminate`. Returns the condition and the fast
    /// branch, or `None` where this does not apply.
    fn link_pivot(
        &self,
        k: usize,
        c: usize,
        plan: &NodePlan,
    ) -> Option<(TokenStream, TokenStream)> {
        let n = self.n();
        if k == 0 || k >= n || c > 1 || self.s.effects.beyond_seed() {
            return None;
        }
        // Rows at column c: the two competitors, then the link row.
        let (competitors, link_row) = if c == 0 { ([0, 1], 2) } else { ([1, 2], 3) };
        let eliminated = if c == 0 { vec![1, 2] } else { vec![2, 3] };
        if plan.candidates[c] != [competitors[0], competitors[1], link_row]
            || plan.eliminated[c] != eliminated
        {
            return None;
        }
        let (kl, cl, ll) = (lit(k), lit(c), lit(link_row));
        let (r0, r1) = (lit(competitors[0]), lit(competitors[1]));
        let w = self.s.width(k);
        // (35a) for c = 0: -0.5 at X_k (col 2), 1 at H_{k+1} (col w), -0.5 at X_{k+1}
        // (col w + 2) when node k+1 is interior; (35b) the same one column on.
        let own = lit(2 + c);
        let far = lit(w + c);
        let far_x = lit(w + 2 + c);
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
        Some((
            quote!(self.a[#kl][#r0][#cl].abs() < 1.0 && self.a[#kl][#r1][#cl].abs() < 1.0),
            quote! {
                self.piv[#kl][#cl] = #ll;
                self.a[#kl].swap(#ll, #cl);
                self.inv[#kl][#cl] = -1.0;
                #(#updates)*
            },
        ))
    }

    /// Forward substitution node by node (`chain_core::block::forward`), from `rhs`.
    fn forward_tokens(&self) -> Vec<TokenStream> {
        let n = self.n();
        let mut forward = Vec::new();
        for k in 0..=n {
            let kl = lit(k);
            let rows = self.s.rows(k);
            let width = self.s.width(k);
            let carried = rows - if k < n { 4 } else { 0 };
            let mut init: Vec<TokenStream> = (0..carried)
                .map(|i| {
                    let il = lit(i);
                    quote!(carried[#il])
                })
                .collect();
            if k < n {
                init.extend((0..4).map(|i| {
                    let ri = lit(4 * k + i);
                    quote!(rhs[#ri])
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
            let yk = format_ident!("y{}", k);
            let ys = (0..width).map(|c| {
                let c = lit(c);
                quote!(b[#c])
            });
            let left = rows - width;
            let carry_out = (0..left).map(|i| {
                let (il, bi) = (lit(i), lit(width + i));
                quote!(carried[#il] = b[#bi];)
            });
            forward.push(quote! {
                let mut b: [f64; #rl] = [#(#init),*];
                #(#steps)*
                let #yk = [#(#ys),*];
                #(#carry_out)*
            });
        }
        forward
    }

    /// Back substitution from the last node (`chain_core::block::backward`), into `u0`,
    /// `u1`, ...; with the seed's link-row fast paths unless the kernel has effects.
    fn backward_tokens(&self) -> Vec<TokenStream> {
        let n = self.n();
        let mut backward = Vec::new();
        for k in (0..=n).rev() {
            let kl = lit(k);
            let width = self.s.width(k);
            let uk = format_ident!("u{}", k);
            let wl = lit(width);
            let general = self.backward_rows(k, 0..width);
            let body = if k < n && !self.s.effects.beyond_seed() {
                // Node 0 always, an interior node when its first two pivots were link k's
                // own rows (35a, 35b): those rows of U are constants (see `link_cells`).
                let fast = self.backward_link_rows(k);
                if k == 0 {
                    quote! { #fast }
                } else {
                    let rest = self.backward_rows(k, 2..width);
                    quote! {
                        if self.piv[#kl][0] == 2 && self.piv[#kl][1] == 3 {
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
            backward.push(quote! {
                let mut #uk = [0.0f64; #wl];
                #body
            });
        }
        backward
    }

    /// Order j: right sides of Eqs. (35a-35c, 37) with the Cauchy products written out,
    /// forward and back substitution through every node's block, and the new coefficients.
    fn order(&self, j: usize) -> TokenStream {
        let n = self.n();
        let pl = self.pl();
        let fl = self.fl();
        let f = format_ident!("order_{}", j);
        let (_, load_params) = self.load_args();
        let weight = self.s.effects.weight;
        let loads = self.s.effects.loads;
        let jl = lit(j);
        let xi = |k: usize, i: usize| lit(k * pl + i);
        let fi = |k: usize, i: usize| lit(k * fl + i);
        let da = |l: usize, i: usize| {
            let (ll, il) = (lit(l), lit(i));
            quote!(self.da[#ll][#il])
        };
        let db = |l: usize, i: usize| {
            let (ll, il) = (lit(l), lit(i));
            quote!(self.db[#ll][#il])
        };
        let mut links = Vec::new();
        for l in 0..n {
            let (k0, k1) = (l, l + 1);
            let (k1l, ll) = (lit(k1), lit(l));
            let rb0 = if weight && j == 0 {
                quote!(t2 * gravity)
            } else {
                quote!(0.0)
            };
            let daj = da(l, j);
            let rc0 = if weight {
                quote!(-t2 * gravity * #daj * half_inv_a)
            } else {
                quote!(0.0)
            };
            let mut stmts = vec![quote! {
                let [cl, sl] = dirs[#ll];
                let mut ra = 0.0f64;
                let mut rb: f64 = #rb0;
                let mut rc: f64 = #rc0;
            }];
            if j > 0 {
                let terms = (0..j).map(|r| {
                    let rl = lit(r);
                    let (dbr, dar) = (db(l, j - r), da(l, j - r));
                    quote! {
                        cauchy += self.fx[#ll][#rl] * #dbr - self.fy[#ll][#rl] * #dar;
                    }
                });
                stmts.push(quote! {
                    let mut cauchy = 0.0f64;
                    #(#terms)*
                    rc -= cauchy * inv_a;
                });
            }
            if loads {
                let qj = fi(l, j);
                let terms = (0..=j).map(|r| {
                    let qr = fi(l, r);
                    let (dbr, dar) = (db(l, j - r), da(l, j - r));
                    quote!(moment += q[#qr] * #dbr + p[#qr] * #dar;)
                });
                stmts.push(quote! {
                    ra -= t2 * q[#qj] * inv_mu;
                    rb += t2 * p[#qj] * inv_mu;
                    let mut moment = 0.0f64;
                    #(#terms)*
                    rc -= t2 * moment * (half_inv_a * inv_mu);
                });
            }
            // `chain_core::kernel::quad_sum`: symmetric pairs once, doubled, then the middle term.
            let pairs = (1..(j + 3) / 2).map(|r| {
                let (d1, d2, e1, e2) = (da(l, r), da(l, j + 2 - r), db(l, r), db(l, j + 2 - r));
                quote!(pairs += #d1 * #d2 + #e1 * #e2;)
            });
            let middle = if j.is_multiple_of(2) {
                let r = j / 2 + 1;
                let (d, e) = (da(l, r), db(l, r));
                quote!(quad += #d * #d + #e * #e;)
            } else {
                quote!()
            };
            let ph = phi2(j);
            stmts.push(quote! {
                let mut pairs = 0.0f64;
                #(#pairs)*
                let mut quad = 2.0 * pairs;
                #middle
                let mut rd = quad * (-#ph * half_inv_a);
            });
            if k0 == 0 {
                stmts.push(quote! {
                    let (xa, ya) = (self.ax[0][#jl], self.ay[0][#jl]);
                    ra += 0.5 * xa;
                    rb += 0.5 * ya;
                    rc += sl * (1.0 / 6.0) * xa - cl * (1.0 / 6.0) * ya;
                    rd += cl * xa + sl * ya;
                });
            }
            if k1 == n {
                stmts.push(quote! {
                    let (xa, ya) = (self.ax[#k1l][#jl], self.ay[#k1l][#jl]);
                    ra += 0.5 * xa;
                    rb += 0.5 * ya;
                    rc += sl * (1.0 / 3.0) * xa - cl * (1.0 / 3.0) * ya;
                    rd -= cl * xa + sl * ya;
                });
            }
            let r0 = lit(4 * l);
            let (r1, r2, r3) = (lit(4 * l + 1), lit(4 * l + 2), lit(4 * l + 3));
            stmts.push(quote! {
                rhs[#r0] = ra;
                rhs[#r1] = rb;
                rhs[#r2] = rc;
                rhs[#r3] = rd;
            });
            links.push(quote!({ #(#stmts)* }));
        }
        let forward = self.forward_tokens();
        let backward = self.backward_tokens();
        // New coefficients.
        let scatter = (0..=n).map(|k| {
            let uk = format_ident!("u{}", k);
            let (hi, kl) = (fi(k, j), lit(k));
            let mut s = quote! {
                h[#hi] = #uk[0];
                v[#hi] = #uk[1];
            };
            if k > 0 && k < n {
                let xi2 = xi(k, j + 2);
                let ph = phi2(j);
                s.extend(quote! {
                    self.ax[#kl][#jl] = #uk[2];
                    self.ay[#kl][#jl] = #uk[3];
                    x[#xi2] = #uk[2] * (1.0 / #ph);
                    y[#xi2] = #uk[3] * (1.0 / #ph);
                });
            }
            s
        });
        // What later orders reuse: effective forces of order j and differences of order j+2.
        let reuse = (0..n).map(|l| {
            let (ll, k0l, k1l) = (lit(l), lit(l), lit(l + 1));
            let h1 = fi(l + 1, j);
            let (i1, i0, i2) = (xi(l + 1, j + 2), xi(l, j + 2), lit(j + 2));
            quote! {
                self.fx[#ll][#jl] = h[#h1] - (2.0 * self.ax[#k1l][#jl] + self.ax[#k0l][#jl]) * (1.0 / 6.0);
                self.fy[#ll][#jl] = v[#h1] - (2.0 * self.ay[#k1l][#jl] + self.ay[#k0l][#jl]) * (1.0 / 6.0);
                self.da[#ll][#i2] = x[#i1] - x[#i0];
                self.db[#ll][#i2] = y[#i1] - y[#i0];
            }
        });
        let xlen = lit((n + 1) * pl);
        let hlen = lit((n + 1) * fl);
        let nlit = lit(n);
        let rhs_len = lit(4 * n);
        let doc = format!(
            " Order j = {j}: the linear system for X_{{k{j}}}, Y_{{k{j}}}, H_{{k{j}}}, V_{{k{j}}}."
        );
        quote! {
            #[doc = #doc]
            #[allow(clippy::too_many_arguments, unused_variables, unused_mut, clippy::eq_op, clippy::identity_op)]
            fn #f(
                &mut self,
                x: &mut [f64; #xlen],
                y: &mut [f64; #xlen],
                h: &mut [f64; #hlen],
                v: &mut [f64; #hlen],
                #load_params
                dirs: &[[f64; 2]; #nlit],
                a: f64,
                t2: f64,
                gravity: f64,
                mu: f64,
            ) {
                // Reciprocals, as `chain_core::kernel::GenericKernel::solve` uses them.
                let inv_a = 1.0 / a;
                let half_inv_a = 0.5 * inv_a;
                let inv_mu = 1.0 / mu;
                let mut rhs = [0.0f64; #rhs_len];
                #(#links)*
                let mut carried = [0.0f64; 2];
                #(#forward)*
                #(#backward)*
                #(#scatter)*
                #(#reuse)*
            }
        }
    }
}
