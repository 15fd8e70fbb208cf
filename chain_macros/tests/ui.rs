//! Compile-time behaviour of `chain_solver!`: a valid call expands into a kernel; each
//! invalid argument is an error pointing at its token (expected messages in `ui/*.stderr`).

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.pass("tests/ui/expands.rs");
    t.pass("tests/ui/expands_in_space.rs");
    t.compile_fail("tests/ui/links_too_few.rs");
    t.compile_fail("tests/ui/terms_out_of_range.rs");
    t.compile_fail("tests/ui/unknown_effect.rs");
    t.compile_fail("tests/ui/effects_that_cannot_go_together.rs");
    t.compile_fail("tests/ui/repeated_key.rs");
    t.compile_fail("tests/ui/unknown_key.rs");
    t.compile_fail("tests/ui/bad_dims.rs");
}
