//! A global allocator that counts the allocations and frees of one thread
//! while asked to, for the tests that check a control path allocates nothing.
//! Included by each such test crate with `#[path]` (each test binary needs
//! its own `#[global_allocator]`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting.
pub struct Counting;

thread_local! {
    /// Allocations and frees made by this thread while counting.
    static COUNT: Cell<Option<(usize, usize)>> = const { Cell::new(None) };
}

fn note(alloc: bool) {
    // `try_with`: the allocator also runs while thread-locals are torn down.
    let _ = COUNT.try_with(|c| {
        if let Some((a, f)) = c.get() {
            c.set(Some(if alloc { (a + 1, f) } else { (a, f + 1) }));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(true);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note(false);
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Starts counting this thread's allocations and frees.
pub fn start() {
    COUNT.with(|c| c.set(Some((0, 0))));
}

/// Stops counting; the (allocations, frees) since [`start`].
pub fn stop() -> (usize, usize) {
    COUNT
        .with(|c| c.replace(None))
        .expect("counting was started")
}
