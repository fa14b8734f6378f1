"""Readers: BVH and DeepMimic motion files into a :class:`dirinv.Motion`.

- :func:`read_bvh` parses in Rust (``dirinv._core.parse_bvh``, GIL released, frames in
  parallel) and converts every joint's Euler channels to quaternions there.
- :func:`read_deepmimic` reads DeepMimic's JSON motion format with forward kinematics
  through a character file (``humanoid3d_character.txt`` by default). The frames table is
  read in one Rust pass (``dirinv._core.deepmimic_frames``); files it does not expect go
  through Python's ``json`` module, which also words the errors.
- :func:`read_motion` picks the reader from the file's extension or content (``.npz`` files
  written by :meth:`dirinv.Motion.save` too).

Every problem with a file's content raises :class:`MotionFileError` (a ``ValueError``) whose
message starts with the file and the line: ``"walk.bvh:123: expected 69 numbers, got 68"``.

Facing inference (BVH). A BVH file does not say where its character faces, and rigs differ
(CMU rigs face +Z, others +X or -Z). :func:`infer_facing` reads it from the rest pose (all
rotations the identity, which is the root's own frame):

1. *lateral*: joints are paired by name into left and right (``Left``/``Right`` anywhere in
   the name, or a single ``L``/``R`` as a prefix before an upper-case letter, digit or
   separator, or as a separated token: ``LeftUpLeg``, ``lThigh``, ``RHipJoint``,
   ``Bip01 L Thigh``, ``hip.R``). The pairs of hips, legs, shoulders and arms are used
   (all pairs if there are none of those); ``lateral`` is the normalised sum of their
   right-minus-left rest-position differences: it points to the character's right.
2. *spine*: from the root to the rest position of the head (else the neck, else a chest or
   spine joint; without any, from the hip pairs' midpoint to the shoulder pairs' midpoint).
3. *facing* = normalise(up_rest x lateral), where up_rest is the file's vertical (``up``) when
   the spine is within 45 degrees of it (a standing rest pose: facing is then exactly
   horizontal at rest) and the spine itself otherwise: "up" crossed with "right" is
   "forward", the side of the belly (DeepMimic's frame: +Y x +Z = +X).

Pass ``facing=`` and/or ``lateral=`` to :func:`read_bvh` to override.
"""

from __future__ import annotations

import json
import math
import re
import warnings
import zipfile
from functools import lru_cache
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from ._conventions import parse_direction, parse_up
from ._quat import multiply
from .motion import Motion

PathLike = Union[str, Path]

__all__ = [
    "MotionFileError",
    "infer_facing",
    "read_bvh",
    "read_deepmimic",
    "read_motion",
]


class MotionFileError(ValueError):
    """A motion file whose content cannot be read.

    Attributes
    ----------
    path : str
        The file as given.
    line : int
        1-based line of the problem; 0 when it concerns no particular line.
    reason : str
        The problem, without the file and line.
    """

    def __init__(self, path: Any, line: int, reason: str):
        self.path = str(path)
        self.line = int(line)
        self.reason = reason
        where = f"{self.path}:{self.line}" if self.line > 0 else self.path
        super().__init__(f"{where}: {reason}")


# ============================================================================ BVH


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
        3-vector). Inferred from the rest pose when not given (see :func:`infer_facing`);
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
    f, lat = _resolve_facing(motion, facing, lateral)
    motion.facing, motion.lateral = f, lat
    return motion


# ---------------------------------------------------------------------------- facing

_SIDE_WORD = re.compile(r"(?i)(left|right)")
_SIDE_TOKEN = re.compile(r"(?:^|(?<=[_.\-\s:|]))([LlRr])(?=[_.\-\s:|]|$)")
_SIDE_PREFIX = re.compile(r"^([LlRr])(?=[A-Z0-9])")
_LIMB = re.compile(
    r"(?i)hip|upleg|thigh|buttock|femur|leg|shoulder|shldr|collar|clavicle|arm|humerus"
)
_SPINE_KEYS = (("head",), ("neck",), ("chest", "spine", "torso", "abdomen", "back"))


