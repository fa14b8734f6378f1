//! The fused yaw kernel's dispatch: the conventions fixed at compile time, the frames cut
//! into chunks run in parallel, and on each chunk the AVX2 kernel ([`super::lanes`]) where
//! the CPU has it, else the portable one ([`super::block`]), with streaming stores for huge
//! outputs.

use super::block::{yaw_frames_chunk, Inputs};
use super::conventions::{Conventions, DirT, Direction, Up};
#[cfg(target_arch = "x86_64")]
use super::lanes::fused_chunk;
use super::rows::frame_error;
use super::stream::{stream_fence, STREAM_BYTES};
use crate::error::Result;
use crate::par::{for_row_chunks, for_row_chunks2};
use crate::real::Real;

/// Runs [`yaw_frames_chunk`] over all frames in parallel, conventions fixed at compile time.
fn yaw_frames_par<T: Real, const Z: bool, const SF: bool>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    d: &DirT<T>,
    oq: Option<&mut [T]>,
    ov: &mut [T],
    nan: bool,
) -> Option<usize> {
    let stride = 3 * k;
    let work = 8 + 2 * stride;
    let wide = wide_simd();
    // Streaming pays where the kernel is memory-bound: every type on the fused AVX2 pass,
    // which streams from registers; f64 on the portable pass, whose extra trip through the
    // scratch costs f32, nearer its compute limit there, about as much as it saves
    // (benches/bench.py, rust/core/benches).
    let stream = cfg!(target_arch = "x86_64")
        && (wide || core::mem::size_of::<T>() == 8)
        && core::mem::size_of_val(ov) >= STREAM_BYTES;
    let inp = Inputs {
        quat,
        vecs,
        k,
        d,
        stream,
        nan,
    };
    let chunk = |r0: usize, rows: usize, oq: Option<&mut [T]>, ov: &mut [T]| {
        #[cfg(target_arch = "x86_64")]
        let bad = if wide {
            // SAFETY: `wide_simd` checked at run time that this CPU has AVX2.
            unsafe { yaw_frames_chunk_avx2::<T, Z, SF>(inp, r0, rows, oq, ov) }
        } else {
            yaw_frames_chunk::<T, Z, SF>(inp, r0, rows, oq, ov)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let bad = yaw_frames_chunk::<T, Z, SF>(inp, r0, rows, oq, ov);
        if stream {
            stream_fence();
        }
        bad
    };
    match oq {
        Some(oq) if k == 0 => for_row_chunks(oq, 4, work, |r0, a| {
            chunk(r0, a.len() / 4, Some(a), &mut [])
        }),
        Some(oq) => for_row_chunks2(oq, 4, ov, stride, work, |r0, a, b| {
            chunk(r0, a.len() / 4, Some(a), b)
        }),
        None => for_row_chunks(ov, stride, work, |r0, b| {
            chunk(r0, b.len() / stride, None, b)
        }),
    }
}

/// Whether the wider SIMD path can run on this CPU (AVX2, detected at run time: the wheels
/// are built for the x86-64 baseline, SSE2). Both paths do the same IEEE operations in the
/// same order (no FMA contraction), so their results are bitwise identical.
#[inline]
fn wide_simd() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The fused yaw kernel on one chunk, compiled for AVX2 (8 f32 / 4 f64 lanes): the
/// interleaved vector pass of [`fused_chunk`] for f32 and f64.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn yaw_frames_chunk_avx2<T: Real, const Z: bool, const SF: bool>(
    inp: Inputs<'_, T>,
    r0: usize,
    rows: usize,
    oq: Option<&mut [T]>,
    ov: &mut [T],
) -> Option<usize> {
    // SAFETY: this function's caller guarantees AVX2.
    unsafe { fused_chunk::<T, Z, SF>(inp, r0, rows, oq, ov) }
}

/// Dispatches the fused yaw kernel on the conventions (lengths checked; `k` may be 0).
pub(super) fn yaw_frames<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    dir: &Direction,
    conv: Conventions,
    oq: Option<&mut [T]>,
    ov: &mut [T],
) -> Result<()> {
    let d = dir.cast::<T>();
    let nan = conv.on_invalid.is_nan();
    let bad = match (conv.up, conv.scalar_first) {
        (Up::Y, false) => yaw_frames_par::<T, false, false>(quat, vecs, k, &d, oq, ov, nan),
        (Up::Y, true) => yaw_frames_par::<T, false, true>(quat, vecs, k, &d, oq, ov, nan),
        (Up::Z, false) => yaw_frames_par::<T, true, false>(quat, vecs, k, &d, oq, ov, nan),
        (Up::Z, true) => yaw_frames_par::<T, true, true>(quat, vecs, k, &d, oq, ov, nan),
    };
    match bad {
        None => Ok(()),
        Some(frame) => Err(frame_error(quat, vecs, k, frame, conv.scalar_first)),
    }
}
