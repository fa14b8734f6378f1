"""Clips, rig groups, splits, held-out headings and the rows the models learn from.

A *clip* is one motion file read with :func:`dirinv.read_motion`, resampled to ~30 fps and, for
BVH, rescaled so that its rest skeleton is 1.7 m tall. Clips with the same skeleton (joint
names and parents) form a *rig group*: one model is trained per group, split and feature set,
since a model's input size is fixed by the skeleton. Two splits per group:

- ``"clip"`` (groups of two or more clips): whole clips are held out (:func:`clip_split`);
- ``"time"``: the first 80 % of every clip trains, the last 20 % is held out (the within-clip
  split of the earlier study).

*Rows* (:func:`feature_rows`): row ``r`` of a clip is the state of frame ``r + 1`` and how it got
there: the per-frame arrays of :func:`dirinv.features` (root height, root-relative joint
positions, joint rotations) at ``r + 1``, then the velocities from ``r`` to ``r + 1`` (GF: root
and joint velocities; DIF/DIM: yaw rate, planar root velocity, joint velocities).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

import dirinv

Array = np.ndarray
FPS = 30.0
HEIGHT = 1.7
KINDS = ("gf", "dif", "dim")
#: Files whose header's frame time is wrong: name prefix -> seconds per frame. The acRNN salsa
#: headers say 120 fps; CMU (subjects 60/61) and acRNN's train_data_bvh/readme.txt say 60
#: (../shared/data/corpus/README.md, "Salsa frame rate").
FRAME_TIME_OVERRIDES = {"acrnn_salsa_": 1.0 / 60.0}
#: Files of a folder that are not motion (DeepMimic's skeleton file).
NOT_MOTION = ("humanoid3d_character.txt",)


@dataclasses.dataclass
class Clip:
    """One motion file, at ~30 fps, in metres.

    Attributes
    ----------
    name : str
        File name without extension.
    set : str
        The data set it was given under (``--data SET=PATH``), e.g. "dance".
    motion : dirinv.Motion
        Resampled to ``FPS`` (an integer frame step), BVH rescaled to a 1.7 m rest skeleton.
    """

    name: str
    set: str
    motion: dirinv.Motion

    @property
    def frames(self) -> int:
        return int(self.motion.num_frames)


@dataclasses.dataclass
class Group:
    """Clips of one set that share a skeleton, and the direction DIM uses for all of them.

    ``direction`` is :func:`dirinv.motion_direction` (``method="auto"``) of the root
    orientations of the training clips of the clip split (all clips when there is one): a
    single root-frame direction for the whole group, so that every clip's DIM rows are in the
    same convention. On upright motion "auto" keeps the facing axis, and then DIM equals DIF.
    """

    set: str
    rig: str
    clips: List[Clip]
    direction: Tuple[float, float, float] = (1.0, 0.0, 0.0)
    dim_is_dif: bool = False

    @property
    def name(self) -> str:
        return f"{self.set}/{self.rig}"


@dataclasses.dataclass
class Split:
    """Frame ranges ``(clip index, start, stop)`` that train and that are held out."""

    name: str
    train: List[Tuple[int, int, int]]
    test: List[Tuple[int, int, int]]


# ---------------------------------------------------------------------------- loading
def parse_data_arg(item: str) -> Tuple[str, Path]:
    """``"SET=PATH"`` or ``"PATH"`` -> (set, path); the set defaults to the folder's name.

    Examples
    --------
    >>> parse_data_arg("rotational=../x/crawl.txt")
    ('rotational', PosixPath('../x/crawl.txt'))
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp()) / "dance"
    >>> folder.mkdir()
    >>> parse_data_arg(str(folder))[0]  # a folder: its own name
    'dance'
    >>> parse_data_arg(str(folder / "salsa_01.bvh"))[0]  # a file: its folder's name
    'dance'
    """
    if "=" in item:
        name, _, path = item.partition("=")
        if not name:
            raise ValueError(f"--data {item!r}: empty set name before '='")
        return name, Path(path)
    p = Path(item)
    return (p.name if p.is_dir() else p.parent.name), p


def motion_files(path: Path) -> List[Path]:
    """The motion files of a folder (``*.bvh``, ``*.txt``, ``*.npz``), or the file itself."""
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f"--data: {path} is neither a file nor a folder")
    return sorted(
        p
        for p in path.iterdir()
        if p.suffix in (".bvh", ".txt", ".npz")
        and p.name not in NOT_MOTION
        and not p.name.startswith(("LICENSE", "README"))
    )


def load_clip(path: Path, set_name: str, fps: float = FPS) -> Clip:
    """Read one file at ~``fps`` (integer frame step) in metres (BVH: 1.7 m rest skeleton).

    Raises
    ------
    ValueError
        The file's rate is not within 10 % of ``fps`` after the integer step (e.g. DeepMimic's
        16 Hz backflip), so it cannot share a model with 30 fps clips.
    """
    override = next((t for p, t in FRAME_TIME_OVERRIDES.items() if path.name.startswith(p)), None)
    kwargs = {"end_sites": False} if path.suffix == ".bvh" else {}
    m = dirinv.read_motion(path, frame_time=override, **kwargs)
    step = max(1, int(round(1.0 / (m.frame_time * fps))))
    got = 1.0 / (m.frame_time * step)
    if abs(got - fps) > 0.1 * fps:
        raise ValueError(f"{1 / m.frame_time:.1f} fps cannot be resampled to {fps:.0f} fps")
    m = dataclasses.replace(m[::step], frame_time=m.frame_time * step)
    if path.suffix == ".bvh":
        rest = m.rest_positions()
        up = 1 if m.up == "y" else 2
        s = HEIGHT / float(np.ptp(rest[:, up]))
        lp = None if m.local_pos is None else m.local_pos * s
        m = dataclasses.replace(m, root_pos=m.root_pos * s, offsets=m.offsets * s, local_pos=lp)
    return Clip(path.stem, set_name, m)


def load_sets(items: Sequence[str], *, min_frames: int = 40) -> Tuple[List[Clip], List[str]]:
    """Every clip of the ``--data`` items, duplicates (same bytes) kept once; and what was skipped.

    Returns
    -------
    clips : list of Clip
    skipped : list of str
        One line per file left out and why (duplicate, unreadable, wrong rate, too short).
    """
    clips: List[Clip] = []
    skipped: List[str] = []
    seen: Dict[str, str] = {}
    for item in items:
        set_name, path = parse_data_arg(item)
        if not path.exists():
            skipped.append(f"{path}: not found")
            continue
        for f in motion_files(path):
            digest = hashlib.sha1(f.read_bytes()).hexdigest()
            if digest in seen:
                skipped.append(f"{f.name}: same bytes as {seen[digest]}")
                continue
            seen[digest] = f.name
            try:
                clip = load_clip(f, set_name)
            except (ValueError, dirinv.MotionFileError) as e:
                skipped.append(f"{f.name}: {e}")
                continue
            if clip.frames < min_frames:
                skipped.append(f"{f.name}: {clip.frames} frames at {FPS:.0f} fps, < {min_frames}")
                continue
            clips.append(clip)
    return clips, skipped


def rig_of(m: dirinv.Motion) -> Tuple[Tuple[str, ...], Tuple[int, ...]]:
    """The skeleton key that decides which clips can share a model."""
    return tuple(m.joint_names), tuple(int(p) for p in m.parents)


def rig_groups(clips: Sequence[Clip]) -> List[Group]:
    """Clips grouped by (set, skeleton), largest total length first within a set.

    A group is named after the first clip's source prefix (the file name up to its first
    ``_``) and its joint count, e.g. ``"acrnn-43j"``.
    """
    by: Dict[Tuple[str, object], List[Clip]] = {}
    for c in clips:
        by.setdefault((c.set, rig_of(c.motion)), []).append(c)
    groups = []
    for (set_name, _), cs in by.items():
        cs = sorted(cs, key=lambda c: c.name)
        rig = f"{cs[0].name.split('_')[0]}-{cs[0].motion.num_joints}j"
        groups.append(Group(set_name, rig, cs))
    order = {s: i for i, s in enumerate(dict.fromkeys(c.set for c in clips))}
    groups.sort(key=lambda g: (order[g.set], -sum(c.frames for c in g.clips)))
    return groups


# ---------------------------------------------------------------------------- splits
def held_out_clips(names: Sequence[str], frames: Sequence[int]) -> List[int]:
    """Indices of the clips the clip split holds out.

    Four or more clips: every fourth in name order, starting at the second (so the acRNN
    indian, martial and salsa sets all lose some); two or three: the shortest; one: none.

    Examples
    --------
    >>> held_out_clips(["a", "b", "c", "d", "e"], [9, 9, 9, 9, 9])
    [1]
    >>> held_out_clips(["long", "short"], [300, 100])
    [1]
    """
    n = len(names)
    if n >= 4:
        order = sorted(range(n), key=lambda i: names[i])
        return sorted(order[i] for i in range(1, n, 4))
    if n >= 2:
        return [int(np.argmin(frames))]
    return []


def clip_split(group: Group) -> Optional[Split]:
    """Train on some clips, hold the others out whole; None for a one-clip group."""
    names = [c.name for c in group.clips]
    frames = [c.frames for c in group.clips]
    test = held_out_clips(names, frames)
    if not test:
        return None
    train = [i for i in range(len(names)) if i not in test]
    return Split(
        "clip",
        [(i, 0, frames[i]) for i in train],
        [(i, 0, frames[i]) for i in test],
    )


def time_split(group: Group, fraction: float = 0.8) -> Split:
    """The first ``fraction`` of every clip trains, the rest is held out."""
    train, test = [], []
    for i, c in enumerate(group.clips):
        s = int(fraction * c.frames)
        train.append((i, 0, s))
        test.append((i, s, c.frames))
    return Split("time", train, test)


def splits_of(group: Group) -> List[Split]:
    """The group's splits: ``"clip"`` when it has two or more clips, and ``"time"``."""
    s = clip_split(group)
    return ([s] if s is not None else []) + [time_split(group)]


