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

/// Frames per block of the frame kernels: the yaws of a block are computed first (each
/// frame an independent chain of square roots and divisions, so they overlap in the
/// pipeline), then the block's vectors stream through with no dependency between rows.
const BLOCK: usize = 32;

/// `true` if every value of `xs` is finite. `x * 0` is 0 for a finite `x` and NaN for NaN
/// or infinity; eight independent partial sums keep the loop short and vectorised.
#[inline(always)]
fn all_finite<T: Real>(xs: &[T]) -> bool {
    let mut acc = [T::ZERO; 8];
    let mut blocks = xs.chunks_exact(8);
    for b in &mut blocks {
        for i in 0..8 {
            acc[i] = acc[i] + b[i] * T::ZERO;
        }
    }
    let mut sum = T::ZERO;
    for &x in blocks.remainder() {
        sum = sum + x * T::ZERO;
    }
    for a in acc {
        sum = sum + a;
    }
    sum == T::ZERO
}

/// The first frame in `first..first + n` whose quaternion or vectors are unusable (the
/// exact check, for the slow path).
fn first_bad_frame<T: Real>(
    quat: &[T],
    vecs: &[T],
    stride: usize,
    first: usize,
    n: usize,
    sf: bool,
) -> Option<usize> {
    (first..first + n).find(|&r| {
        load::<T>(&quat[4 * r..4 * r + 4], sf).is_err()
            || !all_finite(&vecs[stride * r..stride * (r + 1)])
    })
}

