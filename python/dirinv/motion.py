"""`Motion`: a skeleton and its animation, the container every reader returns.

Conventions: quaternions are (x, y, z, w) (scipy, glam); ``up`` is the world vertical
("y" or "z"). Joint ``j``'s global rotation is ``global[parent[j]] * local[j]`` and its
global position ``pos[parent[j]] + global[parent[j]](offsets[j])``; the root (joint 0, the
only one with parent -1) is placed at ``root_pos`` with rotation ``root_quat``, which equals
``local_quat[:, 0]``. Parents precede their children (``parents[j] < j``).
A joint's translation in its parent's frame is ``offsets[j]``, or ``local_pos[:, j]`` per
frame when the motion animates translations of non-root joints (BVH position channels).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from . import _core, _kinematics
from ._batch import floats
from ._conventions import CORE_FLOATS, Vector3, float_array, parse_direction, parse_flag, parse_up
from ._npz import atomic_savez, dirinv_format, open_npz

PathLike = Union[str, "Path"]

_FORMAT = "dirinv.Motion/1"


def is_saved_motion(path: PathLike) -> bool:
    """Whether ``path`` is an ``.npz`` that :meth:`~dirinv.Motion.save` wrote (any version of its
    format; :meth:`~dirinv.Motion.load` says if it cannot read this one). The one test of it: the
    motion-file dispatch and the CLI's folder scan both ask here.

    >>> import tempfile, dirinv
    >>> from pathlib import Path
    >>> m = dirinv.read_motion(dirinv.sample_path("run"))
    >>> d = Path(tempfile.mkdtemp())
    >>> is_saved_motion(m.save(d / "m.npz")), is_saved_motion(dirinv.features(m).save(d / "f"))
    (True, False)
    """
    return (dirinv_format(path) or "").startswith("dirinv.Motion/")


def _numbers(x: Any, what: str) -> np.ndarray:
    """``x`` as a real-valued array (ints and bools allowed), else a TypeError naming it."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as e:
        raise TypeError(f"`{what}` must be an array of numbers: {e}") from None
    if a.dtype.kind not in "biuf":
        raise TypeError(f"`{what}` must hold real numbers, got dtype {a.dtype}.")
    return a


def _check_rows(a: np.ndarray, what: str, quat: bool) -> None:
    """The first non-finite (or, for quaternions, zero-norm) row, named by its index: one
    pass in the core for C-contiguous float32/float64 arrays, NumPy for the others."""
    if a.size == 0:
        return
    if a.dtype in CORE_FLOATS and a.flags.c_contiguous:
        found = _core.first_bad_row(a, quat)
        if found is None:
            return
        flat, kind = found
        idx = tuple(int(i) for i in np.unravel_index(flat, a.shape[:-1]))
        zero = kind == "zero norm"
    else:
        finite = np.isfinite(a).all(axis=-1)
        zeros = ~np.any(a != 0, axis=-1) if quat else np.zeros(finite.shape, bool)
        bad = ~finite | zeros
        if not bad.any():
            return
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        zero = bool(finite[idx])
    where = f"{what}[{', '.join(map(str, idx))}]"
    if zero:
        raise ValueError(
            f"{where} has zero norm; every joint rotation must be a non-zero quaternion."
        )
    raise ValueError(f"{where} is not finite (NaN or infinity).")


