//! Kernels for effect sets: the arithmetic of `chain_core::effects::EffectKernel` for one
//! N, M and set of effects, with only those effects' code.
//!
//! The chain's constants (each link's length and mass, weights, uplifts, added masses,
//! drag coefficients, point bodies) are run-time data set once with `set_params` from
//! `chain_core::effect_terms::EffectParams`, so one kernel serves every chain of its size
//! and effect set. Each effect's terms are calls to `chain_core::effect_terms`, the
//! functions the hand-written effects kernel calls, in the same order: both give the same
//! numbers (up to the sign of an exact zero, where an effect that is off would add one).
//! The block elimination is the one of the seed's kernels ([`super::Gen::factor_fn`],
//! forward and back substitution) over the effects' non-zero pattern, evaluated at
//! generation time from `chain_core::effect_terms::link_rows`; the seed's link-row fast
//! paths are left out (their constant entries do not hold with effects).
//!
//! The kernel's parts come first: the link rows of the matrix, the kernel in the shared
//! skeleton ([`Gen::effect_kernel`]), its state, `set_params`, solve and matrix, each
//! order with its right sides, new coefficients and effective forces. Each effect's code
//! then comes from its own functions, one section per effect (weight, loads, points, free
//! ends, buoyancy, added mass, drag, seabed), each returning what the kernel has with the
//! effect off (nothing, or a zero) as well as on: an effect added to the generator gets
//! its section and one call in each part it contributes to, where the effects kernel adds
//! its terms.

use chain_core::effect_terms::{LinkCoefficients, NodeKind};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::nodes::At;
use super::skeleton::Skeleton;
use super::{Gen, lit, phi2};

/// What an effect adds to a kernel's state: its fields in the struct, their zeros in
/// `new`, and their values from `chain_core::effect_terms::EffectParams` in `set_params`.
#[derive(Default)]
struct State {
    fields: TokenStream,
    zeros: TokenStream,
    params: TokenStream,
}

impl State {
    /// Appends `other`'s fields, zeros and parameters after this state's.
    fn push(&mut self, other: State) {
        self.fields.extend(other.fields);
        self.zeros.extend(other.zeros);
        self.params.extend(other.params);
    }
}

impl Gen {
    /// The kind of node k in this kernel.
    pub(crate) fn node_kind(&self, k: usize) -> NodeKind {
        let e = &self.s.effects;
        if (k == 0 && e.free_left) || (k == self.n() && e.free_right) {
            NodeKind::Free
        } else if k == 0 || k == self.n() {
            NodeKind::Prescribed
        } else {
            NodeKind::Interior
        }
    }

