"""HumanML3D-272: MotionStreamer's 272-dimensional representation, and its inverse.

Written from the published definition (Li-xingXiao/272-dim-Motion-Representation, MIT: its
``face_z_transform.py``, ``representation_272.py`` and ``recover_visualize.py``); no code of
theirs is used. Input: 22 SMPL joint positions and the SMPL axis-angle rotations that made
them, Y-up, metres. One vector per frame (T frames give T vectors), float64, laid out as
:data:`LAYOUT272`:

======================  =========  ===========================================================
root_xz_velocity        0:2        root (pelvis) displacement from the previous frame, in the
                                   previous frame's heading frame (x, z); 0 on frame 0
heading_velocity        2:8        the heading change from the previous frame as a rotation
                                   about +Y, 6D as the first two **rows** of its matrix; the
                                   identity on frame 0
local_positions         8:74       the 22 joints with the root's XZ removed, turned by the
                                   frame's heading (the root keeps its height)
local_velocities        74:140     ``local_positions[t] - local_positions[t - 1]``; 0 on frame 0
local_rotations         140:272    the 22 joints' SMPL rotations (the root's with the heading
                                   removed), 6D as the first two **rows** of each matrix
======================  =========  ===========================================================

The heading ``h`` of a frame is the rotation about +Y that removes it; ``Ry(h)`` (``[[c, 0,
s], [0, 1, 0], [-s, 0, c]]``) is applied to the positions and to the root rotation.

* ``mode="legacy"``: theirs, ``h = -atan2(R[0, 2], R[2, 2])`` of the pelvis rotation ``R``,
  i.e. the yaw of the pelvis' z axis: undefined where that axis is vertical (lying on the
  back or the belly, mid-somersault), where it jumps (their code divides nothing by zero:
  ``atan2(0, 0)`` is 0 and the heading snaps).
* ``mode="dim"``: ``h = dirinv.yaw_angle(R, r)`` about the clip's motion direction ``r``
  (``dirinv.motion_direction(method="auto")``, root frame: z forward, x left), the same
  formula when ``r`` is the pelvis' z axis and defined on every frame where it is not.

Both first turn the whole clip about +Y so that frame 0's heading is 0 (their
``face_z_transform``, applied to the joints and the root rotations), put it on the floor
(lowest joint of the clip at y = 0) and frame 0's root at the XZ origin. Their decoder
assumes frame 0's heading is 0 (it starts the heading at the identity), so
:func:`recover272` gives back exactly those aligned joints.
"""

from __future__ import annotations

from typing import Any, Dict, NamedTuple, Tuple

import numpy as np

from .._conventions import float_array
from .._yaw import yaw_angle
from ..rotations import (
    matrix_to_quat,
    quat_to_axis_angle,
    sixd_to_matrix,
)
from ..search import motion_direction
from ._layout import yaw_matrices
from ._skeleton import F64, JOINT_NAMES, NUM_JOINTS

__all__ = ["LAYOUT272", "WIDTH272", "Smpl272", "features272", "recover272", "recover272_smpl"]

#: Width of a HumanML3D-272 vector.
WIDTH272 = 272
#: The feature groups of a 272 vector (also the groups whose std ``cal_mean_std`` averages).
LAYOUT272: Dict[str, slice] = {
    "root_xz_velocity": slice(0, 2),
    "heading_velocity": slice(2, 8),
    "local_positions": slice(8, 8 + 3 * NUM_JOINTS),
    "local_velocities": slice(8 + 3 * NUM_JOINTS, 8 + 6 * NUM_JOINTS),
    "local_rotations": slice(8 + 6 * NUM_JOINTS, 8 + 12 * NUM_JOINTS),
}
_MODES = ("legacy", "dim")
_IDENTITY_ROWS = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])


class Smpl272(NamedTuple):
    """SMPL parameters decoded from 272 vectors (:func:`recover272_smpl`).

    Attributes
    ----------
    poses : ndarray, shape (..., T, 22, 3)
        Axis-angle rotations of the 22 body joints (the root's in the Y-up world).
    root : ndarray, shape (..., T, 3)
        The pelvis joint's position (their ``smpl_85`` translation slot holds this, not
        SMPL's ``trans``: ``trans = root - rest_pelvis(betas)``).
    """

    poses: np.ndarray
    root: np.ndarray


