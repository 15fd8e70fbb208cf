//! The generated kernels in space embedded as the plane's are: no allocation in a step of
//! the stepper or in a tick of a `FixedChain<_, _, _, 3>` (a counting global allocator),
//! no std in their source or in their crate, and the controller example in space
//! (`examples/controller_space.rs`), run here so that it keeps working.

use chain_core::fixed::{EndSample, FixedChain};
use chain_core::initial::initial_state_in_space;
use chain_core::kernel::LinkConstants;
use chain_core::scene::{Scene, parse_scene};
use chain_core::stepper::Stepper;
use generated::{SpaceKernelN10M5Weight, SpaceKernelN50M12Weight};

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

use counting_alloc::allocations;

#[path = "../examples/controller_space.rs"]
#[allow(dead_code)]
mod controller_space;

/// `scenes/example1_space.toml` (the fairlead moving in all three axes) with `links` links
/// and M = `terms`.
fn example1_space(links: usize, terms: usize) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/example1_space.toml");
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains("links = 10\n") && text.contains("terms = 12\n"));
    let text = text
        .replace("links = 10\n", &format!("links = {links}\n"))
        .replace("terms = 12\n", &format!("terms = {terms}\n"));
    parse_scene(&text).unwrap()
}

/// 200 tolerance-driven subintervals of example 1 in space (tolerance 1e-10, the scene's)
/// on the generated kernel in space, N = 10 and M = 5, and 60 at N = 50, M = 12: the
/// kernel, continuation, step control, residual check, drift projection and dense output
/// allocate nothing. Bound: zero allocations, since every buffer is a fixed-size array in
/// the kernel or sized when the stepper is built.
#[test]
fn steps_in_space_do_not_allocate() {
    fn check<K: chain_core::kernel::Kernel<3>>(scene: &Scene, kernel: K, steps: usize) {
        let init = initial_state_in_space(&scene.model, &scene.initial).unwrap();
        let mut stepper = Stepper::with_settings(&scene.model, kernel, &init.state, &scene.solver);
        let n = scene.model.chain.links;
        let mut f = vec![[0.0; 3]; n + 1];
        let (mut p, mut v, mut a) = (f.clone(), f.clone(), f.clone());
        stepper.advance().unwrap();
        let before = allocations();
        for _ in 0..steps {
            stepper.advance().unwrap();
            let dense = stepper.dense();
            dense.kinematics(0.5, &mut p, &mut v, &mut a);
            dense.pin_forces(0.5, &mut f);
        }
        assert_eq!(
            allocations() - before,
            0,
            "allocations in {steps} steps, N = {n}"
        );
        // The fairlead carries the chain's weight upwards.
        assert!(stepper.next_start() > 0.0 && f[n][2] > 0.0, "{f:?}");
    }
    check(&example1_space(10, 5), SpaceKernelN10M5Weight::new(), 200);
    check(&example1_space(50, 12), SpaceKernelN50M12Weight::new(), 60);
}

/// A fixed-size line in space, `FixedChain<SpaceKernelN10M5Weight, X, H, 3>`, ticked 400
/// times (5 s at 12.5 ms) with the fairlead's motion of the example: no allocation in the
/// ticks. Bound: zero, the whole state being the one value on the stack.
#[test]
fn fixed_chain_in_space_ticks_do_not_allocate() {
    type K = SpaceKernelN10M5Weight;
    let scene = example1_space(10, 5);
    let init = initial_state_in_space(&scene.model, &scene.initial).unwrap();
    let chain = &scene.model.chain;
    let constants = LinkConstants {
        link_length: chain.link_length(),
        mass_per_length: chain.mass_per_length,
        gravity: chain.gravity,
    };
    let mut line = FixedChain::<K, { K::X_LEN }, { K::H_LEN }, 3>::new(
        K::new(),
        constants,
        controller_space::TICK,
        &init.state.nodes,
        &init.state.velocities,
    )
    .unwrap();
    let anchor = EndSample::<3>::default();
    let before = allocations();
    let mut largest = 0.0f64;
    for tick in 0..400u32 {
        let t = f64::from(tick) * controller_space::TICK;
        line.tick(&anchor, &controller_space::fairlead(t)).unwrap();
        largest = largest.max(line.pin_force(10, 1.0)[2]);
    }
    assert_eq!(allocations() - before, 0, "allocations in 400 ticks");
    // The fairlead holds up about the chain's weight (47 m at 50 N/m) or more.
    assert!(largest > 2000.0, "{largest} N");
}

/// The controller example in space, 800 ticks (10 s): the generated kernel's series equal
/// `SpaceKernel`'s on the same ticks to the last bit, every coefficient of every tick
/// (`f64::to_bits`), and the fairlead force is finite and upward.
#[test]
fn the_controller_example_in_space_runs() {
    let outcome = controller_space::run(800, 0).unwrap();
    assert_eq!(outcome.differing, 0, "{outcome:?}");
    assert!(outcome.last_force.iter().all(|f| f.is_finite()) && outcome.last_force[2] > 0.0);
}

/// The kernels in space are part of the `#![no_std]` crate and their source names nothing
/// of std or of the heap (no `std::`, no `alloc::`, `Vec` or `Box`, no `unwrap`): what the
/// crate's no_std build (`no_std.rs`, on cargo's resolved graph) builds them with.
#[test]
fn kernels_in_space_are_no_std() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/src/");
    let lib = std::fs::read_to_string(format!("{dir}lib.rs")).unwrap();
    assert!(lib.contains("#![no_std]"));
    assert!(!generated::KERNELS_IN_SPACE.is_empty());
    for &(n, m, weight, loads) in generated::KERNELS_IN_SPACE {
        let mut name = format!("space_n{n}_m{m}");
        for (on, effect) in [(weight, "_weight"), (loads, "_loads")] {
            if on {
                name.push_str(effect);
            }
        }
        assert!(
            lib.contains(&format!("pub mod {name};")),
            "{name} not in lib.rs"
        );
        let source = std::fs::read_to_string(format!("{dir}{name}.rs")).unwrap();
        for forbidden in ["std::", "alloc::", "Vec<", "Box<", ".unwrap()", "vec!"] {
            assert!(!source.contains(forbidden), "{name}.rs names {forbidden}");
        }
    }
}
