chain_macros::chain_solver!(links = 10, terms = 5, links = 4);
fn main() {}
