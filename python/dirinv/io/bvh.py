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
    if not end_sites:
        keep = np.flatnonzero(~np.asarray(d["end_site"], dtype=bool))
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
        frame_time=float(d["frame_time"]),
        up=parse_up(up),
        root_pos=d["root_pos"],
        local_quat=local_quat,
        name=name if name is not None else Path(path).stem,
        source=path_s,
        local_pos=local_pos,
    )
    motion.facing, motion.lateral = resolve_facing(motion, facing, lateral)
    return motion