def _side(name: str) -> Optional[Tuple[str, str]]:
    """``("l" or "r", base name)`` when ``name`` names a left or right body part."""
    m = _SIDE_WORD.search(name)
    if m is None:
        m = _SIDE_TOKEN.search(name)
    if m is None:
        m = _SIDE_PREFIX.search(name)
    if m is None:
        return None
    side = m.group(1)[0].lower()
    base = (name[: m.start(1)] + name[m.end(1) :]).lower()
    base = re.sub(r"[_.\-\s:|]+", "_", base).strip("_")
    return side, base


def _lr_pairs(names: Sequence[str]) -> List[Tuple[int, int, str]]:
    """(left index, right index, base) for every name that has a mirror partner."""
    sides: Dict[str, Dict[str, int]] = {}
    for i, n in enumerate(names):
        s = _side(n)
        if s is not None:
            sides.setdefault(s[1], {}).setdefault(s[0], i)
    return [(v["l"], v["r"], b) for b, v in sides.items() if "l" in v and "r" in v]


def _unit(v: np.ndarray) -> Optional[np.ndarray]:
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n < 1e-9:
        return None
    return v / n


def _clean(v: np.ndarray) -> Tuple[float, float, float]:
    v = np.where(np.abs(v) < 1e-12, 0.0, v) + 0.0
    return (float(v[0]), float(v[1]), float(v[2]))


def _rest_spine(motion: Motion, rest: np.ndarray, pairs) -> Optional[np.ndarray]:
    lower = [n.lower() for n in motion.joint_names]
    for keys in _SPINE_KEYS:
        for j, n in enumerate(lower):
            if j > 0 and any(k in n for k in keys) and _side(motion.joint_names[j]) is None:
                s = _unit(rest[j] - rest[0])
                if s is not None:
                    return s
    hips = [(a, b) for a, b, base in pairs if re.search(r"(?i)hip|upleg|thigh|buttock", base)]
    shoulders = [(a, b) for a, b, base in pairs if re.search(r"(?i)shoulder|shldr|arm", base)]
    if hips and shoulders:
        lo = np.mean([(rest[a] + rest[b]) / 2 for a, b in hips], axis=0)
        hi = np.mean([(rest[a] + rest[b]) / 2 for a, b in shoulders], axis=0)
        return _unit(hi - lo)
    return None


def _rest_up(motion: Motion, spine: np.ndarray) -> np.ndarray:
    """The rest pose's "up": the file's vertical axis when the spine is within 45 degrees of
    it (a standing rest pose; facing then comes out exactly horizontal at rest), else the
    spine itself (rigs modelled lying along another axis)."""
    up = np.eye(3)[1 if motion.up == "y" else 2]
    return up if float(spine @ up) > math.cos(math.radians(45.0)) else spine


