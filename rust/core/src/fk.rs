//! Forward kinematics of a kinematic tree: global joint rotations and positions from the
//! local ones, one pass per frame.
//!
//! Conventions (those of `dirinv.Motion`): `J` joints, joint 0 the root (parent -1), every
//! other joint's parent before it (`parents[j] < j`). Quaternions are (x, y, z, w) rows;
//! each local one is normalised as it is read (a zero-norm or non-finite row is an error,
//! or with [`OnInvalid::Nan`] a NaN rotation that makes everything depending on it NaN).
//! Joint `j`'s global rotation is `G[j] = G[parents[j]] * L[j]` (`G[0] = L[0]`) and its
//! position `P[j] = P[parents[j]] + G[parents[j]](offset[j])` (`P[0]` = the root position),
//! where `offset[j]` is the skeleton's rest offset, or the frame's own `local_pos[j]` when
//! the motion animates joint translations. Buffers are flat and frame-major: `local_quat`
//! and `out_quat` hold `4 J` values a frame, `root_pos` 3, `local_pos` and `out_pos` `3 J`.

use crate::error::{check_len, Error, Result, RowProblem};
use crate::par::{for_row_chunks, for_row_chunks2};
use crate::real::Real;
use crate::yaw::{load, OnInvalid};

/// A validated kinematic tree: the parent of every joint and the rest offsets.
#[derive(Clone, Debug)]
pub struct Skeleton<T> {
    /// `parents[j] < j` for `j >= 1`; `parents[0]` is 0 (unused: the root has none).
    parents: Vec<usize>,
    /// Joint `j`'s translation in its parent's frame at rest.
    offsets: Vec<[T; 3]>,
}

impl<T: Real> Skeleton<T> {
    /// Checks `parents` (length `J`: `parents[0] == -1`, `0 <= parents[j] < j`) and
    /// `offsets` (`3 J` finite values, joint `j`'s translation in its parent's frame).
    ///
    /// # Errors
    /// [`Error::Invalid`] for no joint, a root that has a parent, or a parent out of range or
    /// not before its child (the message names the entry); [`Error::Shape`] for `offsets` of
    /// the wrong length; [`Error::BadRow`] (`"offsets"`, the joint) for a non-finite offset.
    pub fn new(parents: &[i64], offsets: &[T]) -> Result<Self> {
        let joints = parents.len();
        if joints == 0 {
            return Err(Error::Invalid(
                "a skeleton needs at least one joint (the root)".into(),
            ));
        }
        if parents[0] != -1 {
            return Err(Error::Invalid(format!(
                "`parents[0]` = {}: joint 0 is the root, whose parent must be -1",
                parents[0]
            )));
        }
        let mut checked = Vec::with_capacity(joints);
        checked.push(0);
        for (j, &p) in parents.iter().enumerate().skip(1) {
            match usize::try_from(p) {
                Ok(p) if p < j => checked.push(p),
                _ => {
                    return Err(Error::Invalid(format!(
                        "`parents[{j}]` = {p}: every joint's parent must come before it \
                         (0 <= parents[j] < j, the root first)"
                    )))
                }
            }
        }
        if offsets.len() != 3 * joints {
            return Err(Error::Shape(format!(
                "`offsets` holds {} values where {} (3 per joint) were expected",
                offsets.len(),
                3 * joints
            )));
        }
        let offsets: Vec<[T; 3]> = offsets
            .chunks_exact(3)
            .map(|o| [o[0], o[1], o[2]])
            .collect();
        if let Some(j) = offsets.iter().position(|o| !T::none_special(o)) {
            return Err(Error::BadRow {
                arg: "offsets",
                row: j,
                problem: RowProblem::NonFinite,
            });
        }
        Ok(Skeleton {
            parents: checked,
            offsets,
        })
    }

    /// The number of joints, `J`.
    #[inline]
    #[must_use]
    pub fn num_joints(&self) -> usize {
        self.parents.len()
    }

