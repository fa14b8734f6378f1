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
//! row is an error that names the first such row.

use crate::error::{Error, Result, RowProblem};
use crate::par::{for_row_chunks, for_row_chunks2};
use crate::real::Real;

/// The world's vertical axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Up {
    /// +Y is up (the paper, DeepMimic, BVH).
    Y,
    /// +Z is up (IsaacGym, MimicKit, MuJoCo).
    Z,
}

impl Up {
    /// Index of the vertical component of a vector.
    #[inline]
    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Up::Y => 1,
            Up::Z => 2,
        }
    }

    /// Heading-plane coordinates `(h_x, h_y)` of `v`: `heading(v) = atan2(h_y, h_x)`.
    #[inline(always)]
    #[must_use]
    pub fn heading_coords<T: Real>(self, v: [T; 3]) -> (T, T) {
        match self {
            Up::Y => (v[0], -v[2]),
            Up::Z => (v[0], v[1]),
        }
    }
}

/// Conventions every call carries: the world vertical and the quaternion layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conventions {
    /// The world vertical.
    pub up: Up,
    /// `true`: rows are (w, x, y, z) (DeepMimic); `false`: (x, y, z, w) (scipy, glam).
    pub scalar_first: bool,
}

/// A unit direction `r` in the root frame, with its own heading precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direction {
    r: [f64; 3],
    head: [f64; 2],
}

impl Direction {
    /// Normalises `r`; `heading(r)` is taken about `up` (0 when `r` is vertical).
    ///
    /// # Errors
    /// [`Error::BadDirection`] if `r` is zero or not finite.
    pub fn new(r: [f64; 3], up: Up) -> Result<Self> {
        let n2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        if !n2.is_finite() {
            return Err(Error::BadDirection(format!(
                "`direction` must be finite, got {r:?}"
            )));
        }
        if n2 == 0.0 {
            return Err(Error::BadDirection(
                "`direction` must be a non-zero 3-vector, got [0, 0, 0]".into(),
            ));
        }
        let inv = 1.0 / n2.sqrt();
        let r = [r[0] * inv, r[1] * inv, r[2] * inv];
        let (hx, hy) = up.heading_coords(r);
        let h2 = hx * hx + hy * hy;
        let head = if h2 == 0.0 {
            [1.0, 0.0]
        } else {
            let i = 1.0 / h2.sqrt();
            [hx * i, hy * i]
        };
        Ok(Direction { r, head })
    }

    /// The unit vector `r`.
    #[inline]
    #[must_use]
    pub fn vector(&self) -> [f64; 3] {
        self.r
    }

    #[inline(always)]
    fn cast<T: Real>(&self) -> DirT<T> {
        DirT {
            r: [
                T::from_f64(self.r[0]),
                T::from_f64(self.r[1]),
                T::from_f64(self.r[2]),
            ],
            ax: T::from_f64(self.head[0]),
            ay: T::from_f64(self.head[1]),
        }
    }
}

#[derive(Clone, Copy)]
struct DirT<T> {
    r: [T; 3],
    ax: T,
    ay: T,
}

/// Reads one quaternion row and normalises it.
#[inline(always)]
pub(crate) fn load<T: Real>(
    row: &[T],
    scalar_first: bool,
) -> core::result::Result<T::Quat, RowProblem> {
    let (x, y, z, w) = if scalar_first {
        (row[1], row[2], row[3], row[0])
    } else {
        (row[0], row[1], row[2], row[3])
    };
    let n2 = x * x + y * y + z * z + w * w;
    // The squared norm is exact enough between these bounds (in f32 and f64 alike); outside
    // them (NaN, zero, or squares that underflow or overflow) take the careful path.
    if !(n2 >= T::from_f64(1e-30) && n2 <= T::from_f64(1e30)) {
        return load_scaled(x, y, z, w);
    }
    let inv = T::ONE / n2.sqrt();
    Ok(T::quat(x * inv, y * inv, z * inv, w * inv))
}

