//! Bindings of `dirinv_core::yaw`: every function takes C-contiguous buffers (of any shape,
//! read flat) and writes into `out`; an input that overlaps an output is copied first.

use dirinv_core::yaw as core_yaw;
use dirinv_core::{Conventions, Direction};
use numpy::{
    AsSliceError, Element, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyReadwriteArrayDyn,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::pybacked::PyBackedStr;

use crate::interrupt::{chunked, shift_rows};
use crate::{dtype_error, in_pool, parse_on_invalid, parse_up, CoreError, OverlapError};

/// `a` as a C-contiguous array of `T` (any shape: the kernels read it flat).
pub(crate) fn array<'a, 'py, T: Element>(
    a: &'a Bound<'py, PyAny>,
    name: &str,
) -> PyResult<&'a Bound<'py, PyArrayDyn<T>>> {
    let arr = a.cast::<PyArrayDyn<T>>().map_err(|_| dtype_error(name))?;
    if arr.is_c_contiguous() {
        Ok(arr)
    } else {
        Err(AsSliceError.into())
    }
}

/// The bytes `a`'s elements occupy: `[start, end)`, empty for an empty array.
fn span<T: Element>(a: &Bound<'_, PyArrayDyn<T>>) -> (usize, usize) {
    let start = a.data() as usize;
    (
        start,
        start.saturating_add(a.len().saturating_mul(std::mem::size_of::<T>())),
    )
}

fn overlap(a: (usize, usize), b: (usize, usize)) -> bool {
    a.0 < a.1 && b.0 < b.1 && a.0 < b.1 && b.0 < a.1
}

/// `OverlapError` if two outputs overlap in memory (the call writes nothing then).
pub(crate) fn outputs_apart<T: Element>(
    outs: &[(&str, &Bound<'_, PyArrayDyn<T>>)],
) -> PyResult<()> {
    for (i, &(name, o)) in outs.iter().enumerate() {
        for &(other, p) in &outs[i + 1..] {
            if overlap(span(o), span(p)) {
                let msg = format!("`{name}` and `{other}` overlap in memory");
                return Err(OverlapError::new_err((
                    msg,
                    name.to_string(),
                    other.to_string(),
                )));
            }
        }
    }
    Ok(())
}

/// An input of a batch call: borrowed, or copied when it overlaps an output (`out=` an
/// input, in place), so the kernel reads what the input held before the call.
pub(crate) enum Input<'py, T: Element> {
    Borrowed(PyReadonlyArrayDyn<'py, T>),
    Copied(Vec<T>),
}

impl<T: Element> Input<'_, T> {
    pub(crate) fn as_slice(&self) -> PyResult<&[T]> {
        match self {
            Input::Borrowed(a) => Ok(a.as_slice()?),
            Input::Copied(v) => Ok(v),
        }
    }
}

/// Borrows the input `a` for reading, or copies it (and lets it go) if it overlaps one of
/// `outs`, which the call then borrows for writing.
pub(crate) fn input<'py, T: Element + Copy>(
    a: &Bound<'py, PyArrayDyn<T>>,
    name: &str,
    outs: &[&Bound<'py, PyArrayDyn<T>>],
) -> PyResult<Input<'py, T>> {
    let r = read(a, name)?;
    if outs.iter().any(|o| overlap(span(a), span(o))) {
        Ok(Input::Copied(r.as_slice()?.to_vec()))
    } else {
        Ok(Input::Borrowed(r))
    }
}

/// Borrows `a` for reading. rust-numpy's `extract` panics when the array is already
/// borrowed for writing (an input in use by a concurrent call writing into it with the GIL
/// released); this is a `ValueError` instead.
pub(crate) fn read<'py, T: Element>(
    a: &Bound<'py, PyArrayDyn<T>>,
    name: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    a.try_readonly().map_err(|e| borrow_error(name, e))
}

