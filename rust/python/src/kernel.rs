//! The fused yaw kernel's path (`dirinv_core::yaw::Kernel`), for tests: forced at import by
//! the environment variable `DIRINV_KERNEL`, or by the private `_set_kernel`.

use dirinv_core::yaw::{self as core_yaw, Kernel};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::CoreError;

/// The environment variable that forces a path at import.
const ENV: &str = "DIRINV_KERNEL";

/// Chooses the fused yaw kernel's path: `"auto"`, `"avx2"`, `"portable"` or `"scalar"`.
/// Returns the previous choice (to restore it). Raises `ValueError` for another name, or
/// for `"avx2"` on a CPU without AVX2 (the choice is then unchanged).
#[pyfunction]
fn _set_kernel(name: &str) -> PyResult<&'static str> {
    let kernel = Kernel::from_name(name).map_err(CoreError)?;
    Ok(core_yaw::set_kernel(kernel).map_err(CoreError)?.name())
}

/// The name of the path the fused yaw kernel takes now (`"auto"` resolved for this CPU).
#[pyfunction]
fn _kernel() -> &'static str {
    core_yaw::active_kernel().name()
}

/// The names of the paths that can run on this CPU, fastest first.
#[pyfunction]
fn _kernels() -> Vec<&'static str> {
    core_yaw::available_kernels()
        .into_iter()
        .map(Kernel::name)
        .collect()
}

/// Applies `DIRINV_KERNEL` (unset or empty: `auto`); a name that is not a kernel, or one
/// this CPU cannot run, fails the import with a `ValueError` that names the variable, so a
/// run meant for one path never silently tests another.
fn from_env() -> PyResult<()> {
    let value = match std::env::var(ENV) {
        Ok(v) => v,
        Err(std::env::VarError::NotPresent) => return Ok(()),
        Err(std::env::VarError::NotUnicode(v)) => {
            return Err(PyValueError::new_err(format!(
                "{ENV}={v:?} is not a kernel name"
            )))
        }
    };
    let name = value.trim();
    if name.is_empty() {
        return Ok(());
    }
    Kernel::from_name(name)
        .and_then(core_yaw::set_kernel)
        .map(|_| ())
        .map_err(|e| PyValueError::new_err(format!("{ENV}={value:?}: {e}")))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    from_env()?;
    m.add_function(wrap_pyfunction!(_set_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(_kernels, m)?)?;
    Ok(())
}
