//! Binding of `dirinv_core::signs`: sign continuity along the first axis, the GIL released.

use dirinv_core::signs::sign_continuous as core_sign_continuous;
use numpy::{PyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::yaw::{array, input, write};
use crate::CoreError;

/// `out` = `quat` (C-contiguous float32/float64, shape (T, ..., 4), the same dtype and
/// shape) made sign-continuous along its first axis (see `dirinv.sign_continuous`).
#[pyfunction]
fn sign_continuous(
    py: Python<'_>,
    quat: &Bound<'_, PyAny>,
    scalar_first: bool,
    out: &Bound<'_, PyAny>,
) -> PyResult<()> {
    fn run<T: numpy::Element + dirinv_core::real::Real + Copy>(
        py: Python<'_>,
        quat: &Bound<'_, PyAny>,
        scalar_first: bool,
        out: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let (qa, oa) = (array::<T>(quat, "quat")?, array::<T>(out, "out")?);
        let shape = qa.shape().to_vec();
        if shape.len() < 2 || shape.last() != Some(&4) || oa.shape() != shape.as_slice() {
            return Err(PyValueError::new_err(format!(
                "`quat` must have shape (T, ..., 4) and `out` the same, got {shape:?} and {:?}",
                oa.shape()
            )));
        }
        let frames = shape[0];
        let per_frame = shape[1..shape.len() - 1].iter().product::<usize>();
        let q = input(qa, "quat", &[oa])?;
        let mut o = write(oa, "out")?;
        let (qs, os) = (q.as_slice()?, o.as_slice_mut()?);
        py.detach(|| core_sign_continuous(qs, frames, per_frame, scalar_first, os))
            .map_err(CoreError)?;
        Ok(())
    }
    if quat.cast::<PyArrayDyn<f64>>().is_ok() {
        run::<f64>(py, quat, scalar_first, out)
    } else {
        run::<f32>(py, quat, scalar_first, out)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sign_continuous, m)?)
}
