//! The scalar types dirinv computes in, with the glam types that go with them.
//!
//! `f64` pairs with [`glam::DQuat`] / [`glam::DVec3`] (plain structs); `f32` pairs with
//! [`glam::Quat`] (a 16-byte SIMD type) and [`glam::Vec3`]. Rows of a NumPy buffer are
//! always read with `from_xyzw` and written back component by component, never
//! reinterpreted in place.

use core::fmt::Debug;
use core::ops::{Add, Div, Mul, Neg, Sub};

/// A floating-point type with a glam quaternion of the same precision.
pub trait Real:
    Copy
    + Send
    + Sync
    + Debug
    + Default
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + 'static
{
    /// glam's quaternion of this precision.
    type Quat: Copy + Mul<Output = Self::Quat>;

    const ZERO: Self;
    const ONE: Self;
    const HALF: Self;

    /// Converts from `f64` (used for directions, which arrive as `f64`).
    fn from_f64(x: f64) -> Self;
    /// Converts to `f64`.
    fn to_f64(self) -> f64;
    #[must_use]
    fn sqrt(self) -> Self;
    #[must_use]
    fn abs(self) -> Self;
    #[must_use]
    fn atan2(self, other: Self) -> Self;
    /// `true` if no value of `xs` is NaN or infinite. Checks the exponent bits (all ones
    /// means NaN or infinity): `(bits & EXP) + EXP_LSB` carries into the sign bit exactly
    /// then, and an OR over the slice collects it: a few integer operations per SIMD
    /// register, no floating-point compare in the loop.
    fn none_special(xs: &[Self]) -> bool;

    /// Builds a quaternion from its (x, y, z, w) parts; no normalisation.
    fn quat(x: Self, y: Self, z: Self, w: Self) -> Self::Quat;
    /// The (x, y, z, w) parts of a quaternion.
    fn quat_parts(q: Self::Quat) -> [Self; 4];
    /// Rotates `v` by the unit quaternion `q` (glam's `mul_vec3`).
    fn rotate(q: Self::Quat, v: [Self; 3]) -> [Self; 3];
    /// `xs` as the concrete type it is (for kernels written per type, such as SIMD).
    fn lanes(xs: &[Self]) -> Lanes<'_>;
    /// `xs` as the concrete type it is, mutably.
    fn lanes_mut(xs: &mut [Self]) -> LanesMut<'_>;
}

/// A slice of a [`Real`] as its concrete type.
pub enum Lanes<'a> {
    F32(&'a [f32]),
    F64(&'a [f64]),
}

/// A mutable slice of a [`Real`] as its concrete type.
pub enum LanesMut<'a> {
    F32(&'a mut [f32]),
    F64(&'a mut [f64]),
}

macro_rules! impl_real {
    ($t:ty, $quat:ty, $vec:ty, $bits:ty, $exp:expr, $mant_bits:expr, $lanes:ident) => {
        impl Real for $t {
            type Quat = $quat;
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const HALF: Self = 0.5;

            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn atan2(self, other: Self) -> Self {
                <$t>::atan2(self, other)
            }
            #[inline(always)]
            fn none_special(xs: &[Self]) -> bool {
                const EXP: $bits = $exp;
                const SIGN_SHIFT: u32 = <$bits>::BITS - 1;
                let acc = xs.iter().fold(0, |acc: $bits, x| {
                    acc | ((x.to_bits() & EXP) + (1 << $mant_bits))
                });
                acc >> SIGN_SHIFT == 0
            }
            #[inline(always)]
            fn quat(x: Self, y: Self, z: Self, w: Self) -> Self::Quat {
                <$quat>::from_xyzw(x, y, z, w)
            }
            #[inline(always)]
            fn quat_parts(q: Self::Quat) -> [Self; 4] {
                [q.x, q.y, q.z, q.w]
            }
            #[inline(always)]
            fn rotate(q: Self::Quat, v: [Self; 3]) -> [Self; 3] {
                let r = q.mul_vec3(<$vec>::new(v[0], v[1], v[2]));
                [r.x, r.y, r.z]
            }
            #[inline(always)]
            fn lanes(xs: &[Self]) -> Lanes<'_> {
                Lanes::$lanes(xs)
            }
            #[inline(always)]
            fn lanes_mut(xs: &mut [Self]) -> LanesMut<'_> {
                LanesMut::$lanes(xs)
            }
        }
    };
}

impl_real!(
    f64,
    glam::DQuat,
    glam::DVec3,
    u64,
    0x7ff0_0000_0000_0000,
    52,
    F64
);
impl_real!(f32, glam::Quat, glam::Vec3, u32, 0x7f80_0000, 23, F32);
