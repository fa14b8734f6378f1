//! The AVX2 row rotation of the fused yaw kernel: one pass over a block's vectors that
//! loads, checks, rotates and stores, so reads and writes overlap as in a memcpy. Huge
//! outputs go through [`super::stage`], which writes them as whole non-temporal lines.
//!
//! Rows are x, y, z, x, y, z, ... (3 `k` values), all rotated by the row's (cos, sin)
//! about +up. Every output value is `c * v[j] + n * v[partner(j)]`, or `v[j]` itself for
//! the vertical component, where the partner is the other horizontal component of the same
//! vector: `j + D` or `j - D` with `D = 1` (Z-up: x and y) or `D = 2` (Y-up: x and z). A
//! register of `W` lanes takes its partners from two unaligned loads at `j + D` and `j - D`
//! and a blend, so no lane crosses a register; the lane pattern repeats every 3 registers
//! (`W` = 4 f64 or 8 f32 is not a multiple of 3). The arithmetic is that of
//! [`super::scalar::yaw_rotate`], operation for operation (no FMA), so the results are
//! bitwise identical to the portable path's.

#[cfg(target_arch = "x86_64")]
use super::stage::Stage;
#[cfg(target_arch = "x86_64")]
use super::{conventions::Up, scalar::yaw_rotate};
#[cfg(target_arch = "x86_64")]
use crate::real::{Lanes, LanesMut, Real};

/// One run of consecutive rows for [`rotate_rows`]: `rows` rows of `3 k` values from value
/// `v0` of the input, rotated by `c[cs0..]`, `s[cs0..]` into `out[o0..]`.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Run {
    pub v0: usize,
    pub o0: usize,
    pub cs0: usize,
    pub rows: usize,
}

/// Rotates the rows of several runs, one row of each run in turn (several memory streams at
/// once keep more of the memory system busy than one, as glibc's large memcpy also does;
/// see [`super::lanes`]); [`rows_per_turn`] rows of a run at a time. With `stages` (one
/// per run, each made for a turn's bytes), rows go through them and leave as whole
/// non-temporal lines ([`super::stage`]); the caller [`Stage::finish`]es them at the
/// end of its runs. `finite[i]` becomes `false` if some
/// input value of run `i` is NaN or infinite (its outputs are then garbage and the caller
/// redoes them), or if the run does not fit the buffers. Returns `false` if `T` has no SIMD
/// path (nothing done).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn rotate_rows<T: Real, const Z: bool>(
    vecs: &[T],
    k: usize,
    runs: &[Run],
    c: &[T],
    s: &[T],
    out: &mut [T],
    stages: Option<&mut [Stage]>,
    finite: &mut [bool],
) -> bool {
    match (T::lanes(vecs), T::lanes(c), T::lanes(s), T::lanes_mut(out)) {
        (Lanes::F64(v), Lanes::F64(c), Lanes::F64(s), LanesMut::F64(o)) => {
            // SAFETY: the caller guarantees AVX2.
            unsafe { x86::rows_f64::<Z>(v, k, runs, c, s, o, stages, finite) };
            true
        }
        (Lanes::F32(v), Lanes::F32(c), Lanes::F32(s), LanesMut::F32(o)) => {
            // SAFETY: the caller guarantees AVX2.
            unsafe { x86::rows_f32::<Z>(v, k, runs, c, s, o, stages, finite) };
            true
        }
        _ => false,
    }
}

/// Bytes of one run's rows done in one turn of [`rotate_rows`], about: one f64 row of 24
/// vectors; two f32 ones, which moved 7-10% more bytes per second than one (measured side
/// by side at 10^6 frames x 24 vectors: 512, 576, 864, 1000, 1152 and 2304 bytes; f64 was
/// flat up to 1000 and lost 4% at 1152 and 17% at 2304).
const TURN_BYTES: usize = 576;

/// Rows of one run done in one turn of [`rotate_rows`]: as many as fit in [`TURN_BYTES`]
/// (at least one), so that short rows do not pay a turn's bookkeeping each.
#[inline]
pub(super) fn rows_per_turn(row_bytes: usize) -> usize {
    (TURN_BYTES / row_bytes.max(1)).max(1)
}

/// Asks for the first [`x86::PREFETCH`] bytes of `xs` (the next block's vectors), so they
/// arrive while the block's yaws are computed; the row pass then keeps that far ahead.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn prefetch_head<T>(xs: &[T]) {
    use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
    let bytes = core::mem::size_of_val(xs).min(x86::PREFETCH);
    let p = xs.as_ptr().cast::<i8>();
    for off in (0..bytes).step_by(64) {
        // SAFETY: a prefetch never faults; the address is inside `xs`; SSE is baseline.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(off)) };
    }
}