    fn kind_tokens(&self, k: usize) -> TokenStream {
        let core = &self.core;
        match self.node_kind(k) {
            NodeKind::Free => quote!(#core::effect_terms::NodeKind::Free),
            NodeKind::Prescribed => quote!(#core::effect_terms::NodeKind::Prescribed),
            NodeKind::Interior => quote!(#core::effect_terms::NodeKind::Interior),
        }
    }

    /// Non-zero pattern of link l's rows with this kernel's effects: the rows of
    /// `chain_core::effect_terms::link_rows` at generic values (no entry vanishes by
    /// accident at these), zero where an effect that is off contributes.
    pub(crate) fn effect_pattern(&self, l: usize) -> [[bool; 8]; 4] {
        let e = &self.s.effects;
        let k = LinkCoefficients {
            rho: 1.3,
            alpha: if e.added_mass { 0.7 } else { 0.0 },
            mu_near: if e.points { 0.9 } else { 0.0 },
            mu_far: if e.points { 1.1 } else { 0.0 },
        };
        let w = self.s.width(l);
        let rows = chain_core::effect_terms::link_rows(
            self.node_kind(l),
            self.node_kind(l + 1),
            w,
            &k,
            [0.6, 0.8],
        );
        let mut p = [[false; 8]; 4];
        for r in 0..4 {
            for c in 0..8 {
                p[r][c] = rows[r][c] != 0.0;
            }
        }
        if e.seabed {
            // And the rows with both nodes resting (their Y columns the bed reactions').
            let mut resting = rows;
            chain_core::effect_terms::contact_columns(
                self.node_kind(l),
                self.node_kind(l + 1),
                w,
                [0.6, 0.8],
                false,
                [true, true],
                &mut resting,
            );
            for r in 0..4 {
                for c in 0..8 {
                    p[r][c] |= resting[r][c] != 0.0;
                }
            }
        }
        p
    }

    /// Link k's rows (35a, 35b, 35c, 37) into node k's block, from
    /// `chain_core::effect_terms::link_rows` with the effects' coefficients: the link's mass
    /// ratio, with added mass its submerged part's, with point bodies its nodes' masses;
    /// with a seabed, resting nodes' columns exchanged ([`Gen::resting_columns`]).
    pub(crate) fn effect_link_rows(&self, at: At) -> TokenStream {
        let core = &self.core;
        let l = self.node_of(at);
        let carried = if l == 0 { 0 } else { 2 };
        let (kl, k1) = (self.idx(at, 0), self.idx(at, 1));
        let (near, far) = (self.kind_tokens(l), self.kind_tokens(l + 1));
        let w = lit(self.s.width(l));
        let alpha = self.added_alpha(&kl);
        let (mu_near, mu_far) = self.point_masses(&kl, &k1);
        let resting = self.resting_columns(at);
        let copies = (0..4).map(|r| {
            let (rl, dst) = (lit(r), lit(carried + r));
            quote!(self.a[#kl][#dst] = rows[#rl];)
        });
        quote! {
            let coefficients = #core::effect_terms::LinkCoefficients {
                rho: self.rho[#kl],
                alpha: #alpha,
                mu_near: #mu_near,
                mu_far: #mu_far,
            };
            let rows = #core::effect_terms::link_rows(#near, #far, #w, &coefficients, dirs[#kl]);
            #resting
            #(#copies)*
        }
    }

    /// The kernel for an effect set: the shared skeleton ([`Gen::skeleton`]) with the
    /// effects' state ([`Gen::effect_state`]) and `set_params`, the solve
    /// ([`Gen::effect_solve`]) and the orders ([`Gen::effect_order`]); with a seabed, the
    /// impact ([`Gen::impact_fn`], [`Gen::jump_impl`]).
    pub(crate) fn effect_kernel(&self) -> TokenStream {
        let state = self.effect_state();
        let orders = (0..=self.m()).map(|j| self.effect_order(j));
        let (impact, after) = if self.s.effects.seabed {
            (self.impact_fn(), self.jump_impl())
        } else {
            (quote!(), quote!())
        };
        self.skeleton(Skeleton {
            doc: self.effect_doc(),
            buffer_docs: false,
            fields: state.fields,
            zeros: state.zeros,
            new_doc: quote! {
                /// A kernel with zeroed buffers and constants; give the chain's with
                /// [`Self::set_params`] before solving. It allocates nothing, ever.
            },
            // Every token of a `chain_solver!` expansion has the macro call's span, which
            // misleads this lint's line-based heuristic (the generated files pass it).
            allow: quote!(#[allow(clippy::possible_missing_comma)]),
            setup: self.set_params_fn(&state.params),
            orders: quote!(#(#orders)*),
            solve_allow: quote!(#[allow(unused_variables)]),
            constants: format_ident!("_c"),
            solve: self.effect_solve(),
            impact,
            after,
        })
    }

    /// The effect-set kernel's doc comment: its sizes, effects, units and conventions.
    fn effect_doc(&self) -> String {
        let (n, m) = (self.n(), self.m());
        format!(
            " Generated kernel for N = {n} links and M = {m} terms with the effects {}: the arithmetic of `chain_core::effects::EffectKernel` for these sizes and effects only. The chain's constants come from `set_params`; positions in metres, forces in the kernel's scaled units (T^2 C / R, R the reference link mass), the seed's pin-force convention.",
            self.s.effects.names().join(", ")
        )
    }

    /// The kernel's state, effect by effect in the struct's order: the links' (every
    /// effect set's), buoyancy's, added mass's, the point bodies', drag's, the seabed's.
    fn effect_state(&self) -> State {
        let mut state = self.links_state();
        state.push(self.buoyancy_state());
        state.push(self.added_mass_state());
        state.push(self.points_state());
        state.push(self.drag_state());
        state.push(self.seabed_state());
        state
    }

    /// `set_params`: the chain's constants from `EffectParams`, each table's length checked
    /// (`params`, the effects' parts of [`Gen::effect_state`]).
    fn set_params_fn(&self, params: &TokenStream) -> TokenStream {
        let core = &self.core;
        let shape = self.shape_error();
        quote! {
            /// Takes the chain's constants (lengths and masses of the links, and those of
            /// this kernel's effects); an error if a table's length is not this kernel's
            /// or, with drag, the current is a profile.
            pub fn set_params(
                &mut self,
                p: &#core::effect_terms::EffectParams<'_>,
            ) -> Result<(), #core::kernel::KernelError> {
                #shape
                #params
                Ok(())
            }
        }
    }

    /// `Kernel::solve`'s body for an effect set (`chain_core::effects::EffectKernel::solve`):
    /// the effects' series and buffers checked (loads, point forces, drag's branch signs,
    /// the seabed's active set), the matrix ([`Gen::effect_matrix`]), the prescribed ends'
    /// accelerations of every order (Eq. 28), the known link differences, the orders
    /// 0..=M in turn, drag's branch signs out.
    fn effect_solve(&self) -> TokenStream {
        let loads = self.load_series();
        let forces = self.point_force_series();
        let signs = self.drag_signs_buffer();
        let seabed = self.seabed_series();
        let matrix = self.effect_matrix();
        let end_acc = self.end_accelerations();
        let differences = self.first_differences();
        let (seabed_args, _) = self.seabed_order_args();
        // Orders above `terms` are left to the caller (`Kernel::solve_terms`).
        let orders = (0..=self.m()).map(|j| {
            let f = format_ident!("order_{}", j);
            let call =
                quote!(self.#f(x, y, h, v, q, p, gx, gy, zero, &dirs, t2, inv_t, #seabed_args)?;);
            if j == 0 {
                call
            } else {
                let jl = lit(j);
                quote!(if terms >= #jl { #call })
            }
        });
        let signs_out = self.drag_signs_out();
        quote! {
            #loads
            #forces
            #signs
            let t2 = s.step * s.step;
            let inv_t = 1.0 / s.step;
            let zero = s.drag.zero;
            #seabed
            #matrix
            #(#end_acc)*
            #differences
            #(#orders)*
            #signs_out
        }
    }

    /// The matrix of the subinterval: the links' direction cosines at its start, the loads
    /// frozen over it ([`Gen::frozen_loads`], [`Gen::frozen_node_loads`]), and the matrix
    /// of Eqs. (35a-35c, 37) with the effects' coefficients for them, factorised.
    fn effect_matrix(&self) -> TokenStream {
        let (nl, pl) = (lit(self.n()), lit(self.pl()));
        let links = self.frozen_loads();
        let nodes = self.frozen_node_loads();
        quote! {
            let mut dirs = [[0.0f64; 2]; #nl];
            for l in 0..#nl {
                let inv_a = self.inv_a[l];
                dirs[l] = [
                    (x[(l + 1) * #pl] - x[l * #pl]) * inv_a,
                    (y[(l + 1) * #pl] - y[l * #pl]) * inv_a,
                ];
            }
            #links
            #nodes
            self.factor(&dirs)?;
        }
    }

    /// Each link's loads frozen over the subinterval from its nodes' heights at its start
    /// (`chain_core::effect_terms::frozen_link`, the effects kernel's `Frozen::update`):
    /// its net vertical load P_l / R and moment factor W_l / R, with added mass that of its
    /// submerged part ([`Gen::added_mass_frozen`]), with buoyancy its submerged fraction
    /// ([`Gen::buoyancy_frozen`]).
    fn frozen_loads(&self) -> TokenStream {
        let core = &self.core;
        let (nl, pl) = (lit(self.n()), lit(self.pl()));
        let uplift = self.buoyancy_uplift();
        let added = self.added_mass_full();
        let level = self.water_level();
        let alpha = self.added_mass_frozen();
        let wet = self.buoyancy_frozen();
        quote! {
            for l in 0..#nl {
                let frozen = #core::effect_terms::frozen_link(
                    self.weight[l], #uplift, #added, #level, y[l * #pl], y[(l + 1) * #pl],
                );
                self.vert[l] = frozen[0];
                self.vert_moment[l] = frozen[1];
                #alpha
                #wet
            }
        }
    }

    /// Order j of an effect set (`chain_core::effects::EffectKernel::solve`'s loop body):
    /// drag's relative velocities, the point loads, each link's right sides
    /// ([`Gen::effect_link_rhs`]), the forward and back substitution with each node's new
    /// coefficients ([`Gen::effect_node`]), each link's effective forces
    /// ([`Gen::effect_link_forces`]).
    fn effect_order(&self, j: usize) -> TokenStream {
        let core = &self.core;
        let n = self.n();
        let f = format_ident!("order_{}", j);
        let nl = lit(n);
        let xlen = lit((n + 1) * self.pl());
        let hlen = lit((n + 1) * self.fl());
        let zero = self.drag_zero();
        let ph = phi2(j);
        let (_, seabed_params) = self.seabed_order_args();
        let velocities = self.drag_velocities(j);
        let node_load = self.point_load_fn(j);
        let link = self.effect_link_rhs(j);
        let sweep = self.backward_sweep(&|at| self.effect_node(at, j));
        let forces = self.effect_link_forces(j);
        let doc = format!(" Order j = {j} of the subinterval.");
        quote! {
            #[doc = #doc]
            #[allow(clippy::too_many_arguments, unused_variables, unused_mut, clippy::eq_op, clippy::identity_op, clippy::absurd_extreme_comparisons, unused_comparisons)]
            fn #f(
                &mut self,
                x: &mut [f64; #xlen],
                y: &mut [f64; #xlen],
                h: &mut [f64; #hlen],
                v: &mut [f64; #hlen],
                q: &[f64],
                p: &[f64],
                gx: &[f64],
                gy: &[f64],
                #zero: f64,
                dirs: &[[f64; 2]; #nl],
                t2: f64,
                inv_t: f64,
                #seabed_params
            ) -> Result<(), #core::kernel::KernelError> {
                let inv_r = self.inv_r;
                let inv_phi = 1.0 / #ph;
                #velocities
                #node_load
                for l in 0..#nl {
                    #link
                }
                self.forward();
                #sweep
                for l in 0..#nl {
                    #forces
                }
                Ok(())
            }
        }
    }

    /// Link l's right sides ra (35a), rb (35b), rc (35c), rd (37) at order j into
    /// `self.rhs`, effect by effect in the effects kernel's order: added mass's n n^T, the
    /// weight's, the pin forces' known Cauchy products, the loads', the point bodies',
    /// added mass's inertia, drag's, the constraint's quadratic sum, the prescribed ends'.
    fn effect_link_rhs(&self, j: usize) -> TokenStream {
        let tensor = self.normal_tensor_terms(j);
        let weight = self.weight_terms(j);
        let pin_forces = self.effect_pin_force_products(j);
        let loads = self.load_terms(j);
        let points = self.point_terms();
        let added_mass = self.added_mass_terms(j);
        let drag = self.drag_terms(j);
        let constraint = self.effect_constraint_terms(j);
        let ends = self.end_terms(j);
        quote! {
            let (k0, k1) = (l, l + 1);
            let [cl, sl] = dirs[l];
            let a = self.len[l];
            let inv_a = self.inv_a[l];
            #tensor
            #weight
            #pin_forces
            #loads
            #points
            #added_mass
            #drag
            #constraint
            let mut r = [ra, rb, rc, rd];
            #ends
            self.rhs[4 * l..4 * l + 4].copy_from_slice(&r);
        }
    }

    /// The known part of the pin forces' Cauchy products in (35c) at order j:
    /// -(1/a_l) sum_{r<j} (F_x,r dB_{l,j-r} - F_y,r dA_{l,j-r}) (Eqs. 34a-34d; zero at
    /// order 0).
    fn effect_pin_force_products(&self, j: usize) -> TokenStream {
        let jl = lit(j);
        let cauchy = if j == 0 {
            quote!(let cauchy = 0.0f64;)
        } else {
            quote! {
                let mut cauchy = 0.0f64;
                for r in 0..#jl {
                    cauchy += self.fx[l][r] * self.db[l][#jl - r] - self.fy[l][r] * self.da[l][#jl - r];
                }
            }
        };
        quote! {
            #cauchy
            rc -= cauchy * inv_a;
        }
    }

    /// The constraint's right side rd (37) at order j:
    /// -(phi_{2j} / 2a_l) sum_{r=1}^{j+1} (dA_r dA_{j+2-r} + dB_r dB_{j+2-r})
    /// (`chain_core::kernel::quad_sum`).
    fn effect_constraint_terms(&self, j: usize) -> TokenStream {
        let core = &self.core;
        let (jl, ph) = (lit(j), phi2(j));
        quote! {
            let rd = #core::kernel::quad_sum(#jl, &self.da[l], &self.db[l]) * (-#ph * 0.5 * inv_a);
        }
    }

    /// Node k's new coefficients of order j from its unknowns `u` (`EffectKernel::solve`):
    /// a moving node's accelerations ([`Gen::node_accelerations`]), then its pin force
    /// ([`Gen::node_pin_force`]).
    fn effect_node(&self, at: At, j: usize) -> TokenStream {
        let mut s = self.node_accelerations(at, j);
        s.extend(self.node_pin_force(at, j));
        s
    }

    /// A moving node's accelerations X_{kj}, Y_{kj} (its unknowns 2, 3 inside, 0, 1 at a
    /// free end) and its positions' coefficients A_{k,j+2}, B_{k,j+2} (Eq. 28); with a
    /// seabed, a resting node's bed reaction ([`Gen::bed_reaction`]).
    fn node_accelerations(&self, at: At, j: usize) -> TokenStream {
        let k = self.node_of(at);
        let kl = self.idx(at, 0);
        let jl = lit(j);
        let xi2 = self.flat(at, self.pl(), j + 2);
        let column = match self.node_kind(k) {
            NodeKind::Interior => Some(2usize),
            NodeKind::Free => Some(0),
            NodeKind::Prescribed => None,
        };
        if self.s.effects.seabed {
            return self.bed_reaction(at, j, column);
        }
        let Some(xc) = column else {
            return quote!();
        };
        let (xa, ya) = (lit(xc), lit(xc + 1));
        quote! {
            self.ax[#kl][#jl] = u[#xa];
            self.ay[#kl][#jl] = u[#ya];
            x[#xi2] = u[#xa] * inv_phi;
            y[#xi2] = u[#ya] * inv_phi;
        }
    }

    /// Node k's pin force H_{kj}, V_{kj}: its first two unknowns, or at a free end the
    /// force [`Gen::free_end_force`] gives.
    fn node_pin_force(&self, at: At, j: usize) -> TokenStream {
        let hi = self.flat(at, self.fl(), j);
        match self.node_kind(self.node_of(at)) {
            NodeKind::Free => self.free_end_force(at, j),
            _ => quote! {
                h[#hi] = u[0];
                v[#hi] = u[1];
            },
        }
    }

    /// Link l's effective forces of order j at its far node (35c), F_x = H'_{l+1} - I (2
    /// X_{l+1} + X_l)/6 and F_y likewise, with I its inertia (its added mass's part
    /// [`Gen::added_alpha`]) and H' the far node's force as the link sees it (a point body's
    /// [`Gen::point_far_force`], the bed's reaction [`Gen::bed_load`]); its differences
    /// dA_{l,j+2}, dB_{l,j+2}; with a seabed its tension ([`Gen::link_tension`]).
    fn effect_link_forces(&self, j: usize) -> TokenStream {
        let core = &self.core;
        let (jl, j2) = (lit(j), lit(j + 2));
        let (fl, pl) = (lit(self.fl()), lit(self.pl()));
        let alpha = self.added_alpha(&quote!(l));
        let far_body = self.point_far_force(j);
        let bed = self.bed_load(j);
        let tension = self.link_tension(j);
        quote! {
            let (k0, k1) = (l, l + 1);
            let inertia = self.rho[l] + #alpha;
            let (mut hx, mut hy) = (h[k1 * #fl + #jl], v[k1 * #fl + #jl]);
            #far_body
            #bed
            self.fx[l][#jl] = hx - inertia * (2.0 * self.ax[k1][#jl] + self.ax[k0][#jl]) * #core::kernel::SIXTH;
            self.fy[l][#jl] = hy - inertia * (2.0 * self.ay[k1][#jl] + self.ay[k0][#jl]) * #core::kernel::SIXTH;
            self.da[l][#j2] = x[k1 * #pl + #j2] - x[k0 * #pl + #j2];
            self.db[l][#j2] = y[k1 * #pl + #j2] - y[k0 * #pl + #j2];
            #tension
        }
    }

    // Weight, on the links' own lengths and masses (every effect set's).

    /// The links' state: each link's length a_l, its reciprocal, mass ratio rho_l = R_l / R
    /// and weight over R, 1 / R, and the loads frozen over the subinterval (net vertical
    /// load P_l / R, its moment factor W_l / R).
    fn links_state(&self) -> State {
        let nl = lit(self.n());
        State {
            fields: quote! {
                /// Each link's length, its reciprocal, mass ratio and weight over R.
                len: [f64; #nl],
                inv_a: [f64; #nl],
                rho: [f64; #nl],
                weight: [f64; #nl],
                /// 1 / R.
                inv_r: f64,
                /// Loads frozen over the subinterval: net vertical load and its moment factor.
                vert: [f64; #nl],
                vert_moment: [f64; #nl],
            },
            zeros: quote! {
                len: [0.0; #nl],
                inv_a: [0.0; #nl],
                rho: [0.0; #nl],
                weight: [0.0; #nl],
                inv_r: 0.0,
                vert: [0.0; #nl],
                vert_moment: [0.0; #nl],
            },
            params: quote! {
                let check = |v: &[f64], len: usize| {
                    if v.len() == len { Ok(()) } else { Err(shape) }
                };
                check(p.a, #nl)?;
                check(p.rho, #nl)?;
                check(p.weight, #nl)?;
                for l in 0..#nl {
                    self.len[l] = p.a[l];
                    self.inv_a[l] = 1.0 / p.a[l];
                    self.rho[l] = p.rho[l];
                    self.weight[l] = p.weight[l];
                }
                self.inv_r = 1.0 / p.reference_mass;
            },
        }
    }

    /// The frozen vertical load's terms of link l at order j, with which its right sides
    /// start: T^2 P_l / R in (35b) at order 0 and -T^2 W_l dA_{lj} / (R a_l) in (35c).
    fn weight_terms(&self, j: usize) -> TokenStream {
        let jl = lit(j);
        let rb0 = if j == 0 {
            quote!(t2 * self.vert[l])
        } else {
            quote!(0.0)
        };
        quote! {
            let mut ra = 0.0f64;
            let mut rb: f64 = #rb0;
            let mut rc = -t2 * self.vert_moment[l] * self.da[l][#jl] * inv_a;
        }
    }

    // Distributed loads.

    /// The load series q, p of the step, checked (none is allowed: the chain is then
    /// unloaded); without the effect, none is accepted.
    fn load_series(&self) -> TokenStream {
        let qlen = lit(self.n() * self.fl());
        if self.s.effects.loads {
            quote! {
                let [q, p] = s.load;
                if !q.is_empty() && (q.len() != #qlen || p.len() != #qlen) {
                    return Err(shape);
                }
            }
        } else {
            quote! {
                if !s.load[0].is_empty() {
                    return Err(shape);
                }
                let (q, p): (&[f64], &[f64]) = (&[], &[]);
            }
        }
    }

    /// The distributed loads' terms of link l at order j: -T^2 a_l q_{lj} / R in (35a),
    /// T^2 a_l p_{lj} / R in (35b) and the moment -T^2 M_{lj} / (R a_l) in (35c) (Eq. 10b,
    /// the sum 34e-34f).
    fn load_terms(&self, j: usize) -> TokenStream {
        if !self.s.effects.loads {
            return quote!();
        }
        let (jl, fl) = (lit(j), lit(self.fl()));
        quote! {
            if !q.is_empty() {
                let q = &q[l * #fl..(l + 1) * #fl];
                let p = &p[l * #fl..(l + 1) * #fl];
                ra -= t2 * q[#jl] * a * inv_r;
                rb += t2 * p[#jl] * a * inv_r;
                let mut moment = 0.0f64;
                for r in 0..=#jl {
                    moment += q[r] * self.db[l][#jl - r] + p[r] * self.da[l][#jl - r];
                }
                rc -= t2 * moment * 0.5 * inv_r;
            }
        }
    }

    // Point bodies: point masses and forces at the nodes.

    /// The point bodies' state: each node's mass, weight and full uplift over R, and its
    /// net vertical load frozen over the subinterval.
    fn points_state(&self) -> State {
        if !self.s.effects.points {
            return State::default();
        }
        let nn = lit(self.n() + 1);
        State {
            fields: quote! {
                /// Point masses over R at each node, their weights and full uplifts over R, and
                /// the net vertical load over the subinterval.
                node_mass: [f64; #nn],
                node_weight: [f64; #nn],
                node_uplift: [f64; #nn],
                node_vert: [f64; #nn],
            },
            zeros: quote! {
                node_mass: [0.0; #nn],
                node_weight: [0.0; #nn],
                node_uplift: [0.0; #nn],
                node_vert: [0.0; #nn],
            },
            params: quote! {
                check(p.node_mass, #nn)?;
                check(p.node_weight, #nn)?;
                check(p.node_uplift, #nn)?;
                self.node_mass.copy_from_slice(p.node_mass);
                self.node_weight.copy_from_slice(p.node_weight);
                self.node_uplift.copy_from_slice(p.node_uplift);
            },
        }
    }

    /// The point masses mu_k at link `near`'s and `far`'s nodes in a link's rows (zero
    /// without point bodies).
    fn point_masses(&self, near: &TokenStream, far: &TokenStream) -> (TokenStream, TokenStream) {
        if self.s.effects.points {
            (quote!(self.node_mass[#near]), quote!(self.node_mass[#far]))
        } else {
            (quote!(0.0), quote!(0.0))
        }
    }

    /// The point force series gx, gy of the step, checked (none is allowed: no point
    /// force); without point bodies, none is accepted.
    fn point_force_series(&self) -> TokenStream {
        let hlen = lit((self.n() + 1) * self.fl());
        if self.s.effects.points {
            quote! {
                let [gx, gy] = s.points;
                if !gx.is_empty() && (gx.len() != #hlen || gy.len() != #hlen) {
                    return Err(shape);
                }
            }
        } else {
            quote! {
                if !s.points[0].is_empty() {
                    return Err(shape);
                }
                let (gx, gy): (&[f64], &[f64]) = (&[], &[]);
            }
        }
    }

    /// Each point body's net vertical load frozen over the subinterval from its node's
    /// height at its start (`chain_core::effect_terms::frozen_node`).
    fn frozen_node_loads(&self) -> TokenStream {
        if !self.s.effects.points {
            return quote!();
        }
        let core = &self.core;
        let (nn, pl) = (lit(self.n() + 1), lit(self.pl()));
        let level = self.water_level();
        quote! {
            for k in 0..#nn {
                self.node_vert[k] = #core::effect_terms::frozen_node(
                    self.node_weight[k], self.node_uplift[k], #level, y[k * #pl],
                );
            }
        }
    }

    /// `node_load(k)`, node k's point load G_k of order j (`EffectKernel::solve`'s
    /// `node_load`): its point force T^2 F_{kj} / R, less T^2 times its net vertical load
    /// at order 0.
    fn point_load_fn(&self, j: usize) -> TokenStream {
        if !self.s.effects.points {
            return quote!();
        }
        let (jl, fl, nn) = (lit(j), lit(self.fl()), lit(self.n() + 1));
        let vert = if j == 0 {
            quote!(gy -= t2 * node_vert[k];)
        } else {
            quote!()
        };
        quote! {
            let node_load = |k: usize, node_vert: &[f64; #nn]| -> [f64; 2] {
                let _ = node_vert;
                let forced = !gx.is_empty();
                let gx = if forced { t2 * gx[k * #fl + #jl] * inv_r } else { 0.0 };
                let mut gy = if forced { t2 * gy[k * #fl + #jl] * inv_r } else { 0.0 };
                #vert
                [gx, gy]
            };
        }
    }

    /// The point loads' terms of link l at the order at hand (`node_load`,
    /// [`Gen::point_load_fn`]): its far node's load (unless that node is prescribed) in
    /// (35a, 35b) and its moment in (35c), and at a free left end the near node's in
    /// (35a, 35b).
    fn point_terms(&self) -> TokenStream {
        let e = self.s.effects;
        if !e.points {
            return quote!();
        }
        let nl = lit(self.n());
        let far_moves = if e.free_right {
            quote!(true)
        } else {
            quote!(k1 < #nl)
        };
        let near_free = if e.free_left {
            quote! {
                if k0 == 0 {
                    let [gx, gy] = node_load(k0, &self.node_vert);
                    ra -= gx;
                    rb -= gy;
                }
            }
        } else {
            quote!()
        };
        quote! {
            if #far_moves {
                let [gx, gy] = node_load(k1, &self.node_vert);
                ra -= gx;
                rb -= gy;
                rc -= sl * gx - cl * gy;
            }
            #near_free
        }
    }

    /// The pin force of order j at a free end carrying a point body: its load less its
    /// inertia, G_k - mu_k X_{kj} (the negative at the left end, -1 times exactly).
    fn point_end_force(&self, at: At, j: usize) -> TokenStream {
        let kl = self.idx(at, 0);
        let jl = lit(j);
        let hi = self.flat(at, self.fl(), j);
        let mut s = quote! {
            let [gx, gy] = node_load(#kl, &self.node_vert);
            let mu = self.node_mass[#kl];
        };
        s.extend(if self.node_of(at) == 0 {
            quote! {
                h[#hi] = -(gx - mu * self.ax[#kl][#jl]);
                v[#hi] = -(gy - mu * self.ay[#kl][#jl]);
            }
        } else {
            quote! {
                h[#hi] = gx - mu * self.ax[#kl][#jl];
                v[#hi] = gy - mu * self.ay[#kl][#jl];
            }
        });
        s
    }

    /// An interior far node's point body in link l's effective forces of order j: its load
    /// less its inertia, G_{l+1} - mu_{l+1} X_{l+1,j}, added to H_{l+1}.
    fn point_far_force(&self, j: usize) -> TokenStream {
        if !self.s.effects.points {
            return quote!();
        }
        let (jl, nl) = (lit(j), lit(self.n()));
        quote! {
            if k1 < #nl {
                let [gx, gy] = node_load(k1, &self.node_vert);
                let mu = self.node_mass[k1];
                hx += gx - mu * self.ax[k1][#jl];
                hy += gy - mu * self.ay[k1][#jl];
            }
        }
    }

    // Free ends.

    /// The prescribed ends' accelerations X, Y of order j (Eq. 28), known, moved to the
    /// right sides of the first and the last link with the link's inertia
    /// (`chain_core::effect_terms::add_prescribed`); a free end has none.
    fn end_terms(&self, j: usize) -> TokenStream {
        let core = &self.core;
        let e = self.s.effects;
        let (jl, nl) = (lit(j), lit(self.n()));
        let alpha = self.added_alpha(&quote!(l));
        let left = if e.free_left {
            quote!()
        } else {
            quote! {
                if k0 == 0 {
                    #core::effect_terms::add_prescribed(
                        &mut r, true, self.rho[l], #alpha, dirs[l], self.ax[0][#jl], self.ay[0][#jl],
                    );
                }
            }
        };
        let right = if e.free_right {
            quote!()
        } else {
            quote! {
                if k1 == #nl {
                    #core::effect_terms::add_prescribed(
                        &mut r, false, self.rho[l], #alpha, dirs[l], self.ax[#nl][#jl], self.ay[#nl][#jl],
                    );
                }
            }
        };
        quote! {
            #left
            #right
        }
    }

    /// A free end's pin force of order j: a point body's there ([`Gen::point_end_force`]),
    /// else zero (nothing holds the end).
    fn free_end_force(&self, at: At, j: usize) -> TokenStream {
        if self.s.effects.points {
            return self.point_end_force(at, j);
        }
        let hi = self.flat(at, self.fl(), j);
        quote! {
            h[#hi] = 0.0;
            v[#hi] = 0.0;
        }
    }

    // Buoyancy: still water, submerged weights.

    /// Buoyancy's state: each link's full uplift over R, the water level, and each link's
    /// submerged fraction over the subinterval.
    fn buoyancy_state(&self) -> State {
        if !self.s.effects.buoyancy {
            return State::default();
        }
        let nl = lit(self.n());
        State {
            fields: quote! {
                /// Full uplift of each link over R, the water level.
                uplift: [f64; #nl],
                level: Option<f64>,
                /// Submerged fraction of each link over the subinterval.
                wet: [f64; #nl],
            },
            zeros: quote!(uplift: [0.0; #nl], level: None, wet: [0.0; #nl],),
            params: quote! {
                check(p.uplift, #nl)?;
                self.uplift.copy_from_slice(p.uplift);
                self.level = p.level;
            },
        }
    }

    /// Link l's full uplift over R in its frozen loads (zero without water).
    fn buoyancy_uplift(&self) -> TokenStream {
        if self.s.effects.buoyancy {
            quote!(self.uplift[l])
        } else {
            quote!(0.0)
        }
    }

    /// The water level in the frozen loads (none without water).
    fn water_level(&self) -> TokenStream {
        if self.s.effects.buoyancy {
            quote!(self.level)
        } else {
            quote!(None)
        }
    }

    /// Link l's submerged fraction, frozen over the subinterval (used by drag).
    fn buoyancy_frozen(&self) -> TokenStream {
        if self.s.effects.buoyancy {
            quote!(self.wet[l] = frozen[3];)
        } else {
            quote!()
        }
    }

    // Added mass: the normal added mass of each link's submerged part.

    /// Added mass's state: each link's full normal added mass over R, that of its
    /// submerged part, and the series of n n^T.
    fn added_mass_state(&self) -> State {
        if !self.s.effects.added_mass {
            return State::default();
        }
        let (nl, fl) = (lit(self.n()), lit(self.fl()));
        State {
            fields: quote! {
                /// Full normal added mass of each link over R, that of its submerged part,
                /// and n n^T's series.
                added: [f64; #nl],
                alpha: [f64; #nl],
                nn: [[[f64; 3]; #fl]; #nl],
            },
            zeros: quote!(added: [0.0; #nl], alpha: [0.0; #nl], nn: [[[0.0; 3]; #fl]; #nl],),
            params: quote! {
                check(p.added, #nl)?;
                self.added.copy_from_slice(p.added);
            },
        }
    }

    /// Link l's full added mass over R in its frozen loads (zero without added mass).
    fn added_mass_full(&self) -> TokenStream {
        if self.s.effects.added_mass {
            quote!(self.added[l])
        } else {
            quote!(0.0)
        }
    }

    /// Link l's added mass alpha_l of its submerged part, frozen over the subinterval.
    fn added_mass_frozen(&self) -> TokenStream {
        if self.s.effects.added_mass {
            quote!(self.alpha[l] = frozen[2];)
        } else {
            quote!()
        }
    }

    /// The added mass alpha of link `link` in its rows and inertia (zero without added mass).
    fn added_alpha(&self, link: &TokenStream) -> TokenStream {
        if self.s.effects.added_mass {
            quote!(self.alpha[#link])
        } else {
            quote!(0.0)
        }
    }

    /// Order j of link l's N = n n^T (`chain_core::effect_terms::normal_tensor`, the
    /// Cauchy products of Eq. 34 for (dB^2, -dA dB, dA^2) / a_l^2).
    fn normal_tensor_terms(&self, j: usize) -> TokenStream {
        if !self.s.effects.added_mass {
            return quote!();
        }
        let core = &self.core;
        let jl = lit(j);
        quote! {
            self.nn[l][#jl] = #core::effect_terms::normal_tensor(#jl, &self.da[l], &self.db[l], inv_a * inv_a);
        }
    }

    /// Added mass's known inertia in (35a, 35b) at order j > 0: alpha_l / 2 times the known
    /// part of the Cauchy product N S, sum_{r=1}^{j} N_r (X_l + X_{l+1})_{j-r}.
    fn added_mass_terms(&self, j: usize) -> TokenStream {
        if !self.s.effects.added_mass || j == 0 {
            return quote!();
        }
        let jl = lit(j);
        quote! {
            let alpha = self.alpha[l];
            if alpha != 0.0 {
                let (mut sx, mut sy) = (0.0f64, 0.0f64);
                for r in 1..=#jl {
                    let [nxx, nxy, nyy] = self.nn[l][r];
                    let ux = self.ax[k0][#jl - r] + self.ax[k1][#jl - r];
                    let uy = self.ay[k0][#jl - r] + self.ay[k1][#jl - r];
                    sx += nxx * ux + nxy * uy;
                    sy += nxy * ux + nyy * uy;
                }
                ra += 0.5 * alpha * sx;
                rb += 0.5 * alpha * sy;
            }
        }
    }

    // Drag: Morison drag in still water or a uniform current.

    /// Drag's state: each link's drag coefficients per unit length, the current, and the
    /// series drag's terms build: each node's relative velocity, each link's pair series
    /// and I_0 series (`chain_core::effect_terms::drag_order`).
    fn drag_state(&self) -> State {
        if !self.s.effects.drag {
            return State::default();
        }
        let core = &self.core;
        let (nl, nn, fl) = (lit(self.n()), lit(self.n() + 1), lit(self.fl()));
        State {
            fields: quote! {
                /// Drag coefficients per unit length of each link, the uniform current.
                drag_n: [f64; #nl],
                drag_t: [f64; #nl],
                current: f64,
                /// Relative velocities of each node, the links' pair series and I_0 series.
                ux: [[f64; #fl]; #nn],
                uy: [[f64; #fl]; #nn],
                pn: [#core::effect_terms::PairSeries<#fl>; #nl],
                pt: [#core::effect_terms::PairSeries<#fl>; #nl],
                i0n: [[f64; #fl]; #nl],
                i0t: [[f64; #fl]; #nl],
            },
            zeros: quote! {
                drag_n: [0.0; #nl],
                drag_t: [0.0; #nl],
                current: 0.0,
                ux: [[0.0; #fl]; #nn],
                uy: [[0.0; #fl]; #nn],
                pn: [#core::effect_terms::PairSeries::ZERO; #nl],
                pt: [#core::effect_terms::PairSeries::ZERO; #nl],
                i0n: [[0.0; #fl]; #nl],
                i0t: [[0.0; #fl]; #nl],
            },
            params: quote! {
                check(p.drag_n, #nl)?;
                check(p.drag_t, #nl)?;
                self.drag_n.copy_from_slice(p.drag_n);
                self.drag_t.copy_from_slice(p.drag_t);
                // A current profile is not for this kernel (see `EffectParams::current`).
                self.current = p.current.ok_or(shape)?;
            },
        }
    }

    /// The name of an order's drag threshold (`Series::drag_zero`), read only by drag's
    /// terms (unused without drag).
    fn drag_zero(&self) -> Ident {
        if self.s.effects.drag {
            format_ident!("zero")
        } else {
            format_ident!("_zero")
        }
    }

    /// The buffer of drag's branch signs, four per link (none without drag).
    fn drag_signs_buffer(&self) -> TokenStream {
        if self.s.effects.drag {
            let slen = lit(4 * self.n());
            quote!(let signs: &mut [f64; #slen] = s.drag.signs.try_into().map_err(|_| shape)?;)
        } else {
            quote!(let signs: &mut [f64; 0] = &mut [];)
        }
    }

    /// Each node's velocity relative to the water at order j: (j + 1) A_{k,j+1} / T less
    /// the current at order 0, and likewise in y.
    fn drag_velocities(&self, j: usize) -> TokenStream {
        if !self.s.effects.drag {
            return quote!();
        }
        let (jl, nn, pl) = (lit(j), lit(self.n() + 1), lit(self.pl()));
        let j1 = proc_macro2::Literal::f64_suffixed((j + 1) as f64);
        let u = if j == 0 {
            quote!(self.current)
        } else {
            quote!(0.0)
        };
        quote! {
            for k in 0..#nn {
                self.ux[k][#jl] = #j1 * x[k * #pl + #jl + 1] * inv_t - #u;
                self.uy[k][#jl] = #j1 * y[k * #pl + #jl + 1] * inv_t;
            }
        }
    }

    /// Drag's terms of link l at order j (`chain_core::effect_terms::drag_order`): the
    /// force's order j, -T^2 F / R in (35a, 35b), and its moment, -T^2 c_n a^2 I_1 / (R a)
    /// in (35c), of the link's wet part.
    fn drag_terms(&self, j: usize) -> TokenStream {
        if !self.s.effects.drag {
            return quote!();
        }
        let core = &self.core;
        let jl = lit(j);
        quote! {
            let wet = self.wet[l];
            let (cn, ct) = (self.drag_n[l] * wet, self.drag_t[l] * wet);
            if cn != 0.0 || ct != 0.0 {
                let u = #core::effect_terms::NodeVelocities {
                    near: [self.ux[k0].as_slice(), self.uy[k0].as_slice()],
                    far: [self.ux[k1].as_slice(), self.uy[k1].as_slice()],
                };
                let [fx, fy, mo] = #core::effect_terms::drag_order(
                    &mut self.pn[l],
                    &mut self.pt[l],
                    &mut self.i0n[l],
                    &mut self.i0t[l],
                    u,
                    zero,
                    #jl,
                    (self.da[l].as_slice(), self.db[l].as_slice(), inv_a),
                    (cn, ct, a),
                    true,
                );
                ra -= t2 * fx * inv_r;
                rb -= t2 * fy * inv_r;
                rc -= t2 * mo * inv_r * inv_a;
            }
        }
    }

    /// The branch signs drag's series took, four per link, out to the caller.
    fn drag_signs_out(&self) -> TokenStream {
        if !self.s.effects.drag {
            return quote!();
        }
        let nl = lit(self.n());
        quote! {
            for l in 0..#nl {
                let (pn, pt) = (&self.pn[l], &self.pt[l]);
                for (i, s) in [pn.s0, pn.s1, pt.s0, pt.s1].into_iter().enumerate() {
                    signs[4 * l + i] = s;
                }
            }
        }
    }

    // Seabed: nodes resting on a flat bed, landings and lift-offs.

    /// The seabed's state: the resting nodes of the factorised matrix, R (kg), the bed's
    /// height, the links' directions, the stretch forces' series, and an impact's solution
    /// (`chain_core::jump`; the caller owns the rounds' other buffers, `JumpWork`).
    fn seabed_state(&self) -> State {
        if !self.s.effects.seabed {
            return State::default();
        }
        let (nl, nn, fl) = (lit(self.n()), lit(self.n() + 1), lit(self.fl()));
        State {
            fields: quote! {
                /// The resting nodes of the factorised matrix, R (kg), the bed's height (m), the
                /// links' directions, the stretch forces' series (`chain_core::effects::slack`).
                contact: [bool; #nn],
                reference_mass: f64,
                bed: f64,
                dirs: [[f64; 2]; #nl],
                ex: [[f64; #fl]; #nl],
                ey: [[f64; #fl]; #nl],
                /// An impact's solution (`chain_core::jump`).
                sol: [[f64; 4]; #nn],
            },
            zeros: quote! {
                contact: [false; #nn],
                reference_mass: 0.0,
                bed: 0.0,
                dirs: [[0.0; 2]; #nl],
                ex: [[0.0; #fl]; #nl],
                ey: [[0.0; #fl]; #nl],
                sol: [[0.0; 4]; #nn],
            },
            params: quote! {
                self.reference_mass = p.reference_mass;
                self.bed = p.bed.ok_or(shape)?;
            },
        }
    }

    /// In link k's rows, a resting node's Y column exchanged for its bed reaction's
    /// (`chain_core::effect_terms::contact_columns`; nothing without a seabed).
    fn resting_columns(&self, at: At) -> TokenStream {
        if !self.s.effects.seabed {
            return quote!();
        }
        let core = &self.core;
        let l = self.node_of(at);
        let (kl, k1) = (self.idx(at, 0), self.idx(at, 1));
        let (near, far) = (self.kind_tokens(l), self.kind_tokens(l + 1));
        let w = lit(self.s.width(l));
        quote! {
            let mut rows = rows;
            let rests = [self.contact[#kl], self.contact[#k1]];
            if rests[0] || rests[1] {
                #core::effect_terms::contact_columns(#near, #far, #w, dirs[#kl], false, rests, &mut rows);
            }
        }
    }

    /// The active set and the buffers of the bed reactions and the links' tensions, checked
    /// (a seabed kernel has no slack link); nothing without a seabed.
    fn seabed_series(&self) -> TokenStream {
        if !self.s.effects.seabed {
            return quote!();
        }
        let n = self.n();
        let (nl, nn) = (lit(n), lit(n + 1));
        let hlen = lit((n + 1) * self.fl());
        let qlen = lit(n * self.fl());
        quote! {
            let o = s.one_sided;
            let contact: &[bool; #nn] = (&*o.contact).try_into().map_err(|_| shape)?;
            let reaction: &mut [f64; #hlen] = o.reaction.try_into().map_err(|_| shape)?;
            let tension: &mut [f64; #qlen] = o.tension.try_into().map_err(|_| shape)?;
            if o.slack.len() != #nl || o.slack.iter().any(|&loose| loose) {
                return Err(shape);
            }
            self.contact = *contact;
        }
    }

    /// The bed reactions' and the tensions' buffers as an order's arguments and its
    /// parameters (none without a seabed).
    fn seabed_order_args(&self) -> (TokenStream, TokenStream) {
        if !self.s.effects.seabed {
            return (quote!(), quote!());
        }
        let hlen = lit((self.n() + 1) * self.fl());
        let qlen = lit(self.n() * self.fl());
        (
            quote!(reaction, tension,),
            quote!(reaction: &mut [f64; #hlen], tension: &mut [f64; #qlen],),
        )
    }

    /// With a seabed, node k's accelerations of order j (`column`: where its X is among its
    /// unknowns, none at a prescribed node) and its bed reaction: a resting node's Y
    /// column holds the reaction and its Y_{kj} is zero; a node off the bed, or prescribed,
    /// has none.
    fn bed_reaction(&self, at: At, j: usize, column: Option<usize>) -> TokenStream {
        let hi = self.flat(at, self.fl(), j);
        let Some(xc) = column else {
            return quote!(reaction[#hi] = 0.0;);
        };
        let kl = self.idx(at, 0);
        let jl = lit(j);
        let xi2 = self.flat(at, self.pl(), j + 2);
        let (xa, ya) = (lit(xc), lit(xc + 1));
        // A resting node's Y column holds its bed reaction (no free end here).
        quote! {
            let (xa, mut ya) = (u[#xa], u[#ya]);
            let mut bed = 0.0;
            if self.contact[#kl] {
                bed = ya;
                ya = 0.0;
            }
            self.ax[#kl][#jl] = xa;
            self.ay[#kl][#jl] = ya;
            x[#xi2] = xa * inv_phi;
            y[#xi2] = ya * inv_phi;
            reaction[#hi] = bed;
        }
    }

    /// An interior far node's bed reaction of order j in link l's effective force (like a
    /// point force at the node).
    fn bed_load(&self, j: usize) -> TokenStream {
        if !self.s.effects.seabed {
            return quote!();
        }
        let (jl, nl, fl) = (lit(j), lit(self.n()), lit(self.fl()));
        quote! {
            if k1 < #nl {
                hy += reaction[k1 * #fl + #jl];
            }
        }
    }

    /// Link l's stretch force E of order j and its mean tension, 0.5 (E . d)_j / a_l
    /// (`chain_core::effect_terms::stretch_projection`, `chain_core::effects::slack`).
    fn link_tension(&self, j: usize) -> TokenStream {
        if !self.s.effects.seabed {
            return quote!();
        }
        let core = &self.core;
        let (jl, fl) = (lit(j), lit(self.fl()));
        quote! {
            let r6 = self.rho[l] * #core::kernel::SIXTH;
            self.ex[l][#jl] = hx + h[k0 * #fl + #jl] - r6 * (self.ax[k1][#jl] - self.ax[k0][#jl]);
            self.ey[l][#jl] = hy + v[k0 * #fl + #jl] - r6 * (self.ay[k1][#jl] - self.ay[k0][#jl]);
            let e = #core::effect_terms::stretch_projection(
                [self.ex[l].as_slice(), self.ey[l].as_slice()],
                [self.da[l].as_slice(), self.db[l].as_slice()],
                #jl,
                t2 * (self.vert[l] - 2.0 * self.vert_moment[l]),
            );
            tension[l * #fl + #jl] = 0.5 * e * self.inv_a[l];
        }
    }

    /// `Kernel::impact`: the least-energy jump of a landing or lift-off
    /// (`chain_core::jump::least_energy_jump`) with this kernel's [`Gen::jump_impl`].
    fn impact_fn(&self) -> TokenStream {
        let core = &self.core;
        let n = self.n();
        let (nl, nn, ml) = (lit(n), lit(n + 1), lit(self.m()));
        let xlen = lit((n + 1) * self.pl());
        let shape = self.shape_error();
        quote! {
            fn impact(
                &mut self,
                s: #core::kernel::SeriesMut<'_>,
                cause: #core::kernel::Impact,
                work: #core::kernel::JumpWork<'_>,
            ) -> Result<#core::kernel::Impulses, #core::kernel::KernelError> {
                #shape
                let (o, [x, y]) = (&s.one_sided, &s.pos);
                if [x.len(), y.len(), o.contact.len(), o.slack.len()] != [#xlen, #xlen, #nn, #nl] {
                    return Err(shape);
                }
                #core::jump::least_energy_jump(self, s, cause, #ml, work)
            }
        }
    }

    /// A seabed kernel's part in an impact (`chain_core::jump::JumpKernel`): the chain's
    /// constants, its matrix at the impact's positions with the active set, one solve
    /// with it, the kinetic energy with its inertia. Its chain has no
    /// free end and no slack link.
    fn jump_impl(&self) -> TokenStream {
        let core = &self.core;
        let ty = self.kernel_type();
        let chain = self.jump_chain();
        let factor = self.jump_factor_fn();
        let rows = self.jump_rows();
        let solve = self.jump_solve();
        let energy = self.jump_energy();
        quote! {
            // As on the kernel's impls: a `chain_solver!` expansion's tokens all have the
            // macro call's span, which misleads this lint.
            #[allow(clippy::possible_missing_comma, clippy::needless_range_loop)]
            impl #core::jump::JumpKernel for #ty {
                #chain
                #factor
                #rows
                #solve
                #energy
            }
        }
    }

    /// The impact's view of the chain: its links, node kinds (no free end), R, the links'
    /// lengths, the bed, no slack link.
    fn jump_chain(&self) -> TokenStream {
        let core = &self.core;
        let nl = lit(self.n());
        quote! {
            fn jump_links(&self) -> usize {
                #nl
            }
            fn node_kind(&self, k: usize) -> #core::effect_terms::NodeKind {
                #core::effect_terms::NodeKind::of(k, #nl, None)
            }
            fn reference_mass(&self) -> f64 {
                self.reference_mass
            }
            fn link_length(&self, l: usize) -> f64 {
                self.len[l]
            }
            fn bed(&self) -> Option<f64> {
                Some(self.bed)
            }
            fn slack_on(&self) -> bool {
                false
            }
        }
    }

    /// `factor_at`: the matrix of Eqs. (35a-35c, 37) at the impact's positions with its
    /// active set ([`Gen::effect_matrix`]), and the links' directions kept.
    fn jump_factor_fn(&self) -> TokenStream {
        let core = &self.core;
        let n = self.n();
        let nn = lit(n + 1);
        let xlen = lit((n + 1) * self.pl());
        let shape = self.shape_error();
        let matrix = self.effect_matrix();
        quote! {
            fn factor_at(
                &mut self,
                x: &[f64],
                y: &[f64],
                contact: &[bool],
                slack: &[bool],
            ) -> Result<(), #core::kernel::KernelError> {
                #shape
                let x: &[f64; #xlen] = x.try_into().map_err(|_| shape)?;
                let y: &[f64; #xlen] = y.try_into().map_err(|_| shape)?;
                let contact: &[bool; #nn] = contact.try_into().map_err(|_| shape)?;
                if slack.iter().any(|&loose| loose) {
                    return Err(shape);
                }
                self.contact = *contact;
                #matrix
                self.dirs = dirs;
                Ok(())
            }
            fn dir(&self, l: usize) -> [f64; 2] {
                self.dirs[l]
            }
        }
    }

    /// The impact's right sides: link l's rows without contact (35a-35c, 37, from
    /// `chain_core::effect_terms::link_rows`), a prescribed end's terms
    /// (`chain_core::effect_terms::add_prescribed`), a link's right sides set.
    fn jump_rows(&self) -> TokenStream {
        let core = &self.core;
        let nl = lit(self.n());
        let alpha = self.added_alpha(&quote!(l));
        let (mu_near, mu_far) = self.point_masses(&quote!(l), &quote!(l + 1));
        quote! {
            fn plain_rows(&self, l: usize, _slack: bool) -> [[f64; #core::block::MAX_COLS]; 4] {
                let coefficients = #core::effect_terms::LinkCoefficients {
                    rho: self.rho[l],
                    alpha: #alpha,
                    mu_near: #mu_near,
                    mu_far: #mu_far,
                };
                #core::effect_terms::link_rows(
                    self.node_kind(l),
                    self.node_kind(l + 1),
                    #core::block::node_width(l, #nl),
                    &coefficients,
                    self.dirs[l],
                )
            }
            fn add_prescribed_end(&self, r: &mut [f64; 4], l: usize, near: bool, xa: [f64; 2], _slack: bool) {
                #core::effect_terms::add_prescribed(r, near, self.rho[l], #alpha, self.dirs[l], xa[0], xa[1]);
            }
            fn set_rhs(&mut self, l: usize, r: [f64; 4]) {
                self.rhs[4 * l..4 * l + 4].copy_from_slice(&r);
            }
        }
    }

    /// `solve_jump`: one solve with the factorised matrix, the same forward and back
    /// substitution as an order's, each node's unknowns kept (`sol`).
    fn jump_solve(&self) -> TokenStream {
        let store = |at: At| {
            let k = self.node_of(at);
            let kl = self.idx(at, 0);
            if self.s.width(k) == 4 {
                quote!(self.sol[#kl] = u;)
            } else {
                quote!(self.sol[#kl] = [u[0], u[1], 0.0, 0.0];)
            }
        };
        let sweep = self.backward_sweep(&store);
        quote! {
            #[allow(unused_mut, unused_variables)]
            fn solve_jump(&mut self) {
                self.forward();
                #sweep
            }
            fn sol(&self, k: usize) -> [f64; 4] {
                self.sol[k]
            }
        }
    }

    /// The kinetic energy of node velocities with the chain's inertia: the links'
    /// consistent masses, the added masses on the normal components, the point masses
    /// (`chain_core::effect_terms::kinetic_energy`); no tension impulse (no slack link).
    fn jump_energy(&self) -> TokenStream {
        let core = &self.core;
        let e = self.s.effects;
        // The arrays of the effects on, or none.
        let added = if e.added_mass {
            quote!(&self.alpha)
        } else {
            quote!(&[])
        };
        let point_masses = if e.points {
            quote!(&self.node_mass)
        } else {
            quote!(&[])
        };
        quote! {
            fn kinetic_energy(&self, vel: impl Fn(usize) -> [f64; 2]) -> f64 {
                let e = #core::effect_terms::kinetic_energy(
                    &self.rho, #added, &self.dirs, #point_masses, vel,
                );
                e * self.reference_mass
            }
            /// No slack links in this kernel: no tension impulse.
            fn tension_impulse(&self, _l: usize, _contact: &[bool], _jump: &[[f64; 2]]) -> f64 {
                0.0
            }
        }
    }
}
