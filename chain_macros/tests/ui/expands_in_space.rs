use chain_core::kernel::Kernel;

chain_macros::chain_solver!(links = 3, terms = 2, effects = [weight, loads], dims = 3);

fn main() {
    let k = SpaceKernelN3M2WeightLoads::new();
    assert_eq!((Kernel::<3>::links(&k), Kernel::<3>::terms(&k)), (3, 2));
}
