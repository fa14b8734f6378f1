"""Feature extraction: the GF, DIF and DIM training features of a clip (Ma et al., PG 2019).

:func:`features` turns a :class:`dirinv.Motion` into the features compared in the paper; the
definitions, exactly, are its Notes (``help(dirinv.features)``). The arrays come back in a
:class:`dirinv.Features`; :func:`dirinv.reconstruct` integrates them back.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ._batch import valid_rows
from ._conventions import (
    INVALID,
    Vector3,
    parse_choice,
    parse_direction,
    parse_up,
    result_dtype,
    up_index,
    wrap,
)
from ._direction import parse_direction_spec, resolve_direction
from ._feature_set import NAMES, Features, encode_rotations, parse_kind, parse_rotation
from ._kinematics import forward_kinematics
from ._quat import rotate, rotation_about_up
from ._yaw import canonicalize, yaw_angle
from ._yaw import clearance as _clearance
from .motion import Motion

__all__ = ["features"]


def _parse_dtype(dtype: Any, *arrays: NDArray[Any]) -> np.dtype[Any]:
    """The output dtype: ``dtype`` (float32 or float64), or for None that of the inputs."""
    if dtype is None:
        inputs: np.dtype[Any] = result_dtype(*arrays)
        return inputs
    try:
        dt: np.dtype[Any] = np.dtype(dtype)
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
        return motion.facing if kind == "dif" else None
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


def _usable(motion: Motion, invalid: str) -> Tuple[Motion, int]:
    """``motion`` without its unusable frames (``invalid="skip"``) and how many were dropped;
    ``motion`` itself with "raise" (the kernels then name the first bad row)."""
    if invalid == "raise" or motion.num_frames == 0:
        return motion, 0
    lq = np.asarray(motion.local_quat)
    ok = valid_rows(lq).all(axis=-1) & np.isfinite(np.asarray(motion.root_pos)).all(axis=-1)
    if ok.all():
        return motion, 0
    if not ok.any():
        raise ValueError("every frame of `motion` is unusable (zero-norm or non-finite rows).")
    kept = dataclasses.replace(motion, root_pos=np.asarray(motion.root_pos)[ok], local_quat=lq[ok])
    return kept, int((~ok).sum())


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
    invalid: str = "raise",
) -> Features:
    """Training features of a clip: global (GF), facing-invariant (DIF) or motion-direction
    invariant (DIM).

    The exact definitions are in the Notes below: root height,
    root-relative joint positions, joint rotations, joint velocities and, for DIF/DIM, the
    root's yaw rate and planar velocity, all in the invariant frame ``G_t = R_up(theta_t)``
    with ``theta_t = dirinv.yaw_angle(root_quat[t], r)``. :func:`dirinv.reconstruct` integrates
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
    invalid : {"raise", "skip"}, keyword-only
        Frames with a non-finite root position or a zero-norm or non-finite joint
        quaternion raise ``ValueError`` ("raise"), or are dropped before the features are
        computed ("skip": the remaining frames are treated as consecutive, so velocities
        span the gap; ``Features.skipped_frames`` counts them). A clip with no usable frame
        raises either way. (A Motion checks its rows when it is built, so bad frames come
        from arrays changed after that, e.g. in place.)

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

    ===================  =========== ================================== ===========================
    name                 shape       kind "dif" / "dim"                 kind "gf" (acRNN)
    ===================  =========== ================================== ===========================
    ``root_height``      (T,)        ``p_t[u]``                         same
    ``joint_pos``        (T, J, 3)   ``G_t (P_tj - p_t)``               ``P_tj - p_t`` (world axes)
    ``joint_rot``        (T, J, R)   ``G_t Q_tj``                       ``Q_tj``
    ``joint_vel``        (T-1, J, 3) ``G_t (P_t+1,j - P_tj) / dt``      ``(P_t+1,j - P_tj) / dt``
    ``yaw_rate``         (T-1,)      ``wrap(theta_t - theta_t+1) / dt`` --
    ``root_planar_vel``  (T-1, 2)    ``[G_t (p_t+1 - p_t) / dt][h]``    --
    ``root_vel``         (T-1, 3)    --                                 ``(p_t+1 - p_t) / dt``
    ===================  =========== ================================== ===========================

    ``wrap`` maps to (-pi, pi], so ``yaw_rate`` is the derivative of the *unwrapped* yaw ``psi``
    in rad/s (positive: turning counter-clockwise about +up) as long as the root turns by less
    than pi per frame; reconstruction is exact regardless (modulo 2 pi). Joint rotations are
    (x, y, z, w) quaternions made sign-continuous over time (:func:`dirinv.sign_continuous`:
    the first frame has ``w >= 0``, then no q / -q flips), ``R = 4``, or the continuous 6D
    representation of Zhou et al. (CVPR 2019, :func:`dirinv.quat_to_sixd`), ``R = 6``. Row 0
    of ``joint_pos`` (the root itself) is zero and row 0 of ``joint_rot`` is the root's
    invariant orientation ``G_t g_t = dirinv.canonicalize(g_t, r)``.

    Reconstruction (:func:`dirinv.reconstruct`) inverts these definitions exactly, given the first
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
    kind = parse_kind(kind)
    rotation = parse_rotation(rotation)
    root_pos_in = np.asarray(motion.root_pos)
    out_dtype = _parse_dtype(dtype, root_pos_in, np.asarray(motion.local_quat))
    motion, skipped = _usable(motion, parse_choice(invalid, "invalid", INVALID))
    T = motion.num_frames
    if T == 0:
        raise ValueError("`motion` has no frames.")
    d = _feature_direction(kind, direction, motion)
    up = parse_up(motion.up)
    ui, hi = up_index(up)
    dt = float(motion.frame_time)

    # Everything in float64; per joint, only the core's FK (one pass per frame, no Motion
    # rebuilt) and whole-array passes.
    root_pos = np.asarray(motion.root_pos, dtype=np.float64)
    local_quat = np.asarray(motion.local_quat, dtype=np.float64)
    local_pos = None if motion.local_pos is None else np.asarray(motion.local_pos, np.float64)
    root_vel = np.diff(root_pos, axis=0) / dt

    arrays: Dict[str, NDArray[Any]] = {"root_height": root_pos[:, ui].copy()}
    if kind == "gf":
        clear = math.nan
        start_yaw = math.nan
        gq, pos = forward_kinematics(
            local_quat, motion.parents, motion.offsets, root_pos, local_pos=local_pos
        )
        arrays["joint_pos"] = pos - root_pos[:, None]
        arrays["joint_rot"] = encode_rotations(gq, rotation)
        arrays["root_vel"] = root_vel
        arrays["joint_vel"] = np.diff(pos, axis=0) / dt
    else:
        assert d is not None
        root_q = local_quat[:, 0]  # the root's global rotation is its local one
        theta = np.asarray(yaw_angle(root_q, d, up=up), dtype=np.float64).reshape(T)
        clear = float(np.min(_clearance(root_q, d, up=up)))
        start_yaw = float(theta[0])
        # FK is equivariant: with the root at the origin and turned by G_t (its rotation
        # G_t g_t, canonicalize's), it gives G_t (P_tj - p_t) and G_t Q_tj directly.
        local_g = local_quat.copy()
        local_g[:, 0] = canonicalize(root_q, d, up=up)
        gq, rel = forward_kinematics(
            local_g, motion.parents, motion.offsets, np.zeros_like(root_pos), local_pos=local_pos
        )
        arrays["joint_pos"] = rel
        arrays["joint_rot"] = encode_rotations(gq, rotation)
        arrays["yaw_rate"] = wrap(theta[:-1] - theta[1:]) / dt
        planar = rotate(rotation_about_up(theta[:-1], up), root_vel)  # G_t (p_t+1 - p_t) / dt
        arrays["root_planar_vel"] = planar[:, list(hi)]
        # G_t (P_t+1 - P_t) = G_t G_t+1^-1 rel_t+1 + G_t (p_t+1 - p_t) - rel_t, where
        # G_t G_t+1^-1 = R_up(theta_t - theta_t+1).
        turn = rotation_about_up(theta[:-1] - theta[1:], up)
        vel = rotate(turn[:, None], rel[1:])
        vel -= rel[:-1]
        vel /= dt
        vel += planar[:, None]
        arrays["joint_vel"] = vel

    arrays = {k: np.ascontiguousarray(arrays[k], dtype=out_dtype) for k in NAMES[kind]}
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
        facing=motion.facing,
        lateral=motion.lateral,
        start_yaw=start_yaw,
        start_root_pos=root_pos[0].copy(),
        name=str(motion.name),
        source=str(motion.source),
        skipped_frames=skipped,
    )
