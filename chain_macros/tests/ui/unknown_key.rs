chain_macros::chain_solver!(links = 10, terms = 5, order = 3);
fn main() {}