/// Borrows `a` for writing; an error (not a panic) if it is read-only or in use.
pub(crate) fn write<'py, T: Element>(
    a: &Bound<'py, PyArrayDyn<T>>,
    name: &str,
) -> PyResult<PyReadwriteArrayDyn<'py, T>> {
    a.try_readwrite().map_err(|e| borrow_error(name, e))
}

fn borrow_error(name: &str, e: numpy::BorrowError) -> PyErr {
    PyValueError::new_err(format!(
        "cannot use `{name}`: {e} (is `out` an input, or in use by another thread's call?)"
    ))
}

/// Runs `$body` with `$T` bound to the float type of the array `$probe` (f64 or f32).
macro_rules! with_float {
    ($probe:expr, $name:literal, $T:ident => $body:block) => {{
        if $probe.cast::<PyArrayDyn<f64>>().is_ok() {
            type $T = f64;
            $body
        } else if $probe.cast::<PyArrayDyn<f32>>().is_ok() {
            type $T = f32;
            $body
        } else {
            Err(dtype_error($name))
        }
    }};
}
pub(crate) use with_float;

fn conventions(up: &str, scalar_first: bool, on_invalid: &str) -> PyResult<Conventions> {
    Ok(Conventions {
        up: parse_up(up)?,
        scalar_first,
        on_invalid: parse_on_invalid(on_invalid)?,
    })
}

/// The number of frames if every buffer holds whole frames of its stride (`(len, stride)`
/// pairs), else `None` (the core is then called once, on everything, to report the shape
/// error).
pub(crate) fn frames_of(bufs: &[(usize, usize)]) -> Option<usize> {
    let (len0, stride0) = *bufs.first()?;
    let frames = len0 / stride0.max(1);
    bufs.iter()
        .all(|&(len, stride)| stride.checked_mul(frames) == Some(len))
        .then_some(frames)
}

fn direction(d: [f64; 3], conv: Conventions) -> PyResult<Direction> {
    Ok(Direction::new(d, conv.up).map_err(CoreError)?)
}

/// One binding per quaternion-rows-to-rows kernel (`yaw_angle`, `yaw_quat`, ...).
macro_rules! rows_binding {
    ($name:ident, $ostride:literal) => {
        #[pyfunction]
        #[pyo3(signature = (quat, direction, up, scalar_first, out, on_invalid="raise"))]
        fn $name(
            py: Python<'_>,
            quat: &Bound<'_, PyAny>,
            direction: [f64; 3],
            up: PyBackedStr,
            scalar_first: bool,
            out: &Bound<'_, PyAny>,
            on_invalid: &str,
        ) -> PyResult<()> {
            let conv = conventions(&up, scalar_first, on_invalid)?;
            let dir = self::direction(direction, conv)?;
            with_float!(quat, "quat", T => {
                let (qa, oa) = (array::<T>(quat, "quat")?, array::<T>(out, "out")?);
                let (q, mut o) = (input(qa, "quat", &[oa])?, write(oa, "out")?);
                let (qs, os) = (q.as_slice()?, o.as_slice_mut()?);
                let ostride: usize = $ostride;
                match frames_of(&[(qs.len(), 4), (os.len(), ostride)]) {
                    Some(n) => chunked(py, n, 4 + ostride, |a, b| {
                        core_yaw::$name(&qs[4 * a..4 * b], &dir, conv, &mut os[ostride * a..ostride * b])
                            .map_err(|e| shift_rows(e, a, 0))
                    }),
                    None => Ok(py.detach(|| in_pool(|| core_yaw::$name(qs, &dir, conv, os)))
                        .map_err(CoreError)?),
                }
            })
        }
    };
}

rows_binding!(yaw_angle, 1);
rows_binding!(yaw_quat, 4);
rows_binding!(canonicalize, 4);
rows_binding!(clearance, 1);

