//! The blocks of the fused kernel of `canonicalize`, `to_invariant` and
//! `canonicalize_with_vectors`: yaws of a block of frames first (vectorised across frames),
//! then the block's vectors; the slow path of a block that fails a check; and the portable
//! kernel on one chunk of frames (with streaming stores for huge f64 outputs). The dispatch
//! over chunks, conventions and CPUs is [`super::fused`].

use super::conventions::{DirT, Up};
use super::rows::{read_parts, write_parts};
use super::scalar::{frames_scalar, yaw_rotate, BLOCK};
use super::stream::stream_copy;
use crate::real::Real;

/// Vectors per group of the row rotation (24 values: whole SIMD registers for f32 and f64).
const GROUP: usize = 8;

/// Rotates the vectors of one frame row `v` (x, y, z, x, y, z, ...) about +up by the angle
/// with cosine `c` and sine `s` into `o`. Every value is written in the one shape
/// `m * v[j] + n * v[partner(j)]` (partner: the other horizontal component, or itself), so
/// the compiler packs a group of [`GROUP`] vectors into SIMD lanes; the values are exactly
/// those of [`yaw_rotate`] (`1 * z + 0 * z == z`, `a + (-b) == a - b`, `+` commutes).
#[inline(always)]
fn yaw_rotate_row<T: Real, const Z: bool>(c: T, s: T, v: &[T], o: &mut [T]) {
    let (one, zero, ns) = (T::ONE, T::ZERO, -s);
    let mut vg = v.chunks_exact(3 * GROUP);
    let mut og = o.chunks_exact_mut(3 * GROUP);
    for (vb, ob) in (&mut vg).zip(&mut og) {
        let (Ok(vb), Ok(ob)) = (
            <&[T; 3 * GROUP]>::try_from(vb),
            <&mut [T; 3 * GROUP]>::try_from(ob),
        ) else {
            continue; // unreachable: chunks_exact yields whole groups
        };
        for t in 0..GROUP {
            let (x, y, z) = (vb[3 * t], vb[3 * t + 1], vb[3 * t + 2]);
            if Z {
                ob[3 * t] = c * x + ns * y;
                ob[3 * t + 1] = c * y + s * x;
                ob[3 * t + 2] = one * z + zero * z;
            } else {
                ob[3 * t] = c * x + s * z;
                ob[3 * t + 1] = one * y + zero * y;
                ob[3 * t + 2] = c * z + ns * x;
            }
        }
    }
    let up = if Z { Up::Z } else { Up::Y };
    for (v, o) in vg
        .remainder()
        .chunks_exact(3)
        .zip(og.into_remainder().chunks_exact_mut(3))
    {
        yaw_rotate(c, s, v, o, up);
    }
}

/// Structure-of-arrays scratch of one block of frames: the quaternions (normalised, then
/// overwritten by the canonical ones), the yaw as (cos, sin) and the squared norms.
pub(super) struct Block<T> {
    x: [T; BLOCK],
    y: [T; BLOCK],
    z: [T; BLOCK],
    w: [T; BLOCK],
    pub(super) c: [T; BLOCK],
    pub(super) s: [T; BLOCK],
    n2: [T; BLOCK],
}

impl<T: Real> Block<T> {
    pub(super) fn new() -> Self {
        Block {
            x: [T::ZERO; BLOCK],
            y: [T::ZERO; BLOCK],
            z: [T::ZERO; BLOCK],
            w: [T::ZERO; BLOCK],
            c: [T::ONE; BLOCK],
            s: [T::ZERO; BLOCK],
            n2: [T::ONE; BLOCK],
        }
    }
}

