"""Feature sets for motion learning (GF, DIF, DIM), rotation encodings and exact reconstruction.

:func:`features` turns a :class:`dirinv.Motion` into the training features compared in
Ma et al. (PG 2019); :func:`reconstruct` integrates them back into a global trajectory.

The definitions, exactly, are the Notes of :func:`features` (``help(dirinv.features)``).
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from . import _core
from ._conventions import (
    Vector3,
    float_array,
    from_xyzw,
    parse_direction,
    parse_up,
    to_xyzw,
    up_index,
    wrap,
)
from ._direction import parse_direction_spec, resolve_direction
from ._files import atomic_savez, open_npz
from ._quat import multiply, rotate
from ._yaw import clearance as _clearance
from ._yaw import yaw_angle
from .motion import Motion

__all__ = [
    "Features",
    "Reconstruction",
    "features",
    "reconstruct",
    "sign_continuous",
    "quat_to_matrix",
    "matrix_to_quat",
    "quat_to_6d",
    "sixd_to_matrix",
    "sixd_to_quat",
]

PathLike = Union[str, Path]

KINDS = ("gf", "dif", "dim")
ROTATIONS = ("quat", "6d")
_FORMAT = "dirinv.Features/1"

# Which arrays each kind holds, in a fixed order (the order of Features.matrix()).
_PER_FRAME = ("root_height", "joint_pos", "joint_rot")
_NAMES = {
    "gf": ("root_height", "joint_pos", "joint_rot", "root_vel", "joint_vel"),
    "dif": ("root_height", "joint_pos", "joint_rot", "yaw_rate", "root_planar_vel", "joint_vel"),
    "dim": ("root_height", "joint_pos", "joint_rot", "yaw_rate", "root_planar_vel", "joint_vel"),
}

_CONVENTIONS = (
    "joint_rot: 'quat' = (x, y, z, w) quaternions, sign-continuous over time ('gf': global "
    "Q_tj, 'dif'/'dim': G_t Q_tj), '6d' = first two columns of the rotation matrix (Zhou et "
    "al. 2019), (R00, R10, R20, R01, R11, R21); joint_pos root-relative; velocities are "
    "forward differences (T-1 rows), in the invariant frame of frame t ('gf': world axes); "
    "yaw_rate[t] = "
    "wrap(theta[t] - theta[t+1]) / dt with theta = dirinv.yaw_angle (positive: "
    "counter-clockwise about +up); root_planar_vel components: (x, z) for up='y', (x, y) "
    "for up='z'; world forward reference +X; direction: the unit root-frame vector r whose "
    "yaw is removed; clearance: min over frames of arccos|g_t(r) . up|, radians (0 = a "
    "singular frame); frame_time in seconds; lengths in the file's units"
)


# ----------------------------------------------------------------------------- helpers


def _check_finite(arr: np.ndarray, name: str) -> None:
    """Raise ``ValueError`` naming the first non-finite row of ``arr`` (rows = last axis)."""
    bad = ~np.isfinite(arr).all(axis=-1)
    if bad.any():
        idx = tuple(int(i) for i in np.unravel_index(int(np.argmax(bad)), bad.shape))
        where = "[" + ", ".join(map(str, idx)) + "]" if idx else ""
        raise ValueError(f"{name}{where} is not finite (NaN or infinity).")


def _first_bad(mask: np.ndarray) -> str:
    idx = tuple(int(i) for i in np.unravel_index(int(np.argmax(mask)), mask.shape))
    return "[" + ", ".join(map(str, idx)) + "]" if idx else ""


def _yaw_rotation(theta: np.ndarray, up: str) -> np.ndarray:
    """``R_up(theta)`` as (x, y, z, w) quaternions, shape ``theta.shape + (4,)``, float64."""
    half = 0.5 * np.asarray(theta, dtype=np.float64)
    q = np.zeros(half.shape + (4,))
    q[..., up_index(up)[0]] = np.sin(half)
    q[..., 3] = np.cos(half)
    return q


def _conj(q: np.ndarray) -> np.ndarray:
    out = q.copy()
    out[..., :3] *= -1.0
    return out


# ----------------------------------------------------------------------------- rotations


def sign_continuous(quat: Any, axis: int = 0, *, scalar_first: bool = False) -> np.ndarray:
    """Flip quaternions ``q -> -q`` so that consecutive ones along ``axis`` never point apart.

    ``q`` and ``-q`` are the same rotation; a network fed raw quaternions sees a jump of
    length 2 wherever a file or an algorithm switches hemispheres. The first quaternion along
    ``axis`` is put in the ``w >= 0`` hemisphere, and each next one is ``q`` or ``-q``,
    whichever has a non-negative dot product with its (already fixed) predecessor. Values
    are not normalised; only signs change.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    axis : int
        The time axis among the batch axes (not the last, component axis).
    scalar_first : bool
        Layout: (w, x, y, z) if True, (x, y, z, w) if False (only used to find ``w``).

    Returns
    -------
    ndarray, same shape and dtype as ``quat``
        ``out[t] = +-quat[t]`` with ``dot(out[t], out[t+1]) >= 0`` along ``axis``.

    Raises
    ------
    ValueError
        Wrong trailing dimension, an ``axis`` out of range, non-finite rows.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = np.array([[0, 0, 0.1, 0.995], [0, 0, -0.2, -0.98], [0, 0, 0.3, 0.954]])
    >>> dirinv.sign_continuous(q)[:, 3].tolist()
    [0.995, 0.98, 0.954]
    """
    q = float_array(quat, "quat", 4)
    nb = q.ndim - 1
    if nb == 0 or not -nb <= axis < nb:
        raise ValueError(
            f"`axis` = {axis} is out of range for `quat` of shape {q.shape} "
            f"({nb} batch axes; the last axis holds the components)."
        )
    _check_finite(q, "quat")
    ax = axis % nb
    qm = np.moveaxis(q, ax, 0)
    if qm.shape[0] == 0:
        return q.copy()
    w = qm[0, ..., 0 if scalar_first else 3]
    first = np.where(w < 0, -1, 1).astype(np.int8)
    steps = np.where(np.einsum("...i,...i->...", qm[1:], qm[:-1]) < 0, -1, 1).astype(np.int8)
    signs = np.cumprod(np.concatenate([first[None], steps], axis=0), axis=0, dtype=np.int8)
    out = qm * signs[..., None].astype(q.dtype)
    return np.ascontiguousarray(np.moveaxis(out, 0, ax))


def quat_to_matrix(quat: Any, *, scalar_first: bool = False) -> np.ndarray:
    """Rotation matrices of (normalised) quaternions.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    scalar_first : bool
        (w, x, y, z) if True, (x, y, z, w) if False.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``R`` with ``R @ v`` = ``dirinv.rotate(quat, v)``; dtype of ``quat``.

    Raises
    ------
    ValueError
        Wrong trailing dimension, zero-norm or non-finite rows (the first is named).

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> np.round(dirinv.quat_to_matrix(z90), 12).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    q = to_xyzw(float_array(quat, "quat", 4), scalar_first)
    _check_finite(q, "quat")
    n = np.sqrt(np.einsum("...i,...i->...", q, q))
    if (n == 0).any():
        raise ValueError(f"quat{_first_bad(n == 0)} has zero norm.")
    q = q / n[..., None]
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3), dtype=q.dtype)
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quat(matrix: Any, *, scalar_first: bool = False) -> np.ndarray:
    """Unit quaternions (``w >= 0``) of rotation matrices (Shepperd's method, stable everywhere).

    Parameters
    ----------
    matrix : array_like, shape (..., 3, 3)
        Rotation matrices (orthonormal, determinant +1; not checked).
    scalar_first : bool
        Layout of the result.

    Returns
    -------
    ndarray, shape (..., 4)
        dtype of ``matrix`` (float32 or float64).

    Raises
    ------
    ValueError
        Wrong trailing shape or non-finite matrices.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> R = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]   # 90 deg about Z
    >>> np.round(dirinv.matrix_to_quat(R), 6).tolist()
    [0.0, 0.0, 0.707107, 0.707107]
    """
    m = np.asarray(matrix)
    if m.ndim < 2 or m.shape[-2:] != (3, 3):
        raise ValueError(f"Expected `matrix` to have shape (..., 3, 3), got {m.shape}.")
    m = float_array(m.reshape(m.shape[:-2] + (9,)), "matrix", 9)
    _check_finite(m, "matrix")
    m = m.reshape(m.shape[:-1] + (3, 3))
    diag = np.stack([m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], axis=-1)
    trace = diag.sum(axis=-1)
    choice = np.argmax(np.concatenate([diag, trace[..., None]], axis=-1), axis=-1)
    q = np.empty(m.shape[:-2] + (4,), dtype=m.dtype)
    # Largest of the trace: w is the big component.
    s = choice == 3
    q[s, 3] = 1 + trace[s]
    q[s, 0] = m[s, 2, 1] - m[s, 1, 2]
    q[s, 1] = m[s, 0, 2] - m[s, 2, 0]
    q[s, 2] = m[s, 1, 0] - m[s, 0, 1]
    for i in range(3):  # largest diagonal entry i: component i is the big one
        j, k = (i + 1) % 3, (i + 2) % 3
        s = choice == i
        q[s, i] = 1 - trace[s] + 2 * m[s, i, i]
        q[s, j] = m[s, j, i] + m[s, i, j]
        q[s, k] = m[s, k, i] + m[s, i, k]
        q[s, 3] = m[s, k, j] - m[s, j, k]
    q /= np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    q *= np.where(q[..., 3:] < 0, -1, 1).astype(q.dtype)
    return from_xyzw(q, scalar_first)