#[pyfunction]
#[pyo3(signature = (a, b, scalar_first, out, on_invalid="raise"))]
fn multiply(
    py: Python<'_>,
    a: &Bound<'_, PyAny>,
    b: &Bound<'_, PyAny>,
    scalar_first: bool,
    out: &Bound<'_, PyAny>,
    on_invalid: &str,
) -> PyResult<()> {
    let policy = parse_on_invalid(on_invalid)?;
    with_float!(a, "a", T => {
        let (aa, ba, oa) = (array::<T>(a, "a")?, array::<T>(b, "b")?, array::<T>(out, "out")?);
        let (a, b) = (input(aa, "a", &[oa])?, input(ba, "b", &[oa])?);
        let mut o = write(oa, "out")?;
        let (as_, bs, os) = (a.as_slice()?, b.as_slice()?, o.as_slice_mut()?);
        match frames_of(&[(as_.len(), 4), (bs.len(), 4), (os.len(), 4)]) {
            Some(n) => chunked(py, n, 12, |i, j| {
                let (x, y) = (&as_[4 * i..4 * j], &bs[4 * i..4 * j]);
                core_yaw::multiply(x, y, scalar_first, policy, &mut os[4 * i..4 * j])
                    .map_err(|e| shift_rows(e, i, 0))
            }),
            None => Ok(py
                .detach(|| in_pool(|| core_yaw::multiply(as_, bs, scalar_first, policy, os)))
                .map_err(CoreError)?),
        }
    })
}

#[pyfunction]
#[pyo3(signature = (quat, vectors, k, scalar_first, out, on_invalid="raise"))]
#[allow(clippy::too_many_arguments)]
fn rotate(
    py: Python<'_>,
    quat: &Bound<'_, PyAny>,
    vectors: &Bound<'_, PyAny>,
    k: usize,
    scalar_first: bool,
    out: &Bound<'_, PyAny>,
    on_invalid: &str,
) -> PyResult<()> {
    let policy = parse_on_invalid(on_invalid)?;
    with_float!(quat, "quat", T => {
        let (qa, va) = (array::<T>(quat, "quat")?, array::<T>(vectors, "vectors")?);
        let oa = array::<T>(out, "out")?;
        let (q, v) = (input(qa, "quat", &[oa])?, input(va, "vectors", &[oa])?);
        let mut o = write(oa, "out")?;
        let (qs, vs, os) = (q.as_slice()?, v.as_slice()?, o.as_slice_mut()?);
        let s = k.saturating_mul(3);
        match frames_of(&[(qs.len(), 4), (vs.len(), s), (os.len(), s)]).filter(|_| k > 0) {
            Some(n) => chunked(py, n, 4 + 2 * s, |a, b| {
                let (qc, vc) = (&qs[4 * a..4 * b], &vs[s * a..s * b]);
                core_yaw::rotate(qc, vc, k, scalar_first, policy, &mut os[s * a..s * b])
                    .map_err(|e| shift_rows(e, a, k))
            }),
            None => Ok(py
                .detach(|| in_pool(|| core_yaw::rotate(qs, vs, k, scalar_first, policy, os)))
                .map_err(CoreError)?),
        }
    })
}

#[pyfunction]
#[pyo3(signature = (quat, vectors, k, direction, up, scalar_first, out, on_invalid="raise"))]
#[allow(clippy::too_many_arguments)]
fn to_invariant(
    py: Python<'_>,
    quat: &Bound<'_, PyAny>,
    vectors: &Bound<'_, PyAny>,
    k: usize,
    direction: [f64; 3],
    up: PyBackedStr,
    scalar_first: bool,
    out: &Bound<'_, PyAny>,
    on_invalid: &str,
) -> PyResult<()> {
    let conv = conventions(&up, scalar_first, on_invalid)?;
    let dir = self::direction(direction, conv)?;
    with_float!(quat, "quat", T => {
        let (qa, va) = (array::<T>(quat, "quat")?, array::<T>(vectors, "vectors")?);
        let oa = array::<T>(out, "out")?;
        let (q, v) = (input(qa, "quat", &[oa])?, input(va, "vectors", &[oa])?);
        let mut o = write(oa, "out")?;
        let (qs, vs, os) = (q.as_slice()?, v.as_slice()?, o.as_slice_mut()?);
        let s = k.saturating_mul(3);
        match frames_of(&[(qs.len(), 4), (vs.len(), s), (os.len(), s)]).filter(|_| k > 0) {
            Some(n) => chunked(py, n, 4 + 2 * s, |a, b| {
                let (qc, vc) = (&qs[4 * a..4 * b], &vs[s * a..s * b]);
                core_yaw::to_invariant(qc, vc, k, &dir, conv, &mut os[s * a..s * b])
                    .map_err(|e| shift_rows(e, a, k))
            }),
            None => Ok(py
                .detach(|| in_pool(|| core_yaw::to_invariant(qs, vs, k, &dir, conv, os)))
                .map_err(CoreError)?),
        }
    })
}

