"""The whole HumanML3D folder from AMASS and HumanML3D's ``index.csv``: one row per task.

HumanML3D is made by three notebooks (EricGuo5513/HumanML3D@9176e8f): ``raw_pose_processing``
turns every AMASS clip into joints (``pose_data``) and crops them by ``index.csv`` into
``joints/`` with ``M``-prefixed mirrors, ``motion_representation`` turns every joints file into
``new_joint_vecs/`` and ``new_joints/``, ``cal_mean_variance`` writes ``Mean.npy`` and
``Std.npy``. :func:`build` does the three per row of the index, on the corpus job
(:mod:`dirinv._job`): each row is read, cropped, mirrored and featurised in one task that
writes its six files atomically, and the statistics are merged from per-file moments in name
order, so the bytes do not depend on the number of workers.

``mode="legacy"`` follows the notebooks, quirks included (each is marked *quirk* below and kept
on purpose, so that models trained on HumanML3D see the same numbers):

1. frames: every ``int(fps / 20)``-th frame, ``ceil(T / step)`` of them (*quirk*: 150 fps
   gives 21.4 fps, 50 fps gives 25 fps; the index's frame numbers count those frames);
   under 20 fps the step would be 0 and the row fails;
2. body model: ``betas[:10]``; poses, translations and betas rounded to float32 (their
   ``torch.Tensor``); the male model when ``gender`` is exactly the text ``'male'``, else the
   female one (*quirk*: ``'neutral'``, ``b'male'`` (bytes) and ``'Male'`` get the female
   model); SMPL-H's 52 joints (hands included) go to ``joints/``;
3. axes: (x, y, z) -> (x, z, y), a reflection (Z-up to Y-up, mirrored);
4. trims before the crop, by a substring of ``source_path``: ``Eyes_Japan_Dataset`` and
   ``MPI_HDM05`` drop 60 frames, ``TotalCapture`` and ``MPI_Limits`` 20,
   ``Transitions_mocap`` 10; then ``[start_frame:end_frame]`` with Python's slicing (*quirk*:
   an end beyond the clip is silently shortened, a negative end counts from the end);
5. ``x *= -1`` after the crop (with 3., a proper rotation);
6. rows whose ``source_path`` contains ``humanact12``: the file as it is, no trim, no crop,
   no flip (their ``0,-1`` is never applied);
7. mirrors (``swap_left_right``): x negated, the left and right body chains swapped (the
   spine stays), and with more than 24 joints the hands swapped by their finger lists
   (*quirk*: those lists pair the left index with the right pinky, the left thumb with the
   right ring finger, the left pinky with the right thumb; only ``joints/`` shows it, the
   features use the 22 body joints);
8. features: :func:`dirinv.humanml3d.features` of the first 22 joints on the target skeleton
   of clip ``000021`` (frame 0 of ``joints/000021.npy``; HumanML3D's own lengths,
   :data:`~dirinv.humanml3d.TARGET_LENGTHS`, when the index has no such row), written as
   float32, with ``new_joints`` the joints recovered from them (float32, as their
   ``recover_from_ric(...float())``);
9. Mean/Std over every file written, mirrors and test clips included; a file with a NaN is
   left out; population std (``ddof=0``); then each feature group's std (yaw rate, root XZ
   velocity, root height, ric, rotations, velocities, contacts) is replaced by its mean
   (*quirk*: a group that never varies gets std 0, and normalising by it divides by 0).
   float32.

Where legacy differs from their code, on purpose: joints are computed in float64 from the
float32 inputs (theirs: in float32 by torch; the joints agree to float32 rounding) and stored
as float32 (theirs: float64 arrays holding those float32 values); their yaw and bone
rotations give NaN where they divide 0 by 0 (a vertical across vector, an exactly reversed
bone), dirinv's never do (:mod:`dirinv.humanml3d`), so a clip their Mean/Std leaves out
for its NaN (HumanML3D's 007975 and its mirror) enters dirinv's; Mean/Std sums in float64 in
name order (theirs: in the order ``os.listdir`` gives); a file with only
``mocap_frame_rate`` (SMPL-X releases) is read (theirs: silently not converted, its rows then
fail); a clip that fails is reported with its row instead of printed and skipped, and a
crop of fewer than 2 frames or a negative ``start_frame`` is an error.

``mode="dim"`` keeps the layout and units and changes what legacy cannot: the root yaw about
the clip's motion direction (``features(mode="dim")``); every clip resampled to exactly 20 fps
whatever its rate (spherical interpolation of every joint's rotation, linear of the
translation, at t = k / 20 s; a rate that is a multiple of 20 keeps every k-th frame exactly);
the gender read as text (bytes or str, any case): ``male``, ``female`` or ``neutral``, each its
own model (``neutral/model.npz`` needed only by neutral clips), anything else an error;
everything else as legacy, its own Mean/Std.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .._job import FileResult, Output
from .._npz import NpzSizeError, open_npz
from ..io.amass import _finite_rows, _frame_rate, _get, _numbers, _text
from ..io.body_model import BodyModel, load_body_model
from ..io.errors import MotionFileError
from ..motion import PathLike
from ._api import features
from ._layout import LAYOUT
from ._recover import recover_positions
from ._skeleton import NUM_JOINTS, TARGET_LENGTHS, bone_lengths

#: The columns of HumanML3D's ``index.csv``.
INDEX_COLUMNS = ("source_path", "start_frame", "end_frame", "new_name")
#: HumanML3D's frame rate.
FPS = 20
#: Leading frames dropped before the crop, by a substring of ``source_path`` (in the order
#: ``raw_pose_processing`` tests them: 3 s, 3 s, 1 s, 1 s and 0.5 s at 20 fps).
TRIMS: Tuple[Tuple[str, int], ...] = (
    ("Eyes_Japan_Dataset", 3 * FPS),
    ("MPI_HDM05", 3 * FPS),
    ("TotalCapture", 1 * FPS),
    ("MPI_Limits", 1 * FPS),
    ("Transitions_mocap", int(0.5 * FPS)),
)
#: Rows whose ``source_path`` contains this are humanact12 joints, read from ``humanact12=``.
HUMANACT12 = "humanact12"
#: ``swap_left_right``'s chains: body joints, then the hands (52-joint files only).
RIGHT_CHAIN = (2, 5, 8, 11, 14, 17, 19, 21)
LEFT_CHAIN = (1, 4, 7, 10, 13, 16, 18, 20)
LEFT_HAND_CHAIN = (22, 23, 24, 34, 35, 36, 25, 26, 27, 31, 32, 33, 28, 29, 30)
RIGHT_HAND_CHAIN = (43, 44, 45, 46, 47, 48, 40, 41, 42, 37, 38, 39, 49, 50, 51)
#: The three folders of per-clip files, and the clip whose frame 0 sets the target skeleton.
FOLDERS = ("joints", "new_joints", "new_joint_vecs")
TARGET_CLIP = "000021"
GENDERS = ("male", "female", "neutral")
_NUM_BETAS = 10


@dataclasses.dataclass(frozen=True)
class IndexRow(os.PathLike):  # type: ignore[type-arg]  # os.PathLike[str] at run time: 3.9+
    """One row of ``index.csv`` as a corpus-job input: ``str(row)`` names it
    (``index.csv line 7 (000005.npy)``), ``os.fspath(row)`` is its source file.

    Attributes
    ----------
    index : str
        The ``index.csv`` it comes from.
    line : int
        1-based line in that file (the header is line 1).
    source_path, start_frame, end_frame, new_name : str
        The row's fields, as written.
    source : str
        The file it is read from (``AMASS/X/NAME_poses.npz`` or under ``humanact12=``).

    Examples
    --------
    >>> row = IndexRow("index.csv", 2, "./pose_data/KIT/3/a_poses.npy", "0", "10",
    ...                "000000.npy", "AMASS/KIT/3/a_poses.npz")
    >>> str(row), os.fspath(row)
    ('index.csv line 2 (000000.npy)', 'AMASS/KIT/3/a_poses.npz')
    """

    index: str
    line: int
    source_path: str
    start_frame: str
    end_frame: str
    new_name: str
    source: str

    def __fspath__(self) -> str:
        return self.source

    def __str__(self) -> str:
        return f"{self.index} line {self.line} ({self.new_name})"

    @property
    def is_humanact12(self) -> bool:
        """HumanML3D's own test: ``'humanact12' in source_path``."""
        return HUMANACT12 in self.source_path


