//! Bindings of `dirinv_core::fk`: forward kinematics over C-contiguous frame-major buffers
//! (read flat), written into `out_*`; run in chunks of frames with the GIL released.

use dirinv_core::fk::{self as core_fk, Skeleton};
use dirinv_core::{Error, OnInvalid, Real};
use numpy::{Element, PyArrayDyn, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::interrupt::chunked;
use crate::yaw::{array, frames_of, input, outputs_apart, read, with_float, write, Input};
use crate::{dtype_error, in_pool, parse_on_invalid, CoreError};

/// Adds the frames before a chunk to the row of an error found in it: `frames` for the
/// per-frame `root_pos`, `frames * joints` for the per-joint rows.
fn shift_rows(e: Error, frames: usize, joints: usize) -> Error {
    match e {
        Error::BadRow { arg, row, problem } => {
            let base = if arg == "root_pos" {
                frames
            } else {
                frames * joints
            };
            Error::BadRow {
                arg,
                row: row + base,
                problem,
            }
        }
        other => other,
    }
}

/// The skeleton of `parents` (int64) and `offsets` (the kernel's float type).
fn skeleton<T: Real + Element>(
    parents: &PyReadonlyArray1<'_, i64>,
    offsets: &Bound<'_, PyAny>,
) -> PyResult<Skeleton<T>> {
    let off = read(array::<T>(offsets, "offsets")?, "offsets")?;
    Ok(Skeleton::new(parents.as_slice()?, off.as_slice()?).map_err(CoreError)?)
}

/// An optional input, borrowed or copied like the others.
fn optional<'py, T: Element + Copy>(
    a: Option<&Bound<'py, PyAny>>,
    name: &str,
    outs: &[&Bound<'py, PyArrayDyn<T>>],
) -> PyResult<Option<Input<'py, T>>> {
    a.map(|a| input(array::<T>(a, name)?, name, outs))
        .transpose()
}

#[pyfunction]
#[pyo3(signature = (parents, offsets, local_quat, out_quat, on_invalid="raise"))]
fn global_quat(
    py: Python<'_>,
    parents: PyReadonlyArray1<'_, i64>,
    offsets: &Bound<'_, PyAny>,
    local_quat: &Bound<'_, PyAny>,
    out_quat: &Bound<'_, PyAny>,
    on_invalid: &str,
) -> PyResult<()> {
    let policy: OnInvalid = parse_on_invalid(on_invalid)?;
    with_float!(local_quat, "local_quat", T => {
        let sk = skeleton::<T>(&parents, offsets)?;
        let j = sk.num_joints();
        let (la, oa) = (array::<T>(local_quat, "local_quat")?, array::<T>(out_quat, "out_quat")?);
        let (l, mut o) = (input(la, "local_quat", &[oa])?, write(oa, "out_quat")?);
        let (ls, os) = (l.as_slice()?, o.as_slice_mut()?);
        match frames_of(&[(ls.len(), 4 * j), (os.len(), 4 * j)]) {
            Some(n) => chunked(py, n, 8 * j, |a, b| {
                let (lc, oc) = (&ls[4 * j * a..4 * j * b], &mut os[4 * j * a..4 * j * b]);
                core_fk::global_quat(&sk, lc, policy, oc).map_err(|e| shift_rows(e, a, j))
            }),
            None => Ok(py
                .detach(|| in_pool(|| core_fk::global_quat(&sk, ls, policy, os)))
                .map_err(CoreError)?),
        }
    })
}

