"""BVH files into a :class:`dirinv.Motion`.

The file is parsed in Rust (``dirinv._core.parse_bvh``: GIL released, frames in parallel),
which also turns every joint's Euler channels into quaternions. A BVH file does not say
where its character faces: :mod:`dirinv.io.rig` infers it from the rest pose unless the
caller passes ``facing=``/``lateral=``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, List, Optional

import numpy as np

from .. import _core
from .._conventions import parse_up
from .._kinematics import forward_kinematics
from ..motion import Motion, PathLike
from .errors import MotionFileError
from .rig import resolve_facing

__all__ = ["read_bvh"]


def read_bvh(
    path: PathLike,
    *,
    up: str = "y",
    facing: Any = None,
    lateral: Any = None,
    end_sites: bool = True,
    name: Optional[str] = None,
    root: Optional[str] = "auto",
    frame_time: Optional[float] = None,
) -> Motion:
    """Read a BVH file into a :class:`Motion`.

    Parameters
    ----------
    path : str or Path
        The ``.bvh`` file.
    up : {"y", "z"}, default "y"
        The world vertical of the file (BVH files are usually Y-up).
    facing, lateral : str or array_like of 3 floats, optional
        Root-frame axes where the character faces and to its right ("z", "-x", or a
        3-vector). Inferred from the rest pose when not given (see :func:`dirinv.io.infer_facing`);
        when only one is given the other is inferred and made perpendicular to it.
    end_sites : bool, default True
        Keep each ``End Site`` as a joint of its own, named ``<parent>_end``, with the
        identity rotation: its position (fingertip, toe tip, head top) then comes out of
        :meth:`Motion.global_positions`. ``False`` drops them.
    name : str, optional
        Clip name; the file's stem by default.
    root : "auto", None or str, default "auto"
        The joint that becomes the Motion's root (joint 0), the body the yaw functions
        and features follow. "auto": the file's ROOT, unless it is a static container
        (its position never changes, its rotation is the identity in every frame, and it
        has one child joint), as in Bandai Namco's files, whose ``joint_Root`` stays at the
        origin while the body hangs under its child ``Hips``: then that child (repeatedly,
        for nested containers). A joint name: that joint, whose ancestors must each have
        no other child joint (they are folded into its rotation and position; a
        ``ValueError`` names a sibling that would be lost). None: the file's ROOT as it is.
        ``Motion.joint_names[0]`` is the root used.
    frame_time : float, optional
        Seconds per frame, instead of the header's ``Frame Time`` (for files whose header is
        wrong, e.g. acRNN's salsa clips, captured at 60 fps and labelled 120).

    Returns
    -------
    Motion
        Joints in file order (joint 0 is the ROOT), offsets and positions in the file's
        units, ``local_quat`` (T, J, 4) float64 (x, y, z, w): each joint's rotation channels
        applied intrinsically in the order listed (``Zrotation Xrotation Yrotation`` is
        ``Rz * Rx * Ry``), degrees. ``root_pos`` is the root's position channels (they
        replace its OFFSET; the OFFSET when it has none). Position channels on other joints
        go to ``Motion.local_pos``.

    Raises
    ------
    MotionFileError
        (a ``ValueError``) for malformed content, naming the file and line:
        ``"walk.bvh:123: expected 69 numbers, got 68"``.
    ValueError
        An unknown ``root`` joint or one with siblings on its way up, a ``frame_time``
        that is not a positive number.
    OSError
        When the file cannot be read.

    Examples
    --------
    >>> import dirinv, pathlib, tempfile
    >>> text = '''HIERARCHY
    ... ROOT Hips
    ... {
    ...   OFFSET 0 0 0
    ...   CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    ...   JOINT LeftUpLeg
    ...   {
    ...     OFFSET 10 0 0
    ...     CHANNELS 3 Zrotation Xrotation Yrotation
    ...     End Site
    ...     {
    ...       OFFSET 0 -40 5
    ...     }
    ...   }
    ...   JOINT RightUpLeg
    ...   {
    ...     OFFSET -10 0 0
    ...     CHANNELS 3 Zrotation Xrotation Yrotation
    ...     End Site
    ...     {
    ...       OFFSET 0 -40 5
    ...     }
    ...   }
    ...   JOINT Head
    ...   {
    ...     OFFSET 0 60 0
    ...     CHANNELS 3 Zrotation Xrotation Yrotation
    ...   }
    ... }
    ... MOTION
    ... Frames: 1
    ... Frame Time: 0.0333333
    ... 0 90 0 0 0 0 0 0 0 0 0 0 0 0 0
    ... '''
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "tiny.bvh"
    >>> _ = p.write_text(text)
    >>> m = dirinv.read_bvh(p)
    >>> m.joint_names
    ['Hips', 'LeftUpLeg', 'LeftUpLeg_end', 'RightUpLeg', 'RightUpLeg_end', 'Head']
    >>> m.facing, m.lateral
    ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))
    """
    path_s = str(path)
    data = Path(path).read_bytes()
    try:
        d = _core.parse_bvh(data)
    except _core.BvhParseError as e:
        msg, line = e.args
        raise MotionFileError(path_s, line, msg) from None
    names: List[str] = list(d["names"])
    parents = np.asarray(d["parents"], dtype=np.int64)
    offsets = np.asarray(d["offsets"], dtype=np.float64)
    local_quat = d["local_quat"]
    local_pos = d["local_pos"]
    root_pos = d["root_pos"]
    end_site = np.asarray(d["end_site"], dtype=bool)
    new_root = _body_root(root, names, parents, end_site, local_quat, root_pos, path_s)
    if new_root:
        names, parents, offsets, local_quat, root_pos, local_pos, end_site = _reroot(
            new_root, names, parents, offsets, local_quat, root_pos, local_pos, end_site
        )
    if not end_sites:
        keep = np.flatnonzero(~end_site)
        remap = -np.ones(len(names), dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        names = [names[k] for k in keep]
        parents = np.where(parents[keep] >= 0, remap[np.maximum(parents[keep], 0)], -1)
        offsets = offsets[keep]
        local_quat = np.ascontiguousarray(local_quat[:, keep])
        if local_pos is not None:
            local_pos = np.ascontiguousarray(local_pos[:, keep])
    motion = Motion(
        joint_names=names,
        parents=parents,
        offsets=offsets,
        frame_time=checked_frame_time(frame_time, d["frame_time"]),
        up=parse_up(up),
        root_pos=root_pos,
        local_quat=local_quat,
        name=name if name is not None else Path(path).stem,
        source=path_s,
        local_pos=local_pos,
    )
    motion.facing, motion.lateral = resolve_facing(motion, facing, lateral)
    return motion


def checked_frame_time(given: Any, header: float) -> float:
    """``frame_time=`` checked, or the header's."""
    if given is None:
        return float(header)
    try:
        ft = float(given)
    except (TypeError, ValueError):
        raise TypeError(f"`frame_time` must be a number of seconds, got {given!r}.") from None
    if not (ft > 0 and np.isfinite(ft)):
        raise ValueError(f"`frame_time` must be a positive number of seconds, got {given!r}.")
    return ft


