//! Binding of `dirinv_core::rows`: the first unusable row of an array, the GIL released.

use dirinv_core::error::RowProblem;
use dirinv_core::rows::first_bad_row as core_first_bad_row;
use numpy::{PyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::yaw::{array, read};

/// The first row of `a` (C-contiguous float32/float64, read as rows of its last axis) that
/// holds NaN or infinity or, when `quat`, is all zeros: `(flat row, "not finite" | "zero
/// norm")`, or None when every row is usable. A TypeError for other arrays (the caller
/// checks those with NumPy).
#[pyfunction]
fn first_bad_row(
    py: Python<'_>,
    a: &Bound<'_, PyAny>,
    quat: bool,
) -> PyResult<Option<(usize, &'static str)>> {
    fn run<T: numpy::Element + dirinv_core::real::Real>(
        py: Python<'_>,
        a: &Bound<'_, PyArrayDyn<T>>,
        quat: bool,
    ) -> PyResult<Option<(usize, &'static str)>> {
        let width = a.shape().last().copied().unwrap_or(1);
        let r = read(a, "a")?;
        let values = r.as_slice()?;
        let found = if values.len() < 1 << 14 {
            core_first_bad_row(values, width, quat)
        } else {
            py.detach(|| core_first_bad_row(values, width, quat))
        };
        Ok(found.map(|(row, p)| {
            let kind = match p {
                RowProblem::ZeroNorm => "zero norm",
                RowProblem::NonFinite => "not finite",
            };
            (row, kind)
        }))
    }
    if a.cast::<PyArrayDyn<f64>>().is_ok() {
        run(py, array::<f64>(a, "a")?, quat)
    } else {
        run(py, array::<f32>(a, "a")?, quat)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(first_bad_row, m)?)
}
