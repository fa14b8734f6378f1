"""What ``dirinv analyze`` and ``dirinv features`` compute per file: plain functions of a path.

Each ``*_file(path, **options)`` reads one motion file and returns a
:class:`dirinv._job.FileResult` (the outputs to write, the frames, a JSON-ready row); each
``*_targets(path, **options)`` names the files it would write. Bind the options with
``functools.partial`` and hand both to :class:`dirinv._job.Job`: the same function then runs
in this process, in worker processes or on a Dask cluster.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

from .._features import features
from .._yaw import clearance
from ..humanml3d import features as hml3d_features
from ..humanml3d import recover_joints
from ..io import read_amass, read_motion
from ..io.amass import humanml3d_joints, is_amass_npz
from ..motion import Motion, is_saved_motion
from ..search import motion_direction
from .model import FileResult, Output

__all__ = [
    "analyze_file",
    "analyze_motion",
    "features_file",
    "features_targets",
    "hml3d_file",
    "hml3d_targets",
    "read_clip",
    "HML3D_READERS",
]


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


def is_motion_npz(path: Path) -> bool:
    """AMASS clips and saved Motions; not feature files, nor AMASS's ``shape.npz``."""
    return is_amass_npz(path) or is_saved_motion(path)


def read_clip(path: Path, up: Optional[str] = None) -> Motion:
    """:func:`dirinv.read_motion` of a clip, ``up`` applying to BVH files; a character file
    is refused.

    Examples
    --------
    >>> import dirinv
    >>> from dirinv._job.tasks import read_clip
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
    >>> from dirinv._job.tasks import analyze_motion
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
    from ..plot import plot_report  # on demand: matplotlib is optional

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
    >>> from dirinv._job.tasks import analyze_file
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
    >>> from dirinv._job.tasks import features_targets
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
    >>> from dirinv._job.tasks import features_file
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


# ----------------------------------------------------------------------------- HumanML3D


def _read_joints_npy(path: Path, model: Optional[Path]) -> np.ndarray:
    """A HumanML3D ``joints/*.npy`` file: (T, 22, 3), or (T, >= 22, 3) cut to 22 as HumanML3D
    does (``[:, :22]``); ``model`` is not needed."""
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, EOFError):  # NumPy's message for a non-.npy file talks about pickles
        raise ValueError(f"{path}: not a NumPy .npy array file") from None
    if arr.ndim == 3 and arr.shape[1] > 22 and arr.shape[2] == 3:
        arr = arr[:, :22]
    return np.asarray(arr)


def _read_amass_joints(path: Path, model: Optional[Path]) -> np.ndarray:
    """An AMASS ``.npz`` clip as HumanML3D makes its joints: the user's body model, 10 betas,
    every ``int(fps / 20)``-th frame, its Z-up to Y-up axis change (:func:`humanml3d_joints`)."""
    if model is None:
        raise ValueError(
            f"{path}: an AMASS clip needs --model (the SMPL-H or SMPL-X body-model .npz) for "
            "its joints; dirinv never ships or downloads one"
        )
    return humanml3d_joints(read_amass(path, model=model, num_betas=10))


#: Readers of ``--kind hml3d`` by file suffix: each gives a clip's (T, 22, 3) Y-up joints in
#: SMPL order; the one hook for new inputs.
HML3D_READERS = {".npy": _read_joints_npy, ".npz": _read_amass_joints}


def hml3d_targets(path: Path, *, out_dir: Path, **_options: Any) -> List[Path]:
    """The files :func:`hml3d_file` writes for ``path``: HumanML3D's own layout.

    Examples
    --------
    >>> from pathlib import Path
    >>> from dirinv._job.tasks import hml3d_targets
    >>> [str(p) for p in hml3d_targets(Path("joints/012314.npy"), out_dir=Path("out"))]
    ['out/new_joint_vecs/012314.npy', 'out/new_joints/012314.npy']
    """
    stem = Path(path).stem
    out = Path(out_dir)
    return [out / "new_joint_vecs" / f"{stem}.npy", out / "new_joints" / f"{stem}.npy"]


def hml3d_file(
    path: Path, *, out_dir: Path, mode: Optional[str] = None, model: Optional[Path] = None
) -> FileResult:
    """HumanML3D's 263-dim vectors of one clip and the joints recovered from them, as the two
    ``.npy`` files its loaders read (``new_joint_vecs/NAME.npy``, ``new_joints/NAME.npy``).

    Examples
    --------
    >>> import numpy as np, tempfile
    >>> from pathlib import Path
    >>> from dirinv._job.tasks import hml3d_file
    >>> rng = np.random.default_rng(0)
    >>> j = np.cumsum(rng.normal(scale=0.01, size=(30, 22, 3)), axis=0)
    >>> j += np.arange(22)[:, None] * 0.05
    >>> p = Path(tempfile.mkdtemp()) / "clip.npy"; np.save(p, j)
    >>> res = hml3d_file(p, out_dir=Path("out"))
    >>> [o.path.name for o in res.outputs], res.outputs[0].data.shape
    (['clip.npy', 'clip.npy'], (29, 263))
    """
    path = Path(path)
    reader = HML3D_READERS.get(path.suffix.lower())
    if reader is None:
        known = ", ".join(sorted(HML3D_READERS))
        raise ValueError(
            f"{path}: --kind hml3d reads joint files ({known}: .npy (T, 22, 3) Y-up positions "
            "in SMPL order, or AMASS .npz clips with --model)"
        )
    joints = reader(path, model)
    vecs = hml3d_features(joints, mode=mode or "legacy")
    vec_path, joint_path = hml3d_targets(path, out_dir=out_dir)
    return FileResult(
        frames=int(vecs.shape[0]),
        outputs=[Output(vec_path, vecs), Output(joint_path, recover_joints(vecs))],
    )
