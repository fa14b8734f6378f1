//! Reading and writing quaternion rows, and naming the row an error is about.

use crate::error::{Error, RowProblem};
use crate::real::Real;

/// Reads one quaternion row and normalises it.
#[inline(always)]
pub(crate) fn load<T: Real>(
    row: &[T],
    scalar_first: bool,
) -> core::result::Result<T::Quat, RowProblem> {
    let [x, y, z, w] = read_parts(row, scalar_first);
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
pub(super) fn load_scaled<T: Real>(
    x: T,
    y: T,
    z: T,
    w: T,
) -> core::result::Result<T::Quat, RowProblem> {
    let parts = [x, y, z, w];
    if !T::none_special(&parts) {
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

/// Fills `row` with NaN: the output of an unusable row under [`super::OnInvalid::Nan`].
#[cold]
#[inline(never)]
pub(super) fn fill_nan<T: Real>(row: &mut [T]) {
    row.fill(T::from_f64(f64::NAN));
}

/// Sets every output vector (rows of 3 of `out`) whose input vector in `vecs` is not
/// finite to NaN, so a bad vector gives a whole NaN vector (not a partly finite rotation).
#[cold]
#[inline(never)]
pub(super) fn nan_bad_vectors<T: Real>(vecs: &[T], out: &mut [T]) {
    for (v, o) in vecs.chunks_exact(3).zip(out.chunks_exact_mut(3)) {
        if !T::none_special(v) {
            fill_nan(o);
        }
    }
}

/// Writes `q` into one quaternion row in the given layout.
#[inline(always)]
pub(super) fn store<T: Real>(q: T::Quat, row: &mut [T], scalar_first: bool) {
    write_parts(row, T::quat_parts(q), scalar_first);
}

/// The (x, y, z, w) parts of one quaternion row: (w, x, y, z) with `scalar_first`.
#[inline(always)]
pub(super) fn read_parts<T: Copy>(row: &[T], scalar_first: bool) -> [T; 4] {
    if scalar_first {
        [row[1], row[2], row[3], row[0]]
    } else {
        [row[0], row[1], row[2], row[3]]
    }
}

/// Writes the (x, y, z, w) parts `p` into one quaternion row, in the layout of [`read_parts`].
#[inline(always)]
pub(super) fn write_parts<T: Copy>(row: &mut [T], p: [T; 4], scalar_first: bool) {
    let [x, y, z, w] = p;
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

pub(super) fn quat_error<T: Real>(quat: &[T], row: usize, scalar_first: bool) -> Error {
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
pub(super) fn frame_error<T: Real>(
    quat: &[T],
    vecs: &[T],
    k: usize,
    frame: usize,
    sf: bool,
) -> Error {
    if load(&quat[4 * frame..4 * frame + 4], sf).is_err() {
        return quat_error(quat, frame, sf);
    }
    let first = (0..k)
        .find(|&j| {
            let v = &vecs[3 * (frame * k + j)..3 * (frame * k + j) + 3];
            !T::none_special(v)
        })
        .unwrap_or(0);
    Error::BadRow {
        arg: "vectors",
        row: frame * k + first,
        problem: RowProblem::NonFinite,
    }
}

pub(super) fn rename(e: Error, arg: &'static str) -> Error {
    match e {
        Error::BadRow { row, problem, .. } => Error::BadRow { arg, row, problem },
        other => other,
    }
}

/// The first frame in `first..first + n` whose quaternion or vectors are unusable (the
/// exact check, for the slow path).
pub(super) fn first_bad_frame<T: Real>(
    quat: &[T],
    vecs: &[T],
    stride: usize,
    first: usize,
    n: usize,
    sf: bool,
) -> Option<usize> {
    (first..first + n).find(|&r| {
        load::<T>(&quat[4 * r..4 * r + 4], sf).is_err()
            || !T::none_special(&vecs[stride * r..stride * (r + 1)])
    })
}
