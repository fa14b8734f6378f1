//! The row-at-a-time kernels: yaw of one quaternion, half angle, yaw rotation of a vector,
//! the checked loops over quaternion rows and over frames that run them, and the fused
//! kernel done frame by frame with them ([`frames_scalar`]).

use super::block::Inputs;
use super::conventions::{Conventions, DirT, Up};
use super::rows::{
    fill_nan, first_bad_frame, frame_error, load, nan_bad_vectors, quat_error, write_parts,
};
use super::{check_frames, check_len};
use crate::error::Result;
use crate::par::for_row_chunks;
use crate::real::Real;

/// The yaw of one unit quaternion: `(cos theta, sin theta, |horizontal of r'|, vertical of r')`.
#[inline(always)]
pub(super) fn yaw_cs<T: Real>(q: T::Quat, d: &DirT<T>, up: Up) -> (T, T, T, T) {
    let rp = T::rotate(q, d.r);
    let (bx, by) = up.heading_coords(rp);
    let u = rp[up.index()];
    let nb2 = bx * bx + by * by;
    if nb2 == T::ZERO {
        return (T::ONE, T::ZERO, T::ZERO, u);
    }
    let nb = nb2.sqrt();
    let inv = T::ONE / nb;
    let (cb, sb) = (bx * inv, by * inv);
    (d.ax * cb + d.ay * sb, d.ay * cb - d.ax * sb, nb, u)
}

/// `(cos(theta/2), sin(theta/2))` from `(cos theta, sin theta)` without trigonometry,
/// with `cos(theta/2) >= 0` (theta in (-pi, pi]); well conditioned for every theta.
#[inline(always)]
pub(super) fn half_angle<T: Real>(c: T, s: T) -> (T, T) {
    let two = T::ONE + T::ONE;
    if c >= T::ZERO {
        let w = (T::HALF * (T::ONE + c)).sqrt();
        (w, s / (two * w))
    } else {
        let mut sh = (T::HALF * (T::ONE - c)).sqrt();
        if s < T::ZERO {
            sh = -sh;
        }
        (s / (two * sh), sh)
    }
}

/// `g_y` as a quaternion in (x, y, z, w) parts.
#[inline(always)]
pub(super) fn yaw_quat_of<T: Real>(c: T, s: T, up: Up) -> T::Quat {
    let (w, sh) = half_angle(c, s);
    match up {
        Up::Y => T::quat(T::ZERO, sh, T::ZERO, w),
        Up::Z => T::quat(T::ZERO, T::ZERO, sh, w),
    }
}

/// `g_0 = g_y * q` in (x, y, z, w) parts, `g_y` the rotation about +up by the angle with
/// cosine `c` and sine `s`: only the products by the two non-zero parts of `g_y`, in the
/// block kernel's order (glam's `g_y * q` adds the products by its zeros too, which can
/// flip the sign of a zero part).
#[inline(always)]
pub(super) fn yaw_times<T: Real>(c: T, s: T, q: T::Quat, up: Up) -> [T; 4] {
    let (wh, sh) = half_angle(c, s);
    let [x, y, z, w] = T::quat_parts(q);
    match up {
        Up::Y => [
            wh * x + sh * z,
            wh * y + sh * w,
            wh * z - sh * x,
            wh * w - sh * y,
        ],
        Up::Z => [
            wh * x - sh * y,
            wh * y + sh * x,
            wh * z + sh * w,
            wh * w - sh * z,
        ],
    }
}

/// Rotates `v` about +up by the angle with cosine `c` and sine `s`.
#[inline(always)]
pub(super) fn yaw_rotate<T: Real>(c: T, s: T, v: &[T], o: &mut [T], up: Up) {
    let (x, y, z) = (v[0], v[1], v[2]);
    match up {
        Up::Y => {
            o[0] = c * x + s * z;
            o[1] = y;
            o[2] = c * z - s * x;
        }
        Up::Z => {
            o[0] = c * x - s * y;
            o[1] = s * x + c * y;
            o[2] = z;
        }
    }
}

