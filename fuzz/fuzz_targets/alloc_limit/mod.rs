//! A global allocator that aborts on any single allocation above 256 MiB, so that an
//! allocation sized by an untrusted length is a crash in every build. libFuzzer's own
//! `-malloc_limit_mb` needs a sanitizer's malloc hooks: it does nothing in the
//! `-s none` builds of the long campaign (docs/fuzzing.md), this check does.
// A `GlobalAlloc` impl is unsafe by definition; it only forwards to the system
// allocator after one size comparison.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;

/// The same limit as fuzz/run's `-malloc_limit_mb=256`.
pub const LIMIT_BYTES: usize = 256 << 20;

/// The system allocator with a size limit.
pub struct Limited;

impl Limited {
    fn check(size: usize) {
        if size > LIMIT_BYTES {
            // no formatting: the allocator must not allocate while reporting
            let _ = std::io::stderr()
                .write_all(b"alloc_limit: one allocation above 256 MiB (untrusted length?)\n");
            std::process::abort();
        }
    }
}

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the
// `GlobalAlloc` contract; the only addition is an abort before an oversized request.
unsafe impl GlobalAlloc for Limited {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        Self::check(layout.size());
        // SAFETY: same layout as the caller's, see the impl's comment
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        Self::check(layout.size());
        // SAFETY: as in `alloc`
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout (alloc / realloc above)
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        Self::check(new_size);
        // SAFETY: as in `dealloc`; `new_size` is the caller's
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Limited = Limited;