def infer_facing(
    motion: Motion,
) -> Tuple[Optional[Tuple[float, float, float]], Optional[Tuple[float, float, float]]]:
    """Infer the root-frame ``facing`` and ``lateral`` axes of a rig from its rest pose.

    ``lateral`` is the normalised sum of the right-minus-left rest-position differences of
    the left/right pairs of hips, legs, shoulders and arms (found by name; all pairs when
    none of those); ``facing`` = normalise(up_rest x lateral), where up_rest is the file's
    vertical if the spine (root to head, or neck, chest, spine) is within 45 degrees of it,
    else the spine. See the module docstring for the name rules.

    Parameters
    ----------
    motion : Motion

    Returns
    -------
    (facing, lateral) : tuple of two 3-tuples, or (None, None)
        Unit, perpendicular root-frame vectors; ``None`` for what cannot be inferred
        (no left/right pairs, or no spine).

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import Motion
    >>> from dirinv.io import infer_facing
    >>> m = Motion(["hips", "lThigh", "rThigh", "head"], [-1, 0, 0, 0],
    ...            [[0, 0, 0], [8, 0, 0], [-8, 0, 0], [0, 50, 0]], 0.01, "y",
    ...            np.zeros((1, 3)), np.tile([0.0, 0, 0, 1], (1, 4, 1)))
    >>> infer_facing(m)
    ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))
    """
    rest = motion.rest_positions()
    pairs = _lr_pairs(motion.joint_names)
    limbs = [p for p in pairs if _LIMB.search(p[2])]
    use = limbs or pairs
    lat = None
    if use:
        lat = _unit(np.sum([rest[rgt] - rest[lft] for lft, rgt, _ in use], axis=0))
    spine = _rest_spine(motion, rest, pairs)
    if lat is None:
        return None, None
    if spine is None:
        return None, _clean(lat)
    f = _unit(np.cross(_rest_up(motion, spine), lat))
    if f is None:
        return None, _clean(lat)
    return _clean(f), _clean(lat)


def _resolve_facing(motion: Motion, facing: Any, lateral: Any):
    if facing is not None and lateral is not None:
        f = np.array(parse_direction(facing, "facing"))
        lat = np.array(parse_direction(lateral, "lateral"))
        if abs(float(f @ lat)) > 1e-6:
            raise ValueError(
                f"`facing` {f.tolist()} and `lateral` {lat.tolist()} must be perpendicular."
            )
        return _clean(f), _clean(lat)
    inf_f, inf_l = infer_facing(motion)
    if facing is not None:
        f = np.array(parse_direction(facing, "facing"))
        cand = None
        if inf_l is not None:
            cand = _unit(np.array(inf_l) - (np.array(inf_l) @ f) * f)
        # Otherwise facing x up (forward x up = right), or any perpendicular axis.
        for ref in (np.eye(3)[1 if motion.up == "y" else 2], np.eye(3)[0], np.eye(3)[1]):
            if cand is None:
                cand = _unit(np.cross(f, ref))
        return _clean(f), _clean(cand)
    if lateral is not None:
        lat = np.array(parse_direction(lateral, "lateral"))
        rest = motion.rest_positions()
        spine = _rest_spine(motion, rest, _lr_pairs(motion.joint_names))
        if spine is None:
            spine = np.eye(3)[1 if motion.up == "y" else 2]
        f = _unit(np.cross(_rest_up(motion, spine), lat))
        if f is None:
            raise ValueError(
                f"`lateral` {lat.tolist()} is parallel to the rig's spine; pass `facing` too."
            )
        return _clean(f), _clean(lat)
    if inf_f is None:
        warnings.warn(
            f"{motion.source or motion.name}: cannot infer the facing direction from the "
            "rest pose (no left/right joint pairs or no spine by name); assuming facing "
            "+Z and lateral -X as in CMU rigs. Pass facing= and lateral= to read_bvh.",
            stacklevel=3,
        )
        return (0.0, 0.0, 1.0), (-1.0, 0.0, 0.0)
    return inf_f, inf_l


# ============================================================================ DeepMimic

_DOFS = {"none": 7, "spherical": 4, "revolute": 1, "fixed": 0}


@lru_cache(maxsize=8)
def _character_cached(path: str, mtime: float):
    return _parse_character(path)