def _bad(reason: str) -> ValueError:
    return ValueError(reason)


def source_file(source_path: str, amass: PathLike, humanact12: Optional[PathLike]) -> str:
    """Where a row's ``./pose_data/...`` is read from.

    AMASS rows: ``./pose_data/X/NAME_poses.npy`` is ``AMASS/X/NAME_poses.npz`` (HumanML3D
    saves pose_data under AMASS's own relative paths). humanact12 rows
    (``./pose_data/humanact12/humanact12/NAME.npy``): ``humanact12/humanact12/NAME.npy`` under
    the ``humanact12`` folder given, or ``NAME.npy`` directly in it.

    Examples
    --------
    >>> source_file("./pose_data/KIT/3/kick_poses.npy", "AMASS", None)
    'AMASS/KIT/3/kick_poses.npz'
    """
    rel = source_path.replace("\\", "/")
    for lead in ("./", "pose_data/"):
        if rel.startswith(lead):
            rel = rel[len(lead) :]
    if HUMANACT12 in source_path:
        if humanact12 is None:
            return ""
        base = Path(humanact12)
        inner = rel[len(HUMANACT12) + 1 :] if rel.startswith(HUMANACT12 + "/") else rel
        nested = base / inner
        return os.fspath(nested if nested.is_file() else base / Path(rel).name)
    if rel.endswith(".npy"):
        rel = rel[:-4] + ".npz"
    return os.fspath(Path(amass) / rel)