#[pyfunction]
#[pyo3(signature = (quat, vectors, k, direction, up, scalar_first, out_quat, out_vectors, on_invalid="raise"))]
#[allow(clippy::too_many_arguments)]
fn canonicalize_with_vectors(
    py: Python<'_>,
    quat: &Bound<'_, PyAny>,
    vectors: &Bound<'_, PyAny>,
    k: usize,
    direction: [f64; 3],
    up: PyBackedStr,
    scalar_first: bool,
    out_quat: &Bound<'_, PyAny>,
    out_vectors: &Bound<'_, PyAny>,
    on_invalid: &str,
) -> PyResult<()> {
    let conv = conventions(&up, scalar_first, on_invalid)?;
    let dir = self::direction(direction, conv)?;
    with_float!(quat, "quat", T => {
        let (qa, va) = (array::<T>(quat, "quat")?, array::<T>(vectors, "vectors")?);
        let (oqa, ova) = (array::<T>(out_quat, "out")?, array::<T>(out_vectors, "out")?);
        outputs_apart(&[("out_quat", oqa), ("out_vectors", ova)])?;
        let (q, v) = (input(qa, "quat", &[oqa, ova])?, input(va, "vectors", &[oqa, ova])?);
        let (mut oq, mut ov) = (write(oqa, "out")?, write(ova, "out")?);
        let (qs, vs) = (q.as_slice()?, v.as_slice()?);
        let (oqs, ovs) = (oq.as_slice_mut()?, ov.as_slice_mut()?);
        let s = k.saturating_mul(3);
        let bufs = [(qs.len(), 4), (vs.len(), s), (oqs.len(), 4), (ovs.len(), s)];
        match frames_of(&bufs).filter(|_| k > 0) {
            Some(n) => chunked(py, n, 8 + 2 * s, |a, b| {
                let (qc, vc) = (&qs[4 * a..4 * b], &vs[s * a..s * b]);
                let (oqc, ovc) = (&mut oqs[4 * a..4 * b], &mut ovs[s * a..s * b]);
                core_yaw::canonicalize_with_vectors(qc, vc, k, &dir, conv, oqc, ovc)
                    .map_err(|e| shift_rows(e, a, k))
            }),
            None => Ok(py
                .detach(|| {
                    in_pool(|| {
                        core_yaw::canonicalize_with_vectors(qs, vs, k, &dir, conv, oqs, ovs)
                    })
                })
                .map_err(CoreError)?),
        }
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(yaw_angle, m)?)?;
    m.add_function(wrap_pyfunction!(yaw_quat, m)?)?;
    m.add_function(wrap_pyfunction!(canonicalize, m)?)?;
    m.add_function(wrap_pyfunction!(clearance, m)?)?;
    m.add_function(wrap_pyfunction!(multiply, m)?)?;
    m.add_function(wrap_pyfunction!(rotate, m)?)?;
    m.add_function(wrap_pyfunction!(to_invariant, m)?)?;
    m.add_function(wrap_pyfunction!(canonicalize_with_vectors, m)?)?;
    Ok(())
}
