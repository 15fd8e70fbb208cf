//! `chain_solver!(links = 10, terms = 5, effects = [weight])` expands into the fixed-size
//! kernel `KernelN10M5Weight` (implementing `chain_core::kernel::Kernel`) in the calling
//! crate; with `dims = 3`, into the kernel in space `SpaceKernelN10M5Weight` (implementing
//! `chain_core::kernel::Kernel<3>`). Parsing and validation are in [`args`]; expansion is `chain_codegen`'s, the
//! same generator as `cargo xtask gen`. Invalid arguments are compile errors pointing at
//! the offending token, all reported at once.

mod args;

use proc_macro::TokenStream;

#[proc_macro]
pub fn chain_solver(input: TokenStream) -> TokenStream {
    match args::parse(input.into()) {
        Ok(spec) => chain_codegen::kernel_tokens(&spec, &quote::quote!(::chain_core)).into(),
        Err(e) => e.to_compile_error().into(),
    }
}
