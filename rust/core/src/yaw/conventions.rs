//! The conventions of every call: the world vertical ([`Up`]), the quaternion layout
//! ([`Conventions`]) and the motion direction ([`Direction`]).

use crate::error::{Error, Result, RowProblem};
use crate::real::Real;
use crate::vec3::normalize;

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

/// What a batch kernel does with an unusable row (zero-norm or non-finite quaternion,
/// non-finite vector).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnInvalid {
    /// Return [`crate::Error::BadRow`] naming the first bad row (the default).
    #[default]
    Raise,
    /// Write NaN into that row's outputs and go on: a bad quaternion makes its whole output
    /// row (and all its vectors) NaN, a bad vector only that vector.
    Nan,
}

impl OnInvalid {
    /// Whether bad rows become NaN rows.
    #[inline(always)]
    #[must_use]
    pub fn is_nan(self) -> bool {
        self == OnInvalid::Nan
    }
}

/// Conventions every call carries: the world vertical, the quaternion layout and the
/// invalid-row policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conventions {
    /// The world vertical.
    pub up: Up,
    /// `true`: rows are (w, x, y, z) (DeepMimic); `false`: (x, y, z, w) (scipy, glam).
    pub scalar_first: bool,
    /// What to do with unusable rows.
    pub on_invalid: OnInvalid,
}

impl Conventions {
    /// The conventions `up` and `scalar_first`, raising on bad rows.
    #[must_use]
    pub fn new(up: Up, scalar_first: bool) -> Self {
        Conventions {
            up,
            scalar_first,
            on_invalid: OnInvalid::Raise,
        }
    }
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
        let r = normalize(r).map_err(|problem| {
            Error::BadDirection(match problem {
                RowProblem::NonFinite => format!("`direction` must be finite, got {r:?}"),
                RowProblem::ZeroNorm => {
                    "`direction` must be a non-zero 3-vector, got [0, 0, 0]".to_string()
                }
            })
        })?;
        let (hx, hy) = up.heading_coords(r);
        // Scaled by the larger component first: a hair-from-vertical `r` has a horizontal
        // part whose squared norm is subnormal (or zero), and a unit vector computed from it
        // would carry only the subnormal's few bits, breaking yaw invariance by ~1e-10.
        let m = hx.abs().max(hy.abs());
        let head = if m == 0.0 {
            [1.0, 0.0]
        } else {
            let (sx, sy) = (hx / m, hy / m);
            let i = 1.0 / (sx * sx + sy * sy).sqrt();
            [sx * i, sy * i]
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
    pub(super) fn cast<T: Real>(&self) -> DirT<T> {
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
pub(super) struct DirT<T> {
    pub(super) r: [T; 3],
    pub(super) ax: T,
    pub(super) ay: T,
}