def read_index(
    index: PathLike, amass: PathLike, humanact12: Optional[PathLike] = None
) -> List[IndexRow]:
    """The rows of a HumanML3D ``index.csv`` (columns :data:`INDEX_COLUMNS`), each with the
    file it is read from (:func:`source_file`). Fields are checked when a row is built, so
    that one bad row fails alone.

    Raises
    ------
    ValueError
        The file lacks one of the columns (named); OSError when it cannot be read.

    Examples
    --------
    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "index.csv")
    >>> _ = open(f, "w").write("source_path,start_frame,end_frame,new_name\\n"
    ...                        "./pose_data/KIT/3/a_poses.npy,0,117,000000.npy\\n")
    >>> [(r.line, r.new_name, r.source) for r in read_index(f, "AMASS")]
    [(2, '000000.npy', 'AMASS/KIT/3/a_poses.npz')]
    """
    name = os.fspath(index)
    with open(name, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader, [])
        cols = {c.strip(): i for i, c in enumerate(header)}
        missing = [c for c in INDEX_COLUMNS if c not in cols]
        if missing:
            raise ValueError(
                f"{name}: not a HumanML3D index: no column {', '.join(map(repr, missing))} "
                f"(its header must be {','.join(INDEX_COLUMNS)})"
            )
        rows = []
        for fields in reader:
            if not any(x.strip() for x in fields):
                continue
            src_path, start, end, new_name = (
                fields[cols[c]].strip() if cols[c] < len(fields) else "" for c in INDEX_COLUMNS
            )
            src = source_file(src_path, amass, humanact12)
            rows.append(IndexRow(name, reader.line_num, src_path, start, end, new_name, src))
    return rows


# ----------------------------------------------------------------------------- one row


def _frame(row: IndexRow, field: str) -> int:
    text = getattr(row, field)
    try:
        return int(text)
    except ValueError:
        raise _bad(f"{field} {text!r} is not a whole number of frames") from None