def quat_to_6d(quat: Any, *, scalar_first: bool = False) -> np.ndarray:
    """The continuous 6D rotation representation (Zhou et al., CVPR 2019) of quaternions.

    The first two columns of the rotation matrix, ``(R[:, 0], R[:, 1])`` concatenated:
    ``(R00, R10, R20, R01, R11, R21)``. Unlike quaternions (q ~ -q) or Euler angles it is
    continuous and one-to-one; :func:`sixd_to_quat` maps it (or a network's unnormalised
    prediction of it) back by Gram-Schmidt.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    scalar_first : bool

    Returns
    -------
    ndarray, shape (..., 6)
        dtype of ``quat``.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> np.round(dirinv.quat_to_6d(z90), 12).tolist()   # X -> Y, Y -> -X
    [0.0, 1.0, 0.0, -1.0, 0.0, 0.0]
    """
    r = quat_to_matrix(quat, scalar_first=scalar_first)
    return np.concatenate([r[..., :, 0], r[..., :, 1]], axis=-1)


def sixd_to_matrix(sixd: Any) -> np.ndarray:
    """Rotation matrices from 6D vectors by Gram-Schmidt (Zhou et al., CVPR 2019).

    With ``a1 = sixd[..., :3]``, ``a2 = sixd[..., 3:]``: ``b1 = a1 / |a1|``,
    ``b2 = normalise(a2 - (b1 . a2) b1)``, ``b3 = b1 x b2``; the columns of the result are
    ``b1, b2, b3``. Inputs need not be orthonormal (network outputs).

    Parameters
    ----------
    sixd : array_like, shape (..., 6)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        Wrong trailing dimension, non-finite rows, or rows whose two halves are zero or
        parallel (the first is named).

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> dirinv.sixd_to_matrix([2.0, 0, 0, 1.0, 3.0, 0]).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    d = float_array(sixd, "sixd", 6)
    _check_finite(d, "sixd")
    a1, a2 = d[..., :3], d[..., 3:]
    n1 = np.sqrt(np.einsum("...i,...i->...", a1, a1))
    if (n1 == 0).any():
        raise ValueError(f"sixd{_first_bad(n1 == 0)} has a zero first column.")
    b1 = a1 / n1[..., None]
    b2 = a2 - np.einsum("...i,...i->...", b1, a2)[..., None] * b1
    n2 = np.sqrt(np.einsum("...i,...i->...", b2, b2))
    n2ref = np.sqrt(np.einsum("...i,...i->...", a2, a2))
    bad = ~(n2 > 64 * np.finfo(d.dtype).eps * n2ref)
    if bad.any():
        raise ValueError(
            f"sixd{_first_bad(bad)}: the second column is zero or parallel to the first."
        )
    b2 = b2 / n2[..., None]
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-1)


def sixd_to_quat(sixd: Any, *, scalar_first: bool = False) -> np.ndarray:
    """Unit quaternions (``w >= 0``) from 6D vectors: :func:`sixd_to_matrix` then
    :func:`matrix_to_quat`.

    Parameters
    ----------
    sixd : array_like, shape (..., 6)
    scalar_first : bool
        Layout of the result.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = np.array([0.1, -0.2, 0.3, 0.9]); q /= np.linalg.norm(q)
    >>> bool(np.allclose(dirinv.sixd_to_quat(dirinv.quat_to_6d(q)), q))
    True
    """
    return matrix_to_quat(sixd_to_matrix(sixd), scalar_first=scalar_first)


# ----------------------------------------------------------------------------- features


def _encode(q: np.ndarray, rotation: str) -> np.ndarray:
    if rotation == "6d":
        return quat_to_6d(q)
    return sign_continuous(q, axis=0)


def _decode(r: np.ndarray, rotation: str) -> np.ndarray:
    if rotation == "6d":
        return sixd_to_quat(r)
    return r


def _parse_kind(kind: Any) -> str:
    if isinstance(kind, str) and kind.strip().lower() in KINDS:
        return kind.strip().lower()
    raise ValueError(f"Expected `kind` to be one of 'gf', 'dif', 'dim', got {kind!r}.")


def _parse_rotation(rotation: Any) -> str:
    if isinstance(rotation, str) and rotation.strip().lower() in ROTATIONS:
        return rotation.strip().lower()
    raise ValueError(f"Expected `rotation` to be 'quat' or '6d', got {rotation!r}.")


def _parse_dtype(dtype: Any, *arrays: np.ndarray) -> np.dtype:
    if dtype is None:
        if all(a.dtype == np.float32 for a in arrays):
            return np.dtype(np.float32)
        return np.dtype(np.float64)
    try:
        dt = np.dtype(dtype)
    except TypeError:
        raise TypeError(f"`dtype` must be float32, float64 or None, got {dtype!r}.") from None
    if dt not in (np.float32, np.float64):
        raise ValueError(f"`dtype` must be float32, float64 or None, got {dt}.")
    return dt


def _is_default(direction: Any) -> bool:
    """The default ``direction`` ("auto", or None) that GF and DIF ignore."""
    return direction is None or parse_direction_spec(direction) == "auto"


def _feature_direction(kind: str, direction: Any, motion: Motion) -> Optional[Vector3]:
    """The direction a feature kind uses: DIM resolves ``direction`` for the clip, DIF takes
    ``motion.facing`` (an explicit direction must equal it), GF none."""
    if kind == "dim":
        return resolve_direction("auto" if direction is None else direction, motion)
    if _is_default(direction):
        return tuple(motion.facing) if kind == "dif" else None
    facing = parse_direction(motion.facing, "facing")
    if kind == "dif" and np.allclose(
        resolve_direction(direction, motion), facing, rtol=0, atol=1e-12
    ):
        return facing
    other = "motion.facing" if kind == "dif" else "no direction"
    raise ValueError(
        f"kind={kind!r} uses {other}; got `direction`={direction!r}. Use kind='dim' "
        "for an explicit direction (or set motion.facing for DIF)."
    )


def _check_motion(motion: Any) -> None:
    if not isinstance(motion, Motion):
        hint = ""
        if isinstance(motion, (str, os.PathLike)):
            hint = " (a path: read it first with dirinv.read_motion(path))"
        elif isinstance(motion, np.ndarray) or isinstance(motion, (list, tuple)):
            hint = " (features need a skeleton, not just quaternions: build a dirinv.Motion)"
        raise TypeError(f"`motion` must be a dirinv.Motion, got {type(motion).__name__}{hint}.")


def features(
    motion: Any,
    direction: Any = "auto",
    kind: str = "dim",
    *,
    rotation: str = "quat",
    dtype: Any = None,
) -> Features:
    """Training features of a clip: global (GF), facing-invariant (DIF) or motion-direction
    invariant (DIM).

    The exact definitions are in the Notes below: root height,
    root-relative joint positions, joint rotations, joint velocities and, for DIF/DIM, the
    root's yaw rate and planar velocity, all in the invariant frame ``G_t = R_up(theta_t)``
    with ``theta_t = dirinv.yaw_angle(root_quat[t], r)``. :func:`reconstruct` integrates
    them back exactly.

    Parameters
    ----------
    motion : Motion
    direction : str, array_like of shape (3,), or MotionDirection
        DIM only: the root-frame direction ``r``, any value of the one direction table
        (:mod:`dirinv._direction`): "auto" (default) asks :func:`dirinv.motion_direction`
        for the clip's motion direction, "exact"/"grid" for that search's answer; an axis
        name ("z", "-x"), "facing"/"lateral" or any non-zero 3-vector is used as given.
        DIF always uses ``motion.facing`` and GF no direction: for those, leave the default
        (``"auto"`` or None; DIF also accepts "facing" or ``motion.facing`` itself).
    kind : {"dim", "dif", "gf"}
    rotation : {"quat", "6d"}, keyword-only
        Joint rotation encoding: sign-continuous (x, y, z, w) quaternions, or the 6D
        representation of Zhou et al. (CVPR 2019).
    dtype : {None, float32, float64}, keyword-only
        Output dtype; None keeps the motion's (float32 only if ``root_pos`` and ``local_quat``
        both are). The computation runs in float64 either way.

    Returns
    -------
    Features
        Named arrays (``features["joint_pos"]``) and metadata: kind, direction, its minimum
        clearance over the clip, up, frame time, joint names, the skeleton and the first
        frame's yaw and root position (``start_yaw``, ``start_root_pos``).

    Raises
    ------
    ValueError
        Unknown ``kind``/``rotation``/``dtype``, a bad ``direction``, an explicit direction
        with kind "dif" or "gf", a motion without frames.
    TypeError
        ``motion`` is not a Motion.

    Notes
    -----
    Notation: ``T`` frames ``t = 0 .. T-1``, ``J`` joints, ``dt = motion.frame_time``; ``p_t`` the
    root position, ``g_t`` the root orientation, ``P_tj`` / ``Q_tj`` the global joint positions /
    rotations by forward kinematics; ``up`` the world vertical (index ``u``: 1 for "y", 2 for
    "z"), ``h`` the two horizontal components (Y-up: x, z; Z-up: x, y).

    For DIF and DIM, ``theta_t = dirinv.yaw_angle(g_t, r, up=up)`` is the yaw-removing angle of
    frame ``t`` about the direction ``r`` (DIF: ``r = motion.facing``; DIM: the motion direction)
    and ``G_t = R_up(theta_t)`` the rotation by ``theta_t`` about +up (:func:`dirinv.yaw_quat`),
    which maps world vectors into the invariant frame. ``psi_t = -theta_t`` is the root's yaw
    (heading of ``g_t(r)`` relative to ``r``, counter-clockwise about +up).

    Feature arrays (per-frame ones have ``T`` rows, velocities are forward differences from frame
    ``t`` to ``t + 1`` and have ``T - 1`` rows, expressed in the frame of ``t``):

    ===================  ==========  ===========================================================
    name                 shape       kind "dif" / "dim"                 kind "gf" (acRNN)
    ===================  ==========  ===========================================================
    ``root_height``      (T,)        ``p_t[u]``                         same
    ``joint_pos``        (T, J, 3)   ``G_t (P_tj - p_t)``               ``P_tj - p_t`` (world axes)
    ``joint_rot``        (T, J, R)   ``G_t Q_tj``                       ``Q_tj``
    ``joint_vel``        (T-1, J, 3) ``G_t (P_t+1,j - P_tj) / dt``      ``(P_t+1,j - P_tj) / dt``
    ``yaw_rate``         (T-1,)      ``wrap(theta_t - theta_t+1) / dt`` --
    ``root_planar_vel``  (T-1, 2)    ``[G_t (p_t+1 - p_t) / dt][h]``    --
    ``root_vel``         (T-1, 3)    --                                 ``(p_t+1 - p_t) / dt``
    ===================  ==========  ===========================================================

    ``wrap`` maps to (-pi, pi], so ``yaw_rate`` is the derivative of the *unwrapped* yaw ``psi``
    in rad/s (positive: turning counter-clockwise about +up) as long as the root turns by less
    than pi per frame; reconstruction is exact regardless (modulo 2 pi). Joint rotations are
    (x, y, z, w) quaternions made sign-continuous over time (:func:`sign_continuous`: the first
    frame has ``w >= 0``, then no q / -q flips), ``R = 4``, or the continuous 6D representation
    of Zhou et al. (CVPR 2019, :func:`quat_to_6d`), ``R = 6``. Row 0 of ``joint_pos`` (the root
    itself) is zero and row 0 of ``joint_rot`` is the root's invariant orientation
    ``G_t g_t = dirinv.canonicalize(g_t, r)``.

    Reconstruction (:func:`reconstruct`) inverts these definitions exactly, given the first
    frame's yaw ``theta_0`` and horizontal root position::

        theta_t+1 = theta_t - yaw_rate[t] * dt
        p_t+1[h]  = p_t[h] + [G_t^-1 (root_planar_vel[t] as a horizontal 3-vector)][h] * dt
        p_t[u]    = root_height[t]
        P_tj      = p_t + G_t^-1 joint_pos[t, j],      Q_tj = G_t^-1 joint_rot[t, j]

    Everything is computed in float64 and returned in the motion's dtype (float32 only when both
    ``root_pos`` and ``local_quat`` are float32) or the ``dtype`` asked for.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> T = 5
    >>> m = dirinv.Motion(["root", "head"], [-1, 0], [[0, 0, 0], [0, 0.5, 0]], 0.1, "y",
    ...                   np.c_[np.arange(T) * 0.1, np.ones(T), np.zeros(T)],
    ...                   np.tile([0.0, 0, 0, 1], (T, 2, 1)))
    >>> f = dirinv.features(m, direction="z", kind="dim")
    >>> f["root_planar_vel"][0].round(12).tolist(), f["joint_pos"].shape
    ([1.0, 0.0], (5, 2, 3))
    >>> r = dirinv.reconstruct(f)
    >>> bool(np.allclose(r.global_positions, m.global_positions(), atol=1e-12))
    True
    """
    _check_motion(motion)
    kind = _parse_kind(kind)
    rotation = _parse_rotation(rotation)
    root_pos_in = np.asarray(motion.root_pos)
    out_dtype = _parse_dtype(dtype, root_pos_in, np.asarray(motion.local_quat))
    T = motion.num_frames
    if T == 0:
        raise ValueError("`motion` has no frames.")
    d = _feature_direction(kind, direction, motion)
    up = parse_up(motion.up)
    ui, hi = up_index(up)
    dt = float(motion.frame_time)

    m64 = dataclasses.replace(
        motion,
        root_pos=np.asarray(motion.root_pos, dtype=np.float64),
        local_quat=np.asarray(motion.local_quat, dtype=np.float64),
    )
    gq = m64.global_quat()
    pos = m64.global_positions(gq)
    root_pos = m64.root_pos
    root_q = gq[:, 0]
    rel = pos - root_pos[:, None]
    vel = np.diff(pos, axis=0) / dt
    root_vel = np.diff(root_pos, axis=0) / dt

    arrays: Dict[str, np.ndarray] = {"root_height": root_pos[:, ui].copy()}
    if kind == "gf":
        clear = math.nan
        start_yaw = math.nan
        arrays["joint_pos"] = rel
        arrays["joint_rot"] = _encode(gq, rotation)
        arrays["root_vel"] = root_vel
        arrays["joint_vel"] = vel
    else:
        assert d is not None
        theta = np.asarray(yaw_angle(root_q, d, up=up), dtype=np.float64).reshape(T)
        clear = float(np.min(_clearance(root_q, d, up=up)))
        start_yaw = float(theta[0])
        g = _yaw_rotation(theta, up)
        arrays["joint_pos"] = rotate(g[:, None], rel)
        arrays["joint_rot"] = _encode(multiply(g[:, None], gq), rotation)
        arrays["yaw_rate"] = wrap(theta[:-1] - theta[1:]) / dt
        arrays["root_planar_vel"] = rotate(g[:-1], root_vel)[:, list(hi)]
        arrays["joint_vel"] = rotate(g[:-1, None], vel)

    arrays = {k: np.ascontiguousarray(arrays[k], dtype=out_dtype) for k in _NAMES[kind]}
    return Features(
        kind=kind,
        arrays=arrays,
        frame_time=dt,
        up=up,
        joint_names=list(motion.joint_names),
        rotation=rotation,
        direction=d,
        clearance=clear,
        parents=np.asarray(motion.parents, dtype=np.int64).copy(),
        offsets=np.asarray(motion.offsets, dtype=np.float64).copy(),
        facing=tuple(motion.facing),
        lateral=tuple(getattr(motion, "lateral", (0.0, 0.0, 1.0))),
        start_yaw=start_yaw,
        start_root_pos=root_pos[0].copy(),
        name=str(getattr(motion, "name", "")),
        source=str(getattr(motion, "source", "")),
    )


def _version() -> str:
    return str(_core.__version__)


@dataclasses.dataclass(eq=False)
class Features:
    """Named feature arrays of one clip and the metadata to interpret and invert them.

    Built by :func:`features`; the arrays and their definitions are listed in the module
    docstring of :func:`dirinv.features` (Notes). Index it like a dict (``f["yaw_rate"]``,
    ``"joint_vel" in f``, ``f.names``).

    Attributes
    ----------
    kind : {"gf", "dif", "dim"}
    arrays : dict of str to ndarray
        The feature arrays, float32 or float64 (all the same dtype).
    frame_time : float
        ``dt``, seconds per frame.
    up : {"y", "z"}
    joint_names : list of str
    rotation : {"quat", "6d"}
        Encoding of ``joint_rot``.
    direction : tuple of 3 floats or None
        The root-frame direction ``r`` used (unit); None for GF.
    clearance : float
        ``min_t dirinv.clearance(root_quat[t], direction)`` in radians (NaN for GF): how
        close the clip comes to a singular frame of this direction.
    parents, offsets : ndarray
        The skeleton (for :meth:`Reconstruction.to_motion`).
    facing, lateral : tuple of 3 floats
        The motion's facing and side axes.
    start_yaw : float
        ``theta_0``, the first frame's yaw angle (NaN for GF); not a feature, only metadata
        for :func:`reconstruct`.
    start_root_pos : ndarray, shape (3,)
        The first frame's root position.
    name, source, version : str
        Clip name, source file, dirinv version that wrote the features.
    """

    kind: str
    arrays: Dict[str, np.ndarray]
    frame_time: float
    up: str
    joint_names: List[str]
    rotation: str = "quat"
    direction: Optional[Tuple[float, float, float]] = None
    clearance: float = math.nan
    parents: Optional[np.ndarray] = None
    offsets: Optional[np.ndarray] = None
    facing: Tuple[float, float, float] = (1.0, 0.0, 0.0)
    lateral: Tuple[float, float, float] = (0.0, 0.0, 1.0)
    start_yaw: float = math.nan
    start_root_pos: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    name: str = ""
    source: str = ""
    version: str = dataclasses.field(default_factory=_version)

    def __post_init__(self) -> None:
        self.kind = _parse_kind(self.kind)
        self.rotation = _parse_rotation(self.rotation)
        self.up = parse_up(self.up)
        self.frame_time = float(self.frame_time)
        self.joint_names = [str(n) for n in self.joint_names]
        self.arrays = {str(k): np.asarray(v) for k, v in self.arrays.items()}
        if self.direction is not None:
            self.direction = parse_direction(self.direction)
        self.clearance = float(self.clearance)
        self.start_yaw = float(self.start_yaw)
        self.start_root_pos = np.asarray(self.start_root_pos, dtype=np.float64).reshape(3)
        self.facing = parse_direction(self.facing, "facing")
        self.lateral = parse_direction(self.lateral, "lateral")

    # ------------------------------------------------------------------ mapping
    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.arrays[name]
        except KeyError:
            raise KeyError(
                f"No feature {name!r} in {self.kind!r} features; available: "
                f"{', '.join(self.arrays)}."
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self.arrays

    @property
    def names(self) -> List[str]:
        """The feature array names, in a fixed order."""
        return list(self.arrays)

    @property
    def num_frames(self) -> int:
        """T (per-frame arrays have T rows, velocities T - 1)."""
        return int(self.arrays["root_height"].shape[0])

    @property
    def dtype(self) -> np.dtype:
        """dtype of the arrays."""
        return self.arrays["root_height"].dtype

    @property
    def conventions(self) -> str:
        """The conventions of the arrays, in words (also saved with :meth:`save`)."""
        return f"kind={self.kind!r}; up={self.up!r}; rotation={self.rotation!r}; " + _CONVENTIONS

    def matrix(self) -> Tuple[np.ndarray, List[str]]:
        """All arrays as one (T - 1, D) matrix and its column names.

        Frames 0 .. T-2 (those that have velocities) of the per-frame arrays, then the
        velocities, each flattened per frame, in the order of :attr:`names`. Column names
        read ``"joint_pos[3].y"`` (joint 3's component 1) and so on.

        Examples
        --------
        >>> import numpy as np, dirinv
        >>> m = dirinv.Motion(["root"], [-1], [[0, 0, 0]], 0.1, "y", np.zeros((3, 3)),
        ...                   np.tile([0.0, 0, 0, 1], (3, 1, 1)))
        >>> X, cols = dirinv.features(m, "z").matrix()
        >>> X.shape, cols[:2]
        ((2, 14), ['root_height', 'joint_pos[0].x'])
        """
        n = max(self.num_frames - 1, 0)
        blocks, cols = [], []
        comp = {3: "xyz", 4: "xyzw", 6: ("c0x", "c0y", "c0z", "c1x", "c1y", "c1z")}
        horiz = ("x", "z") if self.up == "y" else ("x", "y")
        for name, a in self.arrays.items():
            a = a[:n]
            blocks.append(a.reshape(n, -1))
            if a.ndim == 1:
                cols.append(name)
            elif a.ndim == 2:
                labels = horiz if name == "root_planar_vel" else comp[a.shape[1]]
                cols.extend(f"{name}.{c}" for c in labels)
            else:
                for j in range(a.shape[1]):
                    cols.extend(f"{name}[{j}].{c}" for c in comp[a.shape[2]])
        return np.concatenate(blocks, axis=1), cols

    @classmethod
    def from_matrix(cls, matrix: Any, like: Features) -> Features:
        """Features from an (N, D) matrix laid out as :meth:`matrix` (e.g. a model's output).

        Every array gets N rows, velocities included (row ``t`` holds the velocity from frame
        ``t`` to ``t + 1``; :func:`reconstruct` ignores the last one). Metadata (kind,
        rotation, direction, skeleton, start) are copied from ``like``.

        Parameters
        ----------
        matrix : array_like, shape (N, D)
            float32 or float64; D must match ``like.matrix()``.
        like : Features
            Features of the same kind, rotation and skeleton.

        Returns
        -------
        Features

        Examples
        --------
        >>> import numpy as np, dirinv
        >>> m = dirinv.Motion(["root"], [-1], [[0, 0, 0]], 0.1, "y",
        ...                   np.c_[np.arange(4) * 0.1, np.ones(4), np.zeros(4)],
        ...                   np.tile([0.0, 0, 0, 1], (4, 1, 1)))
        >>> f = dirinv.features(m, "z")
        >>> g = dirinv.Features.from_matrix(f.matrix()[0], like=f)
        >>> dirinv.reconstruct(g).root_pos[:, 0].round(12).tolist()
        [0.0, 0.1, 0.2]
        """
        if not isinstance(like, Features):
            raise TypeError(f"`like` must be a dirinv.Features, got {type(like).__name__}.")
        x = np.asarray(matrix)
        if x.dtype not in (np.float32, np.float64):
            x = x.astype(np.float64)
        widths = [int(np.prod(a.shape[1:], dtype=np.int64)) for a in like.arrays.values()]
        if x.ndim != 2 or x.shape[1] != sum(widths):
            raise ValueError(
                f"Expected `matrix` to have shape (N, {sum(widths)}) for these features, "
                f"got {x.shape}."
            )
        arrays, col = {}, 0
        for (name, a), w in zip(like.arrays.items(), widths):
            arrays[name] = np.ascontiguousarray(x[:, col : col + w].reshape((-1,) + a.shape[1:]))
            col += w
        return dataclasses.replace(like, arrays=arrays)

    # ------------------------------------------------------------------ npz
    def to_dict(self) -> Dict[str, Any]:
        """Arrays and metadata as a flat dict of NumPy values (what :meth:`save` writes).

        The feature arrays keep their names; ``"features"`` lists them. Metadata: format,
        kind, rotation, direction (NaN for GF), clearance, up, frame_time, joint_names,
        parents, offsets, facing, lateral, start_yaw, start_root_pos, conventions, name,
        source, version.
        """
        out: Dict[str, Any] = {
            "format": np.array(_FORMAT),
            "features": np.array(self.names),
            "kind": np.array(self.kind),
            "rotation": np.array(self.rotation),
            "direction": np.array(self.direction if self.direction is not None else [np.nan] * 3),
            "clearance": np.array(self.clearance),
            "up": np.array(self.up),
            "frame_time": np.array(self.frame_time),
            "joint_names": np.array(self.joint_names, dtype=str),
            "parents": np.asarray(
                self.parents if self.parents is not None else np.zeros(0), np.int64
            ),
            "offsets": np.asarray(
                self.offsets if self.offsets is not None else np.zeros((0, 3)), np.float64
            ),
            "facing": np.array(self.facing),
            "lateral": np.array(self.lateral),
            "start_yaw": np.array(self.start_yaw),
            "start_root_pos": self.start_root_pos,
            "conventions": np.array(self.conventions),
            "name": np.array(self.name),
            "source": np.array(self.source),
            "version": np.array(self.version),
        }
        for k, v in self.arrays.items():
            if k in out:
                raise ValueError(f"Feature name {k!r} collides with a metadata field.")
            out[k] = v
        return out

    def save(self, path: PathLike) -> Path:
        """Write to ``path`` (``.npz``, compressed) atomically; returns the path written."""

        return atomic_savez(path, **self.to_dict())

    @classmethod
    def load(cls, path: PathLike) -> Features:
        """Read features written by :meth:`save`."""

        with open_npz(path, "Features") as z:
            if "format" not in z or str(z["format"]) != _FORMAT:
                raise ValueError(f"{path}: not a dirinv Features file (no format {_FORMAT!r}).")
            direction = z["direction"]
            parents = z["parents"]
            return cls(
                kind=str(z["kind"]),
                arrays={str(k): z[str(k)] for k in z["features"]},
                frame_time=float(z["frame_time"]),
                up=str(z["up"]),
                joint_names=[str(s) for s in z["joint_names"]],
                rotation=str(z["rotation"]),
                direction=None if np.isnan(direction).any() else tuple(direction.tolist()),
                clearance=float(z["clearance"]),
                parents=parents if parents.size else None,
                offsets=z["offsets"] if parents.size else None,
                facing=tuple(z["facing"].tolist()),
                lateral=tuple(z["lateral"].tolist()),
                start_yaw=float(z["start_yaw"]),
                start_root_pos=z["start_root_pos"],
                name=str(z["name"]),
                source=str(z["source"]),
                version=str(z["version"]),
            )

    def __repr__(self) -> str:
        d = (
            "None"
            if self.direction is None
            else "(" + ", ".join(f"{c:.4g}" for c in self.direction) + ")"
        )
        return (
            f"Features({self.kind!r}, {self.name!r}, frames={self.num_frames}, "
            f"joints={len(self.joint_names)}, rotation={self.rotation!r}, direction={d}, "
            f"clearance={self.clearance:.4g}, dtype={self.dtype})"
        )


# ----------------------------------------------------------------------------- reconstruct


@dataclasses.dataclass(eq=False)
class Reconstruction:
    """The global trajectory integrated back from :class:`Features` by :func:`reconstruct`.

    Attributes
    ----------
    root_pos : ndarray, shape (T, 3)
    yaw : ndarray, shape (T,) or None
        ``theta_t`` in (-pi, pi] (the convention of :func:`dirinv.yaw_angle`; the root's
        heading is ``-theta_t``); None for GF.
    global_positions : ndarray, shape (T, J, 3)
    global_quat : ndarray, shape (T, J, 4)
        (x, y, z, w); ``global_quat[:, 0]`` is the root orientation.
    features : Features
        What was integrated (its skeleton serves :meth:`to_motion`).
    """

    root_pos: np.ndarray
    yaw: Optional[np.ndarray]
    global_positions: np.ndarray
    global_quat: np.ndarray
    features: Features

    @property
    def root_quat(self) -> np.ndarray:
        """Root orientations, (T, 4), (x, y, z, w)."""
        return self.global_quat[:, 0]

    def __repr__(self) -> str:
        T, J = self.global_positions.shape[:2]
        return (
            f"Reconstruction({self.features.name!r}, frames={T}, joints={J}, "
            f"kind={self.features.kind!r}, dtype={self.root_pos.dtype})"
        )

    def to_motion(self) -> Any:
        """A :class:`dirinv.Motion` with the features' skeleton and the reconstructed root
        trajectory and rotations (local rotations ``Q_parent^-1 Q_j``)."""

        f = self.features
        if f.parents is None or f.offsets is None:
            raise ValueError("These features carry no skeleton (parents, offsets).")
        gq = np.asarray(self.global_quat, dtype=np.float64)
        local = np.empty_like(gq)
        local[:, 0] = gq[:, 0]
        for j in range(1, gq.shape[1]):
            local[:, j] = multiply(_conj(gq[:, f.parents[j]]), gq[:, j])
        dt = self.global_quat.dtype
        return Motion(
            joint_names=f.joint_names,
            parents=f.parents,
            offsets=f.offsets,
            frame_time=f.frame_time,
            up=f.up,
            root_pos=self.root_pos,
            local_quat=local.astype(dt, copy=False),
            facing=f.facing,
            lateral=f.lateral,
            name=f.name,
            source=f.source,
        )


def _need_direction(f: Features) -> Tuple[float, float, float]:
    if f.direction is None:
        raise ValueError(
            "These features carry no `direction`: give `initial` as {'yaw': ..., 'root_pos': "
            "...} instead of a root orientation."
        )
    return f.direction


def _initial_state(f: Features, initial: Any, ui: int) -> Tuple[float, np.ndarray]:
    """(theta_0, root position at frame 0 (3,)) from ``initial``."""
    gf = f.kind == "gf"
    if initial is None:
        yaw0 = 0.0 if gf or not math.isfinite(f.start_yaw) else f.start_yaw
        return yaw0, f.start_root_pos.copy()
    if isinstance(initial, str):
        if initial.strip().lower() == "origin":
            return 0.0, np.zeros(3)
        raise ValueError(
            f"Expected `initial` to be None, 'origin', a Motion or a dict, got {initial!r}."
        )
    if isinstance(initial, Motion):
        if initial.num_frames == 0:
            raise ValueError("`initial` (a Motion) has no frames.")
        pos0 = np.asarray(initial.root_pos[0], dtype=np.float64)
        if gf:
            return 0.0, pos0
        q0 = np.asarray(initial.root_quat[0], dtype=np.float64)
        return float(yaw_angle(q0, _need_direction(f), up=f.up)), pos0
    if isinstance(initial, dict):
        unknown = set(initial) - {"yaw", "root_quat", "root_pos"}
        if unknown:
            raise ValueError(
                f"Unknown keys in `initial`: {sorted(unknown)}; expected 'yaw' or "
                "'root_quat', and 'root_pos'."
            )
        if "yaw" in initial and "root_quat" in initial:
            raise ValueError("Give `initial['yaw']` or `initial['root_quat']`, not both.")
        yaw0 = 0.0
        if "yaw" in initial:
            yaw0 = float(initial["yaw"])
        elif "root_quat" in initial and not gf:
            q0 = float_array(initial["root_quat"], "initial['root_quat']", 4)
            if q0.shape != (4,):
                raise ValueError(
                    f"Expected `initial['root_quat']` to have shape (4,), got {q0.shape}."
                )
            yaw0 = float(yaw_angle(q0, _need_direction(f), up=f.up))
        pos0 = np.zeros(3)
        if "root_pos" in initial:
            p = np.asarray(initial["root_pos"], dtype=np.float64).reshape(-1)
            if p.shape == (2,):
                pos0[list(up_index(f.up)[1])] = p
            elif p.shape == (3,):
                pos0 = p
            else:
                raise ValueError(
                    "Expected `initial['root_pos']` to have 3 (or 2 horizontal) entries, "
                    f"got shape {p.shape}."
                )
        if not (math.isfinite(yaw0) and np.isfinite(pos0).all()):
            raise ValueError("`initial` must be finite.")
        return yaw0, pos0
    raise TypeError(
        f"`initial` must be None, 'origin', a Motion or a dict, got {type(initial).__name__}."
    )


def _checked_arrays(f: Features) -> Dict[str, np.ndarray]:
    """The arrays :func:`reconstruct` needs, float64, velocities cut to T - 1 rows."""
    a = {}
    for name in _NAMES[f.kind]:
        if name not in f.arrays:
            raise ValueError(f"`features` ({f.kind!r}) lacks the array {name!r}.")
        a[name] = np.asarray(f.arrays[name], dtype=np.float64)
    T = a["root_height"].shape[0] if a["root_height"].ndim else 0
    if a["root_height"].ndim != 1 or T == 0:
        raise ValueError(
            f"Expected features['root_height'] to have shape (T,) with T >= 1, got "
            f"{a['root_height'].shape}."
        )
    J = len(f.joint_names)
    R = 6 if f.rotation == "6d" else 4
    tails = {
        "joint_pos": (J, 3),
        "joint_rot": (J, R),
        "joint_vel": (J, 3),
        "yaw_rate": (),
        "root_planar_vel": (2,),
        "root_vel": (3,),
    }
    for name, arr in a.items():
        if name in _PER_FRAME:
            ok = [(T,) + tails.get(name, ())]
        else:  # velocities: T - 1 rows, or T (the last row, from a matrix(), is unused)
            ok = [(T - 1,) + tails[name], (T,) + tails[name]]
        if arr.shape not in ok:
            want = " or ".join(str(s) for s in ok)
            raise ValueError(f"Expected features[{name!r}] to have shape {want}, got {arr.shape}.")
        if name not in _PER_FRAME:
            a[name] = arr[: T - 1]
        if not np.isfinite(arr).all():
            raise ValueError(f"features[{name!r}] has non-finite values.")
    return a


def reconstruct(features: Features, initial: Any = None) -> Reconstruction:
    """Integrate features back into the global root trajectory, joint positions and rotations.

    DIF/DIM: ``theta_t+1 = theta_t - yaw_rate[t] dt``; the root moves horizontally by
    ``G_t^-1 root_planar_vel[t] dt``, its height is ``root_height``; joints are placed at
    ``p_t + G_t^-1 joint_pos[t, j]`` and rotated by ``G_t^-1 joint_rot[t, j]``. GF: the root
    moves by the horizontal part of ``root_vel[t] dt``; positions and rotations are already in
    world axes. In float64 this reproduces the source clip's ``global_positions()`` to ~1e-12 m
    (rounding accumulates over the frames: ~1e-11 after thousands of frames).

    Parameters
    ----------
    features : Features
    initial : None, "origin", Motion or dict
        The first frame's yaw angle ``theta_0`` (convention of :func:`dirinv.yaw_angle`) and
        root position (only its horizontal part is used; the height comes from the features):

        - None: the values recorded from the source clip (``features.start_yaw``,
          ``features.start_root_pos``), so the round trip reproduces the clip itself;
        - "origin": ``theta_0 = 0`` at the horizontal origin (the canonical start);
        - a Motion: its first frame (``yaw_angle(root_quat[0], features.direction)``,
          ``root_pos[0]``), e.g. the original clip;
        - a dict with ``"root_pos"`` (3, or 2 horizontal components) and either ``"yaw"``
          (theta_0, radians) or ``"root_quat"`` (x, y, z, w); missing entries are 0 / identity.

        GF features ignore the yaw.

    Returns
    -------
    Reconstruction
        ``root_pos`` (T, 3), ``yaw`` (T,) (None for GF), ``global_positions`` (T, J, 3),
        ``global_quat`` (T, J, 4), in the features' dtype; ``to_motion()``.

    Raises
    ------
    ValueError
        Missing or mis-shaped arrays, non-finite values, a bad ``initial``.
    TypeError
        ``features`` is not a Features object.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> T = 4
    >>> m = dirinv.Motion(["root"], [-1], [[0, 0, 0]], 0.5, "y",
    ...                   np.c_[np.arange(T), np.ones(T), np.zeros(T)],
    ...                   np.tile([0.0, 0, 0, 1], (T, 1, 1)))
    >>> r = dirinv.reconstruct(dirinv.features(m, "z"), initial={"root_pos": [5.0, 0, 0]})
    >>> r.root_pos[:, 0].tolist()
    [5.0, 6.0, 7.0, 8.0]
    """
    if not isinstance(features, Features):
        raise TypeError(f"`features` must be a dirinv.Features, got {type(features).__name__}.")
    f = features
    a = _checked_arrays(f)
    up = f.up
    ui, hi = up_index(up)
    hl = list(hi)
    dt = f.frame_time
    yaw0, pos0 = _initial_state(f, initial, ui)
    T = a["root_height"].shape[0]

    root_pos = np.empty((T, 3))
    root_pos[:, ui] = a["root_height"]
    joint_rot = _decode(a["joint_rot"], f.rotation)
    if f.kind == "gf":
        yaw = None
        steps = a["root_vel"][:, hl] * dt
        rel = a["joint_pos"]
        gq = joint_rot
    else:
        theta = np.empty(T)
        theta[0] = yaw0
        theta[1:] = yaw0 - np.cumsum(a["yaw_rate"] * dt)
        inv = _yaw_rotation(-theta, up)
        v = np.zeros((T - 1, 3))
        v[:, hl] = a["root_planar_vel"]
        steps = rotate(inv[:-1], v)[:, hl] * dt
        rel = rotate(inv[:, None], a["joint_pos"])
        gq = multiply(inv[:, None], joint_rot)
        yaw = wrap(theta)
    root_pos[0, hl] = pos0[hl]
    root_pos[1:, hl] = pos0[hl] + np.cumsum(steps, axis=0)
    glob = root_pos[:, None] + rel

    dtype = f.dtype
    return Reconstruction(
        root_pos=root_pos.astype(dtype, copy=False),
        yaw=None if yaw is None else yaw.astype(dtype, copy=False),
        global_positions=glob.astype(dtype, copy=False),
        global_quat=np.asarray(gq).astype(dtype, copy=False),
        features=f,
    )
