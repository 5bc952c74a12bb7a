//! The one global allocator of this test binary. It counts allocations and the bytes held, per
//! thread and only on a thread that asked ([`Counting::start`]), so that a test measures its
//! own allocations while the harness runs other tests on other threads. A copying `realloc` is
//! counted as holding both blocks at its peak. Allocations on threads a counted test starts
//! (rayon's workers) are not counted: the tests that use this run single-threaded code.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

pub struct CountingAllocator;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
    static CURRENT: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn on() -> bool {
    ON.try_with(Cell::get).unwrap_or(false)
}

fn grew(n: usize) {
    let _ = ALLOCS.try_with(|a| a.set(a.get() + 1));
    let _ = CURRENT.try_with(|c| {
        let now = c.get() + n as isize;
        c.set(now);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now)));
    });
}

fn shrank(n: usize) {
    let _ = CURRENT.try_with(|c| c.set(c.get() - n as isize));
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if on() {
            grew(l.size());
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        if on() {
            shrank(l.size());
        }
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let counted = on();
        if counted {
            grew(n);
        }
        let q = System.realloc(p, l, n);
        if counted {
            shrank(l.size());
        }
        q
    }
}

/// What this thread allocated since [`Counting::start`].
pub struct Counting {
    _not_send: std::marker::PhantomData<*const ()>,
}

impl Counting {
    /// Counts this thread's allocations from now on, from zero.
    pub fn start() -> Self {
        ALLOCS.with(|a| a.set(0));
        CURRENT.with(|c| c.set(0));
        PEAK.with(|p| p.set(0));
        ON.with(|o| o.set(true));
        Self {
            _not_send: std::marker::PhantomData,
        }
    }

    /// Allocations (and reallocations) so far.
    pub fn allocations(&self) -> usize {
        ALLOCS.with(Cell::get)
    }

    /// Bytes held now, less what was freed (of blocks allocated before `start` too).
    pub fn current_bytes(&self) -> isize {
        CURRENT.with(Cell::get)
    }

    /// The most bytes held at once.
    pub fn peak_bytes(&self) -> isize {
        PEAK.with(Cell::get)
    }
}

impl Drop for Counting {
    fn drop(&mut self) {
        ON.with(|o| o.set(false));
    }
}