def _model(model: PathLike, gender: str) -> BodyModel:
    path = Path(model) / gender / "model.npz"
    if not path.is_file():
        raise _bad(
            f"the {gender} body model {path} is missing (--model holds male/, female/ "
            "and, where a rule needs it, neutral/)"
        )
    return load_body_model(path)


def _legacy_gender(g: np.ndarray) -> str:
    """``'male'`` only for the text 'male' exactly, as ``bdata['gender'] == 'male'``."""
    return "male" if g.dtype.kind == "U" and bool(np.all(g == "male")) else "female"


def _dim_gender(g: np.ndarray, path: str) -> str:
    text = _text(g) if g.dtype.kind in "US" else ""
    if text not in GENDERS:
        raise MotionFileError(path, 0, f"gender {text or g!r} is not one of {GENDERS}")
    return text


def legacy_step(fps: float) -> int:
    """``int(fps / 20)``, the frame step of ``raw_pose_processing`` (no tolerance: it reads
    the rate from the file), at least 1.

    >>> legacy_step(120.0), legacy_step(150.0), legacy_step(59.94)
    (6, 7, 2)
    """
    k = int(fps / FPS)
    if k < 1:
        raise _bad(
            f"frame rate {fps:g} fps is under HumanML3D's {FPS} fps (int(fps / 20) = 0 frames "
            "per step)"
        )
    return k


def resample_times(frames: int, fps: float, target: float = FPS) -> Tuple[np.ndarray, np.ndarray]:
    """Source frame ``i`` and fraction ``f`` of each sample t = k / ``target`` s (HumanML3D's
    20 fps by default) of a clip of ``frames`` frames at ``fps``, for every t up to its last
    frame.

    >>> i, f = resample_times(7, 60.0)
    >>> i.tolist(), f.tolist()
    ([0, 3, 6], [0.0, 0.0, 0.0])
    """
    if not fps >= target:
        whose = "HumanML3D's" if target == FPS else "the representation's"
        raise _bad(f"frame rate {fps:g} fps is under {whose} {target:g} fps")
    n = int(math.floor((frames - 1) * target / fps + 1e-9)) + 1
    k = np.arange(n, dtype=np.float64)
    u = k * fps / target
    i = np.floor(u + 1e-9).astype(np.int64)
    f = np.where(np.abs(u - i) <= 1e-9 * np.maximum(u, 1.0), 0.0, u - i)
    i = np.minimum(i, frames - 1)
    return i, np.where(i == frames - 1, 0.0, f)


