//! The skeleton every generated kernel has, whatever its family: the struct with the
//! buffers of the elimination and of the orders, its size constants, `new`, `Default`,
//! and the `chain_core::kernel::Kernel` impl around the family's solve.
//!
//! The seed's kernels ([`Gen::kernel`]) and the effect-set kernels
//! ([`Gen::effect_kernel`]) emit this code from here alike; what differs between them is
//! what each puts into it, a [`Skeleton`].

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::{Gen, lit};

/// What a kernel family puts into the shared skeleton.
pub(crate) struct Skeleton {
    /// The struct's doc comment.
    pub doc: String,
    /// Whether the shared buffers' fields carry their doc comments (the seed's kernels';
    /// an effect set's kernel documents only its own fields and the right sides).
    pub buffer_docs: bool,
    /// The family's fields after the shared buffers, and their values in `new`.
    pub fields: TokenStream,
    pub zeros: TokenStream,
    /// `new`'s doc comment.
    pub new_doc: TokenStream,
    /// Lints allowed on both impls, before the loops' `needless_range_loop`.
    pub allow: TokenStream,
    /// Methods of the struct before the factorisation (an effect set's `set_params`).
    pub setup: TokenStream,
    /// The functions of the orders 0..=M.
    pub orders: TokenStream,
    /// Attributes of `Kernel::solve` and the name of its `LinkConstants` parameter.
    pub solve_allow: TokenStream,
    pub constants: Ident,
    /// `Kernel::solve`'s body between the views of the series and its `Ok(())`.
    pub solve: TokenStream,
    /// `Kernel` methods after `solve` (a seabed kernel's `impact`).
    pub impact: TokenStream,
    /// Items after the `Kernel` impl (a seabed kernel's `chain_core::jump::JumpKernel`).
    pub after: TokenStream,
}

impl Gen {
    /// The whole kernel: the struct, its inherent impl (constants, `new`, the family's
    /// setup, the factorisation of Eqs. (35a-35c, 37), the substitutions and the orders),
    /// `Default`, the `Kernel` impl and what follows it.
    pub(crate) fn skeleton(&self, k: Skeleton) -> TokenStream {
        let core = &self.core;
        let ty = self.kernel_type();
        let (nl, ml) = (lit(self.n()), lit(self.m()));
        let kernel_struct = self.kernel_struct(&k.doc, k.buffer_docs, &k.fields);
        let constants = self.kernel_constants();
        let new = self.kernel_new(&k.new_doc, &k.zeros);
        let factor_fn = self.factor_fn();
        let substitution_fns = self.substitution_fns();
        let common = self.kernel_common();
        let solve = self.solve_fn(&k.solve_allow, &k.constants, &k.solve);
        let Skeleton {
            allow,
            setup,
            orders,
            impact,
            after,
            ..
        } = k;
        quote! {
            #kernel_struct

            #allow
            // The loops over links and nodes index several arrays with one index.
            #[allow(clippy::needless_range_loop)]
            impl #ty {
                #constants
                #new
                #setup
                #factor_fn
                #substitution_fns
                #orders
            }

            impl Default for #ty {
                fn default() -> Self {
                    Self::new()
                }
            }

