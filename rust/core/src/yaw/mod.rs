//! Yaw removal about the world vertical (Ma et al. 2019, Section 4).
//!
//! For a root orientation `g` and a motion direction `r` in the root frame, `r' = g(r)`;
//! `heading(v)` is the angle about +up from world +X to the horizontal part of `v`
//! (Y-up: `atan2(-v_z, v_x)`, Z-up: `atan2(v_y, v_x)`); the yaw is
//! `theta = wrap(heading(r) - heading(r'))` in (-pi, pi], and `g_y` is the rotation about
//! +up by `theta`. At an exact singularity (`r'` vertical) `theta = 0`.
//!
//! Everything here works on flat row-major buffers: quaternions are rows of 4 in
//! (x, y, z, w) or, with `scalar_first`, (w, x, y, z) order; vectors are rows of 3.
//! Quaternions need not be unit: each row is normalised, and a zero-norm or non-finite
//! row is an error that names the first such row, or with [`OnInvalid::Nan`] a NaN output
//! row (a non-finite vector: a NaN output vector). The policy is looked at only where a row
//! has already failed its check, so valid batches run the same code either way.
//!
//! The fused kernel of [`canonicalize`], [`to_invariant`] and [`canonicalize_with_vectors`]
//! has several paths ([`Kernel`]: AVX2, portable blocks, per-frame formulas), chosen from
//! the CPU or forced with [`set_kernel`]; they give bitwise identical results, which the
//! tests check on every path the host has.

mod block;
mod conventions;
mod fused;
mod kernel;
#[cfg(target_arch = "x86_64")]
mod lanes;
mod rows;
mod scalar;
#[cfg(target_arch = "x86_64")]
mod simd;
#[cfg(target_arch = "x86_64")]
mod stage;
mod stream;

pub use conventions::{Conventions, Direction, OnInvalid, Up};
pub use kernel::{active_kernel, available_kernels, kernel, set_kernel, Kernel};
pub(crate) use rows::load;

use crate::error::{check_len, Error, Result};
use crate::par::for_row_chunks;
use crate::real::Real;
use fused::yaw_frames;
use rows::{fill_nan, quat_error, rename, store};
use scalar::{map_frames, map_quat_rows, yaw_cs, yaw_quat_of};

/// Checks the buffers of a per-frame vector kernel: whole quaternions, and `k` vectors per
/// frame in `vecs` and in `out`. Returns their length, `3 k frames`.
fn check_frames<T>(quat: &[T], vecs: &[T], k: usize, out: &[T]) -> Result<usize> {
    let frames = quat.len() / 4;
    check_len("quat", quat.len(), 4 * frames)?;
    let need = vector_len(k, frames)?;
    check_len("vectors", vecs.len(), need)?;
    check_len("out", out.len(), need)?;
    Ok(need)
}

/// `3 k frames`, the length of the vector buffers, or a shape error if it overflows.
fn vector_len(k: usize, frames: usize) -> Result<usize> {
    k.checked_mul(3)
        .and_then(|s| s.checked_mul(frames))
        .filter(|&n| n <= isize::MAX as usize / 4)
        .ok_or_else(|| {
            Error::Shape(format!(
                "{k} vectors per quaternion over {frames} quaternions is too large"
            ))
        })
}

/// Yaw angle `theta` in (-pi, pi] of each quaternion row of `quat` into `out` (one per row).
///
/// # Errors
/// Shape mismatch, or the first zero-norm / non-finite row.
pub fn yaw_angle<T: Real>(
    quat: &[T],
    dir: &Direction,
    conv: Conventions,
    out: &mut [T],
) -> Result<()> {
    let d = dir.cast::<T>();
    let pi = T::from_f64(core::f64::consts::PI);
    map_quat_rows(quat, out, 1, conv, |q, o| {
        let (c, s, _, _) = yaw_cs(q, &d, conv.up);
        let t = s.atan2(c);
        // atan2(-0, negative) is -pi; the contract's interval is (-pi, pi].
        o[0] = if t <= -pi { pi } else { t };
    })
}

/// `g_y` of each row, as quaternion rows in the input's layout.
///
/// # Errors
/// Shape mismatch, or the first zero-norm / non-finite row.
pub fn yaw_quat<T: Real>(
    quat: &[T],
    dir: &Direction,
    conv: Conventions,
    out: &mut [T],
) -> Result<()> {
    let d = dir.cast::<T>();
    map_quat_rows(quat, out, 4, conv, |q, o| {
        let (c, s, _, _) = yaw_cs(q, &d, conv.up);
        store::<T>(yaw_quat_of(c, s, conv.up), o, conv.scalar_first);
    })
}

/// `g_0 = g_y * g` of each row (unit), in the input's layout.
///
/// # Errors
/// Shape mismatch, or the first zero-norm / non-finite row.
pub fn canonicalize<T: Real>(
    quat: &[T],
    dir: &Direction,
    conv: Conventions,
    out: &mut [T],
) -> Result<()> {
    check_len("quat", quat.len(), 4 * (out.len() / 4))?;
    check_len("out", out.len(), 4 * (quat.len() / 4))?;
    yaw_frames(quat, &[], 0, dir, conv, Some(out), &mut [])
}

