#![no_main]
//! cargo-fuzz target `bvh`: see `src/harness.rs` for what it checks.

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    dirinv_fuzz::harness::bvh(data);
});