            #allow
            #[allow(clippy::needless_range_loop)]
            impl #core::kernel::Kernel for #ty {
                type Shape = #core::kernel::Fixed<#nl, #ml>;
                #common
                #solve
                #impact
            }

            #after
        }
    }

    /// The kernel's type name, e.g. `KernelN10M5Weight`.
    pub(crate) fn kernel_type(&self) -> Ident {
        format_ident!("{}", self.s.type_name())
    }

    /// The struct: every node's block, multipliers, pivots and pivots' reciprocals of the
    /// elimination (`chain_core::block`), the orders' accelerations X, Y, link differences
    /// dA, dB and effective forces Fx, Fy (Eqs. 34a-34d), one order's right sides; then the
    /// family's fields.
    fn kernel_struct(&self, doc: &str, buffer_docs: bool, fields: &TokenStream) -> TokenStream {
        let ty = self.kernel_type();
        let (nl, nn) = (lit(self.n()), lit(self.n() + 1));
        let (fl, pl) = (lit(self.fl()), lit(self.pl()));
        let rhs_len = lit(4 * self.n());
        let doc_of = |d: TokenStream| if buffer_docs { d } else { quote!() };
        let a = doc_of(quote! {
            /// Block of each node after elimination (`chain_core::block::Step::a`).
        });
        let l = doc_of(quote! {
            /// Multipliers of each node's elimination.
        });
        let piv = doc_of(quote! {
            /// Pivot row chosen at each column of each node.
        });
        let inv = doc_of(quote! {
            /// Reciprocals of U's diagonal.
        });
        let ax = doc_of(quote! {
            /// Second-derivative coefficients X_{kr}, Y_{kr} of every node.
        });
        let da = doc_of(quote! {
            /// Link differences dA_{li}, dB_{li} of the orders known so far.
        });
        let fx = doc_of(quote! {
            /// Effective forces Fx_{lr}, Fy_{lr} at each link's far node.
        });
        quote! {
            #[doc = #doc]
            #[derive(Clone, Debug)]
            pub struct #ty {
                #a
                a: [[[f64; 8]; 6]; #nn],
                #l
                l: [[[f64; 4]; 6]; #nn],
                #piv
                piv: [[usize; 4]; #nn],
                #inv
                inv: [[f64; 4]; #nn],
                #ax
                ax: [[f64; #fl]; #nn],
                ay: [[f64; #fl]; #nn],
                #da
                da: [[f64; #pl]; #nl],
                db: [[f64; #pl]; #nl],
                #fx
                fx: [[f64; #fl]; #nl],
                fy: [[f64; #fl]; #nl],
                /// One order's right sides (4 per link) and the pivot rows' right sides of
                /// each node after the forward substitution (`chain_core::block::BlockLu::solve`).
                rhs: [f64; #rhs_len],
                ys: [[f64; 4]; #nn],
                #fields
            }
        }
    }

    /// The sizes as associated constants: N, M and the lengths of the series' buffers.
    pub(crate) fn kernel_constants(&self) -> TokenStream {
        let n = self.n();
        let (nl, ml) = (lit(n), lit(self.m()));
        let xlen = lit((n + 1) * self.pl());
        let hlen = lit((n + 1) * self.fl());
        quote! {
            /// Number of links N.
            pub const LINKS: usize = #nl;
            /// Number of orders M.
            pub const TERMS: usize = #ml;
            /// Length of each position-coefficient buffer, (N + 1)(M + 3).
            pub const X_LEN: usize = #xlen;
            /// Length of each force-coefficient buffer, (N + 1)(M + 1).
            pub const H_LEN: usize = #hlen;
        }
    }

    /// `new`: the struct with every buffer zeroed, then the family's fields' values.
    fn kernel_new(&self, doc: &TokenStream, zeros: &TokenStream) -> TokenStream {
        let (nl, nn) = (lit(self.n()), lit(self.n() + 1));
        let (fl, pl) = (lit(self.fl()), lit(self.pl()));
        let rhs_len = lit(4 * self.n());
        quote! {
            #doc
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
                    rhs: [0.0; #rhs_len],
                    ys: [[0.0; 4]; #nn],
                    #zeros
                }
            }
        }
    }

    /// The `Kernel` methods every generated kernel has alike: sizes, name and the pivot
    /// ratio (`chain_core::block::BlockLu::pivot_ratio`: every pivot's reciprocal).
    pub(crate) fn kernel_common(&self) -> TokenStream {
        let core = &self.core;
        let (nl, ml) = (lit(self.n()), lit(self.m()));
        let name = format!("generated {}", self.s.module_name());
        let pivot_terms = self.pivot_terms();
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
                #pivot_terms
                hi / lo
            }
        }
    }

    /// `Kernel::solve`: the series' buffers as fixed-size arrays (an error naming the
    /// kernel's shape for any other length), then the family's `body`.
    fn solve_fn(&self, allow: &TokenStream, constants: &Ident, body: &TokenStream) -> TokenStream {
        let core = &self.core;
        let shape = self.shape_error();
        let xlen = lit((self.n() + 1) * self.pl());
        let hlen = lit((self.n() + 1) * self.fl());
        let ml = lit(self.m());
        quote! {
            fn solve(
                &mut self,
                c: &#core::kernel::LinkConstants,
                s: #core::kernel::SeriesMut<'_>,
            ) -> Result<(), #core::kernel::KernelError> {
                self.solve_terms(c, s, #ml).map(|_| ())
            }
            #allow
            fn solve_terms(
                &mut self,
                #constants: &#core::kernel::LinkConstants,
                s: #core::kernel::SeriesMut<'_>,
                terms: usize,
            ) -> Result<usize, #core::kernel::KernelError> {
                #shape
                let [x, y] = s.pos;
                let [h, v] = s.force;
                let x: &mut [f64; #xlen] = x.try_into().map_err(|_| shape)?;
                let y: &mut [f64; #xlen] = y.try_into().map_err(|_| shape)?;
                let h: &mut [f64; #hlen] = h.try_into().map_err(|_| shape)?;
                let v: &mut [f64; #hlen] = v.try_into().map_err(|_| shape)?;
                #body
                Ok(terms.min(#ml))
            }
        }
    }

    /// `let shape = ...`: the error of a buffer whose length is not this kernel's.
    pub(crate) fn shape_error(&self) -> TokenStream {
        let core = &self.core;
        let (nl, ml) = (lit(self.n()), lit(self.m()));
        quote!(let shape = #core::kernel::KernelError::Shape { links: #nl, terms: #ml };)
    }

    /// The link differences dA_{l0}, dB_{l0}, dA_{l1}, dB_{l1} of the orders known at the
    /// subinterval's start, from the positions' and velocities' coefficients.
    pub(crate) fn first_differences(&self) -> TokenStream {
        let (nl, pl) = (lit(self.n()), lit(self.pl()));
        quote! {
            for l in 0..#nl {
                for i in 0..2 {
                    self.da[l][i] = x[(l + 1) * #pl + i] - x[l * #pl + i];
                    self.db[l][i] = y[(l + 1) * #pl + i] - y[l * #pl + i];
                }
            }
        }
    }
}
