//! Kernels for effect sets: the arithmetic of `chain_core::effects::EffectKernel` for one
//! N, M and set of effects, with only those effects' code.
//!
//! The chain's constants (each link's length and mass, weights, uplifts, added masses,
//! drag coefficients, point bodies) are run-time data set once with `set_params` from
//! `chain_core::effect_terms::EffectParams`, so one kernel serves every chain of its size
//! and effect set. Each effect's terms are calls to `chain_core::effect_terms`, the
//! functions the hand-written effects kernel calls, in the same order: both give the same
//! numbers (up to the sign of an exact zero, where an effect that is off would add one).
//! The block elimination is the one of the seed's kernels ([`super::Gen::factor_node`],
//! forward and back substitution) over the effects' non-zero pattern, evaluated at
//! generation time from `chain_core::effect_terms::link_rows`; the seed's link-row fast
//! paths are left out (their constant entries do not hold with effects).

use chain_core::effect_terms::{LinkCoefficients, NodeKind};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use super::nodes::At;
use super::skeleton::Skeleton;
use super::{Gen, lit, phi2};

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

    /// Link k's rows into node k's block, from `chain_core::effect_terms::link_rows`.
    pub(crate) fn effect_link_rows(&self, at: At) -> TokenStream {
        let core = &self.core;
        let e = &self.s.effects;
        let l = self.node_of(at);
        let carried = if l == 0 { 0 } else { 2 };
        let (kl, k1) = (self.idx(at, 0), self.idx(at, 1));
        let (near, far) = (self.kind_tokens(l), self.kind_tokens(l + 1));
        let w = lit(self.s.width(l));
        let alpha = if e.added_mass {
            quote!(self.alpha[#kl])
        } else {
            quote!(0.0)
        };
        let (mu_near, mu_far) = if e.points {
            (quote!(self.node_mass[#kl]), quote!(self.node_mass[#k1]))
        } else {
            (quote!(0.0), quote!(0.0))
        };
        // Resting nodes' Y columns exchanged for their bed reactions'.
        let resting = if e.seabed {
            quote! {
                let mut rows = rows;
                let rests = [self.contact[#kl], self.contact[#k1]];
                if rests[0] || rests[1] {
                    #core::effect_terms::contact_columns(#near, #far, #w, dirs[#kl], false, rests, &mut rows);
                }
            }
        } else {
            quote!()
        };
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

    /// The kernel for an effect set.
    pub(crate) fn effect_kernel(&self) -> TokenStream {
        let core = &self.core;
        let e = self.s.effects;
        let ty = format_ident!("{}", self.s.type_name());
        let n = self.n();
        let m = self.m();
        let (nl, nn, fl, pl) = (lit(n), lit(n + 1), lit(self.fl()), lit(self.pl()));
        let xlen = lit((n + 1) * self.pl());
        let hlen = lit((n + 1) * self.fl());
        let qlen = lit(n * self.fl());
        let slen = lit(4 * n);
        let mlit = lit(m);
        let doc = format!(
            " Generated kernel for N = {n} links and M = {m} terms with the effects {}: the arithmetic of `chain_core::effects::EffectKernel` for these sizes and effects only. The chain's constants come from `set_params`; positions in metres, forces in the kernel's scaled units (T^2 C / R, R the reference link mass), the seed's pin-force convention.",
            self.s.effects.names().join(", ")
        );
        // Fields of the effects on.
        let mut fields = vec![quote! {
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
        }];
        let mut inits = vec![quote! {
            len: [0.0; #nl],
            inv_a: [0.0; #nl],
            rho: [0.0; #nl],
            weight: [0.0; #nl],
            inv_r: 0.0,
            vert: [0.0; #nl],
            vert_moment: [0.0; #nl],
        }];
        let mut sets = vec![quote! {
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
        }];
        if e.buoyancy {
            fields.push(quote! {
                /// Full uplift of each link over R, the water level.
                uplift: [f64; #nl],
                level: Option<f64>,
                /// Submerged fraction of each link over the subinterval.
                wet: [f64; #nl],
            });
            inits.push(quote!(uplift: [0.0; #nl], level: None, wet: [0.0; #nl],));
            sets.push(quote! {
                check(p.uplift, #nl)?;
                self.uplift.copy_from_slice(p.uplift);
                self.level = p.level;
            });
        }
        if e.added_mass {
            fields.push(quote! {
                /// Full normal added mass of each link over R, that of its submerged part,
                /// and n n^T's series.
                added: [f64; #nl],
                alpha: [f64; #nl],
                nn: [[[f64; 3]; #fl]; #nl],
            });
            inits.push(quote!(added: [0.0; #nl], alpha: [0.0; #nl], nn: [[[0.0; 3]; #fl]; #nl],));
            sets.push(quote! {
                check(p.added, #nl)?;
                self.added.copy_from_slice(p.added);
            });
        }
        if e.points {
            fields.push(quote! {
                /// Point masses over R at each node, their weights and full uplifts over R, and
                /// the net vertical load over the subinterval.
                node_mass: [f64; #nn],
                node_weight: [f64; #nn],
                node_uplift: [f64; #nn],
                node_vert: [f64; #nn],
            });
            inits.push(quote! {
                node_mass: [0.0; #nn],
                node_weight: [0.0; #nn],
                node_uplift: [0.0; #nn],
                node_vert: [0.0; #nn],
            });
            sets.push(quote! {
                check(p.node_mass, #nn)?;
                check(p.node_weight, #nn)?;
                check(p.node_uplift, #nn)?;
                self.node_mass.copy_from_slice(p.node_mass);
                self.node_weight.copy_from_slice(p.node_weight);
                self.node_uplift.copy_from_slice(p.node_uplift);
            });
        }
        if e.drag {
            fields.push(quote! {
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
            });
            inits.push(quote! {
                drag_n: [0.0; #nl],
                drag_t: [0.0; #nl],
                current: 0.0,
                ux: [[0.0; #fl]; #nn],
                uy: [[0.0; #fl]; #nn],
                pn: [#core::effect_terms::PairSeries::ZERO; #nl],
                pt: [#core::effect_terms::PairSeries::ZERO; #nl],
                i0n: [[0.0; #fl]; #nl],
                i0t: [[0.0; #fl]; #nl],
            });
            sets.push(quote! {
                check(p.drag_n, #nl)?;
                check(p.drag_t, #nl)?;
                self.drag_n.copy_from_slice(p.drag_n);
                self.drag_t.copy_from_slice(p.drag_t);
                // A current profile is not for this kernel (see `EffectParams::current`).
                self.current = p.current.ok_or(shape)?;
            });
        }
        if e.seabed {
            fields.push(quote! {
                /// The resting nodes of the factorised matrix, R (kg), the bed's height (m), the
                /// links' directions, the stretch forces' series (`chain_core::effects::slack`).
                contact: [bool; #nn],
                reference_mass: f64,
                bed: f64,
                dirs: [[f64; 2]; #nl],
                ex: [[f64; #fl]; #nl],
                ey: [[f64; #fl]; #nl],
                /// An impact's solution, velocities before it, jumps and released nodes
                /// (`chain_core::jump`).
                sol: [[f64; 4]; #nn],
                before: [[f64; 2]; #nn],
                jump: [[f64; 2]; #nn],
                released: [bool; #nn],
            });
            inits.push(quote! {
                contact: [false; #nn],
                reference_mass: 0.0,
                bed: 0.0,
                dirs: [[0.0; 2]; #nl],
                ex: [[0.0; #fl]; #nl],
                ey: [[0.0; #fl]; #nl],
                sol: [[0.0; 4]; #nn],
                before: [[0.0; 2]; #nn],
                jump: [[0.0; 2]; #nn],
                released: [false; #nn],
            });
            sets.push(quote! {
                self.reference_mass = p.reference_mass;
                self.bed = p.bed.ok_or(shape)?;
            });
        }
        let order_fns: Vec<TokenStream> = (0..=m).map(|j| self.effect_order(j)).collect();
        let order_calls: Vec<TokenStream> = (0..=m)
            .map(|j| {
                let f = format_ident!("order_{}", j);
                let seabed = if e.seabed {
                    quote!(reaction, tension,)
                } else {
                    quote!()
                };
                quote!(self.#f(x, y, h, v, q, p, gx, gy, zero, &dirs, t2, inv_t, #seabed)?;)
            })
            .collect();
        // Frozen loads (`chain_core::effects::kernel`'s `Frozen::update`).
        let uplift = if e.buoyancy {
            quote!(self.uplift[l])
        } else {
            quote!(0.0)
        };
        let added = if e.added_mass {
            quote!(self.added[l])
        } else {
            quote!(0.0)
        };
        let level = if e.buoyancy {
            quote!(self.level)
        } else {
            quote!(None)
        };
        let mut frozen_sets = vec![quote! {
            self.vert[l] = frozen[0];
            self.vert_moment[l] = frozen[1];
        }];
        if e.added_mass {
            frozen_sets.push(quote!(self.alpha[l] = frozen[2];));
        }
        if e.buoyancy {
            frozen_sets.push(quote!(self.wet[l] = frozen[3];));
        }
        let frozen_nodes = if e.points {
            quote! {
                for k in 0..#nn {
                    self.node_vert[k] = #core::effect_terms::frozen_node(
                        self.node_weight[k], self.node_uplift[k], #level, y[k * #pl],
                    );
                }
            }
        } else {
            quote!()
        };
        // Directions and frozen loads at the subinterval's start, and the factorisation.
        let prepare = quote! {
            let mut dirs = [[0.0f64; 2]; #nl];
            for l in 0..#nl {
                let inv_a = self.inv_a[l];
                dirs[l] = [
                    (x[(l + 1) * #pl] - x[l * #pl]) * inv_a,
                    (y[(l + 1) * #pl] - y[l * #pl]) * inv_a,
                ];
            }
            for l in 0..#nl {
                let frozen = #core::effect_terms::frozen_link(
                    self.weight[l], #uplift, #added, #level, y[l * #pl], y[(l + 1) * #pl],
                );
                #(#frozen_sets)*
            }
            #frozen_nodes
            self.factor(&dirs)?;
        };
        // The active set and multipliers: a seabed kernel needs them (and no slack link).
        let seabed_check = if e.seabed {
            quote! {
                let contact: &[bool; #nn] = (&*s.contact).try_into().map_err(|_| shape)?;
                let reaction: &mut [f64; #hlen] = s.reaction.try_into().map_err(|_| shape)?;
                let tension: &mut [f64; #qlen] = s.tension.try_into().map_err(|_| shape)?;
                if s.slack.len() != #nl || s.slack.iter().any(|&loose| loose) {
                    return Err(shape);
                }
                self.contact = *contact;
            }
        } else {
            quote!()
        };
        let impact = if e.seabed {
            quote! {
                fn impact(
                    &mut self,
                    s: #core::kernel::SeriesMut<'_>,
                    cause: #core::kernel::Impact,
                ) -> Result<#core::kernel::Impulses, #core::kernel::KernelError> {
                    let shape = #core::kernel::KernelError::Shape { links: #nl, terms: #mlit };
                    if s.x.len() != #xlen || s.y.len() != #xlen || s.contact.len() != #nn || s.slack.len() != #nl {
                        return Err(shape);
                    }
                    #core::jump::least_energy_jump(self, s, cause, #mlit)
                }
            }
        } else {
            quote!()
        };
        let jump_impl = if e.seabed {
            self.jump_impl(&ty, &prepare)
        } else {
            quote!()
        };
        let end_acc = self.end_accelerations();
        // Series of the loads on, or none (a kernel without the effect takes no series).
        let loads_check = if e.loads {
            quote! {
                let (q, p) = (s.q, s.p);
                if !q.is_empty() && (q.len() != #qlen || p.len() != #qlen) {
                    return Err(shape);
                }
            }
        } else {
            quote! {
                if !s.q.is_empty() {
                    return Err(shape);
                }
                let (q, p): (&[f64], &[f64]) = (&[], &[]);
            }
        };
        let forces_check = if e.points {
            quote! {
                let (gx, gy) = (s.gx, s.gy);
                if !gx.is_empty() && (gx.len() != #hlen || gy.len() != #hlen) {
                    return Err(shape);
                }
            }
        } else {
            quote! {
                if !s.gx.is_empty() {
                    return Err(shape);
                }
                let (gx, gy): (&[f64], &[f64]) = (&[], &[]);
            }
        };
        let signs_out = if e.drag {
            quote! {
                for l in 0..#nl {
                    let (pn, pt) = (&self.pn[l], &self.pt[l]);
                    for (i, s) in [pn.s0, pn.s1, pt.s0, pt.s1].into_iter().enumerate() {
                        signs[4 * l + i] = s;
                    }
                }
            }
        } else {
            quote!()
        };
        let signs_check = if e.drag {
            quote!(let signs: &mut [f64; #slen] = s.signs.try_into().map_err(|_| shape)?;)
        } else {
            quote!(let signs: &mut [f64; 0] = &mut [];)
        };
        let differences = self.first_differences();
        let solve = quote! {
            #loads_check
            #forces_check
            #signs_check
            let t2 = s.step * s.step;
            let inv_t = 1.0 / s.step;
            let zero = s.drag_zero;
            #seabed_check
            #prepare
            #(#end_acc)*
            #differences
            #(#order_calls)*
            #signs_out
        };
        let shape = self.shape_error();
        let setup = quote! {
            /// Takes the chain's constants (lengths and masses of the links, and those of
            /// this kernel's effects); an error if a table's length is not this kernel's
            /// or, with drag, the current is a profile.
            pub fn set_params(
                &mut self,
                p: &#core::effect_terms::EffectParams<'_>,
            ) -> Result<(), #core::kernel::KernelError> {
                #shape
                #(#sets)*
                Ok(())
            }
        };
        self.skeleton(Skeleton {
            doc,
            buffer_docs: false,
            fields: quote!(#(#fields)*),
            zeros: quote!(#(#inits)*),
            new_doc: quote! {
                /// A kernel with zeroed buffers and constants; give the chain's with
                /// [`Self::set_params`] before solving. It allocates nothing, ever.
            },
            // Every token of a `chain_solver!` expansion has the macro call's span, which
            // misleads this lint's line-based heuristic (the generated files pass it).
            allow: quote!(#[allow(clippy::possible_missing_comma)]),
            setup,
            orders: quote!(#(#order_fns)*),
            solve_allow: quote!(#[allow(unused_variables)]),
            constants: format_ident!("_c"),
            solve,
            impact,
            after: jump_impl,
        })
    }

    /// A seabed kernel's part in an impact (`chain_core::jump::JumpKernel`): its matrix at
    /// the impact's positions with the active set, one solve with it (the same forward and
    /// back substitution as an order's), the kinetic energy with its inertia. Its chain has
    /// no free end and no slack link.
    fn jump_impl(&self, ty: &proc_macro2::Ident, prepare: &TokenStream) -> TokenStream {
        let core = &self.core;
        let e = self.s.effects;
        let n = self.n();
        let (nl, nn) = (lit(n), lit(n + 1));
        let xlen = lit((n + 1) * self.pl());
        let mlit = lit(self.m());
        let alpha = if e.added_mass {
            quote!(self.alpha[l])
        } else {
            quote!(0.0)
        };
        let (mu_near, mu_far) = if e.points {
            (quote!(self.node_mass[l]), quote!(self.node_mass[l + 1]))
        } else {
            (quote!(0.0), quote!(0.0))
        };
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
        // The arrays of the effects on, or none (`chain_core::effect_terms::kinetic_energy`).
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
            #[allow(clippy::needless_range_loop)]
            impl #core::jump::JumpKernel for #ty {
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
                fn factor_at(
                    &mut self,
                    x: &[f64],
                    y: &[f64],
                    contact: &[bool],
                    slack: &[bool],
                ) -> Result<(), #core::kernel::KernelError> {
                    let shape = #core::kernel::KernelError::Shape { links: #nl, terms: #mlit };
                    let x: &[f64; #xlen] = x.try_into().map_err(|_| shape)?;
                    let y: &[f64; #xlen] = y.try_into().map_err(|_| shape)?;
                    let contact: &[bool; #nn] = contact.try_into().map_err(|_| shape)?;
                    if slack.iter().any(|&loose| loose) {
                        return Err(shape);
                    }
                    self.contact = *contact;
                    #prepare
                    self.dirs = dirs;
                    Ok(())
                }
                fn dir(&self, l: usize) -> [f64; 2] {
                    self.dirs[l]
                }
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
                #[allow(unused_mut, unused_variables)]
                fn solve_jump(&mut self) {
                    self.forward();
                    #sweep
                }
                fn sol(&self, k: usize) -> [f64; 4] {
                    self.sol[k]
                }
                fn before(&self, k: usize) -> [f64; 2] {
                    self.before[k]
                }
                fn set_before(&mut self, k: usize, v: [f64; 2]) {
                    self.before[k] = v;
                }
                fn jump(&self, k: usize) -> [f64; 2] {
                    self.jump[k]
                }
                fn set_jump(&mut self, k: usize, v: [f64; 2]) {
                    self.jump[k] = v;
                }
                fn released(&self, node: bool, i: usize) -> bool {
                    node && self.released[i]
                }
                fn set_released(&mut self, node: bool, i: usize) {
                    if node {
                        self.released[i] = true;
                    }
                }
                fn clear_released(&mut self) {
                    self.released = [false; #nn];
                }
                fn kinetic_energy(&self, vel: impl Fn(usize) -> [f64; 2]) -> f64 {
                    let e = #core::effect_terms::kinetic_energy(
                        &self.rho, #added, &self.dirs, #point_masses, vel,
                    );
                    e * self.reference_mass
                }
                /// No slack links in this kernel: no tension impulse.
                fn tension_impulse(&self, _l: usize, _contact: &[bool]) -> f64 {
                    0.0
                }
            }
        }
    }

    /// Order j of an effects kernel (`chain_core::effects::EffectKernel::solve`'s loop body):
    /// right sides, forward and back substitution, the new coefficients.
    fn effect_order(&self, j: usize) -> TokenStream {
        let core = &self.core;
        let e = self.s.effects;
        let n = self.n();
        let f = format_ident!("order_{}", j);
        let (nl, nn, fl, pl) = (lit(n), lit(n + 1), lit(self.fl()), lit(self.pl()));
        let xlen = lit((n + 1) * self.pl());
        let hlen = lit((n + 1) * self.fl());
        // The drag's zero threshold (`Series::drag_zero`), read only by the drag's terms.
        let zero = if e.drag {
            format_ident!("zero")
        } else {
            format_ident!("_zero")
        };
        let jl = lit(j);
        let ph = phi2(j);
        let j1 = proc_macro2::Literal::f64_suffixed((j + 1) as f64);
        let first = j == 0;
        let mut pre = Vec::new();
        if e.drag {
            let u = if first {
                quote!(self.current)
            } else {
                quote!(0.0)
            };
            pre.push(quote! {
                for k in 0..#nn {
                    self.ux[k][#jl] = #j1 * x[k * #pl + #jl + 1] * inv_t - #u;
                    self.uy[k][#jl] = #j1 * y[k * #pl + #jl + 1] * inv_t;
                }
            });
        }
        // The point load of node k at this order (`EffectKernel::solve`'s `node_load`).
        let node_load = if e.points {
            let vert = if first {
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
        } else {
            quote!()
        };
        let mut link = vec![quote! {
            let (k0, k1) = (l, l + 1);
            let [cl, sl] = dirs[l];
            let a = self.len[l];
            let inv_a = self.inv_a[l];
        }];
        if e.added_mass {
            link.push(quote! {
                self.nn[l][#jl] = #core::effect_terms::normal_tensor(#jl, &self.da[l], &self.db[l], inv_a * inv_a);
            });
        }
        let cauchy = if first {
            quote!(let cauchy = 0.0f64;)
        } else {
            quote! {
                let mut cauchy = 0.0f64;
                for r in 0..#jl {
                    cauchy += self.fx[l][r] * self.db[l][#jl - r] - self.fy[l][r] * self.da[l][#jl - r];
                }
            }
        };
        let rb0 = if first {
            quote!(t2 * self.vert[l])
        } else {
            quote!(0.0)
        };
        link.push(quote! {
            let mut ra = 0.0f64;
            let mut rb: f64 = #rb0;
            let mut rc = -t2 * self.vert_moment[l] * self.da[l][#jl] * inv_a;
            #cauchy
            rc -= cauchy * inv_a;
        });
        if e.loads {
            link.push(quote! {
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
            });
        }
        if e.points {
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
            link.push(quote! {
                if #far_moves {
                    let [gx, gy] = node_load(k1, &self.node_vert);
                    ra -= gx;
                    rb -= gy;
                    rc -= sl * gx - cl * gy;
                }
                #near_free
            });
        }
        if e.added_mass && !first {
            link.push(quote! {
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
            });
        }
        if e.drag {
            link.push(quote! {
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
                    );
                    ra -= t2 * fx * inv_r;
                    rb -= t2 * fy * inv_r;
                    rc -= t2 * mo * inv_r * inv_a;
                }
            });
        }
        let alpha_l = if e.added_mass {
            quote!(self.alpha[l])
        } else {
            quote!(0.0)
        };
        let left_end = if e.free_left {
            quote!()
        } else {
            quote! {
                if k0 == 0 {
                    #core::effect_terms::add_prescribed(
                        &mut r, true, self.rho[l], #alpha_l, dirs[l], self.ax[0][#jl], self.ay[0][#jl],
                    );
                }
            }
        };
        let right_end = if e.free_right {
            quote!()
        } else {
            quote! {
                if k1 == #nl {
                    #core::effect_terms::add_prescribed(
                        &mut r, false, self.rho[l], #alpha_l, dirs[l], self.ax[#nl][#jl], self.ay[#nl][#jl],
                    );
                }
            }
        };
        link.push(quote! {
            let rd = #core::kernel::quad_sum(#jl, &self.da[l], &self.db[l]) * (-#ph * 0.5 * inv_a);
            let mut r = [ra, rb, rc, rd];
            #left_end
            #right_end
            self.rhs[4 * l..4 * l + 4].copy_from_slice(&r);
        });
        // New coefficients (`EffectKernel::solve`): accelerations of moving nodes, pin forces.
        let scatter = |at: At, uk: &TokenStream| {
            let k = self.node_of(at);
            let kl = self.idx(at, 0);
            let hi = self.flat(at, self.fl(), j);
            let xi2 = self.flat(at, self.pl(), j + 2);
            let kind = self.node_kind(k);
            let mut s = quote!();
            let xc = match kind {
                NodeKind::Interior => Some(2usize),
                NodeKind::Free => Some(0),
                NodeKind::Prescribed => None,
            };
            if let Some(xc) = xc {
                let (xa, ya) = (lit(xc), lit(xc + 1));
                if e.seabed {
                    // A resting node's Y column holds its bed reaction (no free end here).
                    s.extend(quote! {
                        let (xa, mut ya) = (#uk[#xa], #uk[#ya]);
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
                    });
                } else {
                    s.extend(quote! {
                        self.ax[#kl][#jl] = #uk[#xa];
                        self.ay[#kl][#jl] = #uk[#ya];
                        x[#xi2] = #uk[#xa] * inv_phi;
                        y[#xi2] = #uk[#ya] * inv_phi;
                    });
                }
            } else if e.seabed {
                s.extend(quote!(reaction[#hi] = 0.0;));
            }
            match kind {
                NodeKind::Free if e.points => {
                    // Left: the negative (-1 times, exactly).
                    s.extend(quote! {
                        let [gx, gy] = node_load(#kl, &self.node_vert);
                        let mu = self.node_mass[#kl];
                    });
                    s.extend(if k == 0 {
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
                }
                // No body at the free end: its pin force is zero.
                NodeKind::Free => s.extend(quote! {
                    h[#hi] = 0.0;
                    v[#hi] = 0.0;
                }),
                _ => s.extend(quote! {
                    h[#hi] = #uk[0];
                    v[#hi] = #uk[1];
                }),
            }
            s
        };
        let node = |at: At| scatter(at, &quote!(u));
        let sweep = self.backward_sweep(&node);
        let interior_load = if e.points {
            quote! {
                if k1 < #nl {
                    let [gx, gy] = node_load(k1, &self.node_vert);
                    let mu = self.node_mass[k1];
                    hx += gx - mu * self.ax[k1][#jl];
                    hy += gy - mu * self.ay[k1][#jl];
                }
            }
        } else {
            quote!()
        };
        // The bed's reaction at an interior far node, and the link's stretch force and
        // mean tension (`chain_core::effects::slack`).
        let (bed_load, tension, seabed_params) = if e.seabed {
            let qlen = lit(n * self.fl());
            (
                quote! {
                    if k1 < #nl {
                        hy += reaction[k1 * #fl + #jl];
                    }
                },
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
                },
                quote!(reaction: &mut [f64; #hlen], tension: &mut [f64; #qlen],),
            )
        } else {
            (quote!(), quote!(), quote!())
        };
        let doc = format!(" Order j = {j} of the subinterval.");
        let j2 = lit(j + 2);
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
                #(#pre)*
                #node_load
                for l in 0..#nl {
                    #(#link)*
                }
                self.forward();
                #sweep
                for l in 0..#nl {
                    let (k0, k1) = (l, l + 1);
                    let inertia = self.rho[l] + #alpha_l;
                    let (mut hx, mut hy) = (h[k1 * #fl + #jl], v[k1 * #fl + #jl]);
                    #interior_load
                    #bed_load
                    self.fx[l][#jl] = hx - inertia * (2.0 * self.ax[k1][#jl] + self.ax[k0][#jl]) * #core::kernel::SIXTH;
                    self.fy[l][#jl] = hy - inertia * (2.0 * self.ay[k1][#jl] + self.ay[k0][#jl]) * #core::kernel::SIXTH;
                    self.da[l][#j2] = x[k1 * #pl + #j2] - x[k0 * #pl + #j2];
                    self.db[l][#j2] = y[k1 * #pl + #j2] - y[k0 * #pl + #j2];
                    #tension
                }
                Ok(())
            }
        }
    }
}
