//! The NumPy front end's fast path for small calls (a few frames): the whole call checked
//! and run here, so that one frame costs little more than the binding itself. Anything it
//! does not take (other shapes, dtypes, spellings, a Motion, an `out=` that is not the
//! right array apart from the inputs, a bad row) returns None and the Python path runs as usual, raising its errors.

use dirinv_core::yaw as core_yaw;
use dirinv_core::{Conventions, Direction};
use numpy::{Element, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::pybacked::PyBackedStr;
use pyo3::types::{PyBool, PyTuple};

use crate::yaw::read;

/// Values of the largest input the fast path takes (larger calls release the GIL and
/// run in chunks on the usual path).
const SMALL_VALUES: usize = 1 << 10;

/// The operations of [`yaw_small`], numbered as `dirinv._yaw` names them.
const YAW_ANGLE: u8 = 0;
const YAW_QUAT: u8 = 1;
const CANONICALIZE: u8 = 2;
const CLEARANCE: u8 = 3;
/// The operations of [`yaw_vectors_small`].
const TO_INVARIANT: u8 = 0;
const WITH_VECTORS: u8 = 1;
/// The operations of [`quat_small`].
const ROTATE: u8 = 0;
const MULTIPLY: u8 = 1;

/// The conventions and direction of a call, when every argument is in its plain form:
/// `direction` an axis name ("x", "-z", ...), `up` None (Y), "y" or "z", `scalar_first` a
/// bool, `on_invalid` "raise" or "nan".
fn plain(
    direction: &Bound<'_, PyAny>,
    up: &Bound<'_, PyAny>,
    scalar_first: &Bound<'_, PyAny>,
    on_invalid: &Bound<'_, PyAny>,
) -> Option<(Direction, Conventions)> {
    let sf = scalar_first.cast::<PyBool>().ok()?.is_true();
    let up = if up.is_none() {
        core_yaw::Up::Y
    } else {
        match &*up.extract::<PyBackedStr>().ok()? {
            "y" => core_yaw::Up::Y,
            "z" => core_yaw::Up::Z,
            _ => return None,
        }
    };
    let on_invalid = match &*on_invalid.extract::<PyBackedStr>().ok()? {
        "raise" => core_yaw::OnInvalid::Raise,
        "nan" => core_yaw::OnInvalid::Nan,
        _ => return None,
    };
    let d = match &*direction.extract::<PyBackedStr>().ok()? {
        "x" => [1.0, 0.0, 0.0],
        "-x" => [-1.0, 0.0, 0.0],
        "y" => [0.0, 1.0, 0.0],
        "-y" => [0.0, -1.0, 0.0],
        "z" => [0.0, 0.0, 1.0],
        "-z" => [0.0, 0.0, -1.0],
        _ => return None,
    };
    let conv = Conventions {
        up,
        scalar_first: sf,
        on_invalid,
    };
    Some((Direction::new(d, up).ok()?, conv))
}

/// A small aligned C-contiguous array of `T` with `last` values a row, or None.
fn small<'a, 'py, T: Element>(
    a: &'a Bound<'py, PyAny>,
    last: usize,
) -> Option<&'a Bound<'py, PyArrayDyn<T>>> {
    let arr = a.cast::<PyArrayDyn<T>>().ok()?;
    let aligned = (arr.data() as usize) % std::mem::align_of::<T>() == 0;
    let ok = aligned
        && arr.is_c_contiguous()
        && arr.ndim() >= 1
        && arr.shape().last() == Some(&last)
        && arr.len() <= SMALL_VALUES;
    ok.then_some(arr)
}

/// `$call` with `$x`, `$y` bound to the small arrays `$a` (rows of `$la` values) and `$b`
/// (rows of `$lb`) when both are float64 or both float32 ([`small`]), else `Ok(None)`.
macro_rules! on_small_pair {
    ($a:expr, $la:expr, $b:expr, $lb:expr, |$x:ident, $y:ident| $call:expr) => {
        if let (Some($x), Some($y)) = (small::<f64>($a, $la), small::<f64>($b, $lb)) {
            $call
        } else if let (Some($x), Some($y)) = (small::<f32>($a, $la), small::<f32>($b, $lb)) {
            $call
        } else {
            Ok(None)
        }
    };
}

/// The bytes an array's elements occupy.
fn span<T: Element>(a: &Bound<'_, PyArrayDyn<T>>) -> (usize, usize) {
    let start = a.data() as usize;
    (start, start + a.len() * std::mem::size_of::<T>())
}

/// The output of a call: `out` when it is an array of `T` and of `shape`, C-contiguous,
/// writeable and apart from every input (`inputs`: their spans), filled by `fill`; a new
/// array when `out` is None; None otherwise, or if `fill` fails (a bad row: the Python
/// path then names it).
fn emit<'py, T: Element + Copy + Default>(
    py: Python<'py>,
    out: &Bound<'py, PyAny>,
    shape: &[usize],
    inputs: &[(usize, usize)],
    fill: impl FnOnce(&mut [T]) -> dirinv_core::Result<()>,
) -> Option<Bound<'py, PyAny>> {
    if out.is_none() {
        let n: usize = shape.iter().product();
        let mut buf = vec![T::default(); n];
        fill(&mut buf).ok()?;
        let arr = numpy::PyArray1::from_vec(py, buf);
        return arr.reshape(shape).ok().map(Bound::into_any);
    }
    let oa = out.cast::<PyArrayDyn<T>>().ok()?;
    let aligned = (oa.data() as usize) % std::mem::align_of::<T>() == 0;
    if oa.shape() != shape || !oa.is_c_contiguous() || !aligned {
        return None;
    }
    let o = span(oa);
    if inputs
        .iter()
        .any(|&(a, b)| a < b && o.0 < o.1 && a < o.1 && o.0 < b)
    {
        return None;
    }
    let mut w = oa.try_readwrite().ok()?;
    fill(w.as_slice_mut().ok()?).ok()?;
    Some(out.clone())
}

