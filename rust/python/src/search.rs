//! Bindings of `dirinv_core::search`: lists of clips in, one list of [`SearchResult`] per
//! clip out.
//!
//! Every clip is a flat C-contiguous float32/float64 buffer of quaternion rows. The core
//! searches the clips in parallel ([`core_search::search_clips`]) with the GIL released; this
//! module only converts. A clip that fails does not fail the others: its entry is the
//! exception object, which the Python layer raises with the clip's index in the message.

use dirinv_core::search::{self as core_search, Clip, ClipResult, Found, GridAccel, Job, Method};
use dirinv_core::{Conventions, OnInvalid};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::pybacked::PyBackedStr;
use pyo3::types::PyList;

use crate::{dtype_error, parse_up, CoreError};

/// One scored direction of a search.
#[pyclass(frozen, get_all, skip_from_py_object, module = "dirinv._core")]
#[derive(Clone, Debug)]
pub(crate) struct SearchResult {
    /// The search that produced it: "grid", "exact", "auto" or "score" (the clearance of a
    /// given direction; the root axes of a report).
    method: String,
    /// For method "auto": the rule that fired, "facing", "lateral" or "exact"; else None.
    rule: Option<String>,
    /// Unit vector in the root frame.
    direction: (f64, f64, f64),
    /// `min_t arccos |direction . p_t|`, radians in [0, pi/2].
    clearance: f64,
    /// The lowest frame attaining the clearance.
    worst_frame: usize,
    /// `max_t |direction . p_t|`, the score the searches minimise.
    max_dot: f64,
    /// When the exact optimum was computed: "general", "great_circle" or "collinear".
    case: Option<String>,
    /// For method "grid": the index of `direction` in `fibonacci_sphere(samples)`.
    grid_index: Option<usize>,
    /// When the exact optimum was computed: vertices of its certified hull (0 for the
    /// degenerate cases).
    hull_vertices: Option<usize>,
}

#[pymethods]
impl SearchResult {
    fn __repr__(&self) -> String {
        let (x, y, z) = self.direction;
        format!(
            "SearchResult(method={:?}, rule={:?}, direction=({x}, {y}, {z}), clearance={}, \
             worst_frame={})",
            self.method, self.rule, self.clearance, self.worst_frame
        )
    }
}

impl SearchResult {
    fn new(method: &str, f: &Found) -> Self {
        let d = f.direction;
        SearchResult {
            method: method.to_string(),
            rule: None,
            direction: (d[0], d[1], d[2]),
            clearance: f.clearance,
            worst_frame: f.worst_frame,
            max_dot: f.max_dot,
            case: None,
            grid_index: None,
            hull_vertices: None,
        }
    }

    fn exact(e: &core_search::Exact) -> Self {
        SearchResult {
            case: Some(e.case.name().to_string()),
            hull_vertices: Some(e.hull_vertices),
            ..SearchResult::new("exact", &e.found)
        }
    }

    fn auto(a: &core_search::Auto) -> Self {
        SearchResult {
            rule: Some(a.rule.name().to_string()),
            case: a.exact.map(|e| e.case.name().to_string()),
            hull_vertices: a.exact.map(|e| e.hull_vertices),
            ..SearchResult::new("auto", &a.found)
        }
    }
}

/// The results of one clip: one per method, five for a report (root +X, +Y, +Z, the
/// automatic choice, the exact optimum).
fn results(r: &ClipResult) -> Vec<SearchResult> {
    match r {
        ClipResult::Grid(g) => vec![SearchResult {
            grid_index: Some(g.index),
            ..SearchResult::new("grid", &g.found)
        }],
        ClipResult::Exact(e) => vec![SearchResult::exact(e)],
        ClipResult::Auto(a) => vec![SearchResult::auto(a)],
        ClipResult::Score(f) => vec![SearchResult::new("score", f)],
        ClipResult::Report(r) => vec![
            SearchResult::new("score", &r.axes[0]),
            SearchResult::new("score", &r.axes[1]),
            SearchResult::new("score", &r.axes[2]),
            SearchResult::auto(&r.auto),
            SearchResult::exact(&r.exact),
        ],
    }
}