    /// The number of frames of a buffer of `per_joint` values per joint and frame, or a
    /// shape error naming `what`.
    fn frames(&self, what: &str, len: usize, per_joint: usize) -> Result<usize> {
        let stride = per_joint * self.num_joints();
        if len % stride == 0 {
            Ok(len / stride)
        } else {
            Err(Error::Shape(format!(
                "`{what}` holds {len} values, not a whole number of frames of {stride} \
                 ({} joints)",
                self.num_joints()
            )))
        }
    }

    /// One frame in one pass over its joints: the global rotations into `g` (and, with
    /// `COMPOSE`, into `oq`, composed from the local rows `quat`; without, `quat` holds the
    /// global rows themselves) and, with `POS`, the positions into `p` and `op` from the
    /// root position and the offsets or the frame's `local_pos`. `false` at a bad row under
    /// [`OnInvalid::Raise`] (`nan == false`); with `nan`, bad rows give NaN outputs.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn frame<const COMPOSE: bool, const POS: bool>(
        &self,
        quat: &[T],
        root: &[T],
        local_pos: Option<&[T]>,
        nan: bool,
        g: &mut [T::Quat],
        p: &mut [[T; 3]],
        oq: &mut [T],
        op: &mut [T],
    ) -> bool {
        let joints = self.num_joints();
        let mut ok = true;
        if POS {
            ok = T::none_special(&root[..3]);
            if let Some(lp) = local_pos {
                ok &= T::none_special(&lp[..3 * joints]);
            }
            if !ok && !nan {
                return false;
            }
        }
        for j in 0..joints {
            let q = match load::<T>(&quat[4 * j..4 * j + 4], false) {
                Ok(q) => q,
                Err(_) if nan => nan_quat::<T>(),
                Err(_) => return false,
            };
            if j == 0 {
                g[0] = q;
                if POS {
                    let r = [root[0], root[1], root[2]];
                    p[0] = r;
                    op[..3].copy_from_slice(&r);
                }
            } else {
                let par = self.parents[j];
                let gp = g[par];
                g[j] = if COMPOSE { gp * q } else { q };
                if POS {
                    let off = match local_pos {
                        Some(lp) => [lp[3 * j], lp[3 * j + 1], lp[3 * j + 2]],
                        None => self.offsets[j],
                    };
                    let r = T::rotate(gp, off);
                    let pp = p[par];
                    let pj = [pp[0] + r[0], pp[1] + r[1], pp[2] + r[2]];
                    p[j] = pj;
                    op[3 * j..3 * j + 3].copy_from_slice(&pj);
                }
            }
            if COMPOSE {
                oq[4 * j..4 * j + 4].copy_from_slice(&T::quat_parts(g[j]));
            }
        }
        if !ok {
            self.nan_bad_positions(root, local_pos, op);
        }
        true
    }

    /// Under [`OnInvalid::Nan`]: NaN for every position that depends on a non-finite root
    /// position or joint translation (the joint's own and its descendants').
    #[cold]
    #[inline(never)]
    fn nan_bad_positions(&self, root: &[T], local_pos: Option<&[T]>, out: &mut [T]) {
        let nan = T::from_f64(f64::NAN);
        let mut bad = vec![false; self.num_joints()];
        bad[0] = !T::none_special(root);
        for j in 0..self.num_joints() {
            let own = local_pos.is_some_and(|lp| j > 0 && !T::none_special(&lp[3 * j..3 * j + 3]));
            bad[j] = bad[j] || own || (j > 0 && bad[self.parents[j]]);
            if bad[j] {
                out[3 * j..3 * j + 3].fill(nan);
            }
        }
    }

    /// The error for frame `t`, which failed its check: its first bad local quaternion
    /// (`quat_arg`), else its root position, else its first non-finite joint translation.
    #[cold]
    #[inline(never)]
    fn frame_error(
        &self,
        quat_arg: &'static str,
        quat: &[T],
        root_pos: Option<&[T]>,
        local_pos: Option<&[T]>,
        t: usize,
    ) -> Error {
        let joints = self.num_joints();
        let rows = &quat[4 * joints * t..4 * joints * (t + 1)];
        for (j, row) in rows.chunks_exact(4).enumerate() {
            if let Err(problem) = load::<T>(row, false) {
                return Error::BadRow {
                    arg: quat_arg,
                    row: t * joints + j,
                    problem,
                };
            }
        }
        let bad = |arg, row| Error::BadRow {
            arg,
            row,
            problem: RowProblem::NonFinite,
        };
        if let Some(rp) = root_pos {
            if !T::none_special(&rp[3 * t..3 * t + 3]) {
                return bad("root_pos", t);
            }
        }
        if let Some(lp) = local_pos {
            let frame = &lp[3 * joints * t..3 * joints * (t + 1)];
            if let Some(j) = frame.chunks_exact(3).position(|v| !T::none_special(v)) {
                return bad("local_pos", t * joints + j);
            }
        }
        bad(quat_arg, t * joints)
    }
}

