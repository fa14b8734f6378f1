//! The AVX2 row rotation of the fused yaw kernel: one pass over a block's vectors that
//! loads, checks, rotates and stores (non-temporally for huge outputs), so reads and
//! writes overlap as in a memcpy.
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
/// see [`super::lanes`]). `finite[i]` becomes `false` if some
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
    stream: bool,
    finite: &mut [bool],
) -> bool {
    match (T::lanes(vecs), T::lanes(c), T::lanes(s), T::lanes_mut(out)) {
        (Lanes::F64(v), Lanes::F64(c), Lanes::F64(s), LanesMut::F64(o)) => {
            // SAFETY: the caller guarantees AVX2.
            unsafe { x86::rows_f64::<Z>(v, k, runs, c, s, o, stream, finite) };
            true
        }
        (Lanes::F32(v), Lanes::F32(c), Lanes::F32(s), LanesMut::F32(o)) => {
            // SAFETY: the caller guarantees AVX2.
            unsafe { x86::rows_f32::<Z>(v, k, runs, c, s, o, stream, finite) };
            true
        }
        _ => false,
    }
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
    use super::{rows_tail, Run};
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
            $addi:ident, $movemask:ident, $stream:ident, $lo:ident, $hi:ident, $join:ident,
            $stream_half:ident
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
                stream: bool,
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
                let most = runs.iter().map(|r| r.rows).max().unwrap_or(0);
                for f in finite.iter_mut() {
                    *f = true;
                }
                for r in 0..most {
                    for (run, ok) in runs.iter().zip(finite.iter_mut()) {
                        if r >= run.rows {
                            continue;
                        }
                        let (base, ob, ci) =
                            (run.v0 + r * stride, run.o0 + r * stride, run.cs0 + r);
                        let (Some(row), Some(orow), Some(&cr), Some(&sr)) = (
                            vecs.get(base..base + stride),
                            out.get_mut(ob..ob + stride),
                            c.get(ci),
                            s.get(ci),
                        ) else {
                            *ok = false; // cannot happen: the caller's runs fit its buffers
                            continue;
                        };
                        if base < d || base + stride + d > len {
                            *ok &= rows_tail::<$t, Z>(row, 0, cr, sr, orow);
                            continue;
                        }
                        let mut acc = $set_int(0);
                        let cv = $set1(cr);
                        // n: the sine coefficient of the partner: -s for partners at j + D and
                        // +s at j - D in Z-up; the reverse in Y-up.
                        let (n_plus, n_minus) = if Z { (-sr, sr) } else { (sr, -sr) };
                        let (np, nm) = ($set1(n_plus), $set1(n_minus));
                        let coef = [
                            $blendv(np, nm, minus[0]),
                            $blendv(np, nm, minus[1]),
                            $blendv(np, nm, minus[2]),
                        ];
                        let o = orow.as_mut_ptr();
                        let periods = stride / (3 * W);
                        let addr = o as usize;
                        // SAFETY (the closures' loads and stores, below): `base >= d` and
                        // `base + stride + d <= len`, so the loads at `g - d .. g + W + d` for
                        // `g = base + i`, `i + W <= stride`, are inside `vecs`; the stores at
                        // `i .. i + W` are inside `orow`; AVX2 is enabled for this function.
                        let one = |i: usize, ph: usize, acc: &mut $reg_i| -> $reg {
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
                                *acc =
                                    _mm256_or_si256(*acc, $addi(_mm256_and_si256(bits, exp), lsb));
                                $blendv(rot, v, pass[ph])
                            }
                        };
                        // Stores: non-temporal where `stream` and the row is 16-byte aligned
                        // (a half register first, then whole registers made of the upper half
                        // of one result and the lower half of the next, so every 32-byte store
                        // is aligned), else plain.
                        let mode = match (stream, addr % 32) {
                            (true, 0) => Store::Stream,
                            (true, 16) => Store::StreamShifted,
                            _ => Store::Plain,
                        };
                        let mut prev: Option<$reg> = None;
                        let mut put = |i: usize, a: $reg| {
                            // SAFETY: as above; `i + W <= stride`, and the shifted stores
                            // cover `i - W / 2 .. i + W / 2` with `i >= W`.
                            unsafe {
                                match mode {
                                    Store::Stream => $stream(o.add(i), a),
                                    Store::StreamShifted => match prev {
                                        None => $stream_half(o.add(i), $lo(a)),
                                        Some(b) => $stream(o.add(i - W / 2), $join(b, a)),
                                    },
                                    Store::Plain => $storeu(o.add(i), a),
                                }
                            }
                            prev = Some(a);
                        };
                        let (p1, p2) = (W % 3, (2 * W) % 3);
                        for q in 0..periods {
                            let i = 3 * W * q;
                            put(i, one(i, 0, &mut acc));
                            put(i + W, one(i + W, p1, &mut acc));
                            put(i + 2 * W, one(i + 2 * W, p2, &mut acc));
                        }
                        if let (Store::StreamShifted, Some(b)) = (mode, prev) {
                            // SAFETY: the upper half of the last register, inside `orow`.
                            unsafe { $stream_half(o.add(3 * W * periods - W / 2), $hi(b)) };
                        }
                        *ok &= rows_tail::<$t, Z>(row, 3 * W * periods, cr, sr, orow);
                        // The sign bits of the accumulator: set where some value was not finite.
                        *ok &= $movemask($cast_from_int(acc)) == 0;
                    }
                }
            }
        };
    }

    /// How a row's results are stored.
    #[derive(Clone, Copy)]
    enum Store {
        Plain,
        Stream,
        StreamShifted,
    }

    /// The upper half of `a` and the lower half of `b`.
    #[inline(always)]
    unsafe fn join_pd(a: __m256d, b: __m256d) -> __m256d {
        _mm256_permute2f128_pd::<0x21>(a, b)
    }
    #[inline(always)]
    unsafe fn join_ps(a: __m256, b: __m256) -> __m256 {
        _mm256_permute2f128_ps::<0x21>(a, b)
    }
    #[inline(always)]
    unsafe fn lo_pd(x: __m256d) -> __m128d {
        _mm256_castpd256_pd128(x)
    }
    #[inline(always)]
    unsafe fn hi_pd(x: __m256d) -> __m128d {
        _mm256_extractf128_pd::<1>(x)
    }
    #[inline(always)]
    unsafe fn lo_ps(x: __m256) -> __m128 {
        _mm256_castps256_ps128(x)
    }
    #[inline(always)]
    unsafe fn hi_ps(x: __m256) -> __m128 {
        _mm256_extractf128_ps::<1>(x)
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
        _mm256_movemask_pd,
        _mm256_stream_pd,
        lo_pd,
        hi_pd,
        join_pd,
        _mm_stream_pd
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
        _mm256_movemask_ps,
        _mm256_stream_ps,
        lo_ps,
        hi_ps,
        join_ps,
        _mm_stream_ps
    );
}
