//! `dirinv._core`: the thin PyO3 layer over `dirinv-core`.
//!
//! The Python package (`python/dirinv`) checks shapes, broadcasts and allocates; this crate
//! receives C-contiguous `float32`/`float64` buffers (any shape, read flat), copies an
//! input that overlaps an output, refuses overlapping outputs (`OverlapError`), releases
//! the GIL around every batch call (`py.detach`), runs the core inside dirinv's rayon pool
//! and maps the core's one error enum to Python exceptions in one place (`CoreError`).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use pyo3::create_exception;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

mod bvh;
mod crc;
mod deepmimic;
mod fk;
mod humanml3d;
mod interrupt;
mod kernel;
mod rows;
mod search;
mod signs;
mod small;
mod yaw;

create_exception!(
    _core,
    RowError,
    PyValueError,
    "A row of an input batch is unusable. args: (message, argument, flat row, problem)."
);

create_exception!(
    _core,
    OverlapError,
    PyValueError,
    "Two outputs of a batch call overlap in memory (the call writes nothing). args: \
     (message, output, other output)."
);

/// Wraps a core error so it converts into a Python exception with `?`.
pub(crate) struct CoreError(pub dirinv_core::Error);

impl From<dirinv_core::Error> for CoreError {
    fn from(e: dirinv_core::Error) -> Self {
        CoreError(e)
    }
}

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        use dirinv_core::{Error, RowProblem};
        let msg = e.0.to_string();
        match e.0 {
            Error::BadRow { arg, row, problem } => {
                let kind = match problem {
                    RowProblem::ZeroNorm => "zero norm",
                    RowProblem::NonFinite => "not finite",
                };
                RowError::new_err((msg, arg, row, kind))
            }
            Error::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err(msg),
            _ => PyValueError::new_err(msg),
        }
    }
}

/// dirinv's own rayon pool; `None` means rayon's global pool (sized by `RAYON_NUM_THREADS`).
static POOL: Mutex<Option<Arc<rayon::ThreadPool>>> = Mutex::new(None);
/// The thread count `set_num_threads` asked for (0: the default), for a pool rebuilt after
/// a fork.
static THREADS: AtomicUsize = AtomicUsize::new(0);
/// Set in a forked child (`_after_fork_in_child`, which the Python package registers with
/// `os.register_at_fork`): the parent's pool threads do not exist there, so a job sent to
/// them would wait forever. The child's next call builds a pool of its own.
static FORKED: AtomicBool = AtomicBool::new(false);
/// Whether this process is a forked child: rayon's global pool is dead in it for good, so
/// "the default" becomes a pool of dirinv's own with the default size.
static IN_CHILD: AtomicBool = AtomicBool::new(false);

/// Runs `f` inside dirinv's pool.
pub(crate) fn in_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let pool = {
        let mut guard = POOL.lock().unwrap_or_else(|p| p.into_inner());
        if FORKED.swap(false, Ordering::AcqRel) {
            // The parent's size, else one thread: never the global pool, dead in a child.
            *guard = build_pool(THREADS.load(Ordering::Acquire))
                .or_else(|_| build_pool(1))
                .ok()
                .map(Arc::new);
        }
        guard.clone()
    };
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// A pool of `n` threads named `dirinv-i`; `n == 0` takes rayon's default size (all cores,
/// or `RAYON_NUM_THREADS`).
fn build_pool(n: usize) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("dirinv-{i}"))
        .build()
}

/// Sets the number of worker threads dirinv uses; 0 restores the default (all cores,
/// or `RAYON_NUM_THREADS`).
#[pyfunction]
fn set_num_threads(n: usize) -> PyResult<()> {
    const MAX_THREADS: usize = 1024;
    if n > MAX_THREADS {
        return Err(PyValueError::new_err(format!(
            "`n` must be between 0 and {MAX_THREADS} threads, got {n}"
        )));
    }
    let new = if n == 0 && !IN_CHILD.load(Ordering::Acquire) {
        None
    } else {
        let pool = build_pool(n)
            .map_err(|e| PyValueError::new_err(format!("cannot start {n} threads: {e}")))?;
        Some(Arc::new(pool))
    };
    *POOL.lock().unwrap_or_else(|p| p.into_inner()) = new;
    THREADS.store(n, Ordering::Release);
    FORKED.store(false, Ordering::Release);
    Ok(())
}

/// Marks this process as a forked child, so that its next call builds a pool of its own
/// (the parent's threads were not copied by `fork`). Registered by `dirinv/__init__.py`
/// with `os.register_at_fork(after_in_child=...)`; cheap, and safe to call at any time.
#[pyfunction]
fn _after_fork_in_child() {
    IN_CHILD.store(true, Ordering::Release);
    FORKED.store(true, Ordering::Release);
}

/// The number of worker threads dirinv uses now.
#[pyfunction]
fn get_num_threads() -> usize {
    in_pool(rayon::current_num_threads)
}

/// Parses the `up` convention ("y" or "z"); the Python layer has already validated it.
pub(crate) fn parse_up(up: &str) -> PyResult<dirinv_core::Up> {
    match up {
        "y" => Ok(dirinv_core::Up::Y),
        "z" => Ok(dirinv_core::Up::Z),
        other => Err(PyValueError::new_err(format!(
            "`up` must be \"y\" or \"z\", got {other:?}"
        ))),
    }
}

/// Parses the invalid-row policy ("raise" or "nan"); the Python layer has validated it.
pub(crate) fn parse_on_invalid(on_invalid: &str) -> PyResult<dirinv_core::OnInvalid> {
    match on_invalid {
        "raise" => Ok(dirinv_core::OnInvalid::Raise),
        "nan" => Ok(dirinv_core::OnInvalid::Nan),
        other => Err(PyValueError::new_err(format!(
            "`on_invalid` must be \"raise\" or \"nan\", got {other:?}"
        ))),
    }
}

/// The error for buffers that are neither float32 nor float64.
pub(crate) fn dtype_error(name: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "`{name}` must be a C-contiguous float32 or float64 array of the same dtype as the others"
    ))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Import NumPy's C API now, not lazily on a call's first array: a Ctrl-C handled during
    // that lazy import would make rust-numpy panic instead of raising KeyboardInterrupt.
    let _ = numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("RowError", m.py().get_type::<RowError>())?;
    m.add("OverlapError", m.py().get_type::<OverlapError>())?;
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(_after_fork_in_child, m)?)?;
    kernel::register(m)?;
    yaw::register(m)?;
    bvh::register(m)?;
    deepmimic::register(m)?;
    fk::register(m)?;
    search::register(m)?;
    humanml3d::register(m)?;
    crc::register(m)?;
    rows::register(m)?;
    signs::register(m)?;
    small::register(m)?;
    Ok(())
}
