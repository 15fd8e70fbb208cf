chain_macros::chain_solver!(links = 10, terms = 5, effects = [weight, drag]);
fn main() {}
