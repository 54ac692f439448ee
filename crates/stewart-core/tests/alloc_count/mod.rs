//! Counting allocations: a global allocator that counts, per thread, while `COUNTING` is set.
//! Included (`mod alloc_count;`) by the test binaries that check "no allocation per sample";
//! each binary has its own global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The counting allocator (the system's, counted).
pub struct Counting;

thread_local! {
    // Only the measuring thread counts, and each thread has its own count: the harness and the
    // other tests allocate on their own threads.
    /// Whether this thread counts.
    pub static COUNTING: Cell<bool> = const { Cell::new(false) };
    /// This thread's count.
    pub static COUNT: Cell<usize> = const { Cell::new(0) };
}

/// This thread's allocations while counting.
pub fn allocations() -> usize {
    COUNT.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;
