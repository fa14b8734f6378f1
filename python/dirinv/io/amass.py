"""AMASS ``.npz`` motions: the root alone, or the whole SMPL-H / SMPL-X skeleton.

An AMASS file holds ``poses`` (T, 156) for SMPL-H or (T, 165) for SMPL-X, axis-angle per
joint in the model's joint order (root first), ``trans`` (T, 3), ``betas``, ``gender`` and
the frame rate as ``mocap_framerate`` (SMPL-H releases) or ``mocap_frame_rate`` (SMPL-X
releases). The world is Z-up. :func:`read_amass` returns

- without ``model``: a one-joint Motion ("pelvis"): root rotation ``poses[:, :3]``, root
  position ``trans``, enough for ``dirinv analyze``-style work and
  :func:`dirinv.motion_direction` (the pelvis's true position is ``trans`` plus a constant,
  its rest location, which needs the model);
- with ``model``: the model's 52 or 55 joints (:mod:`dirinv.io.body_model`).

Both have ``up="z"``, ``facing=(0, 0, 1)`` and ``lateral=(-1, 0, 0)``: in SMPL's body frame
+Z is the belly and +X the body's left, and the root rotation carries that frame into the
world (a typical AMASS standing pose, a +90 degree turn about X, faces world -Y).

:func:`humanml3d_joints` gives HumanML3D's (T, 22, 3) Y-up joints from a full-skeleton
AMASS Motion, by the rules of HumanML3D's ``raw_pose_processing.ipynb``.
"""

from __future__ import annotations

import math
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import numpy as np

from .._npz import NpzSizeError, open_npz
from ..motion import Motion, PathLike
from ..rotations import axis_angle_to_quat
from .body_model import _BODY, FACING, LATERAL, BodyModel, load_body_model
from .errors import MotionFileError

__all__ = ["humanml3d_joints", "humanml3d_step", "is_amass_npz", "read_amass"]

#: The two names AMASS releases use for the capture rate (frames per second).
FRAMERATE_KEYS = ("mocap_framerate", "mocap_frame_rate")
#: Numbers per frame of ``poses``: SMPL-H (52 joints) and SMPL-X (55 joints).
POSE_WIDTHS = {156: "SMPL-H", 165: "SMPL-X"}
#: HumanML3D's frame rate (``ex_fps`` of raw_pose_processing).
HUMANML3D_FPS = 20.0
#: HumanML3D's 22 joints: SMPL's body joints, in SMPL order.
HUMANML3D_JOINT_NAMES = _BODY

ModelSpec = Union[PathLike, BodyModel, Mapping[str, Any]]


def is_amass_npz(path: PathLike) -> bool:
    """Whether ``path`` is a zip archive holding a ``poses`` or a ``trans`` array (AMASS).

    Only the archive's directory is read. Either key is enough, so that an AMASS file
    missing the other reaches :func:`read_amass`, which names it; AMASS's per-subject
    ``shape.npz`` (betas and gender only) and dirinv's own ``.npz`` files have neither.

    Examples
    --------
    >>> import dirinv
    >>> from dirinv.io.amass import is_amass_npz
    >>> is_amass_npz(dirinv.sample_path("walk"))
    False
    """
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
    except (OSError, zipfile.BadZipFile):
        return False
    return bool({"poses.npy", "trans.npy"} & names)


def _get(z: Any, key: str, path: Any) -> np.ndarray:
    if key not in z:
        raise MotionFileError(
            path, 0, f"missing key {key!r} (an AMASS .npz has 'poses', 'trans', 'betas', "
            "'gender' and 'mocap_framerate' or 'mocap_frame_rate')"
        )  # fmt: skip
    try:
        return np.asarray(z[key])
    except ValueError as e:  # object arrays need pickle, which is never allowed
        raise MotionFileError(path, 0, f"cannot read {key!r} without unpickling: {e}") from None
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError) as e:  # a damaged member
        raise MotionFileError(path, 0, f"cannot read {key!r}: damaged archive ({e})") from None


