//! A counting global allocator, to show that sgp's request paths allocate
//! nothing of their own. Allocations are counted per thread, and those made
//! inside [`foreign`] (around iceoryx2 calls, which allocate a few small
//! objects per request in 0.10) are counted apart from sgp's own.
//!
//! A binary opts in with
//! `#[global_allocator] static A: CountingAllocator = CountingAllocator;`;
//! without it, [`foreign`] costs two thread-local writes and the counts stay 0.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static OURS: Cell<u64> = const { Cell::new(0) };
    static THEIRS: Cell<u64> = const { Cell::new(0) };
    static IN_FOREIGN: Cell<bool> = const { Cell::new(false) };
}

/// The system allocator, counting allocations (and reallocations) per thread.
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

#[inline]
fn count() {
    // `try_with`: during thread teardown the thread-locals may be gone.
    let foreign = IN_FOREIGN.try_with(Cell::get).unwrap_or(false);
    let cell = if foreign { &THEIRS } else { &OURS };
    let _ = cell.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` (a call into iceoryx2) with its allocations counted as foreign.
#[inline]
pub fn foreign<R>(f: impl FnOnce() -> R) -> R {
    let before = IN_FOREIGN.with(|c| c.replace(true));
    let r = f();
    IN_FOREIGN.with(|c| c.set(before));
    r
}

/// This thread's allocation counts so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct AllocCounts {
    /// Allocations made by sgp's own code.
    pub ours: u64,
    /// Allocations made inside [`foreign`] (iceoryx2).
    pub theirs: u64,
}

impl std::ops::Sub for AllocCounts {
    type Output = AllocCounts;
    fn sub(self, rhs: Self) -> Self {
        AllocCounts { ours: self.ours - rhs.ours, theirs: self.theirs - rhs.theirs }
    }
}

/// This thread's counts.
pub fn counts() -> AllocCounts {
    AllocCounts { ours: OURS.with(Cell::get), theirs: THEIRS.with(Cell::get) }
}