def group_direction(group: Group) -> Tuple[Tuple[float, float, float], bool]:
    """DIM's direction for the group (see :class:`Group`) and whether it is the facing axis."""
    s = clip_split(group)
    idx = sorted({i for i, _, _ in s.train}) if s is not None else range(len(group.clips))
    quat = np.concatenate([group.clips[i].motion.root_quat for i in idx])
    m0 = group.clips[0].motion
    d = dirinv.motion_direction(quat, method="auto", up=m0.up, facing=m0.facing)
    r = tuple(float(x) for x in d.direction)
    same = bool(np.allclose(r, np.asarray(m0.facing, dtype=float), atol=1e-9))
    return (r[0], r[1], r[2]), same


# ---------------------------------------------------------------------------- headings
def turn(m: dirinv.Motion, yaw: float, shift: Sequence[float]) -> dirinv.Motion:
    """The clip turned by ``yaw`` radians about the vertical and moved by ``shift`` on the floor.

    The whole motion is rotated about the world origin and then translated: root positions
    ``R p + s``, root orientations ``R g`` (``R`` the yaw rotation about +up, ``s`` horizontal).

    Parameters
    ----------
    m : dirinv.Motion
    yaw : float
        Radians, counter-clockwise about +up.
    shift : array_like of 2 floats
        Horizontal translation (Y-up: x, z; Z-up: x, y), metres.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> m = dirinv.Motion(["root"], [-1], [[0, 0, 0]], 0.1, "y", [[1.0, 0, 0]], [[[0, 0, 0, 1.0]]])
    >>> turn(m, np.pi / 2, [0, 5]).root_pos.round(6).tolist()
    [[0.0, 0.0, 4.0]]
    """
    up = np.zeros(3)
    u = 1 if m.up == "y" else 2
    h = [0, 2] if m.up == "y" else [0, 1]
    up[u] = 1.0
    q = np.r_[up * math.sin(yaw / 2), math.cos(yaw / 2)]
    root_pos = dirinv.rotate(q, m.root_pos)
    root_pos[:, h] += np.asarray(shift, dtype=float)
    lq = np.array(m.local_quat, dtype=np.float64, copy=True)
    lq[:, 0] = dirinv.multiply(q, lq[:, 0])
    return dataclasses.replace(m, root_pos=root_pos, local_quat=lq)


