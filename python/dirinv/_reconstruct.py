"""Reconstruction: integrating :class:`dirinv.Features` back into a global trajectory.

:func:`reconstruct` inverts the definitions in the Notes of :func:`dirinv.features` exactly,
given the first frame's yaw and horizontal root position; :class:`Reconstruction` holds the
result and turns it back into a :class:`dirinv.Motion`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ._conventions import Vector3, float_array, up_index, wrap
from ._feature_set import NAMES, PER_FRAME, Features, decode_rotations
from ._quat import conjugate, multiply, rotate, rotation_about_up
from ._yaw import yaw_angle
from .motion import Motion

__all__ = ["Reconstruction", "reconstruct"]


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

    root_pos: NDArray[Any]
    yaw: Optional[NDArray[Any]]
    global_positions: NDArray[Any]
    global_quat: NDArray[Any]
    features: Features

    @property
    def root_quat(self) -> NDArray[Any]:
        """Root orientations, (T, 4), (x, y, z, w)."""
        return self.global_quat[:, 0]

    def __repr__(self) -> str:
        T, J = self.global_positions.shape[:2]
        return (
            f"Reconstruction({self.features.name!r}, frames={T}, joints={J}, "
            f"kind={self.features.kind!r}, dtype={self.root_pos.dtype})"
        )

    def to_motion(self) -> Motion:
        """A :class:`dirinv.Motion` with the features' skeleton and the reconstructed root
        trajectory and rotations (local rotations ``Q_parent^-1 Q_j``)."""

        f = self.features
        if f.parents is None or f.offsets is None:
            raise ValueError("These features carry no skeleton (parents, offsets).")
        gq = np.asarray(self.global_quat, dtype=np.float64)
        local = np.empty_like(gq)
        local[:, 0] = gq[:, 0]
        for j in range(1, gq.shape[1]):
            local[:, j] = multiply(conjugate(gq[:, f.parents[j]]), gq[:, j])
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


def _need_direction(f: Features) -> Vector3:
    if f.direction is None:
        raise ValueError(
            "These features carry no `direction`: give `initial` as {'yaw': ..., 'root_pos': "
            "...} instead of a root orientation."
        )
    return f.direction


def _initial_state(f: Features, initial: Any, ui: int) -> Tuple[float, NDArray[Any]]:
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


def _checked_arrays(f: Features) -> Dict[str, NDArray[Any]]:
    """The arrays :func:`reconstruct` needs, float64, velocities cut to T - 1 rows."""
    a = {}
    for name in NAMES[f.kind]:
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
        if name in PER_FRAME:
            ok = [(T,) + tails.get(name, ())]
        else:  # velocities: T - 1 rows, or T (the last row, from a matrix(), is unused)
            ok = [(T - 1,) + tails[name], (T,) + tails[name]]
        if arr.shape not in ok:
            want = " or ".join(str(s) for s in ok)
            raise ValueError(f"Expected features[{name!r}] to have shape {want}, got {arr.shape}.")
        if name not in PER_FRAME:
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
    joint_rot = decode_rotations(a["joint_rot"], f.rotation)
    if f.kind == "gf":
        yaw = None
        steps = a["root_vel"][:, hl] * dt
        rel = a["joint_pos"]
        gq = joint_rot
    else:
        theta = np.empty(T)
        theta[0] = yaw0
        theta[1:] = yaw0 - np.cumsum(a["yaw_rate"] * dt)
        inv = rotation_about_up(-theta, up)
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