/// Clearance `arccos(|g(r) . up|)` in [0, pi/2] of each row, computed as
/// `atan2(|horizontal of g(r)|, |vertical of g(r)|)` (accurate near 0).
///
/// # Errors
/// Shape mismatch, or the first zero-norm / non-finite row.
pub fn clearance<T: Real>(
    quat: &[T],
    dir: &Direction,
    conv: Conventions,
    out: &mut [T],
) -> Result<()> {
    let d = dir.cast::<T>();
    map_quat_rows(quat, out, 1, conv, |q, o| {
        let rp = T::rotate(q, d.r);
        let (bx, by) = conv.up.heading_coords(rp);
        o[0] = (bx * bx + by * by).sqrt().atan2(rp[conv.up.index()].abs());
    })
}

/// Elementwise Hamilton product `a * b` of normalised rows (`b` applied first).
///
/// # Errors
/// Shape mismatch, or the first zero-norm / non-finite row of `a` or `b`.
pub fn multiply<T: Real>(
    a: &[T],
    b: &[T],
    scalar_first: bool,
    on_invalid: OnInvalid,
    out: &mut [T],
) -> Result<()> {
    let nan = on_invalid.is_nan();
    check_len("a", a.len(), 4 * (a.len() / 4))?;
    check_len("b", b.len(), a.len())?;
    check_len("out", out.len(), a.len())?;
    let bad = for_row_chunks(out, 4, 12, |r0, chunk| {
        let rows = chunk.len() / 4;
        for i in 0..rows {
            let r = r0 + i;
            let (qa, qb) = match (
                load::<T>(&a[4 * r..4 * r + 4], scalar_first),
                load::<T>(&b[4 * r..4 * r + 4], scalar_first),
            ) {
                (Ok(x), Ok(y)) => (x, y),
                _ if nan => {
                    fill_nan(&mut chunk[4 * i..4 * i + 4]);
                    continue;
                }
                _ => return Some(r),
            };
            store::<T>(qa * qb, &mut chunk[4 * i..4 * i + 4], scalar_first);
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(r) => {
            if load::<T>(&a[4 * r..4 * r + 4], scalar_first).is_err() {
                Err(rename(quat_error(a, r, scalar_first), "a"))
            } else {
                Err(rename(quat_error(b, r, scalar_first), "b"))
            }
        }
    }
}

/// Rotates, for each frame `t`, its `k` vectors `vecs[t, 0..k]` by the unit quaternion
/// `quat[t]` (normalised).
///
/// # Errors
/// Shape mismatch, or the first bad quaternion row / non-finite vector.
pub fn rotate<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    scalar_first: bool,
    on_invalid: OnInvalid,
    out: &mut [T],
) -> Result<()> {
    map_frames(
        quat,
        vecs,
        k,
        scalar_first,
        on_invalid.is_nan(),
        out,
        |q, vrow, orow| {
            for (v, o) in vrow.chunks_exact(3).zip(orow.chunks_exact_mut(3)) {
                let r = T::rotate(q, [v[0], v[1], v[2]]);
                o.copy_from_slice(&r);
            }
        },
    )
}

/// Rotates, for each frame `t`, its `k` vectors by `g_y` of `quat[t]`: one fused pass.
///
/// # Errors
/// Shape mismatch, or the first bad quaternion row / non-finite vector.
pub fn to_invariant<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    dir: &Direction,
    conv: Conventions,
    out: &mut [T],
) -> Result<()> {
    if check_frames(quat, vecs, k, out)? == 0 {
        return Ok(());
    }
    yaw_frames(quat, vecs, k, dir, conv, None, out)
}

/// Fused `canonicalize` + `to_invariant`: for each frame, the yaw-free root quaternion into
/// `out_quat` and its `k` vectors rotated by `g_y` into `out_vecs`, reading every input once.
///
/// # Errors
/// Shape mismatch, or the first bad quaternion row / non-finite vector.
pub fn canonicalize_with_vectors<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    dir: &Direction,
    conv: Conventions,
    out_quat: &mut [T],
    out_vecs: &mut [T],
) -> Result<()> {
    let frames = quat.len() / 4;
    check_len("quat", quat.len(), 4 * frames)?;
    let need = vector_len(k, frames)?;
    check_len("vectors", vecs.len(), need)?;
    check_len("out quat", out_quat.len(), 4 * frames)?;
    check_len("out vectors", out_vecs.len(), need)?;
    yaw_frames(quat, vecs, k, dir, conv, Some(out_quat), out_vecs)
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_invalid;
#[cfg(test)]
mod tests_paths;
#[cfg(test)]
mod tests_prop;
#[cfg(test)]
mod tests_simd;