def random_headings(n: int, seed: int, shift_m: float = 5.0) -> List[Tuple[float, Array]]:
    """``n`` (yaw, shift) pairs: yaw uniform in [0, 2 pi), shift uniform in a +-shift_m square."""
    g = np.random.default_rng(10_000 + seed)
    return [(float(g.uniform(0, 2 * math.pi)), g.uniform(-shift_m, shift_m, 2)) for _ in range(n)]


# ---------------------------------------------------------------------------- rows
@dataclasses.dataclass
class Rows:
    """One clip's rows in one feature set, and what decoding them needs.

    Attributes
    ----------
    rows : ndarray, shape (T - 1, D)
        Row ``r``: per-frame arrays of frame ``r + 1``, then the velocities ``r -> r + 1``.
    features : dirinv.Features
        The clip's features (for decoding: shapes, skeleton, direction).
    truth : dirinv.Reconstruction
        The clip's own reconstruction (global positions (T, J, 3), yaw, root_pos).
    pose_cols : ndarray of int
        The columns of ``joint_pos`` (root-relative joint positions, metres).
    order : list of str
        The feature arrays in column order.
    parents, offsets : the clip's skeleton (its own bone lengths: clips of one rig may
        differ).
    """

    rows: Array
    features: dirinv.Features
    truth: dirinv.Reconstruction
    pose_cols: Array
    order: List[str]
    parents: Array
    offsets: Array


