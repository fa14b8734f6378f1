//! dirinv-core: direction-invariant yaw removal for character animation.
//!
//! Implements the facing-direction (DIF) and motion-direction (DIM) yaw canonicalization
//! of Ma, Yang, Guo and Yin, "Towards Robust Direction Invariance in Character Animation"
//! (Pacific Graphics 2019), on flat row-major buffers of `f32` or `f64`. No Python here:
//! the `dirinv-python` crate converts arrays and maps [`Error`] to exceptions.

pub mod bvh;
pub mod crc;
pub mod deepmimic;
pub mod error;
pub mod fk;
pub mod humanml3d;
pub mod interrupt;
mod number;
mod par;
pub mod real;
pub mod rows;
pub mod search;
pub mod signs;
mod vec3;
pub mod yaw;

pub use error::{Error, Result, RowProblem};
pub use real::Real;
pub use yaw::{Conventions, Direction, OnInvalid, Up};
