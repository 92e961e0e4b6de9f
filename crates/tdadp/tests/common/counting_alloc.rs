//! A global allocator that counts allocations and defers to `System`, for the tests that the
//! hot path allocates nothing. Include it with `#[path = "common/counting_alloc.rs"] mod …;`
//! in a test file of one test (the counter is global to the process) and install it there
//! with `#[global_allocator]`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The counting allocator.
pub struct Counting;

/// Allocations and reallocations so far.
pub static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

/// Allocations so far (read before and after the code under test).
pub fn allocations() -> usize {
    ALLOCATIONS.load(Ordering::SeqCst)
}

// A global allocator is unsafe to implement; this one only counts and defers to System.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
