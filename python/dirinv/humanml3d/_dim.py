"""``mode="dim"``: HumanML3D's layout with the root yaw taken about a motion direction.

The root frame of every frame is built from the pelvis, hips and spine (columns: left, up,
forward; the identity for a body standing upright facing +Z), the clip's motion direction r
is chosen by ``motion_direction(..., method="auto")`` (forward if it stays clear of the
vertical, else left, else the exact optimum), and the root yaw is the yaw of r
(``dirinv.yaw_angle``), unwrapped over time and Gaussian-smoothed like HumanML3D's forward
direction (sigma 20 frames). Everything else is the Rust core's ``hml3d_assemble`` (in NumPy:
:func:`._reference.assemble`).
"""

from __future__ import annotations

from typing import Any, Tuple

import numpy as np

from .._yaw import yaw_angle
from ..rotations import matrix_to_quat
from ..search import motion_direction
from ._layout import rotate_y
from ._skeleton import F64, gaussian_smooth

_PELVIS, _L_HIP, _R_HIP, _SPINE = 0, 1, 2, 3
_EPS = 1e-9


def _fill(bad: np.ndarray, values: F64, default: F64) -> F64:
    """Frames flagged ``bad`` take the nearest earlier good frame's value (or the first good
    one's, before any; ``default`` if there is none)."""
    if not bad.any():
        return values
    good = np.flatnonzero(~bad)
    if good.size == 0:
        return np.asarray(np.broadcast_to(default, values.shape).copy(), dtype=np.float64)
    idx = np.where(~bad, np.arange(len(bad)), 0)
    idx = np.maximum.accumulate(idx)
    idx = np.where(np.arange(len(bad)) < good[0], good[0], idx)
    return values[idx]


def root_frames(pos: F64) -> F64:
    """(T, 3, 3) root frames, columns (left, up, forward): left from the right to the left
    hip, up the pelvis-to-spine1 vector made normal to it, forward their cross product. A
    frame where the hips coincide or line up with the spine takes its predecessor's.

    >>> import numpy as np
    >>> pose = np.zeros((1, 22, 3))
    >>> pose[0, 1], pose[0, 2], pose[0, 3] = (0.1, 0, 0), (-0.1, 0, 0), (0, 0.1, 0)
    >>> root_frames(pose)[0]  # standing upright facing +Z: the identity
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    left = pos[:, _L_HIP] - pos[:, _R_HIP]
    up = pos[:, _SPINE] - pos[:, _PELVIS]
    nl = np.linalg.norm(left, axis=-1, keepdims=True)
    left = left / np.where(nl > _EPS, nl, 1.0)
    up = up - (up * left).sum(-1, keepdims=True) * left
    nu = np.linalg.norm(up, axis=-1, keepdims=True)
    up = up / np.where(nu > _EPS, nu, 1.0)
    bad = (nl[:, 0] <= _EPS) | (nu[:, 0] <= _EPS * max(1.0, float(np.max(nl, initial=0.0))))
    fwd = np.cross(left, up)
    frames = np.stack([left, up, fwd], axis=-1)
    return _fill(bad, frames, np.eye(3))


def dim_yaw(pos: F64) -> Tuple[F64, Any]:
    """Root yaw per frame about the clip's motion direction (unwrapped, smoothed), and the
    :class:`dirinv.MotionDirection` it used."""
    quat = matrix_to_quat(root_frames(pos))
    res = motion_direction(quat, method="auto", facing="z", lateral="x")
    phi = np.unwrap(np.asarray(yaw_angle(quat, res), dtype=np.float64))
    return gaussian_smooth(phi), res


def dim_place(pos: F64) -> Tuple[F64, F64, Any]:
    """The joints turned so that frame 0's (smoothed) yaw is 0, the yaws relative to it, and
    the motion direction."""
    phi, res = dim_yaw(pos)
    glob = rotate_y(np.float64(phi[0]), pos)
    return glob, phi - phi[0], res
