"""HumanML3D's 263-dimensional motion features, exactly (``mode="legacy"``) or about a motion
direction (``mode="dim"``), their inverse and their normalisation.

Input: joint positions (T, 22, 3) in SMPL joint order (:data:`JOINT_NAMES`), metres, Y-up, as
HumanML3D's ``joints/*.npy`` (an AMASS clip turned into HumanML3D's 22 joints, its axis swap
included). Output, per frame pair, the layout of :data:`LAYOUT` (HumanML3D's
``new_joint_vecs``):

=====================  =======  ==============================================================
root_yaw_rate          0        half the yaw change of the root to the next frame, radians
root_xz_velocity       1:3      root displacement to the next frame, in the next frame's root
                                yaw frame (x, z)
root_height            3        root y
ric                    4:67     joints 1..21 minus the root's XZ, in the root yaw frame
rotations              67:193   6D (first two matrix columns) of joints 1..21's local rotations
local_velocity         193:259  displacement of all 22 joints to the next frame, root yaw frame
foot_contacts          259:263  left ankle, left foot, right ankle, right foot: 1 if the squared
                                displacement is below ``feet_threshold``
=====================  =======  ==============================================================

Where ``mode="legacy"`` and ``mode="dim"`` differ (everything else is the same code):

* **root yaw.** legacy: HumanML3D's forward direction ``cross(+Y, a)``, with
  ``a = unit((l_hip - r_hip) + (r_shoulder - l_shoulder))`` (its hip/shoulder ordering quirk),
  smoothed as a vector (Gaussian, sigma 20 frames, edges repeated): undefined, and jumping,
  when ``a`` turns vertical (cartwheels, lying on a side), and weighted towards 0 when it is
  nearly vertical. dim: a full root frame per frame (left = r_hip -> l_hip, up = pelvis ->
  spine1 made normal to it, forward = left x up), the clip's motion direction r from
  ``dirinv.motion_direction(method="auto")`` (forward if its clearance stays >= 30 degrees,
  else left, else the exact optimum), the yaw of r (``dirinv.yaw_angle``), unwrapped over time
  and then smoothed as an angle (same Gaussian): defined and continuous on every frame.
* **initial facing.** legacy: turned to +Z by the unsmoothed across vector of frame 0 (hips
  and shoulders in the right order), then frame 0's root rotation is set to the identity
  whatever its smoothed yaw is (HumanML3D's quirk). dim: turned by frame 0's smoothed yaw, so
  the root yaw of frame 0 is 0 by construction.
* **yaw rate.** legacy: ``arcsin(sin(dphi / 2))`` (HumanML3D reads the quaternion's y).
  dim: ``dphi / 2`` of the unwrapped yaw, never folded.

For upright locomotion the two yaws differ by the twist between the pelvis and the shoulders
only. Both never return NaN for finite input: where HumanML3D divides 0 by 0 (a vertical
across vector, an exactly reversed bone) legacy uses yaw 0 and a half turn.

Frame counts: T joint frames give T - 1 vectors (the last frame only enters through the
velocities); :func:`recover_joints` of T' vectors gives T' frames of joints, as HumanML3D's
``recover_from_ric`` (its published ``new_joints`` are that, not its input).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from .._conventions import float_array
from ._dim import dim_place, dim_yaw
from ._legacy import LAYOUT, WIDTH, assemble, legacy_features, prepare
from ._recover import recover_positions
from ._skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS, TARGET_LENGTHS
from ._stats import denormalize, normalize

__all__ = [
    "JOINT_NAMES",
    "LAYOUT",
    "MODES",
    "PARENTS",
    "TARGET_LENGTHS",
    "WIDTH",
    "denormalize",
    "features",
    "normalize",
    "recover_joints",
]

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


def features(joints: Any, *, mode: str = "legacy", feet_threshold: float = 0.002) -> np.ndarray:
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

    Returns
    -------
    ndarray, shape (T - 1, 263)
        float32 for float32 input, float64 otherwise; the layout of :data:`LAYOUT`.

    Raises
    ------
    ValueError
        Wrong shape (named, e.g. (T, 21, 3)), fewer than 2 frames, a non-finite joint (its
        frame and name), an unknown ``mode``, a negative ``feet_threshold``.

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
    vecs = _features64(np.ascontiguousarray(arr, dtype=np.float64), mode, thr, rust=True)
    return vecs.astype(arr.dtype, copy=False)


def _features64(j64: np.ndarray, mode: str, thr: float, rust: bool) -> np.ndarray:
    """The float64 vectors of checked joints: the Rust core (``rust``) or the NumPy reference.

    legacy is one Rust call; dim prepares in Rust, finds the yaws in Python (the search and
    ``yaw_angle`` are Rust too) and assembles in Rust.
    """
    t = len(j64)
    if mode == "legacy":
        if not rust:
            return legacy_features(j64, thr)
        flat = _core.hml3d_legacy(j64.reshape(-1), t, TARGET_LENGTHS, thr)
        return flat.reshape(t - 1, WIDTH)
    if not rust:
        glob, phi, _ = dim_place(prepare(j64))
        return assemble(glob, phi, thr, fold=False)
    pos = _core.hml3d_prepare(j64.reshape(-1), t, TARGET_LENGTHS).reshape(t, 22, 3)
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
