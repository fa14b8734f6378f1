//! Binding of `dirinv_core::deepmimic`: the numbers of a DeepMimic motion file.

use dirinv_core::deepmimic as core_dm;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

use crate::in_pool;

/// The `"Frames"` table of a DeepMimic motion file's bytes as a (rows, cols) float64 array,
/// or None when the fast path does not apply (the caller then parses the JSON fully).
#[pyfunction]
fn deepmimic_frames<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Option<Bound<'py, PyAny>>> {
    let table = py.detach(|| in_pool(|| core_dm::frames_table(data)));
    match table {
        None => Ok(None),
        Some(t) => {
            let (rows, cols) = (t.rows, t.cols);
            let arr = PyArray1::from_vec(py, t.values).reshape([rows, cols])?;
            Ok(Some(arr.into_any()))
        }
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(deepmimic_frames, m)?)?;
    Ok(())
}