def rot_y(angle: Any) -> F64:
    """``Ry(angle)`` (..., 3, 3): ``[[c, 0, s], [0, 1, 0], [-s, 0, c]]``, as their ``rot_yaw``.

    >>> np.round(rot_y(np.pi / 2) @ [0.0, 0.0, 1.0], 12).tolist()
    [1.0, 0.0, 0.0]
    """
    return yaw_matrices(np.asarray(angle, dtype=np.float64))


def aa_matrices(aa: F64) -> F64:
    """Rotation matrices (..., 3, 3) of finite axis-angles (..., 3), by Rodrigues' formula
    ``cos(t) I + sin(t) / t [a]x + (1 - cos(t)) / t^2 a a^T`` (series below t = 1e-4).

    >>> np.round(aa_matrices(np.array([0.0, 0.0, np.pi / 2])), 12).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    t2 = np.einsum("...i,...i->...", aa, aa)
    t = np.sqrt(t2)
    small = t < 1e-4
    safe = np.where(small, 1.0, t)
    c = np.cos(t)
    s1 = np.where(small, 1.0 - t2 / 6.0, np.sin(t) / safe)
    c1 = np.where(small, 0.5 - t2 / 24.0, (1.0 - c) / (safe * safe))
    x, y, z = aa[..., 0], aa[..., 1], aa[..., 2]
    out = np.empty(aa.shape[:-1] + (3, 3))
    out[..., 0, 0] = c + c1 * x * x
    out[..., 0, 1] = c1 * x * y - s1 * z
    out[..., 0, 2] = c1 * x * z + s1 * y
    out[..., 1, 0] = c1 * x * y + s1 * z
    out[..., 1, 1] = c + c1 * y * y
    out[..., 1, 2] = c1 * y * z - s1 * x
    out[..., 2, 0] = c1 * x * z - s1 * y
    out[..., 2, 1] = c1 * y * z + s1 * x
    out[..., 2, 2] = c + c1 * z * z
    return out


def _rows6(m: F64) -> F64:
    """The first two rows of matrices (..., 3, 3), flattened (..., 6)."""
    return np.ascontiguousarray(m[..., :2, :]).reshape(m.shape[:-2] + (6,))


def _matrix_of_rows6(d: F64) -> F64:
    """Their ``rotation_6d_to_matrix``: Gram-Schmidt of the two rows, the third their cross
    product, stacked as rows."""
    return np.swapaxes(sixd_to_matrix(d), -1, -2)


def _inputs(joints: Any, poses: Any) -> Tuple[F64, F64]:
    j = float_array(joints, "joints", 3)
    if j.ndim != 3 or j.shape[1] < NUM_JOINTS:
        raise ValueError(f"Expected `joints` of shape (T, >= 22, 3), got {j.shape}.")
    p = float_array(poses, "poses", np.shape(poses)[-1] if np.ndim(poses) else 3)
    if p.ndim == 3 and p.shape[1:] == (NUM_JOINTS, 3):
        p = p.reshape(len(p), 3 * NUM_JOINTS)
    if p.ndim != 2 or p.shape[1] < 3 * NUM_JOINTS:
        raise ValueError(
            f"Expected `poses` of shape (T, 22, 3) or (T, >= 66) (SMPL axis-angle), got {p.shape}."
        )
    if len(p) != len(j):
        raise ValueError(f"`joints` has {len(j)} frames but `poses` has {len(p)}.")
    if len(j) < 2:
        raise ValueError(f"`joints` has {len(j)} frame(s): a 272 clip needs at least 2.")
    j64 = np.asarray(j[:, :NUM_JOINTS], dtype=np.float64)
    p64 = np.asarray(p[:, : 3 * NUM_JOINTS], dtype=np.float64).reshape(-1, NUM_JOINTS, 3)
    for name, a in (("joints", j64), ("poses", p64)):
        bad = ~np.isfinite(a).all(axis=-1)
        if bad.any():
            t, k = np.argwhere(bad)[0]
            raise ValueError(f"{name}[{t}, {k}] ({JOINT_NAMES[k]}) is not finite: "
                             f"{a[t, k].tolist()}")  # fmt: skip
    return j64, p64


def pelvis_heading(rot: F64) -> F64:
    """Their heading of pelvis rotations (..., 3, 3): ``-atan2(R[0, 2], R[2, 2])``."""
    h: F64 = -np.arctan2(rot[..., 0, 2], rot[..., 2, 2])
    return h


def dim_heading(rot: F64) -> Tuple[F64, Any]:
    """The heading about the clip's motion direction, and the :class:`dirinv.MotionDirection`
    (root frame: z forward, x left, as SMPL's pelvis)."""
    quat = matrix_to_quat(rot)
    res = motion_direction(quat, method="auto", facing="z", lateral="x")
    return np.asarray(yaw_angle(quat, res), dtype=np.float64), res


def features272(joints: Any, poses: Any, *, mode: str = "legacy") -> np.ndarray:
    """MotionStreamer's 272-dimensional vectors of a clip (the layout of :data:`LAYOUT272`).

    Parameters
    ----------
    joints : array_like, shape (T, J, 3)
        Joint positions, J >= 22 (the first 22 are used, SMPL order), metres, Y-up, T >= 2,
        finite: the body model's joints of ``poses`` (their ``infer_get_joints``). Any
        facing and placement: the clip is turned so that frame 0's heading is 0, put on the
        floor and frame 0's root at the XZ origin.
    poses : array_like, shape (T, 22, 3) or (T, K >= 66)
        SMPL axis-angle rotations (the first 66 numbers: root orientation in the same Y-up
        world as ``joints``, then the 21 body joints' local rotations); an AMASS or
        ``smpl_85`` row works as is.
    mode : {"legacy", "dim"}
        "legacy": their heading ``-atan2(R[0, 2], R[2, 2])`` of the pelvis; "dim": the
        heading about the clip's motion direction, defined when the pelvis' z axis is
        vertical (module docstring).

    Returns
    -------
    ndarray, shape (T, 272), float64
        As their ``Representation_272`` files (float64 whatever the input dtype).

    Raises
    ------
    ValueError
        Wrong shapes, frame counts that differ, fewer than 2 frames, a non-finite joint or
        rotation (frame and joint named), an unknown ``mode``.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import humanml3d
    >>> rng = np.random.default_rng(0)
    >>> joints = np.cumsum(rng.normal(scale=0.05, size=(30, 22, 3)), axis=0)
    >>> poses = rng.normal(scale=0.3, size=(30, 22, 3))
    >>> v = humanml3d.features272(joints, poses)
    >>> v.shape, v.dtype, v[0, 2:8].tolist()
    ((30, 272), dtype('float64'), [1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    """
    if mode not in _MODES:
        raise ValueError(f"`mode` must be 'legacy' or 'dim', got {mode!r}")
    pos, aa = _inputs(joints, poses)
    rot = aa_matrices(aa)
    if mode == "legacy":
        face = rot_y(pelvis_heading(rot[0, 0]))
        rot[:, 0] = face @ rot[:, 0]
        heading = pelvis_heading(rot[:, 0])
    else:
        h, _ = dim_heading(rot[:, 0])
        face = rot_y(h[0])
        rot[:, 0] = face @ rot[:, 0]
        heading = h - h[0]
    return encode(pos @ face.T, rot, heading)


def encode(pos: F64, rot: F64, heading: F64) -> F64:
    """The 272 vectors of Y-up joints (T, 22, 3), rotation matrices (T, 22, 3, 3) and the
    heading per frame (T,), as ``representation_272.py`` (floor, origin, heading removed)."""
    T = len(pos)
    pos = pos - [pos[0, 0, 0], pos[..., 1].min(), pos[0, 0, 2]]
    root_step = pos[1:, 0] - pos[:-1, 0]
    pos[..., 0] -= pos[:, :1, 0]
    pos[..., 2] -= pos[:, :1, 2]
    turn = rot_y(heading)
    local = pos @ np.swapaxes(turn, -1, -2)
    out = np.zeros((T, WIDTH272))
    out[1:, 0:2] = np.einsum("tij,tj->ti", turn[:-1], root_step)[:, [0, 2]]
    out[0, 2:8] = _IDENTITY_ROWS
    out[1:, 2:8] = _rows6(rot_y(heading[1:] - heading[:-1]))
    out[:, LAYOUT272["local_positions"]] = local.reshape(T, -1)
    out[1:, LAYOUT272["local_velocities"]] = (local[1:] - local[:-1]).reshape(T - 1, -1)
    first = LAYOUT272["local_rotations"].start
    out[:, first : first + 6] = _rows6(turn @ rot[:, 0])
    out[:, first + 6 :] = rot[:, 1:, :2, :].reshape(T, -1)
    return out


def _vecs(vecs: Any) -> F64:
    arr = float_array(vecs, "vecs", WIDTH272)
    if arr.ndim < 2:
        raise ValueError(f"Expected `vecs` of shape (..., T, 272), got {arr.shape}.")
    v = np.asarray(arr, dtype=np.float64)
    bad = ~np.isfinite(v).all(axis=-1)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"vecs{list(where)} is not finite")
    return v