PER_FRAME = ("root_height", "joint_pos", "joint_rot")


def feature_rows(m: dirinv.Motion, kind: str, direction: Optional[Sequence[float]]) -> Rows:
    """Rows of ``dirinv.features(m, direction, kind=kind)`` (see the module docstring)."""
    d = direction if kind == "dim" else "auto"
    f = dirinv.features(m, d, kind=kind, dtype=np.float64)
    names = list(f.arrays)
    per_frame = [n for n in names if n in PER_FRAME]
    vel = [n for n in names if n not in PER_FRAME]
    T = f.num_frames
    parts = [f.arrays[n][1:].reshape(T - 1, -1) for n in per_frame]
    parts += [f.arrays[n][: T - 1].reshape(T - 1, -1) for n in vel]
    order = per_frame + vel
    sizes = [p.shape[1] for p in parts]
    start = int(np.sum(sizes[: order.index("joint_pos")]))
    pose_cols = np.arange(start, start + sizes[order.index("joint_pos")])
    rows = np.concatenate(parts, axis=1)
    truth = dirinv.reconstruct(f)
    return Rows(rows, f, truth, pose_cols, order, np.asarray(m.parents), np.asarray(m.offsets))


def decode(r: Rows, t0: int, pred: Array) -> dirinv.Reconstruction:
    """Global motion of predicted rows ``pred`` (k, D) continuing the true frame ``t0``.

    The result has ``k + 1`` frames: frame 0 is the true frame ``t0``, frame ``i`` the one
    predicted row ``i - 1`` describes.
    """
    f = r.features
    k = pred.shape[0]
    arrays: Dict[str, Array] = {}
    col = 0
    for n in r.order:
        shape = f.arrays[n].shape[1:]
        size = int(np.prod(shape))
        block = pred[:, col : col + size].reshape((k,) + shape)
        col += size
        if n in PER_FRAME:
            block = np.concatenate([f.arrays[n][t0 : t0 + 1], block])
        arrays[n] = block
    g = dataclasses.replace(f, arrays=arrays)
    init: Dict[str, object] = {"root_pos": r.truth.root_pos[t0]}
    if r.truth.yaw is not None:
        init["yaw"] = float(r.truth.yaw[t0])
    return dirinv.reconstruct(g, initial=init)
