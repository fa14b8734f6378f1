"""SMPL-H and SMPL-X body models, joints only: shaped rest joints and their Motion.

A body-model ``.npz`` (the user's own licensed file, e.g. ``smplh/male/model.npz`` from
the AMASS site or ``SMPLX_NEUTRAL.npz``; dirinv never ships or downloads one) is read for
four arrays only: ``v_template`` (V, 3), ``shapedirs`` (V, 3, S), ``J_regressor`` (J, V)
and ``kintree_table`` (2, J). ``posedirs``, ``weights`` and ``f`` are never loaded (an
``.npz`` loads per key), so no mesh is built: the joints come from

1. the shaped template's rest joints ``J = J_regressor @ (v_template + shapedirs . betas)``,
   precomputed at load as ``J_regressor @ v_template`` and ``J_regressor @ shapedirs``;
2. forward kinematics of the axis-angle rotations down the kinematic tree (``parents`` =
   ``kintree_table[0]``): a joint's world position is its parent's plus the parent's world
   rotation applied to their rest difference, the pelvis at ``trans + J[0]``.

Pose blend shapes move vertices, not the regressed rest joints, so this equals the ``smplx``
package's first 52 (SMPL-H) or 55 (SMPL-X) joints. Shape directions: SMPL-H uses all ``S``
of them; SMPL-X's ``shapedirs`` holds shape then expression parts (300 + 100, or 10 + 10 in
older files), and only the shape part is used (expression is zero). Betas beyond the shape
directions (or beyond ``num_betas``) are ignored. Note: ``smplx`` 0.1.x caps an SMPL-H
model with fewer than 300 directions at 10 betas, AMASS (``human_body_prior``) uses all 16;
dirinv uses all the model has unless ``num_betas`` says fewer.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Tuple

import numpy as np

from .._npz import open_npz
from ..motion import Motion, PathLike
from ..rotations import axis_angle_to_quat

__all__ = ["BodyModel", "SMPLH_JOINT_NAMES", "SMPLX_JOINT_NAMES", "load_body_model"]

_BODY = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
)  # fmt: skip
_FINGERS = ("index", "middle", "pinky", "ring", "thumb")
_HAND = tuple(f"{f}{i}" for f in _FINGERS for i in (1, 2, 3))
#: SMPL-H's 52 joints: 22 body joints, then the left and the right hand's 15.
SMPLH_JOINT_NAMES: Tuple[str, ...] = (
    _BODY + tuple(f"left_{h}" for h in _HAND) + tuple(f"right_{h}" for h in _HAND)
)
#: SMPL-X's 55 joints: 22 body joints, jaw and eyes, then the two hands (smplx's names).
SMPLX_JOINT_NAMES: Tuple[str, ...] = (
    _BODY
    + ("jaw", "left_eye_smplhf", "right_eye_smplhf")
    + tuple(f"left_{h}" for h in _HAND)
    + tuple(f"right_{h}" for h in _HAND)
)
_KINDS = {52: ("SMPL-H", SMPLH_JOINT_NAMES, 156), 55: ("SMPL-X", SMPLX_JOINT_NAMES, 165)}
#: Root-frame axes of SMPL bodies: +Z is forward (the belly), +X the body's left.
FACING = (0.0, 0.0, 1.0)
LATERAL = (-1.0, 0.0, 0.0)
_NEEDED = ("v_template", "shapedirs", "J_regressor", "kintree_table")


@dataclass(frozen=True, eq=False)
class BodyModel:
    """The joint part of an SMPL-H (52 joints) or SMPL-X (55 joints) body model.

    Attributes
    ----------
    kind : {"SMPL-H", "SMPL-X"}
    joint_names : tuple of str, length J
    parents : ndarray of int64, shape (J,)
        From ``kintree_table[0]``, ``parents[0] == -1``.
    joint_template : ndarray, shape (J, 3)
        Rest joints of the mean shape, ``J_regressor @ v_template`` (metres, body frame:
        +Y up, +Z forward, +X the body's left).
    joint_shapedirs : ndarray, shape (J, 3, S)
        ``J_regressor @ shapedirs`` for the S shape directions used.
    path : str
        The file it was read from.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv.io.body_model import BodyModel
    >>> bm = BodyModel("toy", ("pelvis", "spine"), np.array([-1, 0]),
    ...                np.array([[0.0, 0, 0], [0, 1, 0]]), np.ones((2, 3, 1)), "")
    >>> bm.rest_joints([0.5]).tolist()
    [[0.5, 0.5, 0.5], [0.5, 1.5, 0.5]]
    """

    kind: str
    joint_names: Tuple[str, ...]
    parents: np.ndarray
    joint_template: np.ndarray
    joint_shapedirs: np.ndarray
    path: str

    @property
    def num_joints(self) -> int:
        """J: 52 (SMPL-H) or 55 (SMPL-X)."""
        return len(self.joint_names)

    @property
    def num_betas(self) -> int:
        """S, the shape directions this model uses."""
        return int(self.joint_shapedirs.shape[-1])

    @property
    def pose_width(self) -> int:
        """Numbers per frame of an AMASS ``poses`` array for this model: 3 J (156 or 165)."""
        return 3 * self.num_joints

    def rest_joints(self, betas: Any = None, num_betas: Optional[int] = None) -> np.ndarray:
        """Rest joint locations of a shaped body, (J, 3), float64, in the body frame.

        Parameters
        ----------
        betas : array_like, shape (B,), optional
            Shape coefficients; those beyond the model's S directions (or beyond
            ``num_betas``) are ignored; fewer than S are padded with zeros.
        num_betas : int, optional
            Use only the first ``num_betas`` coefficients (HumanML3D uses 10).

        Returns
        -------
        ndarray, shape (J, 3)
        """
        J0: np.ndarray = np.array(self.joint_template, dtype=np.float64)
        if betas is None:
            return J0
        b = np.asarray(betas, dtype=np.float64).reshape(-1)
        if not np.isfinite(b).all():
            raise ValueError(f"`betas` is not finite: {b.tolist()}")
        n = min(b.size, self.num_betas, self.num_betas if num_betas is None else int(num_betas))
        shaped: np.ndarray = J0 + self.joint_shapedirs[..., :n] @ b[:n]
        return shaped

    def motion(
        self,
        poses: Any,
        trans: Any = None,
        betas: Any = None,
        *,
        frame_time: float = 1 / 30,
        num_betas: Optional[int] = None,
        name: str = "",
        source: str = "",
    ) -> Motion:
        """The posed skeleton as a Motion (world Z-up, as AMASS stores it).

        Parameters
        ----------
        poses : array_like, shape (T, 3 J)
            Axis-angle rotations of the J joints in order (AMASS ``poses``); float32 or
            float64 kept.
        trans : array_like, shape (T, 3), optional
            Root translations (zeros if omitted).
        betas : array_like, shape (B,), optional
            Shape coefficients (see :meth:`rest_joints`).
        frame_time : float
            Seconds per frame.
        num_betas : int, optional
            See :meth:`rest_joints`.
        name, source : str
            Stored on the Motion.

        Returns
        -------
        Motion
            ``joint_names`` and ``parents`` of the model, ``offsets`` = shaped rest joints
            relative to their parents, ``local_quat`` from ``poses``, ``root_pos`` =
            ``trans + rest_joints[0]`` (smplx's joints include the pelvis offset),
            ``up="z"``, ``facing=(0, 0, 1)`` and ``lateral=(-1, 0, 0)`` (SMPL's belly and
            right side). ``motion.global_positions()`` are the model's joints.

        Examples
        --------
        >>> import numpy as np
        >>> from dirinv.io.body_model import BodyModel
        >>> bm = BodyModel("toy", ("pelvis", "spine"), np.array([-1, 0]),
        ...                np.array([[0.0, 0, 0], [0, 1, 0]]), np.zeros((2, 3, 1)), "")
        >>> m = bm.motion([[np.pi / 2, 0, 0, 0, 0, 0]])  # pelvis turned 90 deg about X
        >>> np.round(m.global_positions()[0, 1], 6).tolist()
        [0.0, 0.0, 1.0]
        """
        J = self.num_joints
        p = np.asarray(poses)
        if p.ndim != 2 or p.shape[1] != 3 * J:
            raise ValueError(
                f"`poses` must have shape (T, {3 * J}) for {self.kind} ({J} joints), got {p.shape}."
            )
        dtype = p.dtype if p.dtype in (np.float32, np.float64) else np.dtype(np.float64)
        T = p.shape[0]
        lq = axis_angle_to_quat(p.reshape(T, J, 3).astype(dtype, copy=False))
        rest = self.rest_joints(betas, num_betas)
        offsets = rest.copy()
        offsets[1:] -= rest[self.parents[1:]]
        tr = np.zeros((T, 3), dtype) if trans is None else np.asarray(trans, dtype=dtype)
        return Motion(
            joint_names=list(self.joint_names),
            parents=self.parents,
            offsets=offsets,
            frame_time=frame_time,
            up="z",
            root_pos=(tr + rest[0]).astype(dtype),
            local_quat=lq,
            facing=FACING,
            lateral=LATERAL,
            name=name,
            source=source,
        )

    def joints(self, poses: Any, trans: Any = None, betas: Any = None, **kw: Any) -> np.ndarray:
        """World joint positions (T, J, 3): ``self.motion(...).global_positions()``.

        Examples
        --------
        >>> import numpy as np
        >>> from dirinv.io.body_model import BodyModel
        >>> bm = BodyModel("toy", ("pelvis", "spine"), np.array([-1, 0]),
        ...                np.array([[0.0, 0, 0], [0, 1, 0]]), np.zeros((2, 3, 1)), "")
        >>> bm.joints(np.zeros((1, 6)), [[1.0, 2.0, 3.0]])[0].tolist()
        [[1.0, 2.0, 3.0], [1.0, 3.0, 3.0]]
        """
        pos: np.ndarray = self.motion(poses, trans, betas, **kw).global_positions()
        return pos


def _bad(path: Any, reason: str) -> ValueError:
    return ValueError(f"body model {path}: {reason}")


def _array(z: Any, key: str, path: Any) -> np.ndarray:
    if key not in z:
        raise _bad(path, f"missing key {key!r} (an SMPL-H/SMPL-X model .npz has {_NEEDED})")
    try:
        a = np.asarray(z[key])
    except ValueError as e:  # an object array (e.g. a pickled scipy sparse J_regressor)
        raise _bad(path, f"cannot read {key!r} without unpickling ({e}); re-save it as a "
                   "dense numeric array") from None  # fmt: skip
    if a.dtype.kind not in "biuf":
        raise _bad(path, f"{key!r} must hold numbers, got dtype {a.dtype}")
    return a


def _read_model(path: str) -> BodyModel:
    with open_npz(path, "body model") as z:
        kt = _array(z, "kintree_table", path)
        if kt.ndim != 2 or kt.shape[0] != 2 or kt.shape[1] not in _KINDS:
            raise _bad(path, f"'kintree_table' must have shape (2, 52) for SMPL-H or (2, 55) "
                       f"for SMPL-X, got {kt.shape}")  # fmt: skip
        J = kt.shape[1]
        kind, names, _ = _KINDS[J]
        vt = _array(z, "v_template", path).astype(np.float64)
        if vt.ndim != 2 or vt.shape[1] != 3:
            raise _bad(path, f"'v_template' must have shape (V, 3), got {vt.shape}")
        V = vt.shape[0]
        jr = _array(z, "J_regressor", path).astype(np.float64)
        if jr.shape != (J, V):
            raise _bad(path, f"'J_regressor' must have shape ({J}, {V}) for {J} joints and "
                       f"{V} vertices, got {jr.shape}")  # fmt: skip
        sd = _array(z, "shapedirs", path)
        if sd.ndim != 3 or sd.shape[:2] != (V, 3) or sd.shape[2] < 1:
            raise _bad(path, f"'shapedirs' must have shape ({V}, 3, S), got {sd.shape}")
    S = sd.shape[2]
    if kind == "SMPL-X":  # shape then expression directions
        S = 300 if S >= 400 else min(S, 10)
    for key, a in (("v_template", vt), ("J_regressor", jr), ("shapedirs", sd)):
        if not np.isfinite(a).all():
            raise _bad(path, f"{key!r} is not finite")
    parents = kt[0].astype(np.int64)
    parents[0] = -1
    for j in range(1, J):
        if not 0 <= parents[j] < j:
            raise _bad(path, f"kintree_table[0, {j}] = {parents[j]}: a joint's parent must "
                       "come before it")  # fmt: skip
    sd = np.ascontiguousarray(sd[:, :, :S], dtype=np.float64)
    jdirs = (jr @ sd.reshape(V, 3 * S)).reshape(J, 3, S)
    jt = jr @ vt
    for a in (parents, jt, jdirs):
        a.flags.writeable = False  # shared by the cache
    return BodyModel(kind, names, parents, jt, jdirs, path)


@functools.lru_cache(maxsize=8)
def _cached(path: str, mtime_ns: int, size: int) -> BodyModel:
    return _read_model(path)


def load_body_model(path: PathLike) -> BodyModel:
    """Read the joint part of an SMPL-H or SMPL-X body-model ``.npz``.

    Reads ``v_template``, ``shapedirs``, ``J_regressor`` and ``kintree_table`` only (see
    :mod:`dirinv.io.body_model`); the result is cached per file (path, size and mtime), so
    reading many clips with one model loads it once.

    Parameters
    ----------
    path : str or Path
        The model file (never shipped with dirinv: your own licensed copy).

    Returns
    -------
    BodyModel
        52 joints (SMPL-H) or 55 (SMPL-X), from the ``kintree_table`` width.

    Raises
    ------
    ValueError
        Naming the file and the missing key or mismatched shape.
    OSError
        When the file cannot be read.

    Examples
    --------
    >>> from dirinv.io.body_model import load_body_model
    >>> load_body_model("no/such/model.npz")
    Traceback (most recent call last):
    ...
    FileNotFoundError: [Errno 2] No such file or directory: 'no/such/model.npz'
    """
    p = os.fspath(Path(path))
    st = os.stat(p)
    return _cached(p, st.st_mtime_ns, st.st_size)
