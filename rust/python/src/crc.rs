//! Binding of `dirinv_core::crc`: the CRC-32 of an array's bytes, the GIL released.

use numpy::PyReadonlyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// `zlib.crc32` of the bytes of a C-contiguous 1-d uint8 array, continuing from `value`.
#[pyfunction]
#[pyo3(signature = (data, value = 0))]
fn crc32(py: Python<'_>, data: PyReadonlyArray1<'_, u8>, value: u32) -> PyResult<u32> {
    let bytes = data
        .as_slice()
        .map_err(|_| PyValueError::new_err("`data` must be a C-contiguous uint8 array"))?;
    Ok(py.detach(|| dirinv_core::crc::crc32(bytes, value)))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(crc32, m)?)
}