def _headings(v: F64) -> F64:
    """Their ``accumulate_rotations``: G[0] = D[0], G[t] = D[t] @ G[t - 1], D the heading
    steps (..., T, 3, 3) decoded from the rows."""
    steps = _matrix_of_rows6(v[..., LAYOUT272["heading_velocity"]])
    out = np.empty_like(steps)
    out[..., 0, :, :] = steps[..., 0, :, :]
    for t in range(1, steps.shape[-3]):
        out[..., t, :, :] = steps[..., t, :, :] @ out[..., t - 1, :, :]
    return out


def _root_path(v: F64, inv: F64) -> F64:
    """The root's XZ path (..., T, 3) (y 0): the velocities turned back, summed."""
    step = np.zeros(v.shape[:-1] + (3,))
    step[..., 0] = v[..., 0]
    step[..., 2] = v[..., 1]
    step[..., 1:, :] = np.einsum("...tij,...tj->...ti", inv[..., :-1, :, :], step[..., 1:, :])
    return np.cumsum(step, axis=-2)


def recover272(vecs: Any) -> np.ndarray:
    """Joint positions from 272 vectors, as their ``recover_from_local_position``.

    The heading is accumulated from its per-frame steps (frame 0's is the identity), the
    local positions are turned back by it and moved to the root's XZ path (the velocities
    turned back and summed, frame 0 at the origin).

    Parameters
    ----------
    vecs : array_like, shape (..., T, 272)
        Vectors (unnormalised), finite.

    Returns
    -------
    ndarray, shape (..., T, 22, 3)
        float32 for float32 input, float64 otherwise.

    Raises
    ------
    ValueError
        Wrong shape, a non-finite vector, a heading 6D whose rows are zero or parallel.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import humanml3d
    >>> rng = np.random.default_rng(1)
    >>> joints = np.cumsum(rng.normal(scale=0.05, size=(20, 22, 3)), axis=0)
    >>> poses = rng.normal(scale=0.3, size=(20, 22, 3))
    >>> back = humanml3d.recover272(humanml3d.features272(joints, poses))
    >>> back.shape
    (20, 22, 3)
    """
    dtype = float_array(vecs, "vecs", WIDTH272).dtype
    v = _vecs(vecs)
    inv = np.swapaxes(_headings(v), -1, -2)
    local = v[..., LAYOUT272["local_positions"]].reshape(v.shape[:-1] + (NUM_JOINTS, 3))
    joints = np.einsum("...tij,...tkj->...tki", inv, local)
    root = _root_path(v, inv)
    joints[..., 0] += root[..., None, 0]
    joints[..., 2] += root[..., None, 2]
    result: np.ndarray = joints.astype(dtype, copy=False)
    return result


