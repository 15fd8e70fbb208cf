//! The tests' counting global allocator, written once for every test binary that checks
//! that a step, a tick or an evaluation allocates nothing.
//!
//! A test binary installs it and compares counts around the code under test:
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;
//!
//! let before = counting_alloc::allocations();
//! // ... the code that must not allocate ...
//! assert_eq!(counting_alloc::allocations() - before, 0);
//! ```
//!
//! Every call that hands out memory counts (`alloc`, `alloc_zeroed`, `realloc`), on the
//! calling thread only: the test harness's own threads may allocate meanwhile, and a
//! process-wide count would see them. It forwards to the system allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Allocations made by this thread.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Counts one allocation on the calling thread (not during its teardown, when the
/// thread-local is gone).
fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// Allocations made so far by the calling thread.
pub fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

/// The system allocator, counting what the calling thread allocates.
pub struct Counting;

// SAFETY: every method forwards to `System` with the same arguments; counting touches
// only a thread-local cell and never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[cfg(test)]
mod tests {
    #[global_allocator]
    static GLOBAL: super::Counting = super::Counting;

    /// The count sees a vector's allocation and its growth, and nothing when nothing is
    /// allocated (a counter that never moved would pass every no-allocation test).
    #[test]
    fn counts_this_threads_allocations() {
        let before = super::allocations();
        let x = 1.0f64 + 2.0;
        assert_eq!(super::allocations(), before, "{x}");
        let mut v: Vec<u64> = Vec::with_capacity(1);
        v.push(1);
        assert_eq!(super::allocations(), before + 1);
        v.extend(0..100);
        assert!(super::allocations() >= before + 2, "growth is a realloc");
        let z = vec![0u8; 4096];
        assert!(super::allocations() >= before + 3, "{}", z.len());
    }
}