/// Searches every clip of `clips` (a list of flat quaternion buffers).
///
/// `method`: "grid", "exact", "auto", "report" or "score" (the clearance of `facing`);
/// `accel`: "tree" (None, the default) or "scan" (grid only). Returns, per clip, a list of `SearchResult` or the
/// exception.
#[pyfunction]
#[pyo3(signature = (clips, up, scalar_first, method, samples, facing, lateral, min_clearance, accel=None))]
#[allow(clippy::too_many_arguments)]
fn search_clips<'py>(
    py: Python<'py>,
    clips: &Bound<'py, PyList>,
    up: PyBackedStr,
    scalar_first: bool,
    method: PyBackedStr,
    samples: usize,
    facing: [f64; 3],
    lateral: [f64; 3],
    min_clearance: f64,
    accel: Option<PyBackedStr>,
) -> PyResult<Vec<Py<PyAny>>> {
    let conv = Conventions {
        up: parse_up(&up)?,
        scalar_first,
        on_invalid: OnInvalid::Raise,
    };
    let accel = match accel.as_deref().unwrap_or("tree") {
        "tree" => GridAccel::Tree,
        "scan" => GridAccel::Scan,
        other => {
            return Err(PyValueError::new_err(format!(
                "`accel` must be \"tree\" or \"scan\", got {other:?}"
            )))
        }
    };
    let method = match &*method {
        "grid" => Method::Grid { samples, accel },
        "exact" => Method::Exact,
        "auto" => Method::Auto,
        "report" => Method::Report,
        "score" => Method::Score,
        other => {
            return Err(PyValueError::new_err(format!(
                "`method` must be \"exact\", \"grid\" or \"auto\", got {other:?}"
            )))
        }
    };
    let job = Job {
        conv,
        method,
        facing,
        lateral,
        min_clearance,
    };
    let mut a64: Vec<(usize, PyReadonlyArray1<'py, f64>)> = Vec::new();
    let mut a32: Vec<(usize, PyReadonlyArray1<'py, f32>)> = Vec::new();
    // `cast` + `try_readonly`, not `extract`: rust-numpy's `extract` panics when the array
    // is borrowed for writing (e.g. the `out` of another thread's call with the GIL
    // released); that is a ValueError here.
    let busy = |e: numpy::BorrowError| {
        PyValueError::new_err(format!(
            "cannot use `quat`: {e} (in use by another thread's call?)"
        ))
    };
    for (i, c) in clips.iter().enumerate() {
        if let Ok(a) = c.cast::<PyArray1<f64>>() {
            a64.push((i, a.try_readonly().map_err(busy)?));
        } else if let Ok(a) = c.cast::<PyArray1<f32>>() {
            a32.push((i, a.try_readonly().map_err(busy)?));
        } else {
            return Err(dtype_error("quat"));
        }
    }
    let mut slices: Vec<(usize, Clip<'_>)> = Vec::with_capacity(clips.len());
    for (i, a) in &a64 {
        slices.push((*i, Clip::F64(a.as_slice()?)));
    }
    for (i, a) in &a32 {
        slices.push((*i, Clip::F32(a.as_slice()?)));
    }
    slices.sort_by_key(|(i, _)| *i);
    let slices: Vec<Clip<'_>> = slices.into_iter().map(|(_, c)| c).collect();
    // On a helper thread, so a Ctrl-C stops the search (KeyboardInterrupt) within ~10 ms.
    let answers = crate::interrupt::watched(py, || core_search::search_clips(&slices, &job))?;
    let mut out = Vec::with_capacity(answers.len());
    for r in answers {
        out.push(match r {
            Ok(r) => results(&r).into_pyobject(py)?.into_any().unbind(),
            Err(e) => PyErr::from(CoreError(e)).into_value(py).into_any(),
        });
    }
    Ok(out)
}

/// The `n` directions of the symmetric spherical Fibonacci lattice as an (n, 3) float64
/// array.
#[pyfunction]
fn fibonacci_sphere(py: Python<'_>, n: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    // A fallible allocation: a huge `n` is a MemoryError, not a capacity-overflow panic or
    // an abort of the process.
    let too_large = || {
        PyMemoryError::new_err(format!(
            "cannot allocate {n} lattice points (`n` too large)"
        ))
    };
    let mut out: Vec<f64> = Vec::new();
    n.checked_mul(3)
        .and_then(|len| out.try_reserve_exact(len).ok())
        .ok_or_else(too_large)?;
    py.detach(|| {
        for i in 0..n {
            out.extend_from_slice(&core_search::lattice_point(i, n));
        }
    });
    let a = Array2::from_shape_vec((n, 3), out).map_err(|_| too_large())?;
    Ok(a.into_pyarray(py))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SearchResult>()?;
    m.add_function(wrap_pyfunction!(search_clips, m)?)?;
    m.add_function(wrap_pyfunction!(fibonacci_sphere, m)?)?;
    Ok(())
}
