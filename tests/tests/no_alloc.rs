//! No allocation in a step after set-up: a counting global allocator watches 200
//! subintervals of the generic path (ends, distributed loads, M + 1 solves, continuation,
//! dense output), with fixed and with tolerance-driven steps.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use chain_core::initial::initial_state;
use chain_core::kernel::GenericKernel;
use chain_core::stepper::{Stepper, Stepping};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_does_not_allocate() {
    let text = common::example1(8, 0.0125, 10.0, 0.1)
        + "[[loads]]\nlinks = [2, 3]\nq = \"3*sin(t)\"\np = \"2 + t^2\"\n";
    let s = common::scene(&text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let mut stepper = Stepper::new(&s.model, GenericKernel::new(10, 8), &init.state, 0.0125);
    let (mut p, mut v, mut a, mut f) = (
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
        vec![[0.0; 2]; 11],
    );
    stepper.advance().unwrap();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..200 {
        stepper.advance().unwrap();
        let dense = stepper.dense();
        dense.kinematics(0.5, &mut p, &mut v, &mut a);
        dense.pin_forces(0.5, &mut f);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(after - before, 0, "allocations during 200 subintervals");
    assert!(f[10][1] > 0.0);

    // Tolerance-driven steps too (Jorba-Zou step, rescaling, residual check). In the same
    // test: the counter is global, and tests of one binary run in parallel.
    let stepping = Stepping::Adaptive {
        tolerance: 1e-9,
        max_step: 0.05,
    };
    let mut stepper =
        Stepper::with_stepping(&s.model, GenericKernel::new(10, 8), &init.state, stepping);
    stepper.advance().unwrap();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..200 {
        stepper.advance().unwrap();
        stepper.dense().pin_forces(0.5, &mut f);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(
        after - before,
        0,
        "allocations during 200 tolerance-driven subintervals"
    );
    assert!(stepper.stats().accepted == 201 && stepper.next_start() > 1.0);
}