/// `res`, or its only value as a NumPy scalar when it is 0-d (as `res[()]` gives).
fn scalar_or_array<'py>(res: Bound<'py, PyAny>, zero_d: bool) -> PyResult<Bound<'py, PyAny>> {
    if zero_d {
        res.get_item(PyTuple::empty(res.py()))
    } else {
        Ok(res)
    }
}

/// `yaw_angle`/`yaw_quat`/`canonicalize`/`clearance` (`op` 0-3) of a small array with
/// plain arguments, or None for the Python path.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn yaw_small<'py>(
    py: Python<'py>,
    op: u8,
    quat: &Bound<'py, PyAny>,
    direction: &Bound<'py, PyAny>,
    up: &Bound<'py, PyAny>,
    scalar_first: &Bound<'py, PyAny>,
    out: &Bound<'py, PyAny>,
    on_invalid: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    fn run<'py, T: Element + dirinv_core::real::Real + Copy + Default>(
        py: Python<'py>,
        op: u8,
        qa: &Bound<'py, PyArrayDyn<T>>,
        dir: &Direction,
        conv: Conventions,
        out: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let q = read(qa, "quat")?;
        let qs = q.as_slice()?;
        let shape = qa.shape();
        let batch = &shape[..shape.len() - 1];
        let (ins, out) = ([span(qa)], out);
        let res = match op {
            YAW_ANGLE => emit::<T>(py, out, batch, &ins, |o| {
                core_yaw::yaw_angle(qs, dir, conv, o)
            }),
            CLEARANCE => emit::<T>(py, out, batch, &ins, |o| {
                core_yaw::clearance(qs, dir, conv, o)
            }),
            YAW_QUAT => emit::<T>(py, out, shape, &ins, |o| {
                core_yaw::yaw_quat(qs, dir, conv, o)
            }),
            CANONICALIZE => emit::<T>(py, out, shape, &ins, |o| {
                core_yaw::canonicalize(qs, dir, conv, o)
            }),
            _ => None,
        };
        let zero_d = out.is_none() && batch.is_empty() && (op == YAW_ANGLE || op == CLEARANCE);
        res.map(|r| scalar_or_array(r, zero_d)).transpose()
    }
    let Some((dir, conv)) = plain(direction, up, scalar_first, on_invalid) else {
        return Ok(None);
    };
    if let Some(qa) = small::<f64>(quat, 4) {
        run(py, op, qa, &dir, conv, out)
    } else if let Some(qa) = small::<f32>(quat, 4) {
        run(py, op, qa, &dir, conv, out)
    } else {
        Ok(None)
    }
}

