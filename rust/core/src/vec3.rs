//! The few 3-vector operations of the core, on `[f64; 3]`, written once.

use crate::error::RowProblem;

#[inline(always)]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[inline(always)]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `a / |a|` (as `a * (1 / |a|)`), or what is wrong with `a`: NaN or infinite components
/// (checked first), or zero length. A non-zero squared norm is at least the smallest
/// subnormal, so `|a|` is then at least 1e-162 and its reciprocal is finite.
#[inline]
pub(crate) fn normalize(a: [f64; 3]) -> Result<[f64; 3], RowProblem> {
    let n2 = dot(a, a);
    if !n2.is_finite() {
        return Err(RowProblem::NonFinite);
    }
    if n2 == 0.0 {
        return Err(RowProblem::ZeroNorm);
    }
    Ok(scale(a, 1.0 / n2.sqrt()))
}

/// Unit vector of `a`, or `None` if it is zero or not finite ([`normalize`]).
#[inline]
pub(crate) fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    normalize(a).ok()
}

/// The cube-map face of `p` and its coordinates on it: `(face, u, v, m)` with `face =
/// 2 axis + (p[axis] < 0)` for the dominant axis (ties to the lower), `(u, v)` the other two
/// components in axis order and `m = |p[axis]|` (so `u / m`, `v / m` are in [-1, 1]).
#[inline(always)]
pub(crate) fn cube_face(p: [f64; 3]) -> (usize, f64, f64, f64) {
    let a = [p[0].abs(), p[1].abs(), p[2].abs()];
    let (axis, u, v) = if a[0] >= a[1] && a[0] >= a[2] {
        (0, p[1], p[2])
    } else if a[1] >= a[2] {
        (1, p[0], p[2])
    } else {
        (2, p[0], p[1])
    };
    (2 * axis + usize::from(p[axis] < 0.0), u, v, a[axis])
}
