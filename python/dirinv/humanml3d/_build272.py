"""HumanML3D-272's folder from AMASS and an index: ``build(..., rep=272)``, one row per task.

MotionStreamer's pipeline (Li-xingXiao/272-dim-Motion-Representation) is four scripts:
``amass_process.py`` (AMASS to ``smpl_85`` parameters at 30 fps, cropped, mirrored),
``face_z_transform.py`` (frame 0 turned to face +Z), ``infer_get_joints.py`` (joints from
an SMPL-X body model) and ``representation_272.py``, then ``cal_mean_std.py``. This module
does them per row of the index and writes ``OUT/Representation_272/NEW_NAME`` and
``M NEW_NAME`` (float64 (T, 272), as theirs), ``OUT/Mean.npy`` and ``OUT/Std.npy``.

``mode="legacy"`` follows their code (each *quirk* kept on purpose):

1. frames: every ``int(fps / 30)``-th frame, ``ceil(T / step)`` of them (*quirk*: 100 fps
   gives 33.3 fps, 50 fps stays 50 fps); under 30 fps the step is 0 and the row fails
   (*quirk*: the example their repository ships, ``output/smpl_85/000000.npy``, was made
   at 60 fps, 1287 frames of a 2575-frame 120-fps clip, not at the script's 30);
2. the index's ``start_frame``/``end_frame`` count those 30-fps frames (their index is
   UniMoCap's ``h3d_to_h3d`` run with ``fps=30``; the numbers may be written ``0.0``), Python
   slicing ``[start:end]``; no per-dataset leading trim and no X negation (HumanML3D's
   263 build has both); humanact12 rows have no SMPL parameters and fail;
3. parameters: the first 22 joints' axis-angles (``poses[:, :66]``), ``trans``,
   ``betas[:10]``; rounded to float32 after the axis change;
4. axes: Z-up to Y-up by a proper rotation, ``R_root <- A R_root`` and ``trans <- A trans``
   with ``A = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]`` ((x, y, z) -> (x, z, -y));
5. mirror in SMPL-parameter space: the left/right pairs (1, 2), (4, 5), (7, 8), (10, 11),
   (13, 14), (16, 17), (18, 19), (20, 21) swapped, every axis-angle's y and z negated,
   ``trans`` x negated (*quirk*: the body model's rest skeleton is not exactly symmetric,
   so the mirror's joints are not exactly the mirrored joints);
6. joints: the ``neutral/model.npz`` body model (theirs: SMPL-X neutral, whatever the
   clip's gender; *quirk*: the gender is read and never used, and SMPL-H betas drive the
   SMPL-X shape space) with the 22 joints' rotations, the rest zero;
7. :func:`dirinv.humanml3d.features272` (the face-Z turn, floor, origin, heading
   ``-atan2(R[0, 2], R[2, 2])``);
8. Mean/Std (``cal_mean_std``): over every file written, mirrors included, a file with a
   NaN left out, population std, each of the five groups' std replaced by its mean; float64.

Where legacy differs from their code: joints and vectors are computed in float64 from the
float32 parameters (theirs in float32 by torch: they agree to about 1e-6); the face-Z turn is
computed once, inside ``features272`` (theirs: in float32 on the parameters, then FK); their
``amass_process`` prints and skips a failing row, dirinv reports it with its row.

``mode="dim"``: every clip resampled to exactly 30 fps whatever its rate (spherical
interpolation of each joint's rotation, linear of ``trans``), and ``features272(mode="dim")``
(heading about the clip's motion direction); everything else as legacy, its own Mean/Std.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, List, Tuple

import numpy as np

from .._job import FileResult, Output
from ..io.amass import _finite_rows
from ..motion import PathLike
from ..rotations import axis_angle_to_quat, matrix_to_quat, quat_to_axis_angle, quat_to_matrix
from ._build import IndexRow, _amass_arrays, _bad, _model, _moments, resample_times, slerp
from ._rep272 import features272
from ._skeleton import NUM_JOINTS

#: MotionStreamer's frame rate (``ex_fps`` of ``amass_process.py``).
FPS272 = 30
#: The folder of the 272 vectors.
FOLDER272 = "Representation_272"
#: The SMPL joint pairs their mirror swaps.
MIRROR_PAIRS = ((1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21))
#: Their Z-up to Y-up rotation (``compute_canonical_transform``): (x, y, z) -> (x, z, -y).
Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_NUM_BETAS = 10


def legacy_step272(fps: float, target: int = FPS272) -> int:
    """``int(fps / 30)``, the frame step of ``amass_process.py`` (``target`` is their
    ``ex_fps``), at least 1.

    >>> legacy_step272(120.0), legacy_step272(100.0), legacy_step272(50.0)
    (4, 3, 1)
    """
    k = int(fps / target)
    if k < 1:
        raise _bad(f"frame rate {fps:g} fps is under MotionStreamer's {target} fps "
                   f"(int(fps / {target}) = 0 frames per step)")  # fmt: skip
    return k


def _frame(row: IndexRow, field: str) -> int:
    text = getattr(row, field)
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value.is_integer():
        raise _bad(f"{field} {text!r} is not a whole number of frames")
    return int(value)


def to_y_up(poses: np.ndarray, trans: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Their ``process_pose``: the root rotation and the translation turned from AMASS' Z-up
    to Y-up by :data:`Y_UP` (poses (T, 22, 3) axis-angle, trans (T, 3))."""
    out = poses.copy()
    root = Y_UP @ quat_to_matrix(axis_angle_to_quat(poses[:, 0]))
    out[:, 0] = quat_to_axis_angle(matrix_to_quat(root))
    return out, trans @ Y_UP.T