/// Applies `f(q, out row)` to every quaternion row; a bad row is an error, or with `nan` a
/// NaN output row (checked only on the failing branch of `load`: no cost on valid rows).
pub(super) fn map_quat_rows<T: Real, F>(
    quat: &[T],
    out: &mut [T],
    ostride: usize,
    conv: Conventions,
    f: F,
) -> Result<()>
where
    F: Fn(T::Quat, &mut [T]) + Sync + Send,
{
    let (sf, nan) = (conv.scalar_first, conv.on_invalid.is_nan());
    check_len("quat", quat.len(), 4 * (out.len() / ostride))?;
    check_len("out", out.len(), ostride * (quat.len() / 4))?;
    let bad = for_row_chunks(out, ostride, 4 + ostride, |r0, chunk| {
        let rows = chunk.len() / ostride;
        let qs = &quat[4 * r0..4 * (r0 + rows)];
        for (i, (qrow, orow)) in qs
            .chunks_exact(4)
            .zip(chunk.chunks_exact_mut(ostride))
            .enumerate()
        {
            match load::<T>(qrow, sf) {
                Ok(q) => f(q, orow),
                Err(_) if nan => fill_nan(orow),
                Err(_) => return Some(r0 + i),
            }
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(row) => Err(quat_error(quat, row, sf)),
    }
}

/// Frames per block of the frame kernels: the yaws of a block are computed first (each
/// frame an independent chain of square roots and divisions, so they overlap in the
/// pipeline), then the block's vectors stream through with no dependency between rows.
pub(super) const BLOCK: usize = 32;

/// Checks every frame, then applies `f(q, vector row, out row)`; block-wise finiteness
/// checks keep the per-frame loop free of reductions. With `nan`, a bad quaternion gives a
/// NaN output row and a non-finite vector a NaN output vector.
#[allow(clippy::too_many_arguments)]
pub(super) fn map_frames<T: Real, F>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    sf: bool,
    nan: bool,
    out: &mut [T],
    f: F,
) -> Result<()>
where
    F: Fn(T::Quat, &[T], &mut [T]) + Sync + Send,
{
    if check_frames(quat, vecs, k, out)? == 0 {
        return Ok(());
    }
    let stride = 3 * k;
    let bad = for_row_chunks(out, stride, 4 + 2 * stride, |r0, chunk| {
        let rows = chunk.len() / stride;
        for b0 in (0..rows).step_by(BLOCK) {
            let n = BLOCK.min(rows - b0);
            let (first, last) = (r0 + b0, r0 + b0 + n);
            let special = !T::none_special(&vecs[stride * first..stride * last]);
            if special && !nan {
                return Some(first_bad_frame(quat, vecs, stride, first, n, sf).unwrap_or(first));
            }
            for (i, ((qrow, vrow), orow)) in quat[4 * first..4 * last]
                .chunks_exact(4)
                .zip(vecs[stride * first..stride * last].chunks_exact(stride))
                .zip(chunk[stride * b0..stride * (b0 + n)].chunks_exact_mut(stride))
                .enumerate()
            {
                match load::<T>(qrow, sf) {
                    Ok(q) => f(q, vrow, orow),
                    Err(_) if nan => fill_nan(orow),
                    Err(_) => return Some(first + i),
                }
            }
            if special {
                let ob = &mut chunk[stride * b0..stride * (b0 + n)];
                nan_bad_vectors(&vecs[stride * first..stride * last], ob);
            }
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(frame) => Err(frame_error(quat, vecs, k, frame, sf)),
    }
}

/// The fused yaw kernel done frame by frame with the per-frame formulas ([`load`],
/// [`yaw_cs`], [`yaw_times`], [`yaw_rotate`]), no blocks: frames `first..first + n` of
/// `inp` into `oq` (their canonical quaternions, if any) and `ov` (their vectors rotated by
/// `g_y`), which hold exactly those frames. Returns the first unusable frame, unless
/// `inp.nan`: then a bad quaternion gives a NaN output quaternion and NaN vectors, a
/// non-finite vector a NaN output vector. The block kernels redo a block that fails a check
/// with this ([`super::block::slow_block`]), and [`super::Kernel::Scalar`] runs it on
/// every chunk.
#[allow(clippy::too_many_arguments)]
pub(super) fn frames_scalar<T: Real>(
    inp: Inputs<'_, T>,
    z_up: bool,
    sf: bool,
    first: usize,
    n: usize,
    mut oq: Option<&mut [T]>,
    ov: &mut [T],
) -> Option<usize> {
    let (quat, vecs, d, stride) = (inp.quat, inp.vecs, inp.d, 3 * inp.k);
    if !inp.nan {
        let bad = first_bad_frame(quat, vecs, stride, first, n, sf);
        if bad.is_some() {
            return bad;
        }
    }
    let up = if z_up { Up::Z } else { Up::Y };
    for i in 0..n {
        let r = first + i;
        let orow = &mut ov[stride * i..stride * (i + 1)];
        let Ok(q) = load::<T>(&quat[4 * r..4 * r + 4], sf) else {
            if let Some(o) = oq.as_deref_mut() {
                fill_nan(&mut o[4 * i..4 * i + 4]);
            }
            fill_nan(orow);
            continue;
        };
        let (c, s, _, _) = yaw_cs(q, d, up);
        if let Some(o) = oq.as_deref_mut() {
            write_parts(&mut o[4 * i..4 * i + 4], yaw_times(c, s, q, up), sf);
        }
        let vrow = &vecs[stride * r..stride * (r + 1)];
        for (v, o) in vrow.chunks_exact(3).zip(orow.chunks_exact_mut(3)) {
            yaw_rotate(c, s, v, o, up);
        }
        if !T::none_special(vrow) {
            nan_bad_vectors(vrow, orow);
        }
    }
    None
}