def _parse_character(path: str):
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise MotionFileError(path, e.lineno, f"not valid JSON: {e.msg}") from None
    try:
        joints = doc["Skeleton"]["Joints"]
    except (KeyError, TypeError):
        raise MotionFileError(
            path, 0, 'not a DeepMimic character file (no "Skeleton": {"Joints": [...]})'
        ) from None
    ids = [int(j["ID"]) for j in joints]
    index = {jid: k for k, jid in enumerate(ids)}
    names, parents, offsets, types, attach = [], [], [], [], []
    for k, j in enumerate(joints):
        t = str(j.get("Type", "")).lower()
        p = int(j["Parent"])
        if k == 0:
            if p != -1:
                raise MotionFileError(path, 0, "the first joint must be the root (Parent -1)")
            t = "none"
        elif t not in _DOFS or t == "none":
            raise MotionFileError(
                path,
                0,
                f"joint {j.get('Name', k)!r} has type {t!r}; supported: spherical, revolute, fixed",
            )
        if p != -1 and p not in index:
            raise MotionFileError(path, 0, f"joint {j.get('Name', k)!r}: unknown parent {p}")
        names.append(str(j.get("Name", f"joint{k}")))
        parents.append(-1 if p == -1 else index[p])
        offsets.append(
            [float(j.get("AttachX", 0)), float(j.get("AttachY", 0)), float(j.get("AttachZ", 0))]
        )
        types.append(t)
        attach.append(
            [
                float(j.get("AttachThetaX", 0)),
                float(j.get("AttachThetaY", 0)),
                float(j.get("AttachThetaZ", 0)),
            ]
        )
    offsets_arr = np.array(offsets, dtype=np.float64)
    offsets_arr[0] = 0.0  # DeepMimic ignores the root's attach point
    return names, parents, offsets_arr, types, np.array(attach, dtype=np.float64)


def _attach_quat(theta: np.ndarray) -> np.ndarray:
    """DeepMimic's attach rotation (cMathUtil::RotateMat): Rz(z) * Ry(y) * Rx(x), as xyzw."""
    x, y, z = theta / 2.0
    qx = np.array([math.sin(x), 0.0, 0.0, math.cos(x)])
    qy = np.array([0.0, math.sin(y), 0.0, math.cos(y)])
    qz = np.array([0.0, 0.0, math.sin(z), math.cos(z)])
    return multiply(multiply(qz, qy), qx)


def _json_row_line(text: str, row: int) -> int:
    """1-based line where row ``row`` of the ``"Frames"`` array starts (0 if not found)."""
    k = text.find('"Frames"')
    if k < 0:
        return 0
    k = text.find("[", k)
    if k < 0:
        return 0
    depth, seen, i = 0, -1, k
    n = len(text)
    while i < n:
        c = text[i]
        if c == "[":
            depth += 1
            if depth == 2:
                seen += 1
                if seen == row:
                    return text.count("\n", 0, i) + 1
        elif c == "]":
            depth -= 1
            if depth == 0:
                break
        i += 1
    return text.count("\n", 0, i) + 1


def _frames_via_json(path_s: str, raw: bytes, width: int, char_name: str) -> np.ndarray:
    """The frames table by a full JSON parse, with an error naming the line of any bad row."""
    text = raw.decode("utf-8", "replace")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise MotionFileError(path_s, e.lineno, f"not valid JSON: {e.msg}") from None
    if not isinstance(doc, dict) or "Frames" not in doc:
        if isinstance(doc, dict) and "Skeleton" in doc:
            raise MotionFileError(
                path_s, 0, "a DeepMimic character file, not a motion (pass it as character=)"
            )
        raise MotionFileError(path_s, 0, 'not a DeepMimic motion file (no "Frames")')
    frames = doc["Frames"]
    if not isinstance(frames, list) or not frames:
        raise MotionFileError(
            path_s, _json_row_line(text, 0), '"Frames" must be a non-empty list of rows'
        )
    for k, row in enumerate(frames):
        ok = isinstance(row, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in row
        )
        if not ok:
            raise MotionFileError(
                path_s, _json_row_line(text, k), f"frame {k} is not a list of numbers"
            )
        if len(row) != width:
            raise MotionFileError(
                path_s,
                _json_row_line(text, k),
                f"frame {k}: expected {width} numbers for character {char_name}, got {len(row)}",
            )
    return np.array(frames, dtype=np.float64)