def mirror_smpl(poses: np.ndarray, trans: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Their ``swap_left_right_smplx_85``: pairs swapped, axis-angle y and z negated, trans x
    negated (poses (T, 22, 3), trans (T, 3), Y-up).

    >>> p = np.zeros((1, 22, 3)); p[0, 1] = [0.1, 0.2, 0.3]
    >>> mirror_smpl(p, np.array([[1.0, 2.0, 3.0]]))[0][0, 2].tolist()
    [0.1, -0.2, -0.3]
    """
    out = poses.copy()
    left = [a for a, _ in MIRROR_PAIRS]
    right = [b for _, b in MIRROR_PAIRS]
    out[:, left], out[:, right] = poses[:, right], poses[:, left]
    out[..., 1:] *= -1
    t = trans.copy()
    t[:, 0] *= -1
    return out, t


def row_smpl(
    row: IndexRow, mode: str, target: int = FPS272
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A row's Y-up parameters at ``target`` fps (their ``ex_fps``, 30), cropped: poses
    (T, 22, 3), trans (T, 3), betas (10,) (float32 values in float64 arrays in legacy, as
    their ``smpl_85``)."""
    if row.is_humanact12:
        raise _bad(f"{row.source_path} is a humanact12 clip: it has no SMPL parameters, and "
                   "HumanML3D-272 is made from AMASS only")  # fmt: skip
    if not row.source or not os.path.isfile(row.source):
        raise _bad(f"{row.source}: no such file (for {row.source_path})")
    start, end = _frame(row, "start_frame"), _frame(row, "end_frame")
    if start < 0 or (end >= 0 and start > end):
        raise _bad(f"start_frame {start} > end_frame {end}" if start >= 0
                   else f"start_frame {start} is negative")  # fmt: skip
    a = _amass_arrays(row.source)
    poses, trans, fps, path = a["poses"], a["trans"], float(a["fps"]), row.source
    if poses.shape[1] < 3 * NUM_JOINTS:
        raise _bad(f"{path}: 'poses' has {poses.shape[1]} numbers per frame, fewer than the "
                   "66 of 22 SMPL joints")  # fmt: skip
    if mode == "legacy":
        step = legacy_step272(fps, target)
        p, t = poses[::step, : 3 * NUM_JOINTS], trans[::step]
    else:
        i, f = resample_times(len(poses), fps, target)
        j = np.minimum(i + 1, len(poses) - 1)
        q = axis_angle_to_quat(poses[:, : 3 * NUM_JOINTS].reshape(len(poses), NUM_JOINTS, 3))
        p = quat_to_axis_angle(slerp(q[i], q[j], f[:, None])).reshape(len(i), -1)
        t = trans[i] * (1.0 - f[:, None]) + trans[j] * f[:, None]
    total = len(p)
    p, t = p[start:end], t[start:end]
    if len(p) < 2:
        raise _bad(f"{path}: [{start}:{end}] of its {total} frames at {target} fps leaves "
                   f"{len(p)} frame(s); a 272 clip needs at least 2")  # fmt: skip
    _finite_rows(p, "poses", path)
    _finite_rows(t, "trans", path)
    y_poses, y_trans = to_y_up(np.asarray(p, np.float64).reshape(-1, NUM_JOINTS, 3), t)
    betas = np.asarray(a["betas"][:_NUM_BETAS], dtype=np.float64)
    if mode == "legacy":
        y_poses = y_poses.astype(np.float32).astype(np.float64)
        y_trans = y_trans.astype(np.float32).astype(np.float64)
        betas = betas.astype(np.float32).astype(np.float64)
    return y_poses, y_trans, betas


def row_targets272(row: IndexRow, *, out: PathLike, **_options: Any) -> List[Path]:
    """The two files a row writes: ``Representation_272/NEW_NAME`` and its mirror.

    >>> row = IndexRow("i.csv", 2, "./pose_data/A/b_poses.npy", "0", "9", "000000.npy", "")
    >>> [p.as_posix() for p in row_targets272(row, out="H")]
    ['H/Representation_272/000000.npy', 'H/Representation_272/M000000.npy']
    """
    name = row.new_name if row.new_name.endswith(".npy") else row.new_name + ".npy"
    return [Path(out) / FOLDER272 / n for n in (name, "M" + name)]


def row_file272(row: IndexRow, *, out: PathLike, model: PathLike, mode: str = "legacy",
                **_options: Any) -> FileResult:  # fmt: skip
    """One row of the 272 build: its vectors and its mirror's, and their moments."""
    poses, trans, betas = row_smpl(row, mode)
    bm = _model(model, "neutral")
    vecs = []
    for p, t in ((poses, trans), mirror_smpl(poses, trans)):
        full = np.zeros((len(p), bm.pose_width))
        full[:, : 3 * NUM_JOINTS] = p.reshape(len(p), -1)
        joints = bm.joints(full, t, betas, num_betas=_NUM_BETAS)[:, :NUM_JOINTS]
        vecs.append(features272(joints, p, mode=mode))
    outputs = [Output(path, v) for path, v in zip(row_targets272(row, out=out), vecs)]
    return FileResult(frames=sum(len(v) for v in vecs), outputs=outputs,
                      row={"moments": [_moments(v) for v in vecs]})  # fmt: skip