/// Yaw and canonical quaternion of the `qrows.len() / 4` frames of one block, one frame per
/// lane of a branch-free loop (so it vectorises across frames). The same operations in the
/// same order as the per-frame formulas [`load`](super::rows::load),
/// [`yaw_cs`](super::scalar::yaw_cs) (glam's `mul_vec3`),
/// [`half_angle`](super::scalar::half_angle) and [`yaw_times`](super::scalar::yaw_times),
/// so bitwise the same values ([`super::Kernel::Scalar`] runs those). Returns `false` if some quaternion has zero norm or is not finite (the
/// results are then garbage).
#[inline(always)]
pub(super) fn yaw_block<T: Real, const Z: bool, const SF: bool>(
    qrows: &[T],
    d: &DirT<T>,
    b: &mut Block<T>,
) -> bool {
    let n = qrows.len() / 4;
    for (i, r) in qrows.chunks_exact(4).enumerate().take(BLOCK) {
        let [x, y, z, w] = read_parts(r, SF);
        b.x[i] = x;
        b.y[i] = y;
        b.z[i] = z;
        b.w[i] = w;
    }
    let (zero, one, half) = (T::ZERO, T::ONE, T::HALF);
    let two = one + one;
    let [rx, ry, rz] = d.r;
    let (ax, ay) = (d.ax, d.ay);
    for i in 0..n.min(BLOCK) {
        let (x, y, z, w) = (b.x[i], b.y[i], b.z[i], b.w[i]);
        let n2 = x * x + y * y + z * z + w * w;
        b.n2[i] = n2;
        let inv = one / n2.sqrt();
        let (x, y, z, w) = (x * inv, y * inv, z * inv, w * inv);
        // r' = g(r), in the order of glam's mul_vec3.
        let k0 = w * w - (x * x + y * y + z * z);
        let dot2 = (rx * x + ry * y + rz * z) * two;
        let w2 = w * two;
        let px = (rx * k0 + x * dot2) + (y * rz - ry * z) * w2;
        let py = (ry * k0 + y * dot2) + (z * rx - rz * x) * w2;
        let pz = (rz * k0 + z * dot2) + (x * ry - rx * y) * w2;
        let (hx, hy) = if Z { (px, py) } else { (px, -pz) };
        let nb2 = hx * hx + hy * hy;
        let inv_b = one / nb2.sqrt();
        let (cb, sb) = (hx * inv_b, hy * inv_b);
        let sing = nb2 == zero;
        let (c, s) = (ax * cb + ay * sb, ay * cb - ax * sb);
        let (c, s) = if sing { (one, zero) } else { (c, s) };
        // half_angle, branch-free.
        let pos = c >= zero;
        let m = (half * (if pos { one + c } else { one - c })).sqrt();
        let m = if !pos && s < zero { -m } else { m };
        let o = s / (two * m);
        let (wh, sh) = if pos { (m, o) } else { (o, m) };
        // g_0 = g_y * q with g_y = (0, sh, 0, wh) (Y-up) or (0, 0, sh, wh) (Z-up).
        let (gx, gy, gz, gw) = if Z {
            (
                wh * x - sh * y,
                wh * y + sh * x,
                wh * z + sh * w,
                wh * w - sh * z,
            )
        } else {
            (
                wh * x + sh * z,
                wh * y + sh * w,
                wh * z - sh * x,
                wh * w - sh * y,
            )
        };
        b.x[i] = gx;
        b.y[i] = gy;
        b.z[i] = gz;
        b.w[i] = gw;
        b.c[i] = c;
        b.s[i] = s;
    }
    // Within the range where the plain squared norm is accurate (as in `load`); this also
    // rejects zero, NaN and infinity. Rows outside it take `slow_block`.
    let (lo, hi) = (T::from_f64(1e-30), T::from_f64(1e30));
    b.n2[..n.min(BLOCK)].iter().all(|&n2| n2 >= lo && n2 <= hi)
}

/// What every chunk of one call of the fused kernel reads: the whole call's quaternions
/// and vectors (`k` per frame), the direction, whether outputs are streamed (`stream`)
/// and whether unusable rows become NaN (`nan`) rather than an error.
#[derive(Clone, Copy)]
pub(super) struct Inputs<'a, T> {
    pub(super) quat: &'a [T],
    pub(super) vecs: &'a [T],
    pub(super) k: usize,
    pub(super) d: &'a DirT<T>,
    pub(super) stream: bool,
    pub(super) nan: bool,
}