def read_deepmimic(
    path: PathLike, character: Optional[PathLike] = None, *, name: Optional[str] = None
) -> Motion:
    """Read a DeepMimic motion file (JSON ``{"Loop": ..., "Frames": [...]}``) into a Motion.

    Each frame row is ``[duration, root position (3), root rotation (w, x, y, z), then per
    joint of the character in file order: spherical (w, x, y, z) local quaternion, revolute
    1 angle in radians about the local z axis, fixed nothing]``. The root's position and
    rotation are in the world (Y-up); other rotations are local to the parent joint.

    Parameters
    ----------
    path : str or Path
        The motion file.
    character : str or Path, optional
        The character file with the skeleton (``"Skeleton": {"Joints": [...]}``); default:
        the bundled ``humanoid3d_character.txt``. Its joints become the Motion's joints in
        file order (fixed joints such as the wrists included, with the identity rotation);
        ``AttachX/Y/Z`` become ``offsets`` (metres) and a non-zero ``AttachTheta`` (x, y, z,
        radians, applied as Rz * Ry * Rx like DeepMimic's kinematic tree) is folded into the
        joint's local rotation.
    name : str, optional
        Clip name; the file's stem by default.

    Returns
    -------
    Motion
        ``up="y"``, ``facing=(1, 0, 0)``, ``lateral=(0, 0, 1)`` (DeepMimic's character frame:
        +X forward, +Z to the right); ``frame_time`` is the median of the positive frame
        durations; quaternions are normalised and stored (x, y, z, w).

    Raises
    ------
    MotionFileError
        (a ``ValueError``) naming the file and line: invalid JSON, a frame row with the
        wrong count of numbers or a non-finite or zero-norm quaternion.

    Examples
    --------
    >>> import dirinv
    >>> m = dirinv.read_deepmimic(dirinv.sample_path("walk"))
    >>> m.num_frames, m.num_joints, m.joint_names[:3]
    (39, 15, ['root', 'chest', 'neck'])
    >>> bool(m.global_positions()[0, 2, 1] > m.root_pos[0, 1])  # the neck above the root
    True
    """
    path_s = str(path)
    char_path = Path(character) if character is not None else _default_character()
    cp = str(char_path)
    names, parents, offsets, types, attach = _character_cached(cp, char_path.stat().st_mtime)
    raw = Path(path).read_bytes()
    width = 1 + sum(_DOFS[t] for t in types)
    arr = _core.deepmimic_frames(raw)  # one pass in Rust; None: take the JSON route
    if arr is None or arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        arr = _frames_via_json(path_s, raw, width, char_path.name)

    def line_of(k: int) -> int:
        return _json_row_line(raw.decode("utf-8", "replace"), k)

    T = arr.shape[0]
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise MotionFileError(path_s, line_of(k), f"frame {k} has NaN or infinity")
    J = len(names)
    local = np.zeros((T, J, 4))
    local[..., 3] = 1.0
    root_pos = np.ascontiguousarray(arr[:, 1:4])
    col = 4
    for j, t in enumerate(types):
        if t in ("none", "spherical"):
            q = arr[:, col : col + 4]
            n = np.linalg.norm(q, axis=1)
            if (n < 1e-12).any():
                k = int(np.argmax(n < 1e-12))
                raise MotionFileError(
                    path_s,
                    line_of(k),
                    f"frame {k}: the quaternion of joint {names[j]!r} "
                    f"(numbers {col + 1}-{col + 4}) has zero norm",
                )
            local[:, j, 3] = q[:, 0] / n
            local[:, j, :3] = q[:, 1:] / n[:, None]
            col += 4
        elif t == "revolute":
            half = arr[:, col] / 2.0
            local[:, j, 2] = np.sin(half)
            local[:, j, 3] = np.cos(half)
            col += 1
        if j > 0 and np.any(attach[j] != 0.0):
            local[:, j] = multiply(_attach_quat(attach[j]), local[:, j])
    durations = arr[:, 0]
    positive = durations[durations > 0]
    if positive.size == 0:
        raise MotionFileError(path_s, line_of(0), "no frame has a positive duration")
    frame_time = float(np.median(positive))
    return Motion(
        joint_names=list(names),
        parents=list(parents),
        offsets=offsets.copy(),
        frame_time=frame_time,
        up="y",
        root_pos=root_pos,
        local_quat=local,
        facing=(1.0, 0.0, 0.0),
        lateral=(0.0, 0.0, 1.0),
        name=name if name is not None else Path(path).stem,
        source=path_s,
    )