@dataclasses.dataclass(eq=False)
class Motion:
    """A skeleton and its animation.

    Attributes
    ----------
    joint_names : list of str, length J
    parents : ndarray of int64, shape (J,)
        ``parents[0] == -1``; ``0 <= parents[j] < j`` for every other joint.
    offsets : ndarray, shape (J, 3)
        Each joint's position in its parent's frame at rest (file units: metres for DeepMimic,
        usually centimetres for CMU BVH).
    frame_time : float
        Seconds per frame.
    up : {"y", "z"}
        World vertical.
    root_pos : ndarray, shape (T, 3)
    local_quat : ndarray, shape (T, J, 4)
        Joint rotations relative to the parent, (x, y, z, w); ``local_quat[:, 0]`` is the
        root's world rotation.
    facing, lateral : tuple of 3 floats
        Root-frame axes: where the character faces (used by DIF and by the "auto" policy)
        and its side axis, pointing to the character's right. DeepMimic: +X and +Z. For
        BVH rigs :func:`dirinv.read_bvh` infers them from the rest pose.
    name : str
        Clip name (file stem by default).
    source : str
        Where it was read from ("" if built in memory).
    local_pos : ndarray, shape (T, J, 3), optional
        Per-frame translation of every joint in its parent's frame, replacing ``offsets``
        in forward kinematics; only for motions that animate joint translations (BVH
        position channels on joints other than the root). ``None`` otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import Motion
    >>> m = Motion(["root", "head"], [-1, 0], [[0, 0, 0], [0, 1, 0]], 1 / 30, "y",
    ...            np.zeros((2, 3)), np.tile([0.0, 0, 0, 1], (2, 2, 1)))
    >>> m.global_positions()[0, 1].tolist()
    [0.0, 1.0, 0.0]
    """

    joint_names: List[str]
    parents: np.ndarray
    offsets: np.ndarray
    frame_time: float
    up: str
    root_pos: np.ndarray
    local_quat: np.ndarray
    facing: Tuple[float, float, float] = (1.0, 0.0, 0.0)
    lateral: Tuple[float, float, float] = (0.0, 0.0, 1.0)
    name: str = ""
    source: str = ""
    local_pos: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        if isinstance(self.joint_names, (str, bytes)):
            raise TypeError(
                f"`joint_names` must be a list of joint names, got a string {self.joint_names!r}."
            )
        self.joint_names = [str(n) for n in self.joint_names]
        J = len(self.joint_names)
        if J == 0:
            raise ValueError("A Motion needs at least one joint (the root).")
        parents = _numbers(self.parents, "parents").reshape(-1)
        if parents.shape != (J,):
            raise ValueError(f"`parents` has {parents.shape[0]} entries for {J} joints.")
        if not np.array_equal(parents, np.round(parents)):
            raise ValueError(f"`parents` must hold integer joint indices, got {parents.tolist()}.")
        self.parents = parents.astype(np.int64)
        if self.parents[0] != -1:
            raise ValueError("`parents[0]` must be -1: joint 0 is the root.")
        for j in range(1, J):
            if not 0 <= self.parents[j] < j:
                raise ValueError(
                    f"`parents[{j}]` = {self.parents[j]}: every joint's parent must come "
                    f"before it (joint {self.joint_names[j]!r})."
                )
        offsets = _numbers(self.offsets, "offsets").astype(np.float64)
        if offsets.shape != (J, 3):
            raise ValueError(f"Expected `offsets` to have shape ({J}, 3), got {offsets.shape}.")
        self.offsets = offsets
        try:
            self.frame_time = float(self.frame_time)
        except (TypeError, ValueError):
            raise TypeError(
                f"`frame_time` must be a number of seconds, got {self.frame_time!r}."
            ) from None
        if not (self.frame_time > 0 and np.isfinite(self.frame_time)):
            raise ValueError(f"`frame_time` must be positive, got {self.frame_time}.")
        self.up = parse_up(self.up)
        self.root_pos = _numbers(self.root_pos, "root_pos")
        self.local_quat = _numbers(self.local_quat, "local_quat")
        if self.local_quat.ndim != 3 or self.local_quat.shape[1:] != (J, 4):
            raise ValueError(
                f"Expected `local_quat` to have shape (T, {J}, 4), got {self.local_quat.shape}."
            )
        T = self.local_quat.shape[0]
        if self.root_pos.shape != (T, 3):
            raise ValueError(
                f"Expected `root_pos` to have shape ({T}, 3), got {self.root_pos.shape}."
            )
        _check_rows(self.local_quat, "local_quat", quat=True)
        _check_rows(self.root_pos, "root_pos", quat=False)
        if self.local_pos is not None:
            self.local_pos = _numbers(self.local_pos, "local_pos")
            if self.local_pos.shape != (T, J, 3):
                raise ValueError(
                    f"Expected `local_pos` to have shape ({T}, {J}, 3), got {self.local_pos.shape}."
                )
        self.facing = parse_direction(self.facing, "facing")
        self.lateral = parse_direction(self.lateral, "lateral")

    # ------------------------------------------------------------------ properties
    @property
    def root_quat(self) -> np.ndarray:
        """Root orientation in the world, (T, 4), (x, y, z, w): ``local_quat[:, 0]``."""
        return self.local_quat[:, 0]

    @property
    def num_frames(self) -> int:
        """T."""
        return int(self.local_quat.shape[0])

    @property
    def num_joints(self) -> int:
        """J."""
        return len(self.joint_names)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame: ``(T - 1) * frame_time``."""
        return max(self.num_frames - 1, 0) * self.frame_time

    def children(self, j: int) -> List[int]:
        """Indices of the joints whose parent is ``j``."""
        return [int(i) for i in np.nonzero(self.parents == j)[0]]

    # ------------------------------------------------------------------ kinematics
    def global_quat(self) -> np.ndarray:
        """Global joint rotations by forward kinematics, (T, J, 4), (x, y, z, w), in the dtype
        of ``local_quat``: one pass per frame in the core (:func:`dirinv.forward_kinematics`)."""
        return _kinematics.global_quat(self.local_quat, self.parents, self.offsets)

    def global_positions(self, global_quat: Optional[np.ndarray] = None) -> np.ndarray:
        """Global joint positions by forward kinematics, (T, J, 3), in the file's units.

        ``global_quat`` may be passed to reuse an earlier :meth:`global_quat` result (its rows
        are normalised as they are read); without it the rotations and positions come from one
        pass per frame in the core (:func:`dirinv.forward_kinematics`). float32 only when
        ``root_pos`` and the rotations are.
        """
        if global_quat is not None:
            return _kinematics.global_positions(
                global_quat, self.parents, self.offsets, self.root_pos, self.local_pos
            )
        return self.forward_kinematics().global_positions

    def forward_kinematics(self) -> _kinematics.ForwardKinematics:
        """:meth:`global_quat` and :meth:`global_positions` from one pass per frame in the core.

        Returns
        -------
        ForwardKinematics
            ``(global_quat (T, J, 4), global_positions (T, J, 3))``, a named tuple, both in
            the dtype of :meth:`global_positions` (float32 only when ``root_pos`` and
            ``local_quat`` are).

        Examples
        --------
        >>> import numpy as np
        >>> from dirinv import Motion
        >>> m = Motion(["root", "head"], [-1, 0], [[0, 0, 0], [0, 1, 0]], 1 / 30, "y",
        ...            np.zeros((2, 3)), np.tile([0.0, 0, 0, 1], (2, 2, 1)))
        >>> gq, pos = m.forward_kinematics()
        >>> gq.shape, pos[1, 1].tolist()
        ((2, 2, 4), [0.0, 1.0, 0.0])
        """
        return _kinematics.forward_kinematics(
            self.local_quat, self.parents, self.offsets, self.root_pos, local_pos=self.local_pos
        )

    def rest_positions(self) -> np.ndarray:
        """Joint positions in the rest pose, (J, 3): every rotation the identity, the root at
        the origin, each joint at its parent's position plus ``offsets[j]``.

        For a BVH rig this is the pose the OFFSETs describe (often a T-pose), in the root's
        frame, where :func:`dirinv.read_bvh` infers ``facing`` and ``lateral``.
        """
        J = self.num_joints
        pos = np.zeros((J, 3))
        for j in range(1, J):
            pos[j] = pos[self.parents[j]] + self.offsets[j]
        return pos

    # ------------------------------------------------------------------ slicing
    def __len__(self) -> int:
        return self.num_frames

    def __getitem__(self, frames: Any) -> Motion:
        """A Motion with a subset of frames (``m[10:50]``, ``m[::2]``)."""
        lq = self.local_quat[frames]
        rp = self.root_pos[frames]
        if lq.ndim != 3:
            raise IndexError("Index a Motion with a slice or an index array, not a single frame.")
        lp = None if self.local_pos is None else self.local_pos[frames]
        return dataclasses.replace(self, local_quat=lq, root_pos=rp, local_pos=lp)

    def __repr__(self) -> str:
        return (
            f"Motion({self.name!r}, frames={self.num_frames}, joints={self.num_joints}, "
            f"fps={1 / self.frame_time:.4g}, up={self.up!r})"
        )

    # ------------------------------------------------------------------ npz
    def to_dict(self) -> Dict[str, Any]:
        """Arrays and metadata as a flat dict of NumPy values (what :meth:`save` writes)."""
        d = {
            "format": np.array(_FORMAT),
            "joint_names": np.array(self.joint_names),
            "parents": self.parents,
            "offsets": self.offsets,
            "frame_time": np.array(self.frame_time),
            "up": np.array(self.up),
            "root_pos": self.root_pos,
            "local_quat": self.local_quat,
            "facing": np.array(self.facing),
            "lateral": np.array(self.lateral),
            "name": np.array(self.name),
            "source": np.array(self.source),
        }
        if self.local_pos is not None:
            d["local_pos"] = self.local_pos
        return d

    def save(self, path: PathLike) -> Path:
        """Write to ``path`` (``.npz`` appended if missing) atomically (:mod:`dirinv._atomic`:
        complete or absent, even after a crash); returns the path written."""
        return atomic_savez(path, **self.to_dict())

    @classmethod
    def load(cls, path: PathLike) -> Motion:
        """Read a Motion written by :meth:`save`."""
        with open_npz(path, "Motion") as z:
            if "format" not in z or str(z["format"]) != _FORMAT:
                raise ValueError(f"{path}: not a dirinv Motion file (no format {_FORMAT!r}).")
            m = cls(
                joint_names=[str(s) for s in z["joint_names"]],
                parents=z["parents"],
                offsets=z["offsets"],
                frame_time=float(z["frame_time"]),
                up=str(z["up"]),
                root_pos=z["root_pos"],
                local_quat=z["local_quat"],
                facing=tuple(z["facing"].tolist()),
                lateral=tuple(z["lateral"].tolist()),
                name=str(z["name"]),
                source=str(z["source"]),
                local_pos=z["local_pos"] if "local_pos" in z else None,
            )
            # Exactly as saved (the constructor's renormalisation may move the last bit).
            m.facing = _vector3(z["facing"])
            m.lateral = _vector3(z["lateral"])
            return m


_UP = ("y", "z")


def _vector3(x: Any) -> Vector3:
    a, b, c = (float(v) for v in x)
    return (a, b, c)


def motion_conventions(motion: Motion, up: Any, scalar_first: Any) -> Tuple[str, bool]:
    """A Motion's ``(up, scalar_first)``, checking what the caller also passed.

    ``up=None`` takes the Motion's own; an explicit ``up`` must agree with it, and
    ``scalar_first`` must be False (a Motion's quaternions are (x, y, z, w)): a contradiction
    raises ``ValueError`` instead of being silently overridden.
    """
    if up is not None and parse_up(up) != motion.up:
        raise ValueError(
            f"`up={up!r}` contradicts the Motion's own up={motion.up!r}; leave `up` unset "
            "for a Motion (it brings its own), or fix motion.up."
        )
    if parse_flag(scalar_first):
        raise ValueError(
            "`scalar_first=True` contradicts a Motion, whose quaternions are (x, y, z, w); "
            "leave `scalar_first` unset for a Motion."
        )
    return motion.up, False


def quat_source(
    x: Any, up: Any, scalar_first: Any, name: str = "quat"
) -> Tuple[np.ndarray, str, bool, Optional[Motion]]:
    """Quaternions and their conventions from an array or a Motion (its root orientations).

    Returns ``(quat (..., 4) float32/float64, up, scalar_first, motion or None)``; ``up=None``
    is "y" for arrays.
    """
    if type(x) is np.ndarray:  # the hot path: an array with well-formed conventions
        u = up if type(up) is str and up in _UP else ("y" if up is None else parse_up(up))
        sf = scalar_first if type(scalar_first) is bool else parse_flag(scalar_first)
        return floats(x, name, 4), u, sf, None
    if isinstance(x, Motion):
        u, sf = motion_conventions(x, up, scalar_first)
        return float_array(x.root_quat, name, 4), u, sf, x
    u = "y" if up is None else parse_up(up)
    return float_array(x, name, 4), u, parse_flag(scalar_first), None
