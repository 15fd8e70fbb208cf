chain_macros::chain_solver!(links = 10, terms = 40, effects = [weight]);
fn main() {}
