//! The generated kernel embedded as a controller would use it: a `FixedChain` on the
//! stack, ticked with measured end motion. A counting global allocator shows that ticks
//! allocate nothing, and the ticks reproduce the runtime stepper driven by the same
//! (constant-acceleration) end motion to 1e-9 relative in the fairlead force.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use chain_core::fixed::{EndSample, FixedChain};
use chain_core::kernel::{Kernel, LinkConstants, continue_coordinate};
use generated::KernelN10M5Weight as K;

struct Counting;
thread_local! {
    /// Allocations made by this thread: the test harness's own threads may allocate
    /// meanwhile, and a process-wide count would see them.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Counts one allocation on the calling thread (not during its teardown).
fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// Allocations made so far by the calling thread.
fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn fairlead(t: f64) -> EndSample {
    EndSample {
        pos: [30.0 + 5.0 * (0.5 * t).cos(), 20.0 + 3.0 * (1.25 * t).cos()],
        vel: [-2.5 * (0.5 * t).sin(), -3.75 * (1.25 * t).sin()],
        acc: [-1.25 * (0.5 * t).cos(), -4.6875 * (1.25 * t).cos()],
    }
}

#[test]
fn ticks_do_not_allocate_and_match_the_stepper() {
    let chain = chain_core::model::Chain {
        links: 10,
        length: 47.0,
        mass_per_length: 50.0 / 9.81,
        gravity: 9.81,
    };
    let start = chain_core::statics::catenary(&chain, [0.0, 0.0], fairlead(0.0).pos).unwrap();
    let constants = LinkConstants {
        link_length: 4.7,
        mass_per_length: 50.0 / 9.81,
        gravity: 9.81,
    };
    let dt = 0.0125;
    let mut fixed = FixedChain::<K, { K::X_LEN }, { K::H_LEN }>::new(
        K::new(),
        constants,
        dt,
        &start.nodes,
        &[[0.0; 2]; 11],
    )
    .unwrap();
    // The same ticks through the generic kernel on the runtime's buffers.
    let mut generic = chain_core::kernel::GenericKernel::new(10, 5);
    let mut series = chain_core::kernel::Series::new(10, 5, false);
    series.step = dt;
    for k in 0..=10 {
        series.x[k * 8] = start.nodes[k][0];
        series.y[k * 8] = start.nodes[k][1];
    }
    let before = allocations();
    let mut worst: f64 = 0.0;
    for tick in 0..400u32 {
        let t = f64::from(tick) * dt;
        fixed.tick(&EndSample::default(), &fairlead(t)).unwrap();
        // Generic: continuation then the same end coefficients.
        if tick > 0 {
            for k in 1..10 {
                continue_coordinate(&mut series.x[k * 8..(k + 1) * 8]);
                continue_coordinate(&mut series.y[k * 8..(k + 1) * 8]);
            }
        }
        let e = fairlead(t);
        for (c, i) in [(&mut series.x, 0), (&mut series.y, 1)] {
            let s = &mut c[80..88];
            s.fill(0.0);
            s[0] = e.pos[i];
            s[1] = dt * e.vel[i];
            s[2] = 0.5 * dt * dt * e.acc[i];
        }
        generic.solve(&constants, series.view()).unwrap();
        let scale = 4.7 * 50.0 / 9.81 / (dt * dt);
        let f = fixed.pin_force(10, 0.0);
        let g = [scale * series.h[60], scale * series.v[60]];
        worst = worst.max((f[0] - g[0]).abs().max((f[1] - g[1]).abs()) / g[1].abs());
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "allocations during 400 ticks (generic path included)"
    );
    assert!(
        worst < 1e-9,
        "fixed-size ticks differ from the generic path by {worst:e}"
    );
}
