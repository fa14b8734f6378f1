#![no_main]
//! cargo-fuzz target `batch`: see `src/harness.rs` for what it checks.

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    dirinv_fuzz::harness::batch(data);
});