/// Normalises a quaternion whose squared norm is not representable: divides by the largest
/// magnitude first, so tiny and huge finite quaternions are fine and only rows that are
/// exactly zero or hold NaN/infinity are rejected.
#[cold]
#[inline(never)]
fn load_scaled<T: Real>(x: T, y: T, z: T, w: T) -> core::result::Result<T::Quat, RowProblem> {
    let parts = [x, y, z, w];
    if !parts.iter().all(|p| p.is_finite()) {
        return Err(RowProblem::NonFinite);
    }
    let m = parts
        .iter()
        .fold(T::ZERO, |m, p| if p.abs() > m { p.abs() } else { m });
    if m == T::ZERO {
        return Err(RowProblem::ZeroNorm);
    }
    let [x, y, z, w] = parts.map(|p| p / m);
    let inv = T::ONE / (x * x + y * y + z * z + w * w).sqrt();
    Ok(T::quat(x * inv, y * inv, z * inv, w * inv))
}

/// `true` when every value of `row` is finite. `v * 0` is 0 for finite `v` and NaN for NaN
/// or infinity, so the sum cannot overflow on large finite values (as a plain sum would).
#[inline(always)]
fn all_finite<T: Real>(row: &[T]) -> bool {
    let mut acc = T::ZERO;
    for v in row {
        acc = acc + *v * T::ZERO;
    }
    acc.is_finite()
}

#[inline(always)]
fn store<T: Real>(q: T::Quat, row: &mut [T], scalar_first: bool) {
    let [x, y, z, w] = T::quat_parts(q);
    if scalar_first {
        row[0] = w;
        row[1] = x;
        row[2] = y;
        row[3] = z;
    } else {
        row[0] = x;
        row[1] = y;
        row[2] = z;
        row[3] = w;
    }
}