#[cfg(target_arch = "x86_64")]
/// A row the registers do not cover (the first and last rows of the whole buffer, whose
/// shifted loads would leave it), or the tail of a row past its last whole period: the
/// vectors from value `from` (a multiple of 3) on, by the scalar formula.
#[inline(always)]
fn rows_tail<T: Real, const Z: bool>(row: &[T], from: usize, c: T, s: T, o: &mut [T]) -> bool {
    let up = if Z { Up::Z } else { Up::Y };
    let (from_v, from_o) = (from.min(row.len()), from.min(o.len()));
    let (row, o) = (&row[from_v..], &mut o[from_o..]);
    for (v, o) in row.chunks_exact(3).zip(o.chunks_exact_mut(3)) {
        yaw_rotate(c, s, v, o, up);
    }
    T::none_special(row)
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{rows_per_turn, rows_tail, Run, Stage};
    use core::arch::x86_64::*;

    /// Per-lane component pattern of a register that starts at row offset `i` with
    /// `i % 3 == phase`: `-1` (all bits) in the lanes whose partner is at `j - D`, and in
    /// the lanes of the vertical component (passed through).
    #[inline(always)]
    fn masks<const Z: bool, const W: usize>(phase: usize) -> ([bool; W], [bool; W]) {
        let (minus, pass) = if Z { (1, 2) } else { (2, 1) };
        let mut m = [false; W];
        let mut p = [false; W];
        for l in 0..W {
            let comp = (phase + l) % 3;
            m[l] = comp == minus;
            p[l] = comp == pass;
        }
        (m, p)
    }

    /// How far ahead (bytes) the row pass asks for its input.
    pub(super) const PREFETCH: usize = 1024;

    macro_rules! rows_impl {
        (
            $name:ident, $t:ty, $w:expr, $bits:ty, $exp:expr, $lsb:expr,
            $reg:ty, $reg_i:ty, $loadu:ident, $storeu:ident, $set1:ident, $mul:ident, $add:ident,
            $blendv:ident, $cast_to_int:ident, $cast_from_int:ident, $set_int:ident,
            $addi:ident, $movemask:ident
        ) => {
            /// [`super::rotate_rows`] for this type.
            ///
            /// # Safety
            /// The CPU must support AVX2.
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            pub(super) unsafe fn $name<const Z: bool>(
                vecs: &[$t],
                k: usize,
                runs: &[Run],
                c: &[$t],
                s: &[$t],
                out: &mut [$t],
                mut stages: Option<&mut [Stage]>,
                finite: &mut [bool],
            ) {
                const W: usize = $w;
                let stride = 3 * k;
                let d: usize = if Z { 1 } else { 2 };
                let len = vecs.len();
                let p = vecs.as_ptr();
                let to_mask = |b: [bool; W]| -> $reg {
                    let mut lanes = [0 as $bits; W];
                    for (x, &on) in lanes.iter_mut().zip(b.iter()) {
                        *x = if on { <$bits>::MAX } else { 0 };
                    }
                    // SAFETY: `[$bits; W]` and the register have the same size; an
                    // unaligned load from a local array.
                    unsafe { $loadu(lanes.as_ptr().cast::<$t>()) }
                };
                let phases = [masks::<Z, W>(0), masks::<Z, W>(1), masks::<Z, W>(2)];
                let minus = [
                    to_mask(phases[0].0),
                    to_mask(phases[1].0),
                    to_mask(phases[2].0),
                ];
                let pass = [
                    to_mask(phases[0].1),
                    to_mask(phases[1].1),
                    to_mask(phases[2].1),
                ];
                // Non-finite check: (bits & EXP) + LSB carries into the sign bit exactly
                // for NaN and infinity (as `Real::none_special`).
                let exp = $set_int($exp as _);
                let lsb = $set_int($lsb as _);
                // One row: `row` (its first value at `base` in `vecs`) rotated by (cr, sr)
                // into `orow`, plain stores; `false` if some input value is not finite.
                let row_pass = |row: &[$t], base: usize, orow: &mut [$t], cr: $t, sr: $t| {
                    if base < d || base + stride + d > len || orow.len() < stride {
                        return rows_tail::<$t, Z>(row, 0, cr, sr, orow);
                    }
                    let mut acc = $set_int(0);
                    let cv = $set1(cr);
                    // n: the sine coefficient of the partner: -s for partners at j + D and +s
                    // at j - D in Z-up; the reverse in Y-up.
                    let (n_plus, n_minus) = if Z { (-sr, sr) } else { (sr, -sr) };
                    let (np, nm) = ($set1(n_plus), $set1(n_minus));
                    let coef = [
                        $blendv(np, nm, minus[0]),
                        $blendv(np, nm, minus[1]),
                        $blendv(np, nm, minus[2]),
                    ];
                    let o = orow.as_mut_ptr();
                    let periods = stride / (3 * W);
                    // SAFETY (the loads and stores below): `base >= d` and
                    // `base + stride + d <= len`, so the loads at `g - d .. g + W + d` for
                    // `g = base + i`, `i + W <= stride`, are inside `vecs`; the stores at
                    // `i .. i + W` are inside `orow` (`orow.len() >= stride`); AVX2 is
                    // enabled for this function.
                    let one = |i: usize, ph: usize, acc: &mut $reg_i| {
                        let g = base + i;
                        unsafe {
                            if ph != 1 {
                                _mm_prefetch::<_MM_HINT_T0>(
                                    p.wrapping_add(g + PREFETCH / core::mem::size_of::<$t>())
                                        .cast::<i8>(),
                                );
                            }
                            let v = $loadu(p.add(g));
                            let vp = $loadu(p.add(g + d));
                            let vm = $loadu(p.add(g - d));
                            let partner = $blendv(vp, vm, minus[ph]);
                            let rot = $add($mul(cv, v), $mul(coef[ph], partner));
                            let bits = $cast_to_int(v);
                            *acc = _mm256_or_si256(*acc, $addi(_mm256_and_si256(bits, exp), lsb));
                            $storeu(o.add(i), $blendv(rot, v, pass[ph]));
                        }
                    };
                    let (p1, p2) = (W % 3, (2 * W) % 3);
                    for q in 0..periods {
                        let i = 3 * W * q;
                        one(i, 0, &mut acc);
                        one(i + W, p1, &mut acc);
                        one(i + 2 * W, p2, &mut acc);
                    }
                    rows_tail::<$t, Z>(row, 3 * W * periods, cr, sr, orow)
                        // The accumulator's sign bits: set where some value was not finite.
                        && $movemask($cast_from_int(acc)) == 0
                };
                let most = runs.iter().map(|r| r.rows).max().unwrap_or(0);
                for f in finite.iter_mut() {
                    *f = true;
                }
                if stride == 0 {
                    return;
                }
                let turn = rows_per_turn(stride * core::mem::size_of::<$t>());
                for r in (0..most).step_by(turn) {
                    for (ri, (run, ok)) in runs.iter().zip(finite.iter_mut()).enumerate() {
                        if r >= run.rows {
                            continue;
                        }
                        let n = turn.min(run.rows - r);
                        let (base, ob, ci) =
                            (run.v0 + r * stride, run.o0 + r * stride, run.cs0 + r);
                        let (Some(rows), Some(cr), Some(sr)) = (
                            vecs.get(base..base + n * stride),
                            c.get(ci..ci + n),
                            s.get(ci..ci + n),
                        ) else {
                            *ok = false; // cannot happen: the caller's runs fit its buffers
                            continue;
                        };
                        let mut stage = stages.as_deref_mut().and_then(|st| st.get_mut(ri));
                        let dst = match stage.as_deref_mut() {
                            Some(st) => st.slot(out, ob, n * stride),
                            None => out.get_mut(ob..ob + n * stride),
                        };
                        let Some(orows) = dst else {
                            *ok = false; // cannot happen: as above, and stages fit turns
                            continue;
                        };
                        let each = rows.chunks_exact(stride).zip(orows.chunks_exact_mut(stride));
                        for (i, ((row, orow), (&cr, &sr))) in
                            each.zip(cr.iter().zip(sr)).enumerate()
                        {
                            *ok &= row_pass(row, base + i * stride, orow, cr, sr);
                        }
                        if let Some(st) = stage {
                            // SAFETY: AVX2 is enabled for this function.
                            unsafe { st.commit(out) };
                        }
                    }
                }
            }
        };
    }

    rows_impl!(
        rows_f64,
        f64,
        4,
        u64,
        0x7ff0_0000_0000_0000_u64 as i64,
        1_i64 << 52,
        __m256d,
        __m256i,
        _mm256_loadu_pd,
        _mm256_storeu_pd,
        _mm256_set1_pd,
        _mm256_mul_pd,
        _mm256_add_pd,
        _mm256_blendv_pd,
        _mm256_castpd_si256,
        _mm256_castsi256_pd,
        _mm256_set1_epi64x,
        _mm256_add_epi64,
        _mm256_movemask_pd
    );
    rows_impl!(
        rows_f32,
        f32,
        8,
        u32,
        0x7f80_0000_u32 as i32,
        1_i32 << 23,
        __m256,
        __m256i,
        _mm256_loadu_ps,
        _mm256_storeu_ps,
        _mm256_set1_ps,
        _mm256_mul_ps,
        _mm256_add_ps,
        _mm256_blendv_ps,
        _mm256_castps_si256,
        _mm256_castsi256_ps,
        _mm256_set1_epi32,
        _mm256_add_epi32,
        _mm256_movemask_ps
    );
}
