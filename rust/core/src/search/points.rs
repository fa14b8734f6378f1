//! The points `p_t = g_t^{-1}(up)`: the world vertical seen from the root at each frame.

use rayon::prelude::*;

use super::CHUNK;
use crate::error::{Error, Result};
use crate::real::Real;
use crate::vec3::normalize;
use crate::yaw::{load, Conventions, Up};

/// The unit vectors `p_t = g_t^{-1}(up)`, structure-of-arrays, in `f64`.
#[derive(Clone, Debug, Default)]
pub struct UpPoints {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

/// `g^{-1}(up)` of a unit quaternion (x, y, z, w): row `up` of its rotation matrix.
#[inline(always)]
pub(super) fn up_in_root(q: glam::DQuat, up: Up) -> [f64; 3] {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    let v = match up {
        Up::Y => [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        Up::Z => [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    };
    let inv = 1.0 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] * inv, v[1] * inv, v[2] * inv]
}

fn row_of(e: &Error) -> usize {
    match e {
        Error::BadRow { row, .. } => *row,
        _ => usize::MAX,
    }
}

impl UpPoints {
    /// `p_t` of every quaternion row of a clip (rows normalised, computed in `f64`).
    ///
    /// # Errors
    /// [`Error::Invalid`] for an empty clip, [`Error::Shape`] if `quat.len()` is not a
    /// multiple of 4, [`Error::BadRow`] naming the first zero-norm or non-finite row.
    pub fn from_quat<T: Real>(quat: &[T], conv: Conventions) -> Result<UpPoints> {
        if quat.len() % 4 != 0 {
            return Err(Error::Shape(format!(
                "`quat` holds {} values, not a whole number of quaternions",
                quat.len()
            )));
        }
        let n = quat.len() / 4;
        if n == 0 {
            return Err(Error::Invalid(
                "`quat` has no frames: a clip needs at least one".into(),
            ));
        }
        if n > u32::MAX as usize {
            return Err(Error::Invalid(format!(
                "`quat` has {n} frames; a clip can have at most {}",
                u32::MAX
            )));
        }
        let mut p = UpPoints {
            x: vec![0.0; n],
            y: vec![0.0; n],
            z: vec![0.0; n],
        };
        let fill = |r0: usize, xs: &mut [f64], ys: &mut [f64], zs: &mut [f64]| {
            if crate::interrupt::requested() {
                return None; // the check after the loop reports it
            }
            for i in 0..xs.len() {
                let t = r0 + i;
                let r = &quat[4 * t..4 * t + 4];
                let row = [r[0].to_f64(), r[1].to_f64(), r[2].to_f64(), r[3].to_f64()];
                let q = match load::<f64>(&row, conv.scalar_first) {
                    Ok(q) => q,
                    Err(problem) => {
                        return Some(Error::BadRow {
                            arg: "quat",
                            row: t,
                            problem,
                        })
                    }
                };
                let v = up_in_root(q, conv.up);
                xs[i] = v[0];
                ys[i] = v[1];
                zs[i] = v[2];
            }
            None
        };
        let bad = if n <= CHUNK {
            fill(0, &mut p.x, &mut p.y, &mut p.z)
        } else {
            p.x.par_chunks_mut(CHUNK)
                .zip(p.y.par_chunks_mut(CHUNK))
                .zip(p.z.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((xs, ys), zs))| fill(c * CHUNK, xs, ys, zs))
                .reduce(
                    || None,
                    |a, b| match (a, b) {
                        (Some(x), Some(y)) => Some(if row_of(&y) < row_of(&x) { y } else { x }),
                        (x, None) => x,
                        (None, y) => y,
                    },
                )
        };
        crate::interrupt::check()?;
        match bad {
            Some(e) => Err(e),
            None => Ok(p),
        }
    }

    /// Builds from unit vectors (normalised here).
    ///
    /// # Errors
    /// [`Error::Invalid`] if empty, [`Error::BadRow`] for a zero or non-finite vector.
    pub fn from_vectors(v: &[[f64; 3]]) -> Result<UpPoints> {
        if v.is_empty() || v.len() > u32::MAX as usize {
            return Err(Error::Invalid(format!(
                "{} points: between 1 and 2^32 - 1 are needed",
                v.len()
            )));
        }
        let mut p = UpPoints::default();
        for (t, a) in v.iter().enumerate() {
            let u = normalize(*a).map_err(|problem| Error::BadRow {
                arg: "points",
                row: t,
                problem,
            })?;
            p.x.push(u[0]);
            p.y.push(u[1]);
            p.z.push(u[2]);
        }
        Ok(p)
    }

    /// Number of frames.
    #[inline]
    #[must_use]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// `true` if there are no frames.
    #[inline]
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// `p_t`.
    #[inline]
    #[must_use]
    pub fn get(&self, t: usize) -> [f64; 3] {
        [self.x[t], self.y[t], self.z[t]]
    }
}