def _default_character() -> Path:
    return Path(__file__).parent / "data" / "deepmimic" / "humanoid3d_character.txt"


# ============================================================================ dispatch


def read_motion(
    path: PathLike,
    *,
    up: str = "y",
    facing: Any = None,
    lateral: Any = None,
    character: Optional[PathLike] = None,
    end_sites: bool = True,
) -> Motion:
    """Read any supported motion file: BVH, DeepMimic JSON, or a dirinv ``.npz``.

    The format comes from the extension (``.bvh``, ``.npz``) or, for others (DeepMimic
    uses ``.txt``), from the first non-blank characters (``HIERARCHY`` or ``{``).

    Parameters
    ----------
    path : str or Path
    up : {"y", "z"}, default "y"
        World vertical of BVH files (DeepMimic is always Y-up; ``.npz`` files carry theirs).
    facing, lateral : str or array_like of 3 floats, optional
        Override the root-frame axes of any format (see :func:`read_bvh`); when only one is
        given the other is inferred from the rest pose and made perpendicular.
    character : str or Path, optional
        DeepMimic character file (see :func:`read_deepmimic`).
    end_sites : bool, default True
        BVH: keep End Sites as joints (see :func:`read_bvh`).

    Returns
    -------
    Motion
        As :func:`read_bvh`, :func:`read_deepmimic` or :meth:`Motion.load` return it:
        ``local_quat`` (T, J, 4) in (x, y, z, w), ``root_pos`` (T, 3), the rig's ``facing``
        and ``lateral`` axes.

    Raises
    ------
    MotionFileError
        For content no reader recognises or that its reader rejects.
    OSError
        When the file cannot be read (missing, a folder, no permission).

    Examples
    --------
    >>> import dirinv
    >>> dirinv.read_motion(dirinv.sample_path("run")).num_frames
    25
    """
    p = Path(path)
    suffix = p.suffix.lower()
    kind = {".bvh": "bvh", ".npz": "npz"}.get(suffix)
    if kind is None:
        with open(p, "rb") as fh:
            head = fh.read(4096).lstrip(b"\xef\xbb\xbf").lstrip()
        if head[:9].upper() == b"HIERARCHY":
            kind = "bvh"
        elif head[:1] == b"{":
            kind = "deepmimic"
        elif head[:2] == b"PK":
            kind = "npz"
        else:
            raise MotionFileError(
                str(path),
                0,
                "unknown motion format (expected BVH, DeepMimic JSON or a dirinv .npz)",
            )
    if kind == "bvh":
        return read_bvh(p, up=up, facing=facing, lateral=lateral, end_sites=end_sites)
    if kind == "npz":
        try:
            m = Motion.load(p)
        except (ValueError, OSError, KeyError, zipfile.BadZipFile) as e:
            if isinstance(e, FileNotFoundError):
                raise
            reason = str(e)
            if reason.startswith(f"{path}: "):
                reason = reason[len(f"{path}: ") :]
            raise MotionFileError(str(path), 0, f"not a readable dirinv .npz: {reason}") from None
    else:
        m = read_deepmimic(p, character=character)
    if facing is not None or lateral is not None:
        m.facing, m.lateral = _resolve_facing(m, facing, lateral)
    return m
