//! Non-temporal (streaming) stores for outputs too large to stay in cache.
//!
//! One of the five modules of the core with `unsafe` code, all in the yaw kernels: this one
//! (the SSE2 streaming stores), `stage` (whole-line staging of streamed outputs), and the
//! AVX2 path: `fused` (its dispatch), `lanes` (the chunk) and `simd` (the row pass). The
//! parsers, the search and the binding (`rust/python`) have none.

/// Outputs at least this large (bytes) are written with non-temporal stores: they cannot
/// stay in cache anyway, and streaming them saves the read of every output line.
pub(super) const STREAM_BYTES: usize = 64 << 20;

/// Copies `src` into `dst` (same length), with non-temporal stores where `dst` is 16-byte
/// aligned (x86-64; a plain copy elsewhere). Call [`stream_fence`] before the data is
/// handed to another thread.
#[inline]
pub(super) fn stream_copy<T: Copy>(src: &[T], dst: &mut [T]) {
    let n = src.len().min(dst.len());
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{__m128i, _mm_loadu_si128, _mm_stream_si128};
        let bytes = n * core::mem::size_of::<T>();
        let s = src.as_ptr().cast::<u8>();
        let d = dst.as_mut_ptr().cast::<u8>();
        let head = d.align_offset(16).min(bytes);
        // SAFETY: `s` and `d` are valid for `bytes` bytes (slices of `n` elements of a
        // `Copy` type, which may be copied bytewise) and do not overlap (`&` vs `&mut`);
        // every streamed address `d + i` is 16-byte aligned (`head` aligns it, `i` steps
        // by 16) and `i + 16 <= bytes`; SSE2 is part of the x86-64 baseline.
        unsafe {
            core::ptr::copy_nonoverlapping(s, d, head);
            let mut i = head;
            while i + 16 <= bytes {
                let x = _mm_loadu_si128(s.add(i).cast::<__m128i>());
                _mm_stream_si128(d.add(i).cast::<__m128i>(), x);
                i += 16;
            }
            core::ptr::copy_nonoverlapping(s.add(i), d.add(i), bytes - i);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    dst[..n].copy_from_slice(&src[..n]);
}

/// Writes `src` to `dst` (the same number of bytes, a multiple of 64; `src` 64-byte
/// aligned, `dst` too) as whole lines, each with two non-temporal 32-byte stores back to
/// back, so the write-combining buffer leaves full. Does nothing if the sizes or alignments
/// are not so (callers guarantee they are). Call [`stream_fence`] before the data is
/// handed to another thread.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn stream_lines<T: Copy>(src: &[u8], dst: &mut [T]) {
    use core::arch::x86_64::{__m256i, _mm256_load_si256, _mm256_stream_si256};
    let bytes = src.len();
    if bytes != core::mem::size_of_val(dst)
        || bytes % 64 != 0
        || src.as_ptr().align_offset(64) != 0
        || dst.as_ptr().align_offset(64) != 0
    {
        return;
    }
    let s = src.as_ptr().cast::<__m256i>();
    let d = dst.as_mut_ptr().cast::<__m256i>();
    // SAFETY: `src` has `bytes` readable bytes and `dst` as many writable ones, both
    // 64-byte aligned (checked above), not overlapping (`&` vs `&mut`); `T: Copy` may be
    // written bytewise; the caller guarantees AVX2.
    unsafe {
        for i in 0..bytes / 32 {
            _mm256_stream_si256(d.add(i), _mm256_load_si256(s.add(i)));
        }
    }
}

/// Orders the non-temporal stores of [`stream_copy`] before everything after it.
#[inline]
pub(super) fn stream_fence() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE (sfence) is part of the x86-64 baseline.
    unsafe {
        core::arch::x86_64::_mm_sfence();
    }
}
