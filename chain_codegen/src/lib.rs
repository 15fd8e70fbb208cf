//! Generator of fixed-size kernels for the chain's power-series method.
//!
//! For a [`Spec`] (links N, terms M, effects) it emits the Rust source of a kernel that
//! implements `chain_core::kernel::Kernel` for exactly that N and M: fixed-size arrays,
//! every order's Cauchy products (Eqs. 34a-34f) written out with their fixed lengths, the
//! constants phi_{2j} (Eq. 27) folded, and the block elimination along the chain
//! (`chain_core::block`) with each block's fixed shape, so no block outside the chain's
//! staircase is touched and every column is a literal. Where the chain repeats itself the
//! code loops over the links: each order's per-link work (its Cauchy products, the link's
//! right sides) is emitted once and run in a loop over the links, and the elimination of
//! the interior nodes, all alike, once as a loop over them (`nodes`); the ends and the
//! last interior node are written out. The source grows with M, not with N. The emitted
//! code repeats the generic kernel's floating-point operations in the same order, so both
//! give the same numbers.
//!
//! One generator serves the proc-macro (`chain_macros`) and `cargo xtask gen`: a
//! proc-macro crate can export only macros, so the generator is this ordinary library.
//!
//! What every kernel has, the struct with its buffers, the size constants, `new` and the
//! `Kernel` impl around a solve, is emitted in one place (`skeleton`) for both families:
//! the seed's kernels (this file: their solve and orders) and the kernels for effect sets
//! (`effects`: theirs, with one section per effect). Both use the elimination along the
//! chain of `nodes`.
//!
//! A spec in space (`Spec::in_space`, three coordinates per node) gives a kernel in space
//! (`space`): `Kernel<3>` with the arithmetic of `chain_core::space::SpaceKernel`, in the
//! same loop form, over the same elimination of `nodes` at D = 3.

use std::fmt;

mod effects;
mod nodes;
mod skeleton;
mod space;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use skeleton::Skeleton;

/// Largest number of orders M: the runtime's own limit, defined once there.
pub use chain_core::numerics::MAX_TERMS;
/// Largest number of links a kernel is generated for (the source does not grow with N;
/// the kernel's arrays do, (N + 1)(M + 3) coefficients each).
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
    /// Coordinates per node: 2 for a kernel in the plane (`Kernel<2>`), 3 for one in space
    /// (`Kernel<3>`, the arithmetic of `chain_core::space::SpaceKernel`).
    pub dims: usize,
}

/// A spec outside what the generator supports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SpecError {
    Links(usize),
    Terms(usize),
    UnknownEffect(String),
    /// Effects that cannot go together.
    Combination(&'static str),
    /// Coordinates per node other than 2 or 3.
    Dims(usize),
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
            SpecError::Dims(d) => write!(f, "dims must be 2 (the plane) or 3 (space), got {d}"),
        }
    }
}

impl std::error::Error for SpecError {}

impl Spec {
    /// A checked spec of a kernel in the plane.
    pub fn new(links: usize, terms: usize, effects: EffectSet) -> Result<Self, SpecError> {
        Self::with_dims(links, terms, effects, 2)
    }

    /// A checked spec of a kernel in space (D = 3): the seed's effects only (weight and
    /// distributed loads, each optional), as `chain_core::space::SpaceKernel` has them.
    pub fn in_space(links: usize, terms: usize, effects: EffectSet) -> Result<Self, SpecError> {
        Self::with_dims(links, terms, effects, 3)
    }