/// `on_invalid` and `scalar_first` in plain form ("raise"/"nan", a bool), else None.
fn plain_policy(
    scalar_first: &Bound<'_, PyAny>,
    on_invalid: &Bound<'_, PyAny>,
) -> Option<(bool, core_yaw::OnInvalid)> {
    let sf = scalar_first.cast::<PyBool>().ok()?.is_true();
    let policy = match &*on_invalid.extract::<PyBackedStr>().ok()? {
        "raise" => core_yaw::OnInvalid::Raise,
        "nan" => core_yaw::OnInvalid::Nan,
        _ => return None,
    };
    Some((sf, policy))
}

/// How many vectors each quaternion rotates: 1 for batches that are equal, J for quat
/// (..., T, 1, 4) with vectors (..., T, J, 3); None for any other pair of shapes.
fn per_quat(qshape: &[usize], vshape: &[usize]) -> Option<usize> {
    let (qb, vb) = (&qshape[..qshape.len() - 1], &vshape[..vshape.len() - 1]);
    if qb == vb {
        return Some(1);
    }
    let n = qb.len().checked_sub(1)?;
    (n > 0 && qb.len() == vb.len() && qb[n] == 1 && qb[..n] == vb[..n]).then(|| vb[n])
}

/// `rotate(a, b)` (`op` 0: quaternions `a` with vectors `b`, the batch forms of
/// [`per_quat`]) or `multiply(a, b)` (`op` 1: two quaternion arrays of one shape) of small
/// arrays of one dtype, with a bool `scalar_first` and a plain `on_invalid`, `out` None or
/// the right array apart from the inputs; None for the Python path.
#[pyfunction]
fn quat_small<'py>(
    py: Python<'py>,
    op: u8,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    scalar_first: &Bound<'py, PyAny>,
    out: &Bound<'py, PyAny>,
    on_invalid: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    fn run<'py, T: Element + dirinv_core::real::Real + Copy + Default>(
        py: Python<'py>,
        op: u8,
        aa: &Bound<'py, PyArrayDyn<T>>,
        ba: &Bound<'py, PyArrayDyn<T>>,
        (sf, policy): (bool, core_yaw::OnInvalid),
        out: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let k = match op {
            ROTATE => per_quat(aa.shape(), ba.shape()),
            _ => (aa.shape() == ba.shape()).then_some(0),
        };
        let Some(k) = k else {
            return Ok(None);
        };
        let (x, y) = (read(aa, "a")?, read(ba, "b")?);
        let (xs, ys) = (x.as_slice()?, y.as_slice()?);
        let ins = [span(aa), span(ba)];
        Ok(emit::<T>(py, out, ba.shape(), &ins, |o| match op {
            ROTATE => core_yaw::rotate(xs, ys, k, sf, policy, o),
            _ => core_yaw::multiply(xs, ys, sf, policy, o),
        }))
    }
    let Some(pp) = plain_policy(scalar_first, on_invalid) else {
        return Ok(None);
    };
    match op {
        ROTATE => on_small_pair!(a, 4, b, 3, |aa, ba| run(py, op, aa, ba, pp, out)),
        MULTIPLY => on_small_pair!(a, 4, b, 4, |aa, ba| run(py, op, aa, ba, pp, out)),
        _ => Ok(None),
    }
}

