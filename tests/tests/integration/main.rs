//! The integration tests of the workspace, as modules of one test binary: the crates are
//! compiled and linked once for all of them, not once per file. `tests/tests/no_alloc.rs`
//! stays a binary of its own: its counting allocator must see one test at a time.
//!
//! Run one module with a filter on its path, for example
//! `cargo test --release -p chain_tests --test integration drag:: -- --nocapture`.

#[path = "../common/mod.rs"]
mod common;

mod adaptive;
mod bad_input;
mod bed_statics;
mod conditioning;
mod convergence;
mod coupling;
mod cross_check;
mod degenerate_starts;
mod drag;
mod drift;
mod dynamics;
mod effects;
mod effects_generated;
mod effects_reference;
mod equivalence;
mod general3d_selftest;
mod hard_cases;
mod large_n;
mod moordyn;
mod moorpy;
mod random_scenes;
mod reference3d_selftest;
mod reference_selftest;
mod rest_starts;
mod seabed_start;
mod snap_load;
mod space;
mod space_generated;
mod space_kernel;
mod space_mechanics;
mod space_runs;
mod statics;
mod unilateral;
mod unilateral_reference;
