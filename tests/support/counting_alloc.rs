//! A counting global allocator for the no-allocation tests: included once at the root of
//! each crate's test binary (`crates/*/tests/suite.rs`:
//! `#[path = ".../tests/support/counting_alloc.rs"] mod counting_alloc;`), then
//! `counting_alloc::allocations(|| ...)` counts the allocations (and reallocations) the
//! closure makes on this thread. Counts are per thread, so the other tests of the binary,
//! running on their own threads, do not mix into them.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards to the system allocator and counts, per thread.
pub struct Counting;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations so far on this thread.
pub fn count() -> usize {
    COUNT.with(|c| c.get())
}

/// How many allocations `f` makes on this thread.
pub fn allocations<F: FnMut()>(mut f: F) -> usize {
    let before = count();
    f();
    count() - before
}
