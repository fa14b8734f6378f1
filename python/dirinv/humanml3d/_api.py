"""The entry points of :mod:`dirinv.humanml3d` (its docstring describes the layout and the
two modes): :func:`features` and :func:`recover_joints`."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from .._conventions import float_array
from ._dim import dim_yaw
from ._layout import WIDTH
from ._recover import recover_positions
from ._skeleton import JOINT_NAMES, LEG_BONES, NUM_JOINTS, TARGET_LENGTHS

__all__ = ["MODES", "features", "recover_joints"]

#: The two feature modes.
MODES = ("legacy", "dim")


def _joints(joints: Any) -> np.ndarray:
    arr = float_array(joints, "joints", 3)
    if arr.ndim != 3 or arr.shape[1] != NUM_JOINTS:
        hint = " (HumanML3D's 22 SMPL joints)" if arr.ndim == 3 else ""
        raise ValueError(f"Expected `joints` of shape (T, 22, 3){hint}, got {arr.shape}.")
    if arr.shape[0] < 2:
        raise ValueError(
            f"`joints` has {arr.shape[0]} frame(s): HumanML3D features need at least 2 "
            "(T frames give T - 1 vectors)."
        )
    if np.isfinite(arr).all():
        return arr
    bad = ~np.isfinite(arr).all(axis=-1)
    if bad.any():
        t, j = np.argwhere(bad)[0]
        raise ValueError(f"joints[{t}, {j}] ({JOINT_NAMES[j]}) is not finite: {arr[t, j].tolist()}")
    return arr


def features(
    joints: Any,
    *,
    mode: str = "legacy",
    feet_threshold: float = 0.002,
    target_lengths: Any = None,
) -> np.ndarray:
    """HumanML3D's 263-dimensional feature vectors of a clip of 22 joint positions.

    Parameters
    ----------
    joints : array_like, shape (T, 22, 3)
        Joint positions, SMPL order (:data:`JOINT_NAMES`), metres, Y-up (HumanML3D's
        ``joints/*.npy``), T >= 2, finite. Any scale and placement: the clip is put on
        HumanML3D's target skeleton, on the floor, at the origin, facing +Z.
    mode : {"legacy", "dim"}
        "legacy": HumanML3D's ``process_file`` (its existing Mean/Std and models apply).
        "dim": the root yaw about the clip's motion direction, defined on every frame
        (cartwheels, rolls, lying down); see the module docstring for the differences.
    feet_threshold : float
        Squared displacement per frame (m^2) below which a foot joint is in contact.
    target_lengths : array_like, shape (22,), optional
        Bone lengths of the target skeleton, metres (joint j's bone from its parent, 0 for
        the pelvis); default :data:`TARGET_LENGTHS`, HumanML3D's (clip 000021).
        :func:`dirinv.humanml3d.build` passes those of the corpus' own 000021
        (:func:`target_lengths_of`).

    Returns
    -------
    ndarray, shape (T - 1, 263)
        float32 for float32 input, float64 otherwise; the layout of :data:`LAYOUT`.

    Raises
    ------
    ValueError
        Wrong shape (named, e.g. (T, 21, 3)), fewer than 2 frames, a non-finite joint (its
        frame and name), an unknown ``mode``, a negative ``feet_threshold``, target lengths
        that are not 22 finite numbers >= 0 with a leg (bones 5 and 8) longer than 0.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import humanml3d
    >>> rng = np.random.default_rng(0)
    >>> joints = np.cumsum(rng.normal(scale=0.1, size=(30, 22, 3)), axis=0)
    >>> humanml3d.features(joints).shape
    (29, 263)
    >>> humanml3d.features(joints.astype(np.float32), mode="dim").dtype
    dtype('float32')
    """
    arr = _joints(joints)
    if mode not in MODES:
        raise ValueError(f"`mode` must be 'legacy' or 'dim', got {mode!r}")
    thr = float(feet_threshold)
    if not thr >= 0.0:
        raise ValueError(f"`feet_threshold` must be >= 0, got {feet_threshold!r}")
    lengths = _lengths(target_lengths)
    j64 = np.ascontiguousarray(arr, dtype=np.float64)
    vecs = _features64(j64, mode, thr, lengths)
    return vecs.astype(arr.dtype, copy=False)


def _lengths(target_lengths: Any) -> np.ndarray:
    if target_lengths is None:
        return TARGET_LENGTHS
    a = np.ascontiguousarray(target_lengths, dtype=np.float64)
    if a.shape != (NUM_JOINTS,) or not np.isfinite(a).all() or (a < 0).any():
        raise ValueError(
            f"`target_lengths` must be 22 finite bone lengths >= 0, got shape {a.shape}"
        )
    if not a[LEG_BONES[0]] + a[LEG_BONES[1]] > 0:
        raise ValueError("`target_lengths` has a right leg (bones 5 and 8) of length 0")
    return a


def _features64(
    j64: np.ndarray, mode: str, thr: float, lengths: np.ndarray = TARGET_LENGTHS
) -> np.ndarray:
    """The float64 vectors of checked joints, in the Rust core (its NumPy reference, which the
    tests hold it to, is :func:`dirinv.humanml3d._reference.features64`).

    legacy is one Rust call; dim prepares in Rust, finds the yaws in Python (the search and
    ``yaw_angle`` are Rust too) and assembles in Rust.
    """
    t = len(j64)
    if mode == "legacy":
        flat = _core.hml3d_legacy(j64.reshape(-1), t, lengths, thr)
        return flat.reshape(t - 1, WIDTH)
    pos = _core.hml3d_prepare(j64.reshape(-1), t, lengths).reshape(t, 22, 3)
    phi, _ = dim_yaw(pos)
    rel = np.ascontiguousarray(phi - phi[0])
    return _core.hml3d_assemble(pos.reshape(-1), t, float(phi[0]), rel, thr, False).reshape(
        t - 1, WIDTH
    )


def recover_joints(vecs: Any) -> np.ndarray:
    """Joint positions from HumanML3D vectors, as its ``recover_from_ric``.

    The root yaw is integrated from the yaw rate (frame 0 faces +Z), the root's XZ from its
    velocities (frame 0 at the origin), its height read directly, and joints 1..21 are the
    rotation-invariant coordinates turned back by the root yaw and moved to the root's XZ.

    Parameters
    ----------
    vecs : array_like, shape (..., T, 263)
        Feature vectors (unnormalised: :func:`denormalize` a model's output first).

    Returns
    -------
    ndarray, shape (..., T, 22, 3)
        float32 for float32 input, float64 otherwise.

    Raises
    ------
    ValueError
        Wrong shape.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import humanml3d
    >>> rng = np.random.default_rng(1)
    >>> joints = np.cumsum(rng.normal(scale=0.05, size=(40, 22, 3)), axis=0)
    >>> back = humanml3d.recover_joints(humanml3d.features(joints))
    >>> back.shape
    (39, 22, 3)
    """
    arr = float_array(vecs, "vecs", WIDTH)
    if arr.ndim < 2:
        raise ValueError(f"Expected `vecs` of shape (..., T, 263), got {arr.shape}.")
    return recover_positions(np.asarray(arr, dtype=np.float64)).astype(arr.dtype, copy=False)