/// Block `b0..b0 + n` of the chunk that starts at frame `r0` (whose outputs are `oq`, `ov`)
/// after it failed the fast checks, off the hot loop: its first unusable frame (unless
/// `nan`), else the block redone frame by frame by [`frames_scalar`] (bitwise what the
/// block gives for its usable frames): for quaternions too small or too large for the block
/// kernel's squared norm, and (under [`super::OnInvalid::Nan`]) unusable rows.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(super) fn slow_block<T: Real>(
    inp: Inputs<'_, T>,
    z_up: bool,
    sf: bool,
    r0: usize,
    b0: usize,
    n: usize,
    oq: Option<&mut [T]>,
    ov: &mut [T],
) -> Option<usize> {
    let stride = 3 * inp.k;
    let oq = oq.map(|o| &mut o[4 * b0..4 * (b0 + n)]);
    let ov = &mut ov[stride * b0..stride * (b0 + n)];
    frames_scalar(inp, z_up, sf, r0 + b0, n, oq, ov)
}

/// Writes the canonical quaternions of the `n` frames of block `b` into `orows`; with
/// `stream`, through the L1 scratch `qs` and non-temporal stores (no read of the output
/// lines).
#[inline(always)]
pub(super) fn write_quats<T: Real, const SF: bool>(
    b: &Block<T>,
    n: usize,
    orows: &mut [T],
    stream: bool,
    qs: &mut [T; 4 * BLOCK],
) {
    let target = if stream {
        &mut qs[..4 * n]
    } else {
        &mut *orows
    };
    for (i, o) in target.chunks_exact_mut(4).enumerate().take(BLOCK) {
        write_parts(o, [b.x[i], b.y[i], b.z[i], b.w[i]], SF);
    }
    if stream {
        stream_copy(&qs[..4 * n], orows);
    }
}

/// The portable fused yaw kernel on one chunk of frames `r0..r0 + rows`: for each block of
/// frames, the yaws (and, with `oq`, the canonical quaternions) first, then the `k` vectors
/// of each frame rotated by them into `ov`. `Z` and `SF` fix the conventions at compile
/// time. Returns the first unusable frame, or with `nan` writes NaN for it (through
/// `slow_block`, so the policy costs nothing on blocks that pass the checks).
#[inline(always)]
pub(super) fn yaw_frames_chunk<T: Real, const Z: bool, const SF: bool>(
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
    let mut b = Block::<T>::new();
    // With `stream`, each block's vectors are rotated into this L1-sized scratch and then
    // copied out with non-temporal stores (no read-for-ownership of the output lines).
    let mut qscratch = [T::ZERO; 4 * BLOCK];
    let mut scratch = if stream {
        vec![T::ZERO; BLOCK * stride]
    } else {
        Vec::new()
    };
    for b0 in (0..rows).step_by(BLOCK) {
        let n = BLOCK.min(rows - b0);
        let (first, last) = (r0 + b0, r0 + b0 + n);
        let vblk = &vecs[stride * first..stride * last];
        let special = !T::none_special(vblk);
        if special || !yaw_block::<T, Z, SF>(&quat[4 * first..4 * last], d, &mut b) {
            let bad = slow_block::<T>(inp, Z, SF, r0, b0, n, oq.as_deref_mut(), ov);
            if bad.is_some() {
                return bad;
            }
            continue;
        }
        if let Some(oq) = oq.as_deref_mut() {
            write_quats::<T, SF>(&b, n, &mut oq[4 * b0..4 * (b0 + n)], stream, &mut qscratch);
        }
        if k == 0 {
            continue;
        }
        let oblk = &mut ov[stride * b0..stride * (b0 + n)];
        let target = if stream {
            &mut scratch[..stride * n]
        } else {
            &mut *oblk
        };
        for ((vrow, orow), (&c, &s)) in vblk
            .chunks_exact(stride)
            .zip(target.chunks_exact_mut(stride))
            .zip(b.c.iter().zip(b.s.iter()))
        {
            yaw_rotate_row::<T, Z>(c, s, vrow, orow);
        }
        if stream {
            stream_copy(&scratch[..stride * n], oblk);
        }
    }
    None
}
