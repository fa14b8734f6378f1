"""What ``dirinv analyze`` and ``dirinv features`` compute per file: plain functions of a path.

Each ``*_file(path, **options)`` reads one motion file and returns a
:class:`dirinv._jobs.FileResult` (the outputs to write, the frames, a JSON-ready row); each
``*_targets(path, **options)`` names the files it would write. Bind the options with
``functools.partial`` and hand both to :class:`dirinv._jobs.Job`: the same function then runs
in this process, in worker processes or on a Dask cluster.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

from ._features import features
from ._jobs import FileResult, Output
from ._yaw import clearance
from .io import read_motion
from .motion import Motion
from .search import motion_direction

__all__ = ["analyze_file", "analyze_motion", "features_file", "features_targets", "read_clip"]


def is_character_file(path: Path) -> bool:
    """DeepMimic character (skeleton) files sit beside clips; they are not motions."""
    if path.suffix.lower() == ".bvh":
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.read(4096)
    except OSError:
        return False
    return '"Skeleton"' in head and '"Frames"' not in head


def read_clip(path: Path, up: Optional[str] = None) -> Motion:
    """:func:`dirinv.read_motion` of a clip, ``up`` applying to BVH files; a character file
    is refused.

    Examples
    --------
    >>> import dirinv
    >>> from dirinv._tasks import read_clip
    >>> read_clip(dirinv.sample_path("walk")).up
    'y'
    """
    if is_character_file(path):
        raise ValueError(f"{path}: a DeepMimic character file, not a motion clip")
    if up is not None and path.suffix.lower() == ".bvh":
        return read_motion(path, up=up)
    return read_motion(path)


def analyze_motion(motion: Any, min_clearance_deg: float = 30.0) -> Dict[str, Any]:
    """The per-clip report of ``dirinv analyze`` as a JSON-ready dict (angles in degrees).

    Examples
    --------
    >>> import dirinv
    >>> from dirinv._tasks import analyze_motion
    >>> row = analyze_motion(dirinv.read_motion(dirinv.sample_path("walk")))
    >>> row["clip"], row["exact"]["clearance_deg"] >= row["auto"]["clearance_deg"] - 1e-9
    ('humanoid3d_walk.txt', True)
    """
    row: Dict[str, Any] = {
        "clip": Path(motion.source).name if motion.source else motion.name,
        "source": motion.source,
        "frames": motion.num_frames,
        "duration_s": round(motion.duration, 6),
        "fps": round(1.0 / motion.frame_time, 6),
        "up": motion.up,
        "facing": list(motion.facing),
        "lateral": list(motion.lateral),
    }
    for axis in "xyz":
        c = clearance(motion, axis)
        row[f"clearance_{axis}_deg"] = float(np.degrees(np.min(c)))
    row["clearance_facing_deg"] = float(np.degrees(np.min(clearance(motion, motion.facing))))
    auto = motion_direction(motion, method="auto", min_clearance=math.radians(min_clearance_deg))
    exact = motion_direction(motion, method="exact")
    row["auto"] = {
        "direction": [float(c) for c in auto.direction],
        "clearance_deg": float(np.degrees(auto.clearance)),
        "rule": str(getattr(auto, "rule", "")),
    }
    row["exact"] = {
        "direction": [float(c) for c in exact.direction],
        "clearance_deg": float(np.degrees(exact.clearance)),
        "worst_frame": int(exact.worst_frame),
    }
    row["facing_near_singular"] = row["clearance_facing_deg"] < min_clearance_deg
    return row


def _plots(motion: Any, path: Path, out_dir: Path, row: Dict[str, Any]) -> Dict[str, str]:
    """The three PNGs of one clip (sphere, clearance, features), as ``{kind: path}``."""
    from .plot import plot_report  # on demand: matplotlib is optional

    auto = np.array(row["auto"]["direction"])
    exact = np.array(row["exact"]["direction"])
    paths = plot_report(
        motion,
        out_dir,
        name=path.stem,
        directions={"facing": "facing", "lateral": "lateral", "auto": auto, "optimum": exact},
        dim_direction=auto,
    )
    return {k: str(v) for k, v in paths.items()}


def analyze_file(
    path: Path,
    *,
    min_clearance: float = 30.0,
    up: Optional[str] = None,
    plot_dir: Optional[Path] = None,
) -> FileResult:
    """One row of ``dirinv analyze`` (and its plots, written here, when ``plot_dir`` is set).

    Examples
    --------
    >>> import dirinv
    >>> from dirinv._tasks import analyze_file
    >>> res = analyze_file(dirinv.sample_path("walk"))
    >>> res.frames == res.row["frames"], res.outputs
    (True, ())
    """
    m = read_clip(Path(path), up)
    row = analyze_motion(m, min_clearance)
    if plot_dir is not None:
        row["plots"] = _plots(m, Path(path), Path(plot_dir), row)
    return FileResult(frames=m.num_frames, row=row)


def features_targets(path: Path, *, out_dir: Path, **_options: Any) -> List[Path]:
    """The file :func:`features_file` writes for ``path``: ``OUT_DIR/STEM.npz``.

    Examples
    --------
    >>> from pathlib import Path
    >>> from dirinv._tasks import features_targets
    >>> features_targets(Path("clips/walk.bvh"), out_dir=Path("out")) == [Path("out/walk.npz")]
    True
    """
    return [Path(out_dir) / f"{Path(path).stem}.npz"]


def features_file(
    path: Path,
    *,
    out_dir: Path,
    direction: Any = "auto",
    kind: str = "dim",
    rotation: str = "quat",
    up: Optional[str] = None,
    dtype: Any = None,
) -> FileResult:
    """The features of one clip (:func:`dirinv.features`) as the ``.npz`` to write.

    ``source`` in the file is the clip's absolute path; ``dtype`` None keeps the motion's.

    Examples
    --------
    >>> import dirinv
    >>> from pathlib import Path
    >>> from dirinv._tasks import features_file
    >>> res = features_file(dirinv.sample_path("walk"), out_dir=Path("out"), dtype="float32")
    >>> res.outputs[0].path.name, res.outputs[0].data["joint_pos"].dtype
    ('humanoid3d_walk.npz', dtype('float32'))
    """
    path = Path(path)
    m = read_clip(path, up)
    m.source = str(path.resolve())  # provenance that still means something elsewhere
    f = features(m, direction=direction, kind=kind, rotation=rotation, dtype=dtype)
    (target,) = features_targets(path, out_dir=out_dir)
    return FileResult(frames=m.num_frames, outputs=[Output(target, f.to_dict())])