#[inline(always)]
fn nan_quat<T: Real>() -> T::Quat {
    let n = T::from_f64(f64::NAN);
    T::quat(n, n, n, n)
}

#[inline(always)]
fn identity<T: Real>() -> T::Quat {
    T::quat(T::ZERO, T::ZERO, T::ZERO, T::ONE)
}

/// Per-chunk scratch of a kernel: the global rotations and positions of one frame.
fn scratch<T: Real>(joints: usize) -> (Vec<T::Quat>, Vec<[T; 3]>) {
    (vec![identity::<T>(); joints], vec![[T::ZERO; 3]; joints])
}

/// Global joint rotations: `out_quat` (`4 J` a frame) from `local_quat` (`4 J` a frame),
/// `G[j] = G[parents[j]] * L[j]` with every `L[j]` normalised; parallel over frames for
/// large batches, the same result whatever the number of threads.
///
/// # Errors
/// [`Error::Shape`] for buffers that do not hold the same whole number of frames;
/// [`Error::BadRow`] (`"local_quat"`, flat row `t J + j`) for the first zero-norm or
/// non-finite quaternion, unless `on_invalid` is [`OnInvalid::Nan`] (its joint and every
/// descendant get NaN rotations in that frame).
pub fn global_quat<T: Real>(
    skeleton: &Skeleton<T>,
    local_quat: &[T],
    on_invalid: OnInvalid,
    out_quat: &mut [T],
) -> Result<()> {
    let joints = skeleton.num_joints();
    skeleton.frames("local_quat", local_quat.len(), 4)?;
    check_len("out_quat", out_quat.len(), local_quat.len())?;
    let nan = on_invalid.is_nan();
    let stride = 4 * joints;
    let bad = for_row_chunks(out_quat, stride, 8 * joints, |t0, chunk| {
        let (mut g, mut p) = scratch::<T>(joints);
        for (i, oq) in chunk.chunks_exact_mut(stride).enumerate() {
            let t = t0 + i;
            let lq = &local_quat[stride * t..stride * (t + 1)];
            if !skeleton.frame::<true, false>(lq, &[], None, nan, &mut g, &mut p, oq, &mut []) {
                return Some(t);
            }
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(t) => Err(skeleton.frame_error("local_quat", local_quat, None, None, t)),
    }
}

/// Forward kinematics in one pass per frame: the global rotations (`out_quat`, as
/// [`global_quat`]) and positions (`out_pos`, `3 J` a frame) of every joint from the local
/// rotations, the root positions (`root_pos`, 3 a frame) and the skeleton's offsets, or
/// the per-frame joint translations `local_pos` (`3 J` a frame) when given.
///
/// # Errors
/// [`Error::Shape`] for buffers that do not hold the same number of frames;
/// [`Error::BadRow`] for the first frame with a zero-norm or non-finite local quaternion
/// (`"local_quat"`, row `t J + j`), a non-finite root position (`"root_pos"`, row `t`) or
/// joint translation (`"local_pos"`, row `t J + j`), in that order within a frame. Under
/// [`OnInvalid::Nan`] these give NaN outputs instead: everything that depends on the bad
/// row, in its frame.
pub fn forward_kinematics<T: Real>(
    skeleton: &Skeleton<T>,
    local_quat: &[T],
    root_pos: &[T],
    local_pos: Option<&[T]>,
    on_invalid: OnInvalid,
    out_quat: &mut [T],
    out_pos: &mut [T],
) -> Result<()> {
    let joints = skeleton.num_joints();
    let frames = skeleton.frames("local_quat", local_quat.len(), 4)?;
    check_len("root_pos", root_pos.len(), 3 * frames)?;
    if let Some(lp) = local_pos {
        check_len("local_pos", lp.len(), 3 * joints * frames)?;
    }
    check_len("out_quat", out_quat.len(), local_quat.len())?;
    check_len("out_pos", out_pos.len(), 3 * joints * frames)?;
    let nan = on_invalid.is_nan();
    let (qs, ps) = (4 * joints, 3 * joints);
    let work = 14 * joints;
    let bad = for_row_chunks2(out_quat, qs, out_pos, ps, work, |t0, oq, op| {
        let (mut g, mut p) = scratch::<T>(joints);
        let rows = oq.chunks_exact_mut(qs).zip(op.chunks_exact_mut(ps));
        for (i, (oq, op)) in rows.enumerate() {
            let t = t0 + i;
            let lp = local_pos.map(|lp| &lp[ps * t..ps * (t + 1)]);
            let (lq, root) = (
                &local_quat[qs * t..qs * (t + 1)],
                &root_pos[3 * t..3 * t + 3],
            );
            if !skeleton.frame::<true, true>(lq, root, lp, nan, &mut g, &mut p, oq, op) {
                return Some(t);
            }
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(t) => {
            Err(skeleton.frame_error("local_quat", local_quat, Some(root_pos), local_pos, t))
        }
    }
}

/// Global joint positions (`out_pos`, `3 J` a frame) from global rotations already known
/// (`global_quat`, `4 J` a frame, each normalised as it is read), the root positions and
/// the offsets or `local_pos`, as in [`forward_kinematics`].
///
/// # Errors
/// As [`forward_kinematics`], with `"global_quat"` for a bad quaternion row.
pub fn global_positions<T: Real>(
    skeleton: &Skeleton<T>,
    global_quat: &[T],
    root_pos: &[T],
    local_pos: Option<&[T]>,
    on_invalid: OnInvalid,
    out_pos: &mut [T],
) -> Result<()> {
    let joints = skeleton.num_joints();
    let frames = skeleton.frames("global_quat", global_quat.len(), 4)?;
    check_len("root_pos", root_pos.len(), 3 * frames)?;
    if let Some(lp) = local_pos {
        check_len("local_pos", lp.len(), 3 * joints * frames)?;
    }
    check_len("out_pos", out_pos.len(), 3 * joints * frames)?;
    let nan = on_invalid.is_nan();
    let (qs, ps) = (4 * joints, 3 * joints);
    let bad = for_row_chunks(out_pos, ps, 10 * joints, |t0, chunk| {
        let (mut g, mut p) = scratch::<T>(joints);
        for (i, op) in chunk.chunks_exact_mut(ps).enumerate() {
            let t = t0 + i;
            let lp = local_pos.map(|lp| &lp[ps * t..ps * (t + 1)]);
            let (gq, root) = (
                &global_quat[qs * t..qs * (t + 1)],
                &root_pos[3 * t..3 * t + 3],
            );
            if !skeleton.frame::<false, true>(gq, root, lp, nan, &mut g, &mut p, &mut [], op) {
                return Some(t);
            }
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(t) => {
            Err(skeleton.frame_error("global_quat", global_quat, Some(root_pos), local_pos, t))
        }
    }
}

#[cfg(test)]
mod tests;