def _numbers(a: np.ndarray, key: str, path: Any) -> np.ndarray:
    if a.dtype.kind not in "biuf":
        raise MotionFileError(path, 0, f"{key!r} must hold numbers, got dtype {a.dtype}")
    return a if a.dtype in (np.float32, np.float64) else a.astype(np.float64)


def _finite_rows(a: np.ndarray, key: str, path: Any, step: int = 1) -> None:
    """The first non-finite row, named by its frame in the file (rows are every step-th)."""
    bad = ~np.isfinite(a).all(axis=-1)
    if bad.any():
        t = int(np.argmax(bad)) * step
        raise MotionFileError(path, 0, f"{key}[{t}] (frame {t}) is not finite (NaN or infinity)")


def _text(a: np.ndarray) -> str:
    """A 0-d or 1-element str/bytes array (``gender``) as lower-case text."""
    v = a.reshape(-1)[0] if a.size == 1 else a
    if isinstance(v, (bytes, np.bytes_)):
        return v.decode("utf-8", "replace").strip().lower()
    return str(v).strip().lower()


def _frame_rate(z: Any, path: Any, fps: Optional[float]) -> float:
    for key in FRAMERATE_KEYS:
        if key in z:
            a = _numbers(_get(z, key, path), key, path)
            if a.size != 1 or not (float(a.reshape(-1)[0]) > 0 and np.isfinite(a).all()):
                raise MotionFileError(path, 0, f"{key!r} must be one positive number, got {a}")
            return float(a.reshape(-1)[0])
    if fps is None:
        raise MotionFileError(
            path, 0, "no frame rate: neither 'mocap_framerate' nor 'mocap_frame_rate' is in "
            "the file; pass fps= to give it"
        )  # fmt: skip
    return float(fps)


def _step(source: float, fps: Optional[float], path: Any) -> int:
    """Every k-th frame turns ``source`` into ``fps``; only integer ratios are supported."""
    if fps is None:
        return 1
    if not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"`fps` must be a positive number of frames per second, got {fps!r}.")
    ratio = source / fps
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-6 * ratio:
        raise ValueError(
            f"{path}: cannot resample {source:g} fps to {fps:g} fps: only integer ratios are "
            "supported (every k-th frame is kept); use humanml3d_step for HumanML3D's "
            "rounding-down rule"
        )
    return int(k)


def _model(model: ModelSpec, z: Any, path: Any) -> BodyModel:
    if isinstance(model, BodyModel):
        return model
    if isinstance(model, Mapping):
        gender = _text(_get(z, "gender", path))
        choices = {str(k).lower(): v for k, v in model.items()}
        if gender not in choices:
            raise ValueError(
                f"{path}: gender {gender!r} has no model in `model` (it has {sorted(choices)})"
            )
        return _model(choices[gender], z, path)
    return load_body_model(model)