/// `to_invariant` (`op` 0) or `canonicalize_with_vectors` (`op` 1) of small arrays of one
/// dtype with plain arguments, or None for the Python path. `to_invariant`: quat (..., 4)
/// with vectors (..., 3) of the same batch, or quat (..., T, 1, 4) with vectors (..., T, J,
/// 3), `out` None or the right array apart from the inputs. `canonicalize_with_vectors`:
/// quat (T..., 4) with vectors (T..., J, 3), `out` None or a pair of the right arrays apart
/// from the inputs and from each other; the pair of outputs.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn yaw_vectors_small<'py>(
    py: Python<'py>,
    op: u8,
    quat: &Bound<'py, PyAny>,
    vectors: &Bound<'py, PyAny>,
    direction: &Bound<'py, PyAny>,
    up: &Bound<'py, PyAny>,
    scalar_first: &Bound<'py, PyAny>,
    out: &Bound<'py, PyAny>,
    on_invalid: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    fn to_invariant<'py, T: Element + dirinv_core::real::Real + Copy + Default>(
        py: Python<'py>,
        qa: &Bound<'py, PyArrayDyn<T>>,
        va: &Bound<'py, PyArrayDyn<T>>,
        dir: &Direction,
        conv: Conventions,
        out: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let vs_ = va.shape();
        let Some(k) = per_quat(qa.shape(), vs_) else {
            return Ok(None);
        };
        let (q, v) = (read(qa, "quat")?, read(va, "vectors")?);
        let (qs, vs) = (q.as_slice()?, v.as_slice()?);
        let ins = [span(qa), span(va)];
        Ok(emit::<T>(py, out, vs_, &ins, |o| {
            core_yaw::to_invariant(qs, vs, k, dir, conv, o)
        }))
    }
    fn with_vectors<'py, T: Element + dirinv_core::real::Real + Copy + Default>(
        py: Python<'py>,
        qa: &Bound<'py, PyArrayDyn<T>>,
        va: &Bound<'py, PyArrayDyn<T>>,
        dir: &Direction,
        conv: Conventions,
        out: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let (qsh, vsh) = (qa.shape(), va.shape());
        if vsh.len() < 2 || vsh[..vsh.len() - 2] != qsh[..qsh.len() - 1] {
            return Ok(None);
        }
        let k = vsh[vsh.len() - 2];
        let (q, v) = (read(qa, "quat")?, read(va, "vectors")?);
        let (qs, vs) = (q.as_slice()?, v.as_slice()?);
        if !out.is_none() {
            // Preallocated (quat_out, vectors_out): the right arrays, apart from the inputs
            // and from each other, else the Python path (which copies or refuses).
            let Ok(pair) = out.cast::<PyTuple>() else {
                return Ok(None);
            };
            if pair.len() != 2 {
                return Ok(None);
            }
            let (a, b) = (pair.get_item(0)?, pair.get_item(1)?);
            let (Ok(oqa), Ok(ova)) = (a.cast::<PyArrayDyn<T>>(), b.cast::<PyArrayDyn<T>>()) else {
                return Ok(None);
            };
            let spans = [span(qa), span(va), span(oqa), span(ova)];
            let apart = |x: (usize, usize), y: (usize, usize)| x.0 >= y.1 || y.0 >= x.1;
            let aligned = |p: usize| p % std::mem::align_of::<T>() == 0;
            let ok = oqa.shape() == qsh
                && ova.shape() == vsh
                && aligned(oqa.data() as usize)
                && aligned(ova.data() as usize)
                && oqa.is_c_contiguous()
                && ova.is_c_contiguous()
                && (0..4)
                    .all(|i| (i + 1..4).all(|j| (i < 2 && j < 2) || apart(spans[i], spans[j])));
            if !ok {
                return Ok(None);
            }
            let (Ok(mut wq), Ok(mut wv)) = (oqa.try_readwrite(), ova.try_readwrite()) else {
                return Ok(None);
            };
            let (oq, ov) = (wq.as_slice_mut()?, wv.as_slice_mut()?);
            if core_yaw::canonicalize_with_vectors(qs, vs, k, dir, conv, oq, ov).is_err() {
                return Ok(None);
            }
            return Ok(Some(out.clone()));
        }
        let (mut oq, mut ov) = (vec![T::default(); qs.len()], vec![T::default(); vs.len()]);
        if core_yaw::canonicalize_with_vectors(qs, vs, k, dir, conv, &mut oq, &mut ov).is_err() {
            return Ok(None);
        }
        let oq = numpy::PyArray1::from_vec(py, oq).reshape(qsh)?;
        let ov = numpy::PyArray1::from_vec(py, ov).reshape(vsh)?;
        Ok(Some(
            PyTuple::new(py, [oq.into_any(), ov.into_any()])?.into_any(),
        ))
    }
    let Some((dir, conv)) = plain(direction, up, scalar_first, on_invalid) else {
        return Ok(None);
    };
    match op {
        TO_INVARIANT => on_small_pair!(quat, 4, vectors, 3, |qa, va| to_invariant(
            py, qa, va, &dir, conv, out
        )),
        WITH_VECTORS => on_small_pair!(quat, 4, vectors, 3, |qa, va| with_vectors(
            py, qa, va, &dir, conv, out
        )),
        _ => Ok(None),
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(yaw_small, m)?)?;
    m.add_function(wrap_pyfunction!(yaw_vectors_small, m)?)?;
    m.add_function(wrap_pyfunction!(quat_small, m)?)
}
