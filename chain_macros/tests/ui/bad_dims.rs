chain_macros::chain_solver!(links = 10, terms = 5, dims = 4);
chain_macros::chain_solver!(links = 10, terms = 5, effects = [weight, drag, buoyancy], dims = 3);
fn main() {}