def read_amass(
    path: PathLike,
    *,
    model: Optional[ModelSpec] = None,
    fps: Optional[float] = None,
    num_betas: Optional[int] = None,
) -> Motion:
    """Read an AMASS ``.npz``: the root alone, or with ``model`` the whole skeleton.

    Parameters
    ----------
    path : str or Path
        An AMASS motion file (SMPL-H ``poses`` of width 156 or SMPL-X of width 165).
    model : str, Path, BodyModel or mapping, optional
        The matching body-model ``.npz`` (your own licensed SMPL-H or SMPL-X file), a
        :class:`~dirinv.io.body_model.BodyModel`, or a mapping from gender ("male",
        "female", "neutral") to either, chosen by the file's ``gender``. Without it, only
        the root is read.
    fps : float, optional
        Target frame rate: every k-th frame is kept when the file's rate is k times
        ``fps`` (HumanML3D's rule; ``fps=20`` for 120, 60 or 100 fps captures). Any other
        ratio raises ``ValueError`` naming both rates. A file with no frame-rate key is
        taken to be at ``fps`` already.
    num_betas : int, optional
        With ``model``: use only the first ``num_betas`` shape coefficients (HumanML3D uses
        10); by default all the model has shape directions for.

    Returns
    -------
    Motion
        ``up="z"``, ``facing=(0, 0, 1)``, ``lateral=(-1, 0, 0)``; ``frame_time`` = 1 / rate;
        ``local_quat`` in the file's precision (float32 or float64). Root only: one joint
        "pelvis" at ``trans``. With ``model``: the model's joints and parents, shaped rest
        offsets, the root at ``trans + J_0`` (the pelvis's rest location), so that
        ``global_positions()`` equals the model's joints (smplx's first 52 or 55).

    Raises
    ------
    MotionFileError
        Missing keys, wrong shapes, non-finite frames (by index), no frame rate.
    ValueError
        A body model whose joint count does not fit ``poses``, a bad model file, a
        non-integer resampling ratio.

    Examples
    --------
    >>> import numpy as np, tempfile, os, dirinv
    >>> f = os.path.join(tempfile.mkdtemp(), "clip.npz")
    >>> turn = np.zeros((120, 156)); turn[:, 2] = np.linspace(0, np.pi, 120)
    >>> np.savez(f, poses=turn, trans=np.zeros((120, 3)), betas=np.zeros(16),
    ...          gender="male", mocap_framerate=120.0)
    >>> m = dirinv.read_amass(f, fps=30)
    >>> m.num_frames, round(1 / m.frame_time), m.up, m.joint_names
    (30, 30, 'z', ['pelvis'])
    """
    try:
        archive = open_npz(os.fspath(path), "AMASS motion")
    except NpzSizeError as e:
        raise MotionFileError(path, 0, e.reason) from None
    except ValueError as e:
        raise MotionFileError(path, 0, "not an AMASS .npz (not a zip archive of arrays)") from e
    with archive as z:
        poses = _numbers(_get(z, "poses", path), "poses", path)
        if poses.ndim != 2 or poses.shape[1] not in POSE_WIDTHS:
            raise MotionFileError(
                path, 0, f"'poses' must have shape (T, 156) (SMPL-H) or (T, 165) (SMPL-X), "
                f"got {poses.shape}"
            )  # fmt: skip
        trans = _numbers(_get(z, "trans", path), "trans", path)
        if trans.shape != (poses.shape[0], 3):
            raise MotionFileError(
                path, 0, f"'trans' must have shape ({poses.shape[0]}, 3) like 'poses', "
                f"got {trans.shape}"
            )  # fmt: skip
        source = _frame_rate(z, path, fps)
        k = _step(source, fps, path)
        bm = None if model is None else _model(model, z, path)
        betas = None
        if bm is not None:
            betas = _numbers(_get(z, "betas", path), "betas", path)
            if betas.ndim != 1:
                raise MotionFileError(path, 0, f"'betas' must have shape (B,), got {betas.shape}")
            _finite_rows(betas[None], "betas", path)
    poses, trans = poses[::k], trans[::k]
    _finite_rows(poses, "poses", path, k)  # only the frames kept
    _finite_rows(trans, "trans", path, k)
    dtype = poses.dtype
    name, frame_time = Path(path).stem, k / source
    if bm is None:
        return Motion(
            ["pelvis"], np.array([-1]), np.zeros((1, 3)), frame_time, "z",
            trans.astype(dtype), axis_angle_to_quat(poses[:, None, :3]),
            FACING, LATERAL, name, os.fspath(path),
        )  # fmt: skip
    if bm.pose_width != poses.shape[1]:
        raise ValueError(
            f"{path}: 'poses' has {poses.shape[1]} numbers per frame "
            f"({POSE_WIDTHS[poses.shape[1]]}), but the body model {bm.path or '(in memory)'} "
            f"is {bm.kind} with {bm.num_joints} joints ({bm.pose_width} numbers)"
        )
    return bm.motion(
        poses, trans.astype(dtype), betas, frame_time=frame_time, num_betas=num_betas,
        name=name, source=os.fspath(path),
    )  # fmt: skip


