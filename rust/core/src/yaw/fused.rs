//! The fused yaw kernel's dispatch: the conventions fixed at compile time, the frames cut
//! into chunks run in parallel, and on each chunk the path [`active_kernel`] chose: the
//! AVX2 kernel ([`super::lanes`]) where the CPU has it, else the portable one
//! ([`super::block`]), with streaming stores for huge outputs; or the per-frame formulas
//! ([`super::scalar::frames_scalar`]).

use super::block::{yaw_frames_chunk, Inputs};
use super::conventions::{Conventions, DirT, Direction, Up};
use super::kernel::{active_kernel, small_calls_may_shortcut, Kernel};
#[cfg(target_arch = "x86_64")]
use super::lanes::fused_chunk;
use super::rows::frame_error;
use super::scalar::{frames_scalar, BLOCK};
use super::stream::{stream_fence, STREAM_BYTES};
use crate::error::Result;
use crate::par::{for_row_chunks, for_row_chunks2};
use crate::real::Real;

/// Calls with fewer (frames x (vectors per frame + 1)) than this run the per-frame formulas
/// on every path: two blocks' worth.
pub(super) const SMALL_WORK: usize = 2 * BLOCK;

/// Runs the kernel `path` (resolved: never [`Kernel::Auto`]) over all frames in parallel,
/// conventions fixed at compile time.
#[allow(clippy::too_many_arguments)]
fn yaw_frames_par<T: Real, const Z: bool, const SF: bool>(
    path: Kernel,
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
    // `is_available` checks AVX2 again (a cached test), so no setting can run it without.
    let wide = path == Kernel::Avx2 && path.is_available();
    // A small call (a few frames, few vectors) under `auto`: the per-frame formulas, bitwise
    // equal to the block kernels (`tests_paths`), skip their setup (zeroed scratch blocks, lane
    // bookkeeping), which costs more than the work itself at T = 1.
    let small = (quat.len() / 4).saturating_mul(k + 1) < SMALL_WORK;
    let scalar = path == Kernel::Scalar || (small && small_calls_may_shortcut());
    // Streaming pays where the kernel is memory-bound: every type on the fused AVX2 pass,
    // which streams from registers; f64 on the portable pass, whose extra trip through the
    // scratch costs f32, nearer its compute limit there, about as much as it saves
    // (benches/bench.py, rust/core/benches). The per-frame path never streams.
    let stream = cfg!(target_arch = "x86_64")
        && !scalar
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
        if scalar {
            return frames_scalar(inp, Z, SF, r0, rows, oq, ov);
        }
        #[cfg(target_arch = "x86_64")]
        let bad = if wide {
            // SAFETY: `wide` checked at run time that this CPU has AVX2.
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

/// Dispatches the fused yaw kernel on the path [`active_kernel`] (read once, on the calling
/// thread) and the conventions (lengths checked; `k` may be 0). Every path does the same
/// IEEE operations in the same order (no FMA contraction), so their results are bitwise
/// identical (`tests_paths`, `tests_prop`).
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
    let p = active_kernel();
    let bad = match (conv.up, conv.scalar_first) {
        (Up::Y, false) => yaw_frames_par::<T, false, false>(p, quat, vecs, k, &d, oq, ov, nan),
        (Up::Y, true) => yaw_frames_par::<T, false, true>(p, quat, vecs, k, &d, oq, ov, nan),
        (Up::Z, false) => yaw_frames_par::<T, true, false>(p, quat, vecs, k, &d, oq, ov, nan),
        (Up::Z, true) => yaw_frames_par::<T, true, true>(p, quat, vecs, k, &d, oq, ov, nan),
    };
    match bad {
        None => Ok(()),
        Some(frame) => Err(frame_error(quat, vecs, k, frame, conv.scalar_first)),
    }
}
