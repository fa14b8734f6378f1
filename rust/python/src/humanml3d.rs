//! Binding of `dirinv_core::humanml3d`: HumanML3D's 263-d features of flat float64 joints.

use dirinv_core::humanml3d as core_hml;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::{in_pool, CoreError};

fn slice<'a>(a: &'a PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("`{name}` must be C-contiguous")))
}

/// HumanML3D's `process_file`: flat (T, 22, 3) joints -> flat (T - 1, 263) vectors.
#[pyfunction]
fn hml3d_legacy<'py>(
    py: Python<'py>,
    joints: PyReadonlyArray1<'py, f64>,
    frames: usize,
    lengths: PyReadonlyArray1<'py, f64>,
    feet_threshold: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (j, l) = (slice(&joints, "joints")?, slice(&lengths, "lengths")?);
    let res = py.detach(|| in_pool(|| core_hml::legacy(j, frames, l, feet_threshold)));
    Ok(PyArray1::from_vec(py, res.map_err(CoreError)?))
}

/// Uniform skeleton, floor and XZ origin: flat (T, 22, 3) -> flat (T, 22, 3).
#[pyfunction]
fn hml3d_prepare<'py>(
    py: Python<'py>,
    joints: PyReadonlyArray1<'py, f64>,
    frames: usize,
    lengths: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (j, l) = (slice(&joints, "joints")?, slice(&lengths, "lengths")?);
    let res = py.detach(|| in_pool(|| core_hml::prepare(j, frames, l)));
    Ok(PyArray1::from_vec(py, res.map_err(CoreError)?))
}

/// The vectors of prepared joints turned about +Y by `angle`, under root yaws `phi` (T,).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn hml3d_assemble<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray1<'py, f64>,
    frames: usize,
    angle: f64,
    phi: PyReadonlyArray1<'py, f64>,
    feet_threshold: f64,
    fold: bool,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (p, y) = (slice(&pos, "pos")?, slice(&phi, "phi")?);
    let res = py.detach(|| {
        in_pool(|| {
            let glob = core_hml::place(p, angle);
            core_hml::assemble(&glob, frames, y, feet_threshold, fold)
        })
    });
    Ok(PyArray1::from_vec(py, res.map_err(CoreError)?))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(hml3d_legacy, m)?)?;
    m.add_function(wrap_pyfunction!(hml3d_prepare, m)?)?;
    m.add_function(wrap_pyfunction!(hml3d_assemble, m)?)?;
    Ok(())
}
