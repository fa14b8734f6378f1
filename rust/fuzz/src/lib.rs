//! The fuzz harnesses of dirinv-core, shared by the cargo-fuzz targets and by
//! `rust/core/tests/fuzz_regressions.rs` (which `include!`s `harness.rs` and replays every
//! file under `rust/fuzz/regressions/<target>/`).

use std::alloc::{GlobalAlloc, Layout, System};

/// What the fuzz targets check (see the file for each target).
pub mod harness;

/// The largest single allocation a target may make: far more than any fuzz input (at most
/// 16 KiB) can back, so a bigger one is an allocation driven by a header. libFuzzer's own
/// `-malloc_limit_mb` needs a sanitizer's malloc hooks; this works with `-s none` too.
pub const MAX_ALLOCATION: usize = 256 << 20;

/// The system allocator, aborting (a crash libFuzzer records) on an allocation larger than
/// [`MAX_ALLOCATION`].
pub struct Limited;

// SAFETY: forwards to `System` unchanged; only refuses (by aborting) oversized requests.
unsafe impl GlobalAlloc for Limited {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOCATION {
            std::process::abort();
        }
        System.alloc(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOCATION {
            std::process::abort();
        }
        System.alloc_zeroed(layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > MAX_ALLOCATION {
            std::process::abort();
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Limited = Limited;
