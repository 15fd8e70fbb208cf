chain_macros::chain_solver!(links = 1, terms = 5, effects = [weight]);
fn main() {}
