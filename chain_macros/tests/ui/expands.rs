use chain_core::kernel::Kernel;

chain_macros::chain_solver!(links = 3, terms = 2, effects = [weight, loads]);

fn main() {
    let k = KernelN3M2WeightLoads::new();
    assert_eq!((k.links(), k.terms()), (3, 2));
}