/// The yaw of one unit quaternion: `(cos theta, sin theta, |horizontal of r'|, vertical of r')`.
#[inline(always)]
fn yaw_cs<T: Real>(q: T::Quat, d: &DirT<T>, up: Up) -> (T, T, T, T) {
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
fn half_angle<T: Real>(c: T, s: T) -> (T, T) {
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
fn yaw_quat_of<T: Real>(c: T, s: T, up: Up) -> T::Quat {
    let (w, sh) = half_angle(c, s);
    match up {
        Up::Y => T::quat(T::ZERO, sh, T::ZERO, w),
        Up::Z => T::quat(T::ZERO, T::ZERO, sh, w),
    }
}

/// Rotates `v` about +up by the angle with cosine `c` and sine `s`.
#[inline(always)]
fn yaw_rotate<T: Real>(c: T, s: T, v: &[T], o: &mut [T], up: Up) {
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

fn check_len(what: &str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(Error::Shape(format!(
            "`{what}` holds {got} values where {expected} were expected"
        )))
    }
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

fn quat_error<T: Real>(quat: &[T], row: usize, scalar_first: bool) -> Error {
    let problem = match load(&quat[4 * row..4 * row + 4], scalar_first) {
        Err(p) => p,
        Ok(_) => RowProblem::NonFinite,
    };
    Error::BadRow {
        arg: "quat",
        row,
        problem,
    }
}

/// Finds whether frame `frame` failed on its quaternion or on one of its `k` vectors.
fn frame_error<T: Real>(quat: &[T], vecs: &[T], k: usize, frame: usize, sf: bool) -> Error {
    if load(&quat[4 * frame..4 * frame + 4], sf).is_err() {
        return quat_error(quat, frame, sf);
    }
    let first = (0..k)
        .find(|&j| {
            let v = &vecs[3 * (frame * k + j)..3 * (frame * k + j) + 3];
            !all_finite(v)
        })
        .unwrap_or(0);
    Error::BadRow {
        arg: "vectors",
        row: frame * k + first,
        problem: RowProblem::NonFinite,
    }
}

fn map_quat_rows<T: Real, F>(
    quat: &[T],
    out: &mut [T],
    ostride: usize,
    sf: bool,
    f: F,
) -> Result<()>
where
    F: Fn(T::Quat, &mut [T]) + Sync + Send,
{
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
    map_quat_rows(quat, out, 1, conv.scalar_first, |q, o| {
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
    map_quat_rows(quat, out, 4, conv.scalar_first, |q, o| {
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
    let d = dir.cast::<T>();
    map_quat_rows(quat, out, 4, conv.scalar_first, |q, o| {
        let (c, s, _, _) = yaw_cs(q, &d, conv.up);
        store::<T>(yaw_quat_of(c, s, conv.up) * q, o, conv.scalar_first);
    })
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
    map_quat_rows(quat, out, 1, conv.scalar_first, |q, o| {
        let rp = T::rotate(q, d.r);
        let (bx, by) = conv.up.heading_coords(rp);
        o[0] = (bx * bx + by * by).sqrt().atan2(rp[conv.up.index()].abs());
    })
}

/// Elementwise Hamilton product `a * b` of normalised rows (`b` applied first).
///
/// # Errors
/// Shape mismatch, or the first zero-norm / non-finite row of `a` or `b`.
pub fn multiply<T: Real>(a: &[T], b: &[T], scalar_first: bool, out: &mut [T]) -> Result<()> {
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

fn rename(e: Error, arg: &'static str) -> Error {
    match e {
        Error::BadRow { row, problem, .. } => Error::BadRow { arg, row, problem },
        other => other,
    }
}

fn map_frames<T: Real, F>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    sf: bool,
    out: &mut [T],
    f: F,
) -> Result<()>
where
    F: Fn(T::Quat, &[T], &mut [T]) + Sync + Send,
{
    let frames = quat.len() / 4;
    check_len("quat", quat.len(), 4 * frames)?;
    let need = vector_len(k, frames)?;
    check_len("vectors", vecs.len(), need)?;
    check_len("out", out.len(), need)?;
    if need == 0 {
        return Ok(());
    }
    let stride = 3 * k;
    let bad = for_row_chunks(out, stride, 4 + 2 * stride, |r0, chunk| {
        let rows = chunk.len() / stride;
        let qs = &quat[4 * r0..4 * (r0 + rows)];
        let vs = &vecs[stride * r0..stride * (r0 + rows)];
        for (i, ((qrow, vrow), orow)) in qs
            .chunks_exact(4)
            .zip(vs.chunks_exact(stride))
            .zip(chunk.chunks_exact_mut(stride))
            .enumerate()
        {
            let Ok(q) = load::<T>(qrow, sf) else {
                return Some(r0 + i);
            };
            if !all_finite(vrow) {
                return Some(r0 + i);
            }
            f(q, vrow, orow);
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(frame) => Err(frame_error(quat, vecs, k, frame, sf)),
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
    out: &mut [T],
) -> Result<()> {
    map_frames(quat, vecs, k, scalar_first, out, |q, vrow, orow| {
        for (v, o) in vrow.chunks_exact(3).zip(orow.chunks_exact_mut(3)) {
            let r = T::rotate(q, [v[0], v[1], v[2]]);
            o.copy_from_slice(&r);
        }
    })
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
    let d = dir.cast::<T>();
    map_frames(quat, vecs, k, conv.scalar_first, out, |q, vrow, orow| {
        let (c, s, _, _) = yaw_cs(q, &d, conv.up);
        for (v, o) in vrow.chunks_exact(3).zip(orow.chunks_exact_mut(3)) {
            yaw_rotate(c, s, v, o, conv.up);
        }
    })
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
    if k == 0 {
        // No vectors: a zero-width vector buffer cannot be split into row chunks.
        return canonicalize(quat, dir, conv, out_quat);
    }
    let d = dir.cast::<T>();
    let sf = conv.scalar_first;
    let stride = 3 * k;
    let bad = for_row_chunks2(
        out_quat,
        4,
        out_vecs,
        stride,
        8 + 2 * stride,
        |r0, oq, ov| {
            let rows = oq.len() / 4;
            for i in 0..rows {
                let r = r0 + i;
                let Ok(q) = load::<T>(&quat[4 * r..4 * r + 4], sf) else {
                    return Some(r);
                };
                let vrow = &vecs[stride * r..stride * (r + 1)];
                if !all_finite(vrow) {
                    return Some(r);
                }
                let (c, s, _, _) = yaw_cs(q, &d, conv.up);
                store::<T>(
                    yaw_quat_of(c, s, conv.up) * q,
                    &mut oq[4 * i..4 * i + 4],
                    sf,
                );
                let orow = &mut ov[stride * i..stride * (i + 1)];
                for (v, o) in vrow.chunks_exact(3).zip(orow.chunks_exact_mut(3)) {
                    yaw_rotate(c, s, v, o, conv.up);
                }
            }
            None
        },
    );
    match bad {
        None => Ok(()),
        Some(frame) => Err(frame_error(quat, vecs, k, frame, sf)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn yaw_about_up(phi: f64, up: Up) -> [f64; 4] {
        let (s, c) = (phi / 2.0).sin_cos();
        match up {
            Up::Y => [0.0, s, 0.0, c],
            Up::Z => [0.0, 0.0, s, c],
        }
    }

    const Y: Conventions = Conventions {
        up: Up::Y,
        scalar_first: false,
    };

    #[test]
    fn pure_yaw_is_removed_exactly() {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        for phi in [-3.0, -1.0, 0.0, 0.5, 2.9] {
            let q = yaw_about_up(phi, Up::Y);
            let mut t = [0.0];
            yaw_angle(&q, &d, Y, &mut t).unwrap();
            assert!((t[0] + phi).abs() < 1e-12, "phi {phi} theta {}", t[0]);
            let mut c = [0.0; 4];
            canonicalize(&q, &d, Y, &mut c).unwrap();
            assert!((c[3].abs() - 1.0).abs() < 1e-12, "{c:?}");
        }
    }

    #[test]
    fn singular_frame_gives_zero_not_nan() {
        // Rotation of +90 deg about Z takes root +X to world +Y (vertical).
        let s = (PI / 4.0).sin();
        let q = [0.0, 0.0, s, s];
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let (mut t, mut cl) = ([1.0], [1.0]);
        yaw_angle(&q, &d, Y, &mut t).unwrap();
        clearance(&q, &d, Y, &mut cl).unwrap();
        assert!(t[0].abs() < 1e-7 && cl[0].abs() < 1e-7, "{t:?} {cl:?}");
    }

    #[test]
    fn bad_rows_are_reported_by_first_index() {
        let mut q = vec![0.0f32; 4 * 100_000];
        for r in q.chunks_exact_mut(4) {
            r[3] = 1.0;
        }
        q[4 * 70_000..4 * 70_001].fill(0.0);
        q[4 * 99_999] = f32::NAN;
        let d = Direction::new([0.0, 0.0, 1.0], Up::Y).unwrap();
        let mut out = vec![0.0f32; 100_000];
        let e = yaw_angle(&q, &d, Y, &mut out).unwrap_err();
        assert_eq!(e.to_string(), "quat[70000] has zero norm");
    }

    #[test]
    fn tiny_and_huge_quaternions_are_normalised_not_rejected() {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let g = [0.1, 0.7, -0.2, 0.6];
        let mut want = [0.0; 4];
        canonicalize(&g, &d, Y, &mut want).unwrap();
        for scale in [1e-200, 1e-310, 1e200, 1e300] {
            let q = g.map(|c| c * scale);
            let mut got = [0.0; 4];
            canonicalize(&q, &d, Y, &mut got).unwrap();
            // Subnormal inputs carry fewer digits.
            let tol = if scale < 1e-300 { 1e-12 } else { 1e-14 };
            for i in 0..4 {
                assert!((got[i] - want[i]).abs() < tol, "scale {scale}: {got:?}");
            }
        }
        let q32 = [1e-30f32, 0.0, 0.0, 1e-30];
        let mut t = [0.0f32];
        yaw_angle(&q32, &d, Y, &mut t).unwrap();
        let mut t32 = [0.0f32; 4];
        yaw_quat(&[3e38f32, 0.0, 0.0, 3e38], &d, Y, &mut t32).unwrap();
        assert!(t32.iter().all(|v| v.is_finite()));
        let e = yaw_angle(&[0.0f32, -0.0, 0.0, 0.0], &d, Y, &mut t).unwrap_err();
        assert_eq!(e.to_string(), "quat[0] has zero norm");
        let e = yaw_angle(&[f32::INFINITY, 0.0, 0.0, 1.0], &d, Y, &mut t).unwrap_err();
        assert_eq!(e.to_string(), "quat[0] is not finite (NaN or infinity)");
    }

    #[test]
    fn large_finite_vectors_are_not_called_non_finite() {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let q = [0.0, 0.0, 0.0, 1.0];
        let v = [1e308, 1e308, 1e308];
        let mut o = [0.0; 3];
        to_invariant(&q, &v, 1, &d, Y, &mut o).unwrap();
        assert_eq!(o, v);
        let v = [1.0, f64::INFINITY, 0.0, 1.0, 2.0, 3.0];
        let mut o = [0.0; 6];
        let e = rotate(&q, &v, 2, false, &mut o).unwrap_err();
        assert_eq!(e.to_string(), "vectors[0] is not finite (NaN or infinity)");
    }

    #[test]
    fn bad_lengths_are_errors_not_panics() {
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let mut o = [0.0; 5];
        assert!(multiply(&[1.0; 5], &[1.0; 5], false, &mut o).is_err());
        let mut o = [0.0; 3];
        assert!(rotate(
            &[0.0, 0.0, 0.0, 1.0],
            &[1.0; 3],
            usize::MAX / 2,
            false,
            &mut o
        )
        .is_err());
        // No vectors at all, on a batch large enough to go parallel.
        let q: Vec<f64> = (0..4 * 40_000).map(|i| (i % 4) as f64 + 1.0).collect();
        let mut oq = vec![0.0; q.len()];
        canonicalize_with_vectors(&q, &[], 0, &d, Y, &mut oq, &mut []).unwrap();
        let mut want = vec![0.0; q.len()];
        canonicalize(&q, &d, Y, &mut want).unwrap();
        assert_eq!(oq, want);
    }

    #[test]
    fn zero_direction_is_an_error() {
        assert!(Direction::new([0.0; 3], Up::Y).is_err());
        assert!(Direction::new([f64::NAN, 0.0, 0.0], Up::Z).is_err());
    }

    #[test]
    fn invariance_under_world_yaw() {
        let d = Direction::new([0.3, -0.2, 0.9], Up::Z).unwrap();
        let conv = Conventions {
            up: Up::Z,
            scalar_first: true,
        };
        let g = [0.8f64, 0.1, -0.4, 0.3]; // (w, x, y, z), not unit
        let v = [0.2, 0.5, -1.0];
        let mut c0 = [0.0; 4];
        let mut v0 = [0.0; 3];
        canonicalize_with_vectors(&g, &v, 1, &d, conv, &mut c0, &mut v0).unwrap();
        for phi in [0.7, -2.5, 3.1] {
            let ry = yaw_about_up(phi, Up::Z);
            let ryq = glam::DQuat::from_xyzw(ry[0], ry[1], ry[2], ry[3]);
            let gq = glam::DQuat::from_xyzw(g[1], g[2], g[3], g[0]).normalize();
            let p = ryq * gq;
            let g2 = [p.w, p.x, p.y, p.z];
            let v2 = ryq.mul_vec3(glam::DVec3::from_array(v)).to_array();
            let mut c1 = [0.0; 4];
            let mut v1 = [0.0; 3];
            canonicalize_with_vectors(&g2, &v2, 1, &d, conv, &mut c1, &mut v1).unwrap();
            let dot: f64 = c0.iter().zip(&c1).map(|(a, b)| a * b).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-12);
            for i in 0..3 {
                assert!((v0[i] - v1[i]).abs() < 1e-12);
            }
        }
    }
}
