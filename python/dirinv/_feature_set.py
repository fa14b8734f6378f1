"""The :class:`Features` container: named feature arrays, their metadata and the .npz file.

What the arrays mean is defined once, in the Notes of :func:`dirinv.features`; this module
holds what every reader of them shares: the kinds and their array names (in the order of
:meth:`Features.matrix`), the joint-rotation encodings, the conventions text saved with the
arrays, and the round trip through :meth:`Features.save` / :meth:`Features.load`.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
from numpy.typing import NDArray

from . import _core
from ._conventions import Vector3, parse_direction, parse_up
from ._npz import atomic_savez, open_npz
from .rotations import quat_to_sixd, sign_continuous, sixd_to_quat

__all__ = ["Features"]

PathLike = Union[str, Path]

KINDS = ("gf", "dif", "dim")
ROTATIONS = ("quat", "6d")
_FORMAT = "dirinv.Features/1"

#: The per-frame arrays (T rows); the others are velocities (T - 1 rows).
PER_FRAME = ("root_height", "joint_pos", "joint_rot")
#: Which arrays each kind holds, in a fixed order (the order of Features.matrix()).
NAMES = {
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


def parse_kind(kind: Any) -> str:
    """``"gf"``, ``"dif"`` or ``"dim"`` (any case); ``ValueError`` otherwise."""
    if isinstance(kind, str) and kind.strip().lower() in KINDS:
        return kind.strip().lower()
    raise ValueError(f"Expected `kind` to be one of 'gf', 'dif', 'dim', got {kind!r}.")


def parse_rotation(rotation: Any) -> str:
    """``"quat"`` or ``"6d"`` (any case); ``ValueError`` otherwise."""
    if isinstance(rotation, str) and rotation.strip().lower() in ROTATIONS:
        return rotation.strip().lower()
    raise ValueError(f"Expected `rotation` to be 'quat' or '6d', got {rotation!r}.")


def encode_rotations(quat: NDArray[Any], rotation: str) -> NDArray[Any]:
    """(T, J, 4) (x, y, z, w) joint rotations as ``joint_rot`` in the encoding ``rotation``."""
    if rotation == "6d":
        return quat_to_sixd(quat)
    return sign_continuous(quat, axis=0)


def decode_rotations(joint_rot: NDArray[Any], rotation: str) -> NDArray[Any]:
    """``joint_rot`` in the encoding ``rotation`` back as (x, y, z, w) quaternions."""
    if rotation == "6d":
        return sixd_to_quat(joint_rot)
    return joint_rot


def _version() -> str:
    return str(_core.__version__)


@dataclasses.dataclass(eq=False)
class Features:
    """Named feature arrays of one clip and the metadata to interpret and invert them.

    Built by :func:`dirinv.features`, whose Notes define the arrays. Index it like a dict
    (``f["yaw_rate"]``, ``"joint_vel" in f``, ``f.names``).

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
        The skeleton (for :meth:`dirinv.Reconstruction.to_motion`).
    facing, lateral : tuple of 3 floats
        The motion's facing and side axes.
    start_yaw : float
        ``theta_0``, the first frame's yaw angle (NaN for GF); not a feature, only metadata
        for :func:`dirinv.reconstruct`.
    start_root_pos : ndarray, shape (3,)
        The first frame's root position.
    name, source, version : str
        Clip name, source file, dirinv version that wrote the features.
    skipped_frames : int
        Frames of the motion dropped as unusable (``features(..., invalid="skip")``); saved
        in the .npz (files without it load as 0).
    """

    kind: str
    arrays: Dict[str, NDArray[Any]]
    frame_time: float
    up: str
    joint_names: List[str]
    rotation: str = "quat"
    direction: Optional[Vector3] = None
    clearance: float = math.nan
    parents: Optional[NDArray[Any]] = None
    offsets: Optional[NDArray[Any]] = None
    facing: Vector3 = (1.0, 0.0, 0.0)
    lateral: Vector3 = (0.0, 0.0, 1.0)
    start_yaw: float = math.nan
    start_root_pos: NDArray[Any] = dataclasses.field(default_factory=lambda: np.zeros(3))
    name: str = ""
    source: str = ""
    version: str = dataclasses.field(default_factory=_version)
    skipped_frames: int = 0

    def __post_init__(self) -> None:
        self.skipped_frames = int(self.skipped_frames)
        self.kind = parse_kind(self.kind)
        self.rotation = parse_rotation(self.rotation)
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
    def __getitem__(self, name: str) -> NDArray[Any]:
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
    def dtype(self) -> np.dtype[Any]:
        """dtype of the arrays."""
        return self.arrays["root_height"].dtype

    @property
    def conventions(self) -> str:
        """The conventions of the arrays, in words (also saved with :meth:`save`)."""
        return f"kind={self.kind!r}; up={self.up!r}; rotation={self.rotation!r}; " + _CONVENTIONS

    def matrix(self) -> Tuple[NDArray[Any], List[str]]:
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
        ``t`` to ``t + 1``; :func:`dirinv.reconstruct` ignores the last one). Metadata (kind,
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
        source, version, skipped_frames.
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
            "skipped_frames": np.array(self.skipped_frames, dtype=np.int64),
        }
        for k, v in self.arrays.items():
            if k in out:
                raise ValueError(f"Feature name {k!r} collides with a metadata field.")
            out[k] = v
        return out

    def save(self, path: PathLike, *, compress: bool = True) -> Path:
        """Write to ``path`` (``.npz``; ``compress=False`` stores the arrays uncompressed,
        as fast as copying) atomically; returns the path written. The same features give the
        same bytes (the zip entries carry a fixed date)."""

        return atomic_savez(path, compress=compress, **self.to_dict())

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
                skipped_frames=int(z["skipped_frames"]) if "skipped_frames" in z else 0,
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