    /// A checked spec for `dims` coordinates per node (2 or 3).
    pub fn with_dims(
        links: usize,
        terms: usize,
        effects: EffectSet,
        dims: usize,
    ) -> Result<Self, SpecError> {
        if dims != 2 && dims != 3 {
            return Err(SpecError::Dims(dims));
        }
        if dims == 3 && effects.beyond_seed() {
            return Err(SpecError::Combination(
                "beyond the seed's (weight, loads) have no kernel in space",
            ));
        }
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
        if effects.seabed && (effects.free_left || effects.free_right) {
            return Err(SpecError::Combination(
                "seabed with a free end: the effects kernel has it, no generated kernel",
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
            dims,
        })
    }

    /// Whether the kernel is one in space (`Kernel<3>`).
    pub fn is_in_space(&self) -> bool {
        self.dims == 3
    }

    /// Module name of the kernel, e.g. `n10_m5_weight` (`space_n10_m5_weight` in space).
    pub fn module_name(&self) -> String {
        let prefix = if self.is_in_space() { "space_" } else { "" };
        let mut s = format!("{prefix}n{}_m{}", self.links, self.terms);
        for e in self.effects.names() {
            s.push('_');
            s.push_str(e);
        }
        s
    }

    /// Type name of the kernel, e.g. `KernelN10M5Weight` (`SpaceKernelN10M5Weight` in
    /// space).
    pub fn type_name(&self) -> String {
        let prefix = if self.is_in_space() { "Space" } else { "" };
        let mut s = format!("{prefix}KernelN{}M{}", self.links, self.terms);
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

    /// Unknowns of node k: D at the ends, 2D inside (as `chain_core::block::Dim::node_width`).
    fn width(&self, k: usize) -> usize {
        if k == 0 || k == self.links {
            self.dims
        } else {
            2 * self.dims
        }
    }

    /// Rows of node k's block: carried rows (D) and the link's rows (2D).
    fn rows(&self, k: usize) -> usize {
        if k == 0 {
            2 * self.dims
        } else if k < self.links {
            3 * self.dims
        } else {
            self.dims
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
    if spec.is_in_space() {
        g.space_kernel()
    } else if spec.effects.beyond_seed() {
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
        space: spec.is_in_space(),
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
    /// A kernel in space (three coordinates per node).
    space: bool,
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

    /// The seed's kernel (a uniform chain, its weight and the distributed loads): the
    /// shared skeleton ([`Gen::skeleton`]) with the seed's solve and orders.
    fn kernel(&self) -> TokenStream {
        let orders = (0..=self.m()).map(|j| self.order(j));
        self.skeleton(Skeleton {
            doc: self.seed_doc(),
            buffer_docs: true,
            fields: quote!(),
            zeros: quote!(),
            new_doc: quote! {
                /// A kernel with zeroed buffers; it allocates nothing, ever.
            },
            allow: quote!(),
            setup: quote!(),
            orders: quote!(#(#orders)*),
            solve_allow: quote!(),
            constants: format_ident!("c"),
            solve: self.seed_solve(),
            impact: quote!(),
            after: quote!(),
        })
    }

    /// The seed kernel's doc comment: its sizes, effects, units and pin-force convention.
    fn seed_doc(&self) -> String {
        let (n, m) = (self.n(), self.m());
        format!(
            " Generated kernel for N = {n} links and M = {m} terms (effects: {}). It implements the generic kernel's arithmetic for these sizes only; positions are in metres, forces in the kernel's scaled units (T^2 C / R, see `chain_core::kernel`), and the pin-force convention is the seed's: link k carries +(H_{{k+1}}, V_{{k+1}}) at node k+1 and -(H_k, V_k) at node k.",
            if self.s.effects.names().is_empty() {
                "none".to_string()
            } else {
                self.s.effects.names().join(", ")
            }
        )
    }

    /// `Kernel::solve`'s body for the seed (`chain_core::kernel::GenericKernel::solve`): the
    /// load series, the factorised matrix ([`Gen::seed_matrix`]), the prescribed ends'
    /// accelerations of every order (Eq. 28), the known link differences, order 0's right
    /// sides link by link, then the orders 0..=M in turn.
    fn seed_solve(&self) -> TokenStream {
        let (n, m) = (self.n(), self.m());
        let nl = lit(n);
        let qlen = lit(n * self.fl());
        let (load_args, _) = self.load_args();
        // Orders above `terms` are left to the caller (`Kernel::solve_terms`).
        let order_calls = (0..=m).map(|j| {
            let f = format_ident!("order_{}", j);
            let call = quote!(self.#f(x, y, h, v, #load_args &dirs, t2, gravity, inv_a, half_inv_a, inv_mu););
            if j == 0 {
                call
            } else {
                let jl = lit(j);
                quote!(if terms >= #jl { #call })
            }
        });
        let loads_check = if self.s.effects.loads {
            quote! {
                let q: &[f64; #qlen] = s.load[0].try_into().map_err(|_| shape)?;
                let p: &[f64; #qlen] = s.load[1].try_into().map_err(|_| shape)?;
            }
        } else {
            quote!()
        };
        let matrix = self.seed_matrix();
        let end_acc = self.end_accelerations();
        let differences = self.first_differences();
        quote! {
            #loads_check
            #matrix
            #(#end_acc)*
            #differences
            // Reciprocals, as `chain_core::kernel::GenericKernel::solve` uses them.
            let half_inv_a = 0.5 * inv_a;
            let inv_mu = 1.0 / mu;
            for l in 0..#nl {
                self.rhs_0(l, &dirs, #load_args t2, gravity, inv_a, half_inv_a, inv_mu);
            }
            #(#order_calls)*
        }
    }

    /// The matrix of Eqs. (35a-35c, 37) of the subinterval: the chain's constants, the
    /// links' direction cosines c_k, s_k at its start, and the matrix for them factorised.
    fn seed_matrix(&self) -> TokenStream {
        let (nl, pl) = (lit(self.n()), lit(self.pl()));
        quote! {
            let a = c.link_length;
            let inv_a = 1.0 / a;
            let t2 = s.step * s.step;
            let gravity = c.gravity;
            let mu = c.mass_per_length;
            let mut dirs = [[0.0f64; 2]; #nl];
            for l in 0..#nl {
                dirs[l] = [
                    (x[(l + 1) * #pl] - x[l * #pl]) * inv_a,
                    (y[(l + 1) * #pl] - y[l * #pl]) * inv_a,
                ];
            }
            self.factor(&dirs)?;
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

    /// Arguments and parameters for the load series, when the effect is on.
    fn load_args(&self) -> (TokenStream, TokenStream) {
        if self.s.effects.loads {
            let qlen = lit(self.n() * self.fl());
            (quote!(q, p,), quote!(q: &[f64; #qlen], p: &[f64; #qlen],))
        } else {
            (quote!(), quote!())
        }
    }

    /// Non-zero structure of link l's rows (2D rows of 4D columns): the entries
    /// [`Gen::link_cells`] fills, an effect set's pattern, or in space the pattern of
    /// `chain_core::space::link_rows`.
    fn link_pattern(&self, l: usize) -> Vec<Vec<bool>> {
        if self.s.is_in_space() {
            return self.space_pattern(l);
        }
        if self.s.effects.beyond_seed() {
            return self.effect_pattern(l).iter().map(|r| r.to_vec()).collect();
        }
        self.link_cells(l)
            .iter()
            .map(|row| row.iter().map(Option::is_some).collect())
            .collect()
    }

    /// The symbolic elimination of node k's block (`chain_core::block::eliminate`).
    fn plan(&self, k: usize) -> NodePlan {
        let rows = self.s.rows(k);
        let width = self.s.width(k);
        let cols = width + self.s.next(k);
        let d = self.s.dims;
        let carried = if k == 0 { 0 } else { d };
        let mut pat = vec![vec![false; 4 * d]; rows];
        for row in pat.iter_mut().take(carried) {
            for cell in row.iter_mut().take(width) {
                *cell = true;
            }
        }
        if k < self.n() {
            for (r, row) in self.link_pattern(k).into_iter().enumerate() {
                pat[carried + r] = row;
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
            let mut union = vec![false; 4 * d];
            for &r in &cand {
                for j in 0..4 * d {
                    union[j] |= pat[r][j];
                }
            }
            for &r in &cand {
                pat[r] = union.clone();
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

    /// Link k's rows into node k's block (after the rows carried into it).
    pub(crate) fn link_rows(&self, at: nodes::At) -> TokenStream {
        if self.s.is_in_space() {
            return self.space_link_rows(at);
        }
        if self.s.effects.beyond_seed() {
            return self.effect_link_rows(at);
        }
        let l = self.node_of(at);
        let carried = if l == 0 { 0 } else { 2 };
        let k = self.idx(at, 0);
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

    /// dA_{li} of the link `l` at hand, the difference of its nodes' coefficients of order i.
    fn da(&self, i: usize) -> TokenStream {
        let il = lit(i);
        quote!(self.da[l][#il])
    }

    /// dB_{li} of the link `l` at hand.
    fn db(&self, i: usize) -> TokenStream {
        let il = lit(i);
        quote!(self.db[l][#il])
    }

    /// Order j of the seed: link l's right sides ([`Gen::link_rhs_fn`]) and the order's
    /// solve ([`Gen::order_fn`]).
    fn order(&self, j: usize) -> TokenStream {
        let rhs = self.link_rhs_fn(j);
        let solve = self.order_fn(j);
        quote! {
            #rhs
            #solve
        }
    }

    /// `rhs_j`: link l's right sides of Eqs. (35a-35c, 37) at order j into `self.rhs`, the
    /// terms of [`Gen::link_rhs`].
    fn link_rhs_fn(&self, j: usize) -> TokenStream {
        let nl = lit(self.n());
        let (_, load_params) = self.load_args();
        let rhs_f = format_ident!("rhs_{}", j);
        let terms = self.link_rhs(j);
        let rhs_doc = format!(
            " Link l's right sides of Eqs. (35a-35c, 37) at order j = {j} into `self.rhs`: the weight and load terms, the known parts of the Cauchy products (34a-34f) and, at the end links, the prescribed ends' accelerations."
        );
        quote! {
            #[doc = #rhs_doc]
            #[inline(always)]
            #[allow(clippy::too_many_arguments, unused_variables, unused_mut, clippy::eq_op, clippy::identity_op, clippy::erasing_op)]
            fn #rhs_f(
                &mut self,
                l: usize,
                dirs: &[[f64; 2]; #nl],
                #load_params
                t2: f64,
                gravity: f64,
                inv_a: f64,
                half_inv_a: f64,
                inv_mu: f64,
            ) {
                #terms
            }
        }
    }

    /// Link l's right sides ra (35a), rb (35b), rc (35c), rd (37) at order j, term by term
    /// in the generic kernel's order: the weight's, the pin forces' known Cauchy products,
    /// the loads', the constraint's quadratic sum, the prescribed ends' accelerations.
    fn link_rhs(&self, j: usize) -> TokenStream {
        let weight = self.seed_weight_terms(j);
        let pin_forces = self.pin_force_products(j);
        let loads = self.seed_load_terms(j);
        let constraint = self.constraint_terms(j);
        let ends = self.seed_end_terms(j);
        quote! {
            #weight
            #pin_forces
            #loads
            #constraint
            #ends
            self.rhs[4 * l] = ra;
            self.rhs[4 * l + 1] = rb;
            self.rhs[4 * l + 2] = rc;
            self.rhs[4 * l + 3] = rd;
        }
    }

    /// The weight's terms of link l at order j, with which its right sides start: T^2 g in
    /// (35b) at order 0 and -T^2 g dA_{lj} / (2a) in (35c); zeros without the weight.
    fn seed_weight_terms(&self, j: usize) -> TokenStream {
        let weight = self.s.effects.weight;
        let rb0 = if weight && j == 0 {
            quote!(t2 * gravity)
        } else {
            quote!(0.0)
        };
        let daj = self.da(j);
        let rc0 = if weight {
            quote!(-t2 * gravity * #daj * half_inv_a)
        } else {
            quote!(0.0)
        };
        quote! {
            let [cl, sl] = dirs[l];
            let mut ra = 0.0f64;
            let mut rb: f64 = #rb0;
            let mut rc: f64 = #rc0;
        }
    }

    /// The known part of the pin forces' Cauchy products in (35c) at order j > 0 (Eqs.
    /// 34a-34d): -(1/a) sum_{r<j} (Fx_{lr} dB_{l,j-r} - Fy_{lr} dA_{l,j-r}); none at order 0.
    fn pin_force_products(&self, j: usize) -> TokenStream {
        if j == 0 {
            return quote!();
        }
        let terms = (0..j).map(|r| {
            let rl = lit(r);
            let (dbr, dar) = (self.db(j - r), self.da(j - r));
            quote! {
                cauchy += self.fx[l][#rl] * #dbr - self.fy[l][#rl] * #dar;
            }
        });
        quote! {
            let mut cauchy = 0.0f64;
            #(#terms)*
            rc -= cauchy * inv_a;
        }
    }

    /// The distributed loads' terms of link l at order j: -T^2 q_{lj} / mu in (35a),
    /// T^2 p_{lj} / mu in (35b) and the moment -T^2 M_{lj} / (R a) in (35c), its sum
    /// (Eq. 10b; 34e-34f) written out; none without the loads.
    fn seed_load_terms(&self, j: usize) -> TokenStream {
        if !self.s.effects.loads {
            return quote!();
        }
        let (jl, fll) = (lit(j), lit(self.fl()));
        let terms = (0..=j).map(|r| {
            let rl = lit(r);
            let (dbr, dar) = (self.db(j - r), self.da(j - r));
            quote!(moment += q[l * #fll + #rl] * #dbr + p[l * #fll + #rl] * #dar;)
        });
        quote! {
            ra -= t2 * q[l * #fll + #jl] * inv_mu;
            rb += t2 * p[l * #fll + #jl] * inv_mu;
            let mut moment = 0.0f64;
            #(#terms)*
            rc -= t2 * moment * (half_inv_a * inv_mu);
        }
    }

    /// The constraint's right side rd (37) at order j: -(phi_{2j} / 2a) sum_{r=1}^{j+1}
    /// (dA_r dA_{j+2-r} + dB_r dB_{j+2-r}), the sum as `chain_core::kernel::quad_sum` forms
    /// it (symmetric pairs once, doubled, then the middle term).
    fn constraint_terms(&self, j: usize) -> TokenStream {
        let pairs = (1..(j + 3) / 2).map(|r| {
            let (d1, d2, e1, e2) = (
                self.da(r),
                self.da(j + 2 - r),
                self.db(r),
                self.db(j + 2 - r),
            );
            quote!(pairs += #d1 * #d2 + #e1 * #e2;)
        });
        let middle = if j.is_multiple_of(2) {
            let r = j / 2 + 1;
            let (d, e) = (self.da(r), self.db(r));
            quote!(quad += #d * #d + #e * #e;)
        } else {
            quote!()
        };
        let ph = phi2(j);
        quote! {
            let mut pairs = 0.0f64;
            #(#pairs)*
            let mut quad = 2.0 * pairs;
            #middle
            let mut rd = quad * (-#ph * half_inv_a);
        }
    }

    /// The prescribed ends' accelerations X, Y of order j (Eq. 28), known, moved to the
    /// right sides of the first link (node 0) and of the last (node N) in (35a-35c, 37).
    fn seed_end_terms(&self, j: usize) -> TokenStream {
        let jl = lit(j);
        let (nl, last) = (lit(self.n()), lit(self.n() - 1));
        quote! {
            if l == 0 {
                let (xa, ya) = (self.ax[0][#jl], self.ay[0][#jl]);
                ra += 0.5 * xa;
                rb += 0.5 * ya;
                rc += sl * (1.0 / 6.0) * xa - cl * (1.0 / 6.0) * ya;
                rd += cl * xa + sl * ya;
            }
            if l == #last {
                let (xa, ya) = (self.ax[#nl][#jl], self.ay[#nl][#jl]);
                ra += 0.5 * xa;
                rb += 0.5 * ya;
                rc += sl * (1.0 / 3.0) * xa - cl * (1.0 / 3.0) * ya;
                rd -= cl * xa + sl * ya;
            }
        }
    }

    /// `order_j`: the linear system of order j for X_{kj}, Y_{kj}, H_{kj}, V_{kj} from its
    /// right sides in `self.rhs`: the forward substitution, then the back substitution from
    /// the last node, each node's new coefficients ([`Gen::order_node`]) as it reaches them.
    fn order_fn(&self, j: usize) -> TokenStream {
        let n = self.n();
        let f = format_ident!("order_{}", j);
        let (_, load_params) = self.load_args();
        let nl = lit(n);
        let sweep = self.backward_sweep(&|at| self.order_node(at, j));
        let xlen = lit((n + 1) * self.pl());
        let hlen = lit((n + 1) * self.fl());
        let doc = format!(
            " Order j = {j}: the linear system for X_{{k{j}}}, Y_{{k{j}}}, H_{{k{j}}}, V_{{k{j}}}, from its right sides in `self.rhs`; the right sides of order j + 1 are computed link by link as the back substitution reaches them."
        );
        quote! {
            #[doc = #doc]
            #[allow(clippy::too_many_arguments, unused_variables, unused_mut, clippy::eq_op, clippy::identity_op, clippy::erasing_op)]
            fn #f(
                &mut self,
                x: &mut [f64; #xlen],
                y: &mut [f64; #xlen],
                h: &mut [f64; #hlen],
                v: &mut [f64; #hlen],
                #load_params
                dirs: &[[f64; 2]; #nl],
                t2: f64,
                gravity: f64,
                inv_a: f64,
                half_inv_a: f64,
                inv_mu: f64,
            ) {
                self.forward();
                #sweep
            }
        }
    }

    /// Node k's new coefficients of order j as soon as the back substitution has its
    /// unknowns `u`: its pin force H_{kj}, V_{kj}; at an interior node its accelerations
    /// X_{kj}, Y_{kj} and the positions' coefficients A_{k,j+2} = X_{kj} / phi_{2j},
    /// B_{k,j+2} = Y_{kj} / phi_{2j} (Eq. 28); then link k's ([`Gen::link_reuse`]).
    fn order_node(&self, at: nodes::At, j: usize) -> TokenStream {
        let n = self.n();
        let k = self.node_of(at);
        let (hi, kl) = (self.flat(at, self.fl(), j), self.idx(at, 0));
        let (jl, ph) = (lit(j), phi2(j));
        let mut s = quote! {
            h[#hi] = u[0];
            v[#hi] = u[1];
        };
        if k > 0 && k < n {
            let xi2 = self.flat(at, self.pl(), j + 2);
            s.extend(quote! {
                self.ax[#kl][#jl] = u[2];
                self.ay[#kl][#jl] = u[3];
                x[#xi2] = u[2] * (1.0 / #ph);
                y[#xi2] = u[3] * (1.0 / #ph);
            });
        }
        if k < n {
            s.extend(self.link_reuse(at, j));
        }
        s
    }

    /// For link k, once nodes k and k+1 are known at order j, what later orders reuse: the
    /// effective forces Fx_{kj}, Fy_{kj} at its far node (35c), its differences dA_{k,j+2},
    /// dB_{k,j+2}, and its right sides of order j + 1.
    fn link_reuse(&self, at: nodes::At, j: usize) -> TokenStream {
        let kl = self.idx(at, 0);
        let (jl, j2) = (lit(j), lit(j + 2));
        let (pll, fll) = (lit(self.pl()), lit(self.fl()));
        let (load_args, _) = self.load_args();
        let next_rhs = if j < self.m() {
            let g = format_ident!("rhs_{}", j + 1);
            quote!(self.#g(l, dirs, #load_args t2, gravity, inv_a, half_inv_a, inv_mu);)
        } else {
            quote!()
        };
        quote! {
            let l = #kl;
            self.fx[l][#jl] = h[(l + 1) * #fll + #jl] - (2.0 * self.ax[l + 1][#jl] + self.ax[l][#jl]) * (1.0 / 6.0);
            self.fy[l][#jl] = v[(l + 1) * #fll + #jl] - (2.0 * self.ay[l + 1][#jl] + self.ay[l][#jl]) * (1.0 / 6.0);
            self.da[l][#j2] = x[(l + 1) * #pll + #j2] - x[l * #pll + #j2];
            self.db[l][#j2] = y[(l + 1) * #pll + #j2] - y[l * #pll + #j2];
            #next_rhs
        }
    }
}