def slerp(q0: np.ndarray, q1: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Spherical interpolation of unit quaternions (x, y, z, w) (..., 4) by ``f`` (...),
    along the shorter arc; ``f == 0`` gives ``q0`` exactly.

    >>> import numpy as np
    >>> q0, q1 = np.array([0, 0, 0, 1.0]), np.array([0, 0, 1.0, 0])
    >>> np.round(slerp(q0, q1, np.array(0.5)), 6).tolist()
    [0.0, 0.0, 0.707107, 0.707107]
    """
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)
    d = np.abs(d)
    ff = np.asarray(f, dtype=np.float64)[..., None]
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(theta)
    small = s < 1e-9
    safe = np.where(small, 1.0, s)
    a = np.where(small, 1.0 - ff, np.sin((1.0 - ff) * theta) / safe)
    b = np.where(small, ff, np.sin(ff * theta) / safe)
    q = a * q0 + b * q1
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(ff == 0.0, q0, q)


def _amass_arrays(path: str) -> Dict[str, Any]:
    try:
        archive = open_npz(path, "AMASS motion")
    except NpzSizeError as e:
        raise MotionFileError(path, 0, e.reason) from None
    except ValueError as e:
        raise MotionFileError(path, 0, "not an AMASS .npz (not a zip archive of arrays)") from e
    with archive as z:
        poses = _numbers(_get(z, "poses", path), "poses", path)
        trans = _numbers(_get(z, "trans", path), "trans", path)
        betas = _numbers(_get(z, "betas", path), "betas", path)
        gender = _get(z, "gender", path)
        fps = _frame_rate(z, path, None)
    if poses.ndim != 2 or poses.shape[1] % 3 or trans.shape != (len(poses), 3):
        raise MotionFileError(
            path, 0, f"'poses' (T, 3 J) and 'trans' (T, 3) do not fit: {poses.shape}, {trans.shape}"
        )
    if betas.ndim != 1:
        raise MotionFileError(path, 0, f"'betas' must have shape (B,), got {betas.shape}")
    _finite_rows(betas[None], "betas", path)
    return {"poses": poses, "trans": trans, "betas": betas, "gender": gender, "fps": fps}


def _check_width(bm: BodyModel, poses: np.ndarray, path: str) -> None:
    if bm.pose_width != poses.shape[1]:
        raise _bad(
            f"{path}: 'poses' has {poses.shape[1]} numbers per frame but the body model "
            f"{bm.path} is {bm.kind} with {bm.pose_width}"
        )


def amass_joints(path: str, model: PathLike, mode: str) -> np.ndarray:
    """An AMASS clip's joints at HumanML3D's rate, (T', J, 3) float32, in the notebook's
    (x, z, y) axes, before trims, crop and X negation (``raw_pose_processing``'s pose_data;
    ``mode`` as in :func:`build`)."""
    a = _amass_arrays(path)
    poses, trans, fps = a["poses"], a["trans"], float(a["fps"])
    if mode == "legacy":
        bm = _model(model, _legacy_gender(np.asarray(a["gender"])))
        _check_width(bm, poses, path)
        step = legacy_step(fps)
        p32 = poses[::step].astype(np.float32)
        t32 = trans[::step].astype(np.float32)
        _finite_rows(p32, "poses", path, step)
        _finite_rows(t32, "trans", path, step)
        b32 = a["betas"][:_NUM_BETAS].astype(np.float32).astype(np.float64)
        m = bm.motion(
            p32.astype(np.float64), t32.astype(np.float64), b32, frame_time=step / fps,
            num_betas=_NUM_BETAS,
        )  # fmt: skip
    else:
        bm = _model(model, _dim_gender(np.asarray(a["gender"]), path))
        _check_width(bm, poses, path)
        i, f = resample_times(len(poses), fps)
        j = np.minimum(i + 1, len(poses) - 1)
        _finite_rows(poses[np.union1d(i, j)], "poses", path)
        _finite_rows(trans[np.union1d(i, j)], "trans", path)
        m = bm.motion(poses, trans, a["betas"][:_NUM_BETAS], frame_time=1 / fps,
                      num_betas=_NUM_BETAS)  # fmt: skip
        lq = np.asarray(m.local_quat, dtype=np.float64)
        quat = slerp(lq[i], lq[j], f[:, None])
        ff = f[:, None]
        root = m.root_pos[i] * (1.0 - ff) + m.root_pos[j] * ff
        m = dataclasses.replace(m, local_quat=quat, root_pos=root, frame_time=1 / FPS)
    pos = m.global_positions()
    return np.ascontiguousarray(pos[..., [0, 2, 1]], dtype=np.float32)


def _humanact12_joints(path: str) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, EOFError):
        raise _bad(f"{path}: not a NumPy .npy array file") from None
    if arr.ndim != 3 or arr.shape[1] < NUM_JOINTS or arr.shape[2] != 3 or arr.dtype.kind != "f":
        raise _bad(f"{path}: expected (T, >= 22, 3) float joint positions, got {arr.dtype} "
                   f"{arr.shape}")  # fmt: skip
    _finite_rows(arr.reshape(len(arr), -1), "joints", path)
    return np.asarray(arr, dtype=np.float32)


def swap_left_right(joints: np.ndarray) -> np.ndarray:
    """HumanML3D's mirror: x negated, left and right chains swapped (hands too, with their
    finger lists, for more than 24 joints).

    Parameters
    ----------
    joints : ndarray, shape (T, J, 3)

    Returns
    -------
    ndarray, shape (T, J, 3), same dtype

    Examples
    --------
    >>> import numpy as np
    >>> j = np.zeros((1, 22, 3)); j[0, 1, 0] = 0.1  # l_hip at +x
    >>> swap_left_right(j)[0, 2].tolist()           # becomes the r_hip at -x
    [-0.1, 0.0, 0.0]
    """
    out: np.ndarray = np.array(joints, copy=True)
    out[..., 0] *= -1
    right, left = list(RIGHT_CHAIN), list(LEFT_CHAIN)
    out[:, right], out[:, left] = out[:, left].copy(), out[:, right].copy()
    if out.shape[1] > 24:
        rh, lh = list(RIGHT_HAND_CHAIN), list(LEFT_HAND_CHAIN)
        out[:, rh], out[:, lh] = out[:, lh].copy(), out[:, rh].copy()
    return out


def row_joints(row: IndexRow, *, model: PathLike, mode: str = "legacy") -> np.ndarray:
    """The ``joints/NEW_NAME`` array of one row, (T, J, 3) float32 (J = the model's 52, or
    the humanact12 file's): read, trimmed, cropped and X-negated as ``raw_pose_processing``
    (the module docstring's rules 1-6).

    Raises
    ------
    ValueError
        A missing source file (named), ``start_frame > end_frame``, a rate under 20 fps, a
        body model without the needed keys, a crop of fewer than 2 frames.
    """
    if not row.source:
        raise _bad(f"{row.source_path} is a humanact12 clip: give the humanact12 folder")
    if not os.path.isfile(row.source):
        raise _bad(f"{row.source}: no such file (for {row.source_path})")
    if row.is_humanact12:
        return _humanact12_joints(row.source)
    start, end = _frame(row, "start_frame"), _frame(row, "end_frame")
    if start < 0 or (end >= 0 and start > end):
        raise _bad(f"start_frame {start} > end_frame {end}" if start >= 0
                   else f"start_frame {start} is negative")  # fmt: skip
    data = amass_joints(row.source, model, mode)
    total = len(data)
    for name, frames in TRIMS:
        if name in row.source_path:
            data = data[frames:]
    trimmed = len(data)
    data = data[start:end]
    if len(data) < 2:
        raise _bad(
            f"{row.source}: [{start}:{end}] of its {trimmed} frames (of {total} at 20 fps, "
            f"after the leading trim) leaves {len(data)} frame(s); HumanML3D needs at least 2"
        )
    data = np.array(data)
    data[..., 0] *= -1
    return data


def target_lengths_of(joints: Any) -> np.ndarray:
    """Bone lengths (22,) of frame 0 of a clip's joints (T, >= 22, 3): the target skeleton
    HumanML3D takes from ``joints/000021.npy``.

    Examples
    --------
    >>> import numpy as np
    >>> j = np.zeros((1, 22, 3)); j[0, 1] = [0.3, 0.4, 0.0]
    >>> target_lengths_of(j)[:2].tolist()
    [0.0, 0.5]
    """
    arr = np.asarray(joints, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[1] < NUM_JOINTS or arr.shape[2] != 3 or len(arr) == 0:
        raise ValueError(f"Expected joints of shape (T, >= 22, 3), got {arr.shape}.")
    lengths: np.ndarray = bone_lengths(arr[0, :NUM_JOINTS])
    return lengths


def _moments(vecs: np.ndarray) -> Tuple[int, np.ndarray, np.ndarray]:
    """(frames, mean, sum of squared deviations) of one file; (0, 0, 0) if it has a NaN."""
    v = np.asarray(vecs, dtype=np.float64)
    if len(v) == 0 or np.isnan(v).any():
        z = np.zeros(v.shape[-1])
        return 0, z, z.copy()
    mean = v.mean(axis=0)
    return len(v), mean, ((v - mean) ** 2).sum(axis=0)


def row_targets(row: IndexRow, *, out: PathLike, **_options: Any) -> List[Path]:
    """The six files a row writes: ``joints``, ``new_joints``, ``new_joint_vecs`` of
    ``NEW_NAME`` and of its mirror ``M NEW_NAME``.

    >>> row = IndexRow("index.csv", 2, "./pose_data/A/b_poses.npy", "0", "9", "000000.npy", "")
    >>> [p.as_posix() for p in row_targets(row, out="H")][:2]
    ['H/joints/000000.npy', 'H/joints/M000000.npy']
    """
    o = Path(out)
    name = row.new_name if row.new_name.endswith(".npy") else row.new_name + ".npy"
    return [o / d / n for d in FOLDERS for n in (name, "M" + name)]


def row_file(
    row: IndexRow,
    *,
    out: PathLike,
    model: PathLike,
    mode: str = "legacy",
    lengths: Sequence[float] = tuple(TARGET_LENGTHS),
    feet_threshold: float = 0.002,
) -> FileResult:
    """One row of the build: its joints and mirror, their vectors and recovered joints (the
    six files of :func:`row_targets`), and the vectors' moments for Mean/Std."""
    joints = row_joints(row, model=model, mode=mode)
    mirror = swap_left_right(joints)
    outs: List[Output] = []
    vecs_all = []
    for j in (joints, mirror):
        vecs = features(j[:, :NUM_JOINTS], mode=mode, feet_threshold=feet_threshold,
                        target_lengths=lengths)  # fmt: skip
        vecs_all.append(vecs.astype(np.float32, copy=False))
    recovered = [recover_positions(v.astype(np.float64)).astype(np.float32) for v in vecs_all]
    paths = row_targets(row, out=out)
    for p, data in zip(paths, [joints, mirror, *recovered, *vecs_all]):
        outs.append(Output(p, data))
    frames = sum(len(v) for v in vecs_all)
    moments = [_moments(v) for v in vecs_all]
    return FileResult(frames=frames, outputs=outs, row={"moments": moments})


# ----------------------------------------------------------------------------- statistics


def mean_std(
    moments: Sequence[Tuple[int, np.ndarray, np.ndarray]],
    layout: Optional[Dict[str, slice]] = None,
    dtype: Any = np.float32,
) -> Tuple[np.ndarray, np.ndarray]:
    """``cal_mean_variance``'s Mean and Std (263,) float32 from per-file moments, merged in
    the order given: population std, then every feature group's std replaced by its mean.

    Parameters
    ----------
    moments : sequence of (frames, mean (W,), sum of squared deviations (W,))
        Files with 0 frames (those with a NaN) are left out.
    layout : dict of slices, optional
        The feature groups (default HumanML3D's :data:`~dirinv.humanml3d.LAYOUT`; the 272
        build passes :data:`~dirinv.humanml3d.LAYOUT272`).
    dtype : numpy dtype
        Of the result (float32 as HumanML3D's; the 272 build's are float64, as theirs).

    Examples
    --------
    >>> import numpy as np
    >>> v = np.arange(2 * 263, dtype=np.float64).reshape(2, 263)
    >>> m, s = mean_std([(2, v.mean(0), ((v - v.mean(0)) ** 2).sum(0))])
    >>> float(m[0]), float(s[0]), s.dtype
    (131.5, 131.5, dtype('float32'))
    """
    groups = LAYOUT if layout is None else layout
    width = max(sl.stop for sl in groups.values())
    n, mean, m2 = 0, np.zeros(width), np.zeros(width)
    for k, mu, sq in moments:
        if k == 0:
            continue
        total = n + k
        delta = mu - mean
        mean = mean + delta * (k / total)
        m2 = m2 + sq + delta**2 * (n * k / total)
        n = total
    if n == 0:
        raise ValueError("no feature vectors to take Mean/Std over (every clip failed or had NaN)")
    std = np.sqrt(m2 / n)
    for sl in groups.values():
        std[sl] = std[sl].mean()
    return mean.astype(dtype), std.astype(dtype)