#: How far a container's rotation and position may move and still count as static.
_STATIC_TOL = 1e-9


def _children(parents: np.ndarray, end_site: np.ndarray, j: int) -> List[int]:
    return [int(c) for c in np.flatnonzero((parents == j) & ~end_site)]


def _is_static_container(
    j: int, parents: np.ndarray, end_site: np.ndarray, local_quat: np.ndarray, pos: np.ndarray
) -> bool:
    """Joint ``j`` never moves (rotation the identity, ``pos`` (T, 3) constant over the
    frames) and has exactly one child joint."""
    if len(_children(parents, end_site, j)) != 1 or local_quat.shape[0] == 0:
        return False
    q = local_quat[:, j]
    if not (np.all(np.abs(q[:, :3]) <= _STATIC_TOL) and np.all(q[:, 3] > 0)):
        return False
    scale = max(1.0, float(np.max(np.abs(pos))))
    return bool(np.all(np.ptp(pos, axis=0) <= _STATIC_TOL * scale))


def _body_root(
    root: Any,
    names: List[str],
    parents: np.ndarray,
    end_site: np.ndarray,
    local_quat: np.ndarray,
    root_pos: np.ndarray,
    path: str,
) -> Optional[int]:
    """The index of the joint ``root=`` asks for, or None for the file's ROOT."""
    if root is None:
        return None
    if not isinstance(root, str):
        raise TypeError(f"`root` must be 'auto', None or a joint name, got {root!r}.")
    if root != "auto":
        if root not in names:
            raise ValueError(f"{path}: `root`={root!r} is not a joint of the file: {names}.")
        j = names.index(root)
        k = j
        while parents[k] >= 0:
            p = int(parents[k])
            others = [names[c] for c in _children(parents, end_site, p) if c != k]
            if others:
                raise ValueError(
                    f"{path}: cannot make {root!r} the root: its ancestor {names[p]!r} also "
                    f"has the joints {others}, which would be lost."
                )
            k = p
        return j or None
    j = 0
    pos = root_pos
    while _is_static_container(j, parents, end_site, local_quat, pos):
        j = _children(parents, end_site, j)[0]
        pos = np.zeros((local_quat.shape[0], 3))  # only the file's ROOT has root_pos
    return j or None


def _reroot(
    j: int,
    names: List[str],
    parents: np.ndarray,
    offsets: np.ndarray,
    local_quat: np.ndarray,
    root_pos: np.ndarray,
    local_pos: Optional[np.ndarray],
    end_site: np.ndarray,
) -> Any:
    """The skeleton below joint ``j`` (its ancestors form a chain: :func:`_body_root`), with
    ``j``'s global rotation and position as the new root's; every global transform below it
    is unchanged."""
    gq, gp = forward_kinematics(local_quat, parents, offsets, root_pos, local_pos=local_pos)
    below = np.zeros(len(names), dtype=bool)
    below[j] = True
    for k in range(j + 1, len(names)):  # parents come first
        below[k] = below[parents[k]]
    keep = np.flatnonzero(below)
    remap = np.full(len(names), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    new_parents = np.where(keep == j, -1, remap[np.maximum(parents[keep], 0)])
    lq = np.ascontiguousarray(local_quat[:, keep])
    lq[:, 0] = gq[:, j]
    lp = None if local_pos is None else np.ascontiguousarray(local_pos[:, keep])
    if lp is not None:
        lp[:, 0] = gp[:, j]
    return (
        [names[k] for k in keep],
        new_parents,
        offsets[keep],
        lq,
        np.ascontiguousarray(gp[:, j]),
        lp,
        end_site[keep],
    )