def recover272_smpl(vecs: Any) -> Smpl272:
    """SMPL rotations and the root path from 272 vectors, as their
    ``recover_from_local_rotation`` (no inverse kinematics: the rotations are in the vector).

    Parameters
    ----------
    vecs : array_like, shape (..., T, 272)
        Vectors (unnormalised), finite.

    Returns
    -------
    Smpl272
        ``poses`` (..., T, 22, 3): axis-angle, the root's with the heading put back;
        ``root`` (..., T, 3): the pelvis joint's path (XZ from the velocities, y its local
        height). float64.

    Raises
    ------
    ValueError
        As :func:`recover272`, and for a rotation 6D whose rows are zero or parallel.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import humanml3d
    >>> rng = np.random.default_rng(2)
    >>> poses = rng.normal(scale=0.3, size=(10, 22, 3))
    >>> joints = np.cumsum(rng.normal(scale=0.05, size=(10, 22, 3)), axis=0)
    >>> smpl = humanml3d.recover272_smpl(humanml3d.features272(joints, poses))
    >>> smpl.poses.shape, smpl.root.shape
    ((10, 22, 3), (10, 3))
    >>> np.allclose(smpl.poses[:, 1:], poses[:, 1:])
    True
    """
    v = _vecs(vecs)
    inv = np.swapaxes(_headings(v), -1, -2)
    six = v[..., LAYOUT272["local_rotations"]].reshape(v.shape[:-1] + (NUM_JOINTS, 6))
    rot = _matrix_of_rows6(six)
    rot[..., 0, :, :] = inv @ rot[..., 0, :, :]
    root = _root_path(v, inv)
    root[..., 1] = v[..., LAYOUT272["local_positions"].start + 1]
    aa = quat_to_axis_angle(matrix_to_quat(rot))
    return Smpl272(np.asarray(aa, dtype=np.float64), root)
