//! The AVX2 fused yaw kernel on one chunk of frames, with its memory traffic in several
//! streams: the chunk is cut into up to [`LANES`] equal runs of blocks, and block `i` of
//! every run is done together, its vectors one row of each run in turn. A single
//! sequential stream leaves the memory system idle part of the time: on this machine four
//! interleaved streams move about 1.35x the bytes per second of one in a plain
//! non-temporal copy. Streamed outputs leave every lane through its own [`Stage`] as whole
//! lines, so turns never leave a line half written. Measured at 10^6 frames x 24 vectors on
//! two threads, side by side in one process: four lanes move 6-7% more bytes per second
//! than two (f64 and f32), three and six about as much as four, eight less. Each lane also
//! asks for its next block's quaternions one block ahead (+2-3%).
//!
//! Results are those of the portable kernel ([`super::block`]) bit for bit: the same yaw
//! block, the same rows (see [`super::simd`]), the same slow path for blocks that fail a
//! check. Under `OnInvalid::Raise` the first unusable frame of the chunk is found by a scan
//! when any block fails, since blocks are not visited in frame order.

use super::block::{slow_block, write_quats, yaw_block, Block, Inputs};
use super::rows::first_bad_frame;
use super::scalar::BLOCK;
use super::simd::{prefetch_head, rotate_rows, rows_per_turn, Run};
use super::stage::Stage;
use super::stream::stream_fence;
use crate::real::Real;

/// Memory streams per chunk (measured: 1, 2, 3, 4, 6 and 8; see the module docs).
const LANES: usize = 4;

/// The fused kernel on frames `r0..r0 + rows` (see [`super::block`] for the contract).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn fused_chunk<T: Real, const Z: bool, const SF: bool>(
    inp: Inputs<'_, T>,
    r0: usize,
    rows: usize,
    mut oq: Option<&mut [T]>,
    ov: &mut [T],
) -> Option<usize> {
    let Inputs {
        quat,
        vecs,
        k,
        d,
        stream,
        ..
    } = inp;
    let stride = 3 * k;
    let blocks = rows.div_ceil(BLOCK);
    let lanes = blocks.clamp(1, LANES);
    let per_lane = blocks.div_ceil(lanes);
    let mut b: [Block<T>; LANES] = core::array::from_fn(|_| Block::new());
    let (mut c, mut s) = ([T::ZERO; LANES * BLOCK], [T::ZERO; LANES * BLOCK]);
    let mut qscratch = [T::ZERO; 4 * BLOCK];
    // The first unusable frame of the chunk, by a scan (cold: only once something failed).
    let first_bad = || first_bad_frame(quat, vecs, stride, r0, rows, SF);
    // Streamed outputs leave through one stage per lane, as whole lines (see `stage`).
    let row_bytes = stride * core::mem::size_of::<T>();
    let turn_bytes = rows_per_turn(row_bytes) * row_bytes;
    let mut stages: Vec<Stage> = if stream && k > 0 {
        (0..LANES).map(|_| Stage::new(turn_bytes)).collect()
    } else {
        Vec::new()
    };
    for bi in 0..per_lane {
        let mut runs = [Run::default(); LANES]; // by lane; `rows: 0` where there is none
        let mut at = [None; LANES]; // (b0, n) of each lane's run
        for (lane, blk) in b.iter_mut().enumerate().take(lanes) {
            let b0 = (lane * per_lane + bi) * BLOCK;
            if b0 >= rows {
                continue;
            }
            let n = BLOCK.min(rows - b0);
            let (first, last) = (r0 + b0, r0 + b0 + n);
            prefetch_head(&vecs[stride * first..stride * last]);
            // And the quaternions of the lane's next block, for its yaws.
            prefetch_head(&quat[4 * last..4 * (r0 + rows).min(last + BLOCK)]);
            if !yaw_block::<T, Z, SF>(&quat[4 * first..4 * last], d, blk) {
                let (oq, ov) = (oq.as_deref_mut(), &mut *ov);
                if slow_block::<T>(inp, Z, SF, r0, b0, n, oq, ov).is_some() {
                    return first_bad();
                }
                continue;
            }
            if let Some(oq) = oq.as_deref_mut() {
                let orows = &mut oq[4 * b0..4 * (b0 + n)];
                write_quats::<T, SF>(blk, n, orows, stream, &mut qscratch);
            }
            if k == 0 {
                continue;
            }
            c[lane * BLOCK..lane * BLOCK + n].copy_from_slice(&blk.c[..n]);
            s[lane * BLOCK..lane * BLOCK + n].copy_from_slice(&blk.s[..n]);
            runs[lane] = Run {
                v0: stride * first,
                o0: stride * b0,
                cs0: lane * BLOCK,
                rows: n,
            };
            at[lane] = Some((b0, n));
        }
        if at.iter().all(Option::is_none) {
            continue;
        }
        let mut finite = [true; LANES];
        let st = (!stages.is_empty()).then_some(&mut stages[..]);
        // SAFETY: the caller guarantees AVX2.
        let done = unsafe { rotate_rows::<T, Z>(vecs, k, &runs, &c, &s, ov, st, &mut finite) };
        for (lane, &(b0, n)) in at
            .iter()
            .enumerate()
            .filter_map(|(l, a)| Some((l, a.as_ref()?)))
        {
            if done && finite[lane] {
                continue;
            }
            if let Some(st) = stages.get_mut(lane) {
                // What the lane has staged lands first; the redo's plain stores after the
                // streamed ones.
                st.finish(ov);
                stream_fence();
            }
            let (oq, ov) = (oq.as_deref_mut(), &mut *ov);
            if slow_block::<T>(inp, Z, SF, r0, b0, n, oq, ov).is_some() {
                return first_bad();
            }
        }
    }
    for st in &mut stages {
        st.finish(ov);
    }
    None
}
