//! Bindings of `dirinv_core::search`: lists of clips in, one list of rows per clip out.
//!
//! Every clip is a flat C-contiguous float32/float64 buffer of quaternion rows. The clips are
//! searched in parallel (rayon over clips, each search parallel inside) with the GIL
//! released. A clip that fails does not fail the others: its entry is the exception object,
//! which the Python layer raises with the clip's index in the message.

use dirinv_core::search::{self as core_search, Found, GridAccel, UpPoints};
use dirinv_core::{Conventions, Error};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;
use rayon::prelude::*;

use crate::{dtype_error, in_pool, parse_up, CoreError};

enum Clip<'a> {
    F64(&'a [f64]),
    F32(&'a [f32]),
}

/// One answer row: (name, direction, clearance, worst_frame, max_dot, info, index).
type Row = (String, (f64, f64, f64), f64, usize, f64, String, i64);

fn row(name: &str, f: &Found, info: &str, index: i64) -> Row {
    let d = f.direction;
    (
        name.to_string(),
        (d[0], d[1], d[2]),
        f.clearance,
        f.worst_frame,
        f.max_dot,
        info.to_string(),
        index,
    )
}

#[derive(Clone, Copy)]
enum Method {
    Grid(usize, GridAccel),
    Exact,
    Auto,
    Report,
    Score,
}

#[derive(Clone, Copy)]
struct Job {
    conv: Conventions,
    method: Method,
    facing: [f64; 3],
    lateral: [f64; 3],
    min_clearance: f64,
}

fn run(p: &UpPoints, job: &Job) -> Result<Vec<Row>, Error> {
    let prefer = [job.facing, job.lateral];
    Ok(match job.method {
        Method::Grid(n, accel) => {
            let g = core_search::grid(p, n, accel)?;
            vec![row("grid", &g.found, "", g.index as i64)]
        }
        Method::Exact => {
            let e = core_search::exact(p, prefer)?;
            vec![row(
                "exact",
                &e.found,
                e.case.name(),
                e.hull_vertices as i64,
            )]
        }
        Method::Auto => {
            let a = core_search::auto(p, job.facing, job.lateral, job.min_clearance)?;
            let case = a.exact.map_or("", |e| e.case.name());
            vec![row(a.rule.name(), &a.found, case, -1)]
        }
        Method::Score => vec![row("score", &core_search::evaluate(p, job.facing)?, "", -1)],
        Method::Report => {
            let r = core_search::report(p, job.facing, job.lateral, job.min_clearance)?;
            let case = r.auto.exact.map_or("", |e| e.case.name());
            vec![
                row("x", &r.axes[0], "", -1),
                row("y", &r.axes[1], "", -1),
                row("z", &r.axes[2], "", -1),
                row(r.auto.rule.name(), &r.auto.found, case, -1),
                row(
                    "exact",
                    &r.exact.found,
                    r.exact.case.name(),
                    r.exact.hull_vertices as i64,
                ),
            ]
        }
    })
}

fn run_clip(c: &Clip<'_>, job: &Job) -> Result<Vec<Row>, Error> {
    let p = match c {
        Clip::F64(s) => UpPoints::from_quat(s, job.conv)?,
        Clip::F32(s) => UpPoints::from_quat(s, job.conv)?,
    };
    run(&p, job)
}

/// Searches every clip of `clips` (a list of flat quaternion buffers).
///
/// `method`: "grid", "exact", "auto", "report" or "score" (the clearance of `facing`);
/// `accel`: "tree" or "scan" (grid only). Returns, per clip, a list of rows
/// `(name, direction, clearance, worst_frame, max_dot, info, index)` or the exception.
#[pyfunction]
#[pyo3(signature = (clips, up, scalar_first, method, samples, facing, lateral, min_clearance, accel="tree"))]
#[allow(clippy::too_many_arguments)]
fn search_clips<'py>(
    py: Python<'py>,
    clips: &Bound<'py, PyList>,
    up: &str,
    scalar_first: bool,
    method: &str,
    samples: usize,
    facing: [f64; 3],
    lateral: [f64; 3],
    min_clearance: f64,
    accel: &str,
) -> PyResult<Vec<Py<PyAny>>> {
    let conv = Conventions {
        up: parse_up(up)?,
        scalar_first,
    };
    let accel = match accel {
        "tree" => GridAccel::Tree,
        "scan" => GridAccel::Scan,
        other => {
            return Err(PyValueError::new_err(format!(
                "`accel` must be \"tree\" or \"scan\", got {other:?}"
            )))
        }
    };
    let method = match method {
        "grid" => Method::Grid(samples, accel),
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
    let results: Vec<Result<Vec<Row>, Error>> = py.detach(|| {
        in_pool(|| {
            if slices.len() == 1 {
                vec![run_clip(&slices[0].1, &job)]
            } else {
                slices
                    .par_iter()
                    .with_max_len(1)
                    .map(|(_, c)| run_clip(c, &job))
                    .collect()
            }
        })
    });
    let mut out = Vec::with_capacity(results.len());
    for r in results {
        out.push(match r {
            Ok(rows) => rows.into_pyobject(py)?.into_any().unbind(),
            Err(e) => PyErr::from(CoreError(e)).into_value(py).into_any(),
        });
    }
    Ok(out)
}

/// The `n` directions of the symmetric spherical Fibonacci lattice as a flat list of
/// 3 * n floats (x0, y0, z0, x1, ...).
#[pyfunction]
fn fibonacci_sphere(py: Python<'_>, n: usize) -> PyResult<Vec<f64>> {
    // A fallible allocation: a huge `n` is a MemoryError, not a capacity-overflow panic or
    // an abort of the process.
    let mut out: Vec<f64> = Vec::new();
    n.checked_mul(3)
        .and_then(|len| out.try_reserve_exact(len).ok())
        .ok_or_else(|| {
            PyMemoryError::new_err(format!(
                "cannot allocate {n} lattice points (`n` too large)"
            ))
        })?;
    py.detach(|| {
        for i in 0..n {
            out.extend_from_slice(&core_search::lattice_point(i, n));
        }
    });
    Ok(out)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(search_clips, m)?)?;
    m.add_function(wrap_pyfunction!(fibonacci_sphere, m)?)?;
    Ok(())
}