#[pyfunction]
#[pyo3(signature = (parents, offsets, local_quat, root_pos, local_pos, out_quat, out_pos, on_invalid="raise"))]
#[allow(clippy::too_many_arguments)]
fn forward_kinematics(
    py: Python<'_>,
    parents: PyReadonlyArray1<'_, i64>,
    offsets: &Bound<'_, PyAny>,
    local_quat: &Bound<'_, PyAny>,
    root_pos: &Bound<'_, PyAny>,
    local_pos: Option<&Bound<'_, PyAny>>,
    out_quat: &Bound<'_, PyAny>,
    out_pos: &Bound<'_, PyAny>,
    on_invalid: &str,
) -> PyResult<()> {
    let policy: OnInvalid = parse_on_invalid(on_invalid)?;
    with_float!(local_quat, "local_quat", T => {
        let sk = skeleton::<T>(&parents, offsets)?;
        let j = sk.num_joints();
        let (oqa, opa) = (array::<T>(out_quat, "out_quat")?, array::<T>(out_pos, "out_pos")?);
        outputs_apart(&[("out_quat", oqa), ("out_pos", opa)])?;
        let outs = [oqa, opa];
        let l = input(array::<T>(local_quat, "local_quat")?, "local_quat", &outs)?;
        let r = input(array::<T>(root_pos, "root_pos")?, "root_pos", &outs)?;
        let lp = optional::<T>(local_pos, "local_pos", &outs)?;
        let (mut oq, mut op) = (write(oqa, "out_quat")?, write(opa, "out_pos")?);
        let (ls, rs) = (l.as_slice()?, r.as_slice()?);
        let lps = lp.as_ref().map(|a| a.as_slice()).transpose()?;
        let (oqs, ops) = (oq.as_slice_mut()?, op.as_slice_mut()?);
        let mut bufs = vec![(ls.len(), 4 * j), (rs.len(), 3), (oqs.len(), 4 * j), (ops.len(), 3 * j)];
        bufs.extend(lps.map(|s| (s.len(), 3 * j)));
        match frames_of(&bufs) {
            Some(n) => chunked(py, n, 14 * j + 3, |a, b| {
                let (q, p) = (4 * j, 3 * j);
                let lpc = lps.map(|s| &s[p * a..p * b]);
                let (oqc, opc) = (&mut oqs[q * a..q * b], &mut ops[p * a..p * b]);
                let (lc, rc) = (&ls[q * a..q * b], &rs[3 * a..3 * b]);
                core_fk::forward_kinematics(&sk, lc, rc, lpc, policy, oqc, opc)
                    .map_err(|e| shift_rows(e, a, j))
            }),
            None => Ok(py
                .detach(|| {
                    in_pool(|| core_fk::forward_kinematics(&sk, ls, rs, lps, policy, oqs, ops))
                })
                .map_err(CoreError)?),
        }
    })
}

#[pyfunction]
#[pyo3(signature = (parents, offsets, global_quat, root_pos, local_pos, out_pos, on_invalid="raise"))]
#[allow(clippy::too_many_arguments)]
fn global_positions(
    py: Python<'_>,
    parents: PyReadonlyArray1<'_, i64>,
    offsets: &Bound<'_, PyAny>,
    global_quat: &Bound<'_, PyAny>,
    root_pos: &Bound<'_, PyAny>,
    local_pos: Option<&Bound<'_, PyAny>>,
    out_pos: &Bound<'_, PyAny>,
    on_invalid: &str,
) -> PyResult<()> {
    let policy: OnInvalid = parse_on_invalid(on_invalid)?;
    with_float!(global_quat, "global_quat", T => {
        let sk = skeleton::<T>(&parents, offsets)?;
        let j = sk.num_joints();
        let opa = array::<T>(out_pos, "out_pos")?;
        let g = input(array::<T>(global_quat, "global_quat")?, "global_quat", &[opa])?;
        let r = input(array::<T>(root_pos, "root_pos")?, "root_pos", &[opa])?;
        let lp = optional::<T>(local_pos, "local_pos", &[opa])?;
        let mut op = write(opa, "out_pos")?;
        let (gs, rs) = (g.as_slice()?, r.as_slice()?);
        let lps = lp.as_ref().map(|a| a.as_slice()).transpose()?;
        let ops = op.as_slice_mut()?;
        let mut bufs = vec![(gs.len(), 4 * j), (rs.len(), 3), (ops.len(), 3 * j)];
        bufs.extend(lps.map(|s| (s.len(), 3 * j)));
        match frames_of(&bufs) {
            Some(n) => chunked(py, n, 10 * j + 3, |a, b| {
                let (q, p) = (4 * j, 3 * j);
                let lpc = lps.map(|s| &s[p * a..p * b]);
                let (gc, rc) = (&gs[q * a..q * b], &rs[3 * a..3 * b]);
                core_fk::global_positions(&sk, gc, rc, lpc, policy, &mut ops[p * a..p * b])
                    .map_err(|e| shift_rows(e, a, j))
            }),
            None => Ok(py
                .detach(|| in_pool(|| core_fk::global_positions(&sk, gs, rs, lps, policy, ops)))
                .map_err(CoreError)?),
        }
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(global_quat, m)?)?;
    m.add_function(wrap_pyfunction!(forward_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(global_positions, m)?)?;
    Ok(())
}