/// Checks every frame, then applies `f(q, vector row, out row)`; block-wise finiteness
/// checks keep the per-frame loop free of reductions.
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
        for b0 in (0..rows).step_by(BLOCK) {
            let n = BLOCK.min(rows - b0);
            let (first, last) = (r0 + b0, r0 + b0 + n);
            if !all_finite(&vecs[stride * first..stride * last]) {
                return Some(first_bad_frame(quat, vecs, stride, first, n, sf).unwrap_or(first));
            }
            for (i, ((qrow, vrow), orow)) in quat[4 * first..4 * last]
                .chunks_exact(4)
                .zip(vecs[stride * first..stride * last].chunks_exact(stride))
                .zip(chunk[stride * b0..stride * (b0 + n)].chunks_exact_mut(stride))
                .enumerate()
            {
                let Ok(q) = load::<T>(qrow, sf) else {
                    return Some(first + i);
                };
                f(q, vrow, orow);
            }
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

/// `true` if no value of `xs` is NaN or infinite: the exponent-bit test of
/// [`Real::none_special`], which vectorises to a few integer operations per SIMD register.
#[inline(always)]
fn no_special<T: Real>(xs: &[T]) -> bool {
    T::none_special(xs)
}

/// Structure-of-arrays scratch of one block of frames: the quaternions (normalised, then
/// overwritten by the canonical ones), the yaw as (cos, sin) and the squared norms.
struct Block<T> {
    x: [T; BLOCK],
    y: [T; BLOCK],
    z: [T; BLOCK],
    w: [T; BLOCK],
    c: [T; BLOCK],
    s: [T; BLOCK],
    n2: [T; BLOCK],
}

impl<T: Real> Block<T> {
    fn new() -> Self {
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
/// lane of a branch-free loop (so it vectorises across frames). Same arithmetic as
/// [`load`], [`yaw_cs`] (glam's `mul_vec3`), [`half_angle`] and `g_y * q`. Returns `false`
/// if some quaternion has zero norm or is not finite (the results are then garbage).
#[inline(always)]
fn yaw_block<T: Real, const Z: bool, const SF: bool>(
    qrows: &[T],
    d: &DirT<T>,
    b: &mut Block<T>,
) -> bool {
    let n = qrows.len() / 4;
    for (i, r) in qrows.chunks_exact(4).enumerate().take(BLOCK) {
        let (x, y, z, w) = if SF {
            (r[1], r[2], r[3], r[0])
        } else {
            (r[0], r[1], r[2], r[3])
        };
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

/// One block of frames through the scalar path (`load`, `yaw_cs`, `yaw_rotate`): for blocks
/// holding quaternions too small or too large for the block kernel's squared norm. The
/// caller has checked every row is usable.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn slow_block<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    d: &DirT<T>,
    z_up: bool,
    sf: bool,
    first: usize,
    n: usize,
    mut oq: Option<&mut [T]>,
    ov: &mut [T],
) {
    let up = if z_up { Up::Z } else { Up::Y };
    let stride = 3 * k;
    for i in 0..n {
        let r = first + i;
        let Ok(q) = load::<T>(&quat[4 * r..4 * r + 4], sf) else {
            continue;
        };
        let (c, s, _, _) = yaw_cs(q, d, up);
        if let Some(o) = oq.as_deref_mut() {
            store::<T>(yaw_quat_of(c, s, up) * q, &mut o[4 * i..4 * i + 4], sf);
        }
        let vrow = &vecs[stride * r..stride * (r + 1)];
        let orow = &mut ov[stride * i..stride * (i + 1)];
        for (v, o) in vrow.chunks_exact(3).zip(orow.chunks_exact_mut(3)) {
            yaw_rotate(c, s, v, o, up);
        }
    }
}

/// The fused yaw kernel on one chunk of frames `r0..r0 + rows`: for each block of frames,
/// the yaws (and, with `oq`, the canonical quaternions) first, then the `k` vectors of each
/// frame rotated by them into `ov`. `Z` and `SF` fix the conventions at compile time.
/// Returns the first unusable frame.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn yaw_frames_chunk<T: Real, const Z: bool, const SF: bool>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    d: &DirT<T>,
    r0: usize,
    rows: usize,
    mut oq: Option<&mut [T]>,
    ov: &mut [T],
    stream: bool,
) -> Option<usize> {
    let stride = 3 * k;
    let mut b = Block::<T>::new();
    // With `stream`, each block's vectors are rotated into this L1-sized scratch and then
    // copied out with non-temporal stores (no read-for-ownership of the output lines).
    let mut scratch = if stream {
        vec![T::ZERO; BLOCK * stride]
    } else {
        Vec::new()
    };
    for b0 in (0..rows).step_by(BLOCK) {
        let n = BLOCK.min(rows - b0);
        let (first, last) = (r0 + b0, r0 + b0 + n);
        let vblk = &vecs[stride * first..stride * last];
        if !no_special(vblk) {
            return Some(first_bad_frame(quat, vecs, stride, first, n, SF).unwrap_or(first));
        }
        if !yaw_block::<T, Z, SF>(&quat[4 * first..4 * last], d, &mut b) {
            if let Some(bad) = first_bad_frame(quat, vecs, stride, first, n, SF) {
                return Some(bad);
            }
            // Every row is usable but some squared norm under- or overflows: redo this
            // block frame by frame through `load`'s careful normalisation.
            let oq_blk = oq.as_deref_mut().map(|o| &mut o[4 * b0..4 * (b0 + n)]);
            let ov_blk = &mut ov[stride * b0..stride * (b0 + n)];
            slow_block::<T>(quat, vecs, k, d, Z, SF, first, n, oq_blk, ov_blk);
            continue;
        }
        if let Some(oq) = oq.as_deref_mut() {
            let orows = &mut oq[4 * b0..4 * (b0 + n)];
            for (i, o) in orows.chunks_exact_mut(4).enumerate().take(BLOCK) {
                let (x, y, z, w) = (b.x[i], b.y[i], b.z[i], b.w[i]);
                if SF {
                    o.copy_from_slice(&[w, x, y, z]);
                } else {
                    o.copy_from_slice(&[x, y, z, w]);
                }
            }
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

/// Outputs at least this large (bytes) are written with non-temporal stores: they cannot
/// stay in cache anyway, and streaming them saves the read of every output line.
const STREAM_BYTES: usize = 64 << 20;

/// Copies `src` into `dst` (same length), with non-temporal stores where `dst` is 16-byte
/// aligned (x86-64; a plain copy elsewhere). Call [`stream_fence`] before the data is
/// handed to another thread.
#[inline]
fn stream_copy<T: Copy>(src: &[T], dst: &mut [T]) {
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

/// Orders the non-temporal stores of [`stream_copy`] before everything after it.
#[inline]
fn stream_fence() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE (sfence) is part of the x86-64 baseline.
    unsafe {
        core::arch::x86_64::_mm_sfence();
    }
}

/// Runs [`yaw_frames_chunk`] over all frames in parallel, conventions fixed at compile time.
fn yaw_frames_par<T: Real, const Z: bool, const SF: bool>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    d: &DirT<T>,
    oq: Option<&mut [T]>,
    ov: &mut [T],
) -> Option<usize> {
    let stride = 3 * k;
    let work = 8 + 2 * stride;
    let wide = wide_simd();
    // Streaming pays for f64, where the kernel is memory-bound (about 10% faster at 1e6
    // frames here); the extra pass through the scratch costs f32, which is nearer its
    // compute limit, about as much as it saves (benches/bench.py, rust/core/benches).
    let stream = cfg!(target_arch = "x86_64")
        && core::mem::size_of::<T>() == 8
        && core::mem::size_of_val(ov) >= STREAM_BYTES;
    let chunk = |r0: usize, rows: usize, oq: Option<&mut [T]>, ov: &mut [T]| {
        #[cfg(target_arch = "x86_64")]
        let bad = if wide {
            // SAFETY: `wide_simd` checked at run time that this CPU has AVX2.
            unsafe { yaw_frames_chunk_avx2::<T, Z, SF>(quat, vecs, k, d, r0, rows, oq, ov, stream) }
        } else {
            yaw_frames_chunk::<T, Z, SF>(quat, vecs, k, d, r0, rows, oq, ov, stream)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let bad = yaw_frames_chunk::<T, Z, SF>(quat, vecs, k, d, r0, rows, oq, ov, stream);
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

/// [`yaw_frames_chunk`] compiled for AVX2 (8 f32 / 4 f64 lanes).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn yaw_frames_chunk_avx2<T: Real, const Z: bool, const SF: bool>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    d: &DirT<T>,
    r0: usize,
    rows: usize,
    oq: Option<&mut [T]>,
    ov: &mut [T],
    stream: bool,
) -> Option<usize> {
    yaw_frames_chunk::<T, Z, SF>(quat, vecs, k, d, r0, rows, oq, ov, stream)
}

/// Dispatches the fused yaw kernel on the conventions (lengths checked; `k` may be 0).
fn yaw_frames<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    dir: &Direction,
    conv: Conventions,
    oq: Option<&mut [T]>,
    ov: &mut [T],
) -> Result<()> {
    let d = dir.cast::<T>();
    let bad = match (conv.up, conv.scalar_first) {
        (Up::Y, false) => yaw_frames_par::<T, false, false>(quat, vecs, k, &d, oq, ov),
        (Up::Y, true) => yaw_frames_par::<T, false, true>(quat, vecs, k, &d, oq, ov),
        (Up::Z, false) => yaw_frames_par::<T, true, false>(quat, vecs, k, &d, oq, ov),
        (Up::Z, true) => yaw_frames_par::<T, true, true>(quat, vecs, k, &d, oq, ov),
    };
    match bad {
        None => Ok(()),
        Some(frame) => Err(frame_error(quat, vecs, k, frame, conv.scalar_first)),
    }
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
    let frames = quat.len() / 4;
    check_len("quat", quat.len(), 4 * frames)?;
    let need = vector_len(k, frames)?;
    check_len("vectors", vecs.len(), need)?;
    check_len("out", out.len(), need)?;
    if need == 0 {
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

    /// Pseudo-random test data without extra dependencies.
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed | 1;
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn block_kernels_match_the_per_frame_formulas() {
        // Odd sizes around the block (32) and group (8 vectors) boundaries, every convention.
        for (frames, k) in [(1, 1), (31, 8), (33, 7), (100, 24), (65, 9)] {
            let quat = noise(4 * frames, 7 + frames as u64);
            let vecs = noise(3 * k * frames, 11 + k as u64);
            for (up, sf, r) in [
                (Up::Y, false, [1.0, 0.0, 0.0]),
                (Up::Y, true, [0.2, 0.3, -0.9]),
                (Up::Z, false, [1.0, 0.0, 0.0]),
                (Up::Z, true, [0.0, -1.0, 0.1]),
            ] {
                let conv = Conventions {
                    up,
                    scalar_first: sf,
                };
                let d = Direction::new(r, up).unwrap();
                let mut gy = vec![0.0; 4 * frames];
                yaw_quat(&quat, &d, conv, &mut gy).unwrap();
                let mut want_q = vec![0.0; 4 * frames];
                multiply(&gy, &quat, sf, &mut want_q).unwrap();
                let mut want_v = vec![0.0; 3 * k * frames];
                rotate(&gy, &vecs, k, sf, &mut want_v).unwrap();
                let (mut oq, mut ov) = (vec![0.0; 4 * frames], vec![0.0; 3 * k * frames]);
                canonicalize_with_vectors(&quat, &vecs, k, &d, conv, &mut oq, &mut ov).unwrap();
                let mut cq = vec![0.0; 4 * frames];
                canonicalize(&quat, &d, conv, &mut cq).unwrap();
                let mut tv = vec![0.0; 3 * k * frames];
                to_invariant(&quat, &vecs, k, &d, conv, &mut tv).unwrap();
                assert_eq!(oq, cq);
                assert_eq!(ov, tv);
                for (a, b) in oq.iter().zip(&want_q).chain(ov.iter().zip(&want_v)) {
                    assert!((a - b).abs() < 1e-14, "{a} vs {b} ({up:?}, sf {sf})");
                }
            }
        }
    }

    #[test]
    fn fused_kernels_report_the_first_bad_frame() {
        let (frames, k) = (100, 5);
        let d = Direction::new([1.0, 0.0, 0.0], Up::Y).unwrap();
        let cases: [(Option<usize>, Option<usize>, &str); 4] = [
            (Some(40), None, "quat[40] has zero norm"),
            (
                None,
                Some(33),
                "vectors[167] is not finite (NaN or infinity)",
            ),
            (
                Some(35),
                Some(34),
                "vectors[172] is not finite (NaN or infinity)",
            ),
            (Some(34), Some(35), "quat[34] has zero norm"),
        ];
        for (bad_q, bad_v, msg) in cases {
            let mut quat = noise(4 * frames, 3);
            let mut vecs = noise(3 * k * frames, 5);
            if let Some(f) = bad_q {
                quat[4 * f..4 * f + 4].fill(0.0);
            }
            if let Some(f) = bad_v {
                vecs[3 * (k * f + 2) + 1] = f64::INFINITY;
            }
            let (mut oq, mut ov) = (vec![0.0; 4 * frames], vec![0.0; 3 * k * frames]);
            let e = canonicalize_with_vectors(&quat, &vecs, k, &d, Y, &mut oq, &mut ov);
            assert_eq!(e.unwrap_err().to_string(), msg);
            let e = to_invariant(&quat, &vecs, k, &d, Y, &mut ov);
            assert_eq!(e.unwrap_err().to_string(), msg);
        }
    }

    #[test]
    fn streamed_outputs_equal_cached_ones() {
        // 69 MB of f64 output takes the non-temporal path; the output slice is offset by one
        // element so the unaligned head and tail are exercised too.
        let (frames, k) = (120_000, 24);
        let quat = noise(4 * frames, 1);
        let vecs = noise(3 * k * frames, 2);
        let conv = Conventions {
            up: Up::Z,
            scalar_first: false,
        };
        let d = Direction::new([1.0, 0.0, 0.0], Up::Z).unwrap();
        let mut big = vec![0.0; 3 * k * frames + 1];
        to_invariant(&quat, &vecs, k, &d, conv, &mut big[1..]).unwrap();
        let stride = 3 * k;
        for r0 in (0..frames).step_by(9_973) {
            let n = 40.min(frames - r0);
            let mut small = vec![0.0; stride * n];
            let (q, v) = (
                &quat[4 * r0..4 * (r0 + n)],
                &vecs[stride * r0..stride * (r0 + n)],
            );
            to_invariant(q, v, k, &d, conv, &mut small).unwrap();
            assert_eq!(&big[1 + stride * r0..1 + stride * (r0 + n)], &small[..]);
        }
    }
}
