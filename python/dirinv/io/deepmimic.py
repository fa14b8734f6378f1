"""DeepMimic motion files (JSON ``{"Loop": ..., "Frames": [...]}``) into a :class:`dirinv.Motion`.

The skeleton comes from a character file (``humanoid3d_character.txt``, bundled, by
default) and the joints' rotations from the frame rows. The frames table is read in one
Rust pass (``dirinv._core.deepmimic_frames``); files it does not expect go through
Python's ``json`` module, which also words the errors, naming the line of the bad row.
"""

from __future__ import annotations

import json
import math
import re
from functools import lru_cache
from pathlib import Path
from typing import Any, List, NamedTuple, Optional

import numpy as np

from .. import _core
from .._conventions import to_xyzw
from .._quat import multiply
from .._samples import sample_path
from ..motion import Motion, PathLike
from .errors import MotionFileError

__all__ = ["read_deepmimic"]

#: Numbers per joint in a frame row, by joint type ("none": the root's position and rotation).
#: Nesting past this depth is reported at its line when Python's parser gives up.
_MAX_NESTING = 100
_DOFS = {"none": 7, "spherical": 4, "revolute": 1, "fixed": 0}


class _Character(NamedTuple):
    """A DeepMimic character file's skeleton, joints in file order."""

    names: List[str]
    parents: List[int]
    offsets: np.ndarray  # (J, 3) AttachX/Y/Z, the root's zeroed
    types: List[str]  # "none" (the root), "spherical", "revolute" or "fixed"
    attach: np.ndarray  # (J, 3) AttachThetaX/Y/Z, radians

    @property
    def row_width(self) -> int:
        """Numbers in a frame row: the duration, then each joint's."""
        return 1 + sum(_DOFS[t] for t in self.types)


@lru_cache(maxsize=8)
def _nesting_line(text: str, limit: int) -> int:
    """1-based line of the first bracket nested deeper than ``limit`` (0 if none)."""
    depth = 0
    for m in re.finditer(r"[\[\]{}]", text):
        depth += 1 if m.group() in "[{" else -1
        if depth > limit:
            return text.count("\n", 0, m.start()) + 1
    return 0


def _json_loads(path: str, text: str) -> Any:
    """``json.loads(text)``, every failure a MotionFileError naming the line: bad JSON, and
    nesting too deep for Python's parser (a RecursionError otherwise escapes)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise MotionFileError(path, e.lineno, f"not valid JSON: {e.msg}") from None
    except RecursionError:
        line = _nesting_line(text, _MAX_NESTING)
        raise MotionFileError(
            path,
            line,
            "JSON nested too deep for Python's parser (this line is past "
            f"{_MAX_NESTING} levels; a DeepMimic file has 3)",
        ) from None


def _character_cached(path: str, mtime: float) -> _Character:
    return _parse_character(path)


def _parse_character(path: str) -> _Character:
    doc = _json_loads(path, Path(path).read_text(encoding="utf-8"))
    try:
        joints = doc["Skeleton"]["Joints"]
    except (KeyError, TypeError):
        raise MotionFileError(
            path, 0, 'not a DeepMimic character file (no "Skeleton": {"Joints": [...]})'
        ) from None
    index = {int(j["ID"]): k for k, j in enumerate(joints)}
    names: List[str] = []
    parents: List[int] = []
    types: List[str] = []
    offsets, attach = [], []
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
        offsets.append([float(j.get(f"Attach{a}", 0)) for a in "XYZ"])
        types.append(t)
        attach.append([float(j.get(f"AttachTheta{a}", 0)) for a in "XYZ"])
    offsets_arr = np.array(offsets, dtype=np.float64)
    offsets_arr[0] = 0.0  # DeepMimic ignores the root's attach point
    return _Character(names, parents, offsets_arr, types, np.array(attach, dtype=np.float64))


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
    doc = _json_loads(path_s, text)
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
    char_path = Path(character) if character is not None else sample_path("character")
    char = _character_cached(str(char_path), char_path.stat().st_mtime)
    raw = Path(path).read_bytes()
    width = char.row_width
    arr = _core.deepmimic_frames(raw)  # one pass in Rust; None: take the JSON route
    if arr is not None and arr.ndim == 2 and arr.shape[0] > 0 and arr.shape[1] != width:
        # A well-formed table of the wrong width: say so without a second, JSON parse
        # (which would hold ~32 bytes per number).
        raise MotionFileError(
            path_s, _json_row_line(raw.decode("utf-8", "replace"), 0),
            f"frame 0: expected {width} numbers for character {char_path.name}, "
            f"got {arr.shape[1]}",
        )  # fmt: skip
    if arr is None or arr.ndim != 2 or arr.shape[0] == 0:
        arr = _frames_via_json(path_s, raw, width, char_path.name)

    def line_of(k: int) -> int:
        return _json_row_line(raw.decode("utf-8", "replace"), k)

    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise MotionFileError(path_s, line_of(k), f"frame {k} has NaN or infinity")
    local = np.zeros((arr.shape[0], len(char.names), 4))
    local[..., 3] = 1.0
    col = 4
    for j, t in enumerate(char.types):
        if t in ("none", "spherical"):
            q = arr[:, col : col + 4]
            n = np.linalg.norm(q, axis=1)
            if (n < 1e-12).any():
                k = int(np.argmax(n < 1e-12))
                raise MotionFileError(
                    path_s,
                    line_of(k),
                    f"frame {k}: the quaternion of joint {char.names[j]!r} "
                    f"(numbers {col + 1}-{col + 4}) has zero norm",
                )
            local[:, j] = to_xyzw(q, scalar_first=True) / n[:, None]
            col += 4
        elif t == "revolute":
            half = arr[:, col] / 2.0
            local[:, j, 2] = np.sin(half)
            local[:, j, 3] = np.cos(half)
            col += 1
        if j > 0 and np.any(char.attach[j] != 0.0):
            local[:, j] = multiply(_attach_quat(char.attach[j]), local[:, j])
    durations = arr[:, 0]
    positive = durations[durations > 0]
    if positive.size == 0:
        raise MotionFileError(path_s, line_of(0), "no frame has a positive duration")
    return Motion(
        joint_names=list(char.names),
        parents=np.array(char.parents, dtype=np.int64),
        offsets=char.offsets.copy(),
        frame_time=float(np.median(positive)),
        up="y",
        root_pos=np.ascontiguousarray(arr[:, 1:4]),
        local_quat=local,
        facing=(1.0, 0.0, 0.0),
        lateral=(0.0, 0.0, 1.0),
        name=name if name is not None else Path(path).stem,
        source=path_s,
    )