def humanml3d_step(fps: float) -> int:
    """HumanML3D's frame step for a capture at ``fps``: ``int(fps / 20)``, rounding down.

    ``raw_pose_processing.ipynb`` keeps every ``int(mocap_framerate / 20)``-th frame: 120
    fps becomes 20 fps exactly, 150 fps becomes 150 / 7 = 21.4 fps, 30 fps stays 30 fps.
    (A tolerance of 1e-6 guards rates recovered from a frame time, 1 / (1 / 120).)

    Examples
    --------
    >>> from dirinv.io.amass import humanml3d_step
    >>> humanml3d_step(120), humanml3d_step(150), humanml3d_step(30)
    (6, 7, 1)
    """
    k = int(fps / HUMANML3D_FPS + 1e-6)
    if k < 1:
        raise ValueError(f"HumanML3D needs captures of at least 20 fps, got {fps:g} fps.")
    return k


def humanml3d_joints(motion: Motion, *, downsample: bool = True) -> np.ndarray:
    """HumanML3D's (T', 22, 3) Y-up joint positions from a full-skeleton AMASS Motion.

    As ``raw_pose_processing.ipynb`` makes them: the first 22 SMPL joints (pelvis, l_hip,
    r_hip, spine1, l_knee, r_knee, spine2, l_ankle, r_ankle, spine3, l_foot, r_foot, neck,
    l_collar, r_collar, head, l_shoulder, r_shoulder, l_elbow, r_elbow, l_wrist, r_wrist),
    every ``int(fps / 20)``-th frame (:func:`humanml3d_step`; a Motion already read with
    ``fps=20`` is kept whole), then the notebook's axis change: ``joints @ [[1, 0, 0],
    [0, 0, 1], [0, 1, 0]]`` (x, y, z) -> (x, z, y), followed by its ``data[..., 0] *= -1``,
    so that AMASS's (x, y, z) becomes (-x, z, y): a proper rotation taking Z-up to Y-up.
    HumanML3D also drops leading seconds of some datasets and crops to its index's frame
    range; that is left to the caller. It reads 10 betas (``read_amass(num_betas=10)``).

    Parameters
    ----------
    motion : Motion
        From :func:`read_amass` with ``model=`` (SMPL-H or SMPL-X; Z-up).
    downsample : bool, default True
        Apply HumanML3D's frame step; False keeps every frame.

    Returns
    -------
    ndarray, shape (T', 22, 3)
        In the Motion's precision, metres, Y-up.

    Raises
    ------
    ValueError
        For a Motion without SMPL's 22 body joints (a root-only read) or not Z-up.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv.io.amass import humanml3d_joints
    >>> from dirinv.io.body_model import BodyModel, SMPLH_JOINT_NAMES
    >>> parents = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16,
    ...                     17, 18, 19] + [20] * 15 + [21] * 15)
    >>> rest = np.zeros((52, 3)); rest[15] = [0.0, 0.5, 0.0]   # the head, 0.5 m up (+Y)
    >>> bm = BodyModel("SMPL-H", SMPLH_JOINT_NAMES, parents, rest, np.zeros((52, 3, 1)), "")
    >>> poses = np.zeros((120, 156)); poses[:, 0] = np.pi / 2   # AMASS: body +Y -> world +Z
    >>> m = bm.motion(poses, frame_time=1 / 120)
    >>> j = humanml3d_joints(m)
    >>> j.shape, np.round(j[0, 15], 6).tolist()   # 20 fps; the head up the Y axis
    ((20, 22, 3), [-0.0, 0.5, 0.0])
    """
    n = len(HUMANML3D_JOINT_NAMES)
    if not isinstance(motion, Motion):
        raise TypeError(f"`motion` must be a dirinv Motion, got {type(motion).__name__}.")
    if tuple(motion.joint_names[:n]) != HUMANML3D_JOINT_NAMES or motion.up != "z":
        raise ValueError(
            "`motion` must be a Z-up AMASS Motion with SMPL's 22 body joints first (read it "
            f"with read_amass(path, model=...)); got up={motion.up!r} and joints "
            f"{motion.joint_names[:4]}..."
        )
    body = Motion(
        motion.joint_names[:n], motion.parents[:n], motion.offsets[:n], motion.frame_time,
        "z", motion.root_pos, motion.local_quat[:, :n],
    )  # fmt: skip
    step = humanml3d_step(1.0 / motion.frame_time) if downsample else 1
    body = body[::step]
    pos = body.global_positions()
    out = pos[..., [0, 2, 1]]
    out[..., 0] *= -1
    return out
