//! Binding of `dirinv_core::bvh`: parse a BVH file's bytes into NumPy arrays.

use dirinv_core::bvh as core_bvh;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(
    _core,
    BvhParseError,
    PyValueError,
    "The content of a BVH file is malformed. args: (message, line); line 0: no particular line."
);

/// Parses the bytes of a BVH file (GIL released, frames in parallel).
///
/// Returns a dict: `names` (list of str), `parents` (J,) int64, `offsets` (J, 3),
/// `end_site` (list of bool), `channels` (list of str per joint, space-separated channel
/// names), `frame_time` (float), `root_pos` (T, 3), `local_quat` (T, J, 4) (x, y, z, w),
/// `local_pos` (T, J, 3) or None. Raises `BvhParseError(message, line)`.
#[pyfunction]
fn parse_bvh<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    // Watched: a Ctrl-C stops the frame parsing between tasks (KeyboardInterrupt here).
    let parsed = crate::interrupt::watched(py, || core_bvh::parse(data))?;
    let b = parsed.map_err(|e| BvhParseError::new_err((e.message, e.line)))?;
    let (t, j) = (b.num_frames, b.num_joints());
    let d = PyDict::new(py);
    let channels: Vec<String> = b
        .channels
        .iter()
        .map(|c| c.iter().map(|x| x.name()).collect::<Vec<_>>().join(" "))
        .collect();
    d.set_item("names", b.names)?;
    d.set_item("parents", PyArray1::from_vec(py, b.parents))?;
    d.set_item(
        "offsets",
        PyArray1::from_vec(py, b.offsets).reshape([j, 3])?,
    )?;
    d.set_item("end_site", b.end_site)?;
    d.set_item("channels", channels)?;
    d.set_item("frame_time", b.frame_time)?;
    d.set_item(
        "root_pos",
        PyArray1::from_vec(py, b.root_pos).reshape([t, 3])?,
    )?;
    d.set_item(
        "local_quat",
        PyArray1::from_vec(py, b.local_quat).reshape([t, j, 4])?,
    )?;
    if b.local_pos.is_empty() {
        d.set_item("local_pos", py.None())?;
    } else {
        d.set_item(
            "local_pos",
            PyArray1::from_vec(py, b.local_pos).reshape([t, j, 3])?,
        )?;
    }
    Ok(d)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("BvhParseError", m.py().get_type::<BvhParseError>())?;
    m.add_function(wrap_pyfunction!(parse_bvh, m)?)?;
    Ok(())
}
