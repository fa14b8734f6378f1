"""Motion-direction search: the root-frame direction that stays farthest from vertical.

The facing direction (root +X) fails on exactly the motions people now want to learn: in a
crawl or a get-up it comes within a degree of vertical, where its heading, and so the
yaw-free features of :func:`dirinv.canonicalize`, jump. Ma et al. (PG 2019) choose instead
a *motion direction* ``r`` in the root frame that keeps away from vertical over the clip.

With ``p_t = g_t^{-1}(up)``, the world vertical seen from the root at frame ``t``, a
direction ``r`` has clearance ``c(r) = min_t arccos |r . p_t|``: the smallest angle, over the
clip, between ``g_t(r)`` and the vertical line (``c(r) = c(-r)``). This module finds
directions of large clearance:

- ``method="grid"``: the paper's Algorithm 1 over the ``samples`` directions of
  :func:`fibonacci_sphere`, in Rust (no ``arccos`` in the loop, ``+-r`` symmetry, candidates
  in parallel, exact early abandonment, ties to the lowest lattice index).
- ``method="exact"``: the optimum over the whole sphere, the inradius of
  ``conv{+-p_t}`` (an exact-predicate convex hull of a certified subset of the frames; on
  clips spread over the sphere, a cube-map covering filter first rules out most directions,
  so the hull holds only the frames near the few largest empty caps).
- ``method="auto"``: the paper's policy: the facing axis if its clearance reaches
  ``min_clearance``, else the lateral axis, else the exact optimum.

:func:`clearance_report` puts the root axes, the automatic choice and the optimum of a clip
side by side.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _core
from ._batch import valid_rows
from ._conventions import (
    INVALID,
    Vector3,
    float_array,
    parse_choice,
    parse_direction,
    parse_flag,
    parse_up,
)
from ._docstrings import shared_doc
from .motion import Motion, motion_conventions

__all__ = [
    "MotionDirection",
    "ClearanceReport",
    "ReportRow",
    "motion_direction",
    "clearance_report",
    "fibonacci_sphere",
]

_METHODS = ("exact", "grid", "auto")


@dataclasses.dataclass(frozen=True, eq=False)
class MotionDirection:
    """A motion direction of one clip and how it was chosen.

    Attributes
    ----------
    direction : ndarray, shape (3,)
        Unit vector in the root frame (float64, read-only). Pass it as ``direction=`` to
        :func:`dirinv.canonicalize` and friends.
    clearance : float
        ``c(direction) = min_t arccos |direction . p_t|`` in radians, in [0, pi/2].
    worst_frame : int
        The lowest frame ``t`` attaining it.
    method : str
        The method asked for: "exact", "grid" or "auto".
    rule : str
        What produced the direction: "exact", "grid", or for ``method="auto"`` the rule that
        fired: "facing", "lateral" or "exact".
    frames : int
        Number of frames of the clip.
    case : str
        For the exact optimum: "general", "great_circle" (every ``p_t`` on one great circle:
        its pole, clearance pi/2) or "collinear" (one frame, or all ``p_t`` equal or
        antipodal: the orthogonal direction nearest the facing, then lateral axis).
        "" otherwise.
    samples : int or None
        Lattice size of the grid search.
    lattice_index : int or None
        Index of ``direction`` in ``fibonacci_sphere(samples)`` (grid search).
    max_dot : float
        ``max_t |direction . p_t| = cos(clearance)``, the score the searches minimise.
    skipped_frames : int
        Frames left out of the search as unusable (zero-norm or non-finite quaternions),
        with ``invalid="skip"``; 0 otherwise. ``frames`` and ``worst_frame`` count all of
        the clip's frames.
    """

    direction: np.ndarray
    clearance: float
    worst_frame: int
    method: str
    rule: str
    frames: int
    case: str = ""
    samples: Optional[int] = None
    lattice_index: Optional[int] = None
    max_dot: float = float("nan")
    skipped_frames: int = 0

    @property
    def clearance_deg(self) -> float:
        """The clearance in degrees."""
        return math.degrees(self.clearance)

    def to_dict(self) -> Dict[str, Any]:
        """Plain-Python fields (the direction as a list), for JSON."""
        d = dataclasses.asdict(self)
        d["direction"] = [float(c) for c in self.direction]
        return d

    def __repr__(self) -> str:
        x, y, z = (float(c) for c in self.direction)
        return (
            f"MotionDirection(direction=[{x:.6f}, {y:.6f}, {z:.6f}], "
            f"clearance={self.clearance:.6f} ({self.clearance_deg:.2f} deg), "
            f"worst_frame={self.worst_frame}, method={self.method!r}, rule={self.rule!r})"
        )


@dataclasses.dataclass(frozen=True)
class ReportRow:
    """One line of a :class:`ClearanceReport`."""

    name: str
    direction: Tuple[float, float, float]
    clearance: float
    worst_frame: int

    @property
    def clearance_deg(self) -> float:
        return math.degrees(self.clearance)


@dataclasses.dataclass(frozen=True)
class ClearanceReport:
    """Clearance of the root axes, the automatic choice and the exact optimum of one clip.

    Attributes
    ----------
    rows : tuple of ReportRow
        "root +X", "root +Y", "root +Z", "auto (<rule>)", "exact optimum", in this order.
    auto : MotionDirection
        The choice of ``motion_direction(..., method="auto")``.
    exact : MotionDirection
        The optimum, ``motion_direction(..., method="exact")``.
    frames : int
    min_clearance : float
        The threshold of the automatic policy (radians).
    name : str
        The clip's name (a Motion's name, else "").
    """

    rows: Tuple[ReportRow, ...]
    auto: MotionDirection
    exact: MotionDirection
    frames: int
    min_clearance: float
    name: str = ""

    def to_dict(self) -> Dict[str, Any]:
        """Plain-Python fields, for JSON."""
        return {
            "name": self.name,
            "frames": self.frames,
            "min_clearance": self.min_clearance,
            "auto_rule": self.auto.rule,
            "rows": [
                {
                    "name": r.name,
                    "direction": list(r.direction),
                    "clearance": r.clearance,
                    "clearance_deg": r.clearance_deg,
                    "worst_frame": r.worst_frame,
                }
                for r in self.rows
            ],
        }

    def __str__(self) -> str:
        title = f"{self.name}: " if self.name else ""
        lines = [
            f"{title}{self.frames} frames, auto threshold {math.degrees(self.min_clearance):.1f}"
            " deg",
            f"{'direction':<16}{'x':>8}{'y':>8}{'z':>8}{'clearance':>12}{'worst frame':>13}",
        ]
        for r in self.rows:
            x, y, z = r.direction
            lines.append(
                f"{r.name:<16}{x:>8.3f}{y:>8.3f}{z:>8.3f}{r.clearance_deg:>8.2f} deg"
                f"{r.worst_frame:>13d}"
            )
        return "\n".join(lines)


def fibonacci_sphere(n: int) -> np.ndarray:
    """The ``n`` directions the grid search scores: a symmetric spherical Fibonacci lattice.

    For ``h = ceil(n / 2)`` and ``i < h``::

        z_i   = 1 - (2 i + 1) / n
        rho_i = sqrt(max(0, 1 - z_i**2))
        phi_i = 2 pi * frac(i * psi),    psi = (sqrt(5) - 1) / 2
        v_i   = (rho_i cos(phi_i), rho_i sin(phi_i), z_i)

    and ``v_i = -v_{n-1-i}`` for ``i >= h``: the classic Fibonacci latitudes on both halves,
    with the lower half mirrored so that the set is centrally symmetric (the clearance of
    ``r`` and ``-r`` is the same, so the search scores only the first ``h``). ``sin``/``cos``
    are evaluated by a fixed polynomial in IEEE double precision, so the same ``n`` gives the
    same points, bit for bit, on every machine.

    Parameters
    ----------
    n : int
        Number of points, >= 0.

    Returns
    -------
    ndarray, shape (n, 3)
        Unit vectors, float64.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> v = dirinv.fibonacci_sphere(4)
    >>> np.round(v[:, 2], 3).tolist(), bool(np.allclose(v[0], -v[3]))
    ([0.75, 0.25, -0.25, -0.75], True)
    """
    n = _count(n, "n", minimum=0)
    return _core.fibonacci_sphere(n)


# ----------------------------------------------------------------------------- input


def _count(x: Any, name: str, minimum: int) -> int:
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise TypeError(f"`{name}` must be an integer, got {type(x).__name__}.")
    if int(x) < minimum:
        raise ValueError(f"`{name}` must be at least {minimum}, got {int(x)}.")
    return int(x)


def _is_clip_list(quat: Any) -> bool:
    """A list/tuple of clips (arrays or Motions), as opposed to one clip as nested lists."""
    if not isinstance(quat, (list, tuple)) or len(quat) == 0:
        return isinstance(quat, (list, tuple))
    return all(isinstance(c, Motion) or (isinstance(c, np.ndarray) and c.ndim == 2) for c in quat)


@dataclasses.dataclass(frozen=True)
class Clip:
    """One clip ready for the core: flat (x, y, z, w) or (w, x, y, z) rows and its conventions."""

    flat: np.ndarray  # (4 T,) contiguous float32/float64
    up: str
    scalar_first: bool
    facing: Vector3
    lateral: Vector3
    name: str = ""
    #: With ``invalid="skip"`` and some frames left out: the original index of each row kept.
    kept: Optional[np.ndarray] = None
    skipped: int = 0

    @property
    def frames(self) -> int:
        return int(self.flat.size // 4) + self.skipped


def clip_of(
    x: Any,
    where: str = "",
    up: Optional[str] = None,
    scalar_first: bool = False,
    facing: Any = None,
    lateral: Any = None,
    invalid: str = "raise",
) -> Clip:
    """One clip (a Motion, or (T, 4) quaternions) with its conventions checked.

    ``where`` names the clip in error messages (``"[3]"`` for the fourth of a list). A
    Motion brings its own ``up``, layout and rig axes (``facing``/``lateral`` override the
    axes); arrays take ``up`` (None is "y"), ``scalar_first`` and the axes "x" and "z".
    ``invalid="skip"`` leaves unusable rows out (``kept``, ``skipped`` say which).
    """
    if isinstance(x, Motion):
        arr = float_array(x.root_quat, f"quat{where}", 4)
        u, sf = motion_conventions(x, up, scalar_first)
        f = parse_direction(x.facing if facing is None else facing, "facing")
        lat = parse_direction(x.lateral if lateral is None else lateral, "lateral")
        name = str(x.name)
    else:
        arr = float_array(x, f"quat{where}", 4)
        u, sf = parse_up("y" if up is None else up), parse_flag(scalar_first)
        f = parse_direction("x" if facing is None else facing, "facing")
        lat = parse_direction("z" if lateral is None else lateral, "lateral")
        name = ""
    if arr.ndim > 2:
        raise ValueError(
            f"Expected `quat{where}` to have shape (T, 4) (one clip), got {arr.shape}; "
            "pass several clips as a list."
        )
    if arr.size == 0:
        raise ValueError(f"`quat{where}` is empty: a clip needs at least one frame.")
    kept: Optional[np.ndarray] = None
    skipped = 0
    if invalid == "skip":
        ok = valid_rows(arr)
        if not ok.all():
            if not ok.any():
                raise ValueError(
                    f"every row of `quat{where}` is unusable (zero norm or not finite): "
                    "nothing is left to search."
                )
            kept = np.flatnonzero(ok)
            skipped = len(ok) - kept.size
            arr = arr[ok]
    return Clip(np.ascontiguousarray(arr).reshape(-1), u, sf, f, lat, name, kept, skipped)


def _clips(
    quat: Any,
    up: Optional[str],
    scalar_first: Any,
    facing: Any,
    lateral: Any,
    invalid: str = "raise",
) -> Tuple[bool, List[Clip]]:
    if up is not None:
        up = parse_up(up)  # checked once, even when every clip is a Motion
    scalar_first = parse_flag(scalar_first)
    if _is_clip_list(quat):
        return True, [
            clip_of(q, f"[{i}]", up, scalar_first, facing, lateral, invalid)
            for i, q in enumerate(quat)
        ]
    return False, [clip_of(quat, "", up, scalar_first, facing, lateral, invalid)]


def _raise_clip_error(err: BaseException, where: str) -> None:
    if isinstance(err, _core.RowError):
        _msg, arg, row, kind = err.args
        what = "has zero norm" if kind == "zero norm" else "is not finite (NaN or infinity)"
        raise ValueError(
            f"{arg}{where}[{row}] {what}; every row of `{arg}{where}` must be a finite, "
            "non-zero quaternion."
        ) from None
    raise ValueError(f"{err}" + (f" (clip {where})" if where else "")) from None


def _search(
    clips: List[Clip],
    listed: bool,
    method: str,
    samples: int,
    min_clearance: float,
    accel: str,
) -> List[List[_core.SearchResult]]:
    """Runs the Rust search, one call per group of clips sharing their conventions."""
    groups: Dict[Tuple[str, bool, Vector3, Vector3], List[int]] = {}
    for i, c in enumerate(clips):
        groups.setdefault((c.up, c.scalar_first, c.facing, c.lateral), []).append(i)
    out: List[Any] = [None] * len(clips)
    for (up, sf, facing, lateral), idx in groups.items():
        res = _core.search_clips(
            [clips[i].flat for i in idx],
            up,
            sf,
            method,
            samples,
            facing,
            lateral,
            float(min_clearance),
            accel,
        )
        for i, r in zip(idx, res):
            out[i] = r
    for i, r in enumerate(out):
        if isinstance(r, BaseException):
            _raise_clip_error(r, f"[{i}]" if listed else "")
    return out


def _direction_of(
    res: _core.SearchResult, method: str, clip: Clip, samples: Optional[int]
) -> MotionDirection:
    direction = np.array(res.direction, dtype=np.float64)
    direction.setflags(write=False)
    worst = res.worst_frame if clip.kept is None else int(clip.kept[res.worst_frame])
    return MotionDirection(
        direction=direction,
        clearance=res.clearance,
        worst_frame=worst,
        method=method,
        rule=res.rule or res.method,
        frames=clip.frames,
        case=res.case or "",
        samples=samples if res.method == "grid" else None,
        lattice_index=res.grid_index,
        max_dot=res.max_dot,
        skipped_frames=clip.skipped,
    )


def _threshold(min_clearance: Any) -> float:
    try:
        v = float(min_clearance)
    except (TypeError, ValueError):
        raise TypeError(
            f"`min_clearance` must be a number (radians), got {type(min_clearance).__name__}."
        ) from None
    if not math.isfinite(v):
        raise ValueError(f"`min_clearance` must be finite, got {v}.")
    if not 0.0 <= v <= math.pi / 2:
        raise ValueError(
            f"`min_clearance` must be an angle in [0, pi/2] radians, got {v:g}"
            + (f"; for {v:g} degrees pass np.radians({v:g})." if 0 < v <= 90 else ".")
        )
    return v


# ----------------------------------------------------------------------------- public API


@shared_doc("numpy")
def motion_direction(
    quat: Any,
    *,
    method: str = "exact",
    samples: int = 4096,
    min_clearance: float = math.radians(30.0),
    up: Optional[str] = None,
    scalar_first: bool = False,
    facing: Any = None,
    lateral: Any = None,
    invalid: str = "raise",
) -> Any:
    """The motion direction of a clip: a root-frame direction that stays far from vertical.

    The clearance of a direction ``r`` is ``c(r) = min_t arccos |r . p_t|`` with
    ``p_t = g_t^{-1}(up)``: the smallest angle over the clip between ``g_t(r)`` and the
    vertical line. Yaw removal about ``r`` (``dirinv.canonicalize(quat, r)``) is
    well-conditioned on every frame when ``c(r)`` is large.

    Parameters
    ----------
    quat : array_like, shape (T, 4), a Motion, or a list of these
        Root orientations of one clip (need not be unit). A ``Motion`` brings its own
        ``root_quat`` (x, y, z, w), ``up`` and its ``facing``/``lateral`` axes. A list of
        clips (arrays of shape (T_i, 4) or Motions; lengths may differ) gives a list of
        results, computed in parallel.
    method : {"exact", "grid", "auto"}
        "exact": the global optimum over the whole sphere, certified on every frame (to
        ~1e-12 in ``cos(clearance)``, i.e. far below 1e-9 rad for any useful clearance).
        "grid": the paper's Algorithm 1 over ``fibonacci_sphere(samples)``.
        "auto": the facing axis if ``c(facing) >= min_clearance``, else the lateral axis if
        ``c(lateral) >= min_clearance``, else the exact optimum; ``rule`` says which.
    samples : int
        Lattice size of ``method="grid"``.
    min_clearance : float
        Threshold of ``method="auto"``, radians (default 30 degrees).
    up : {"y", "z"} or None
        {up}
    scalar_first : bool
        {scalar_first}
        A Motion's quaternions are (x, y, z, w): True raises ``ValueError`` for one.
    facing, lateral : str or array_like, shape (3,), optional
        Root axes of the automatic policy, defaults "x" and "z" (a Motion's own axes). They
        also fix the sign of the exact answer (it points along ``facing`` where it can).
    invalid : {"raise", "skip"}
        Frames with a zero-norm or non-finite quaternion raise ``ValueError`` ("raise"), or
        are left out of the search ("skip"; ``skipped_frames`` counts them, ``worst_frame``
        still indexes the whole clip). A clip with no usable frame raises either way.

    Returns
    -------
    MotionDirection or list of MotionDirection
        ``direction``, ``clearance``, ``worst_frame``, ``method``, ``rule``, ...

    Raises
    ------
    ValueError
        Empty clip, zero-norm or non-finite rows (named, e.g. "quat[37] has zero norm", or
        "quat[2][37] ..." in a list), wrong shapes, unknown ``method``.
    TypeError
        Non-integer ``samples``, non-numeric input.

    Notes
    -----
    Rows are normalised and ``p_t`` is computed in float64 whatever the input dtype. The
    exact search is certified to ~1e-12 in ``cos(clearance)`` except on nearly collinear
    clips (every ``p_t`` within 1e-9 to 1e-3 rad of one line), where it returns the better of
    the hull's answer and the orthogonal direction, within ``min(spread, 1e-12 / spread)``
    rad of the optimum. Uniformly spread clips (``p_t`` all over the sphere) are its slow
    case: the certified subset grows to about a quarter of the frames.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> s = np.sin(np.linspace(0, np.pi / 2, 50) / 2)     # pitch from 0 to 90 deg about Z
    >>> c = np.cos(np.linspace(0, np.pi / 2, 50) / 2)
    >>> quat = np.stack([0 * s, 0 * s, s, c], axis=1)    # (x, y, z, w): root X goes vertical
    >>> res = dirinv.motion_direction(quat)
    >>> np.round(res.direction, 6).tolist(), round(res.clearance_deg, 3)
    ([0.0, 0.0, 1.0], 90.0)
    >>> dirinv.motion_direction(quat, method="auto").rule
    'lateral'
    """
    return _motion_direction(
        quat, method, samples, min_clearance, up, scalar_first, facing, lateral, "tree", invalid
    )


def _motion_direction(
    quat: Any,
    method: str,
    samples: int,
    min_clearance: float,
    up: Optional[str],
    scalar_first: bool,
    facing: Any,
    lateral: Any,
    accel: str,
    invalid: str = "raise",
) -> Any:
    """:func:`motion_direction` with the grid search's accelerator chosen: "tree" or "scan"
    (the plain scan, identical answers; for tests and benches)."""
    if method not in _METHODS:
        raise ValueError(f'`method` must be "exact", "grid" or "auto", got {method!r}.')
    samples = _count(samples, "samples", minimum=1)
    threshold = _threshold(min_clearance)
    invalid = parse_choice(invalid, "invalid", INVALID)
    listed, clips = _clips(quat, up, scalar_first, facing, lateral, invalid)
    rows = _search(clips, listed, method, samples, threshold, accel)
    res = [
        _direction_of(r[0], method, c, samples if method == "grid" else None)
        for r, c in zip(rows, clips)
    ]
    return res if listed else res[0]


def clearance_report(
    quat: Any,
    *,
    min_clearance: float = math.radians(30.0),
    up: Optional[str] = None,
    scalar_first: bool = False,
    facing: Any = None,
    lateral: Any = None,
) -> Any:
    """Clearance of root +X, +Y, +Z, the automatic choice and the exact optimum, in one call.

    The table users look at first when choosing a direction for a clip: how close each root
    axis comes to vertical (and at which frame), which direction ``method="auto"`` picks and
    why, and the best any direction can do.

    Parameters
    ----------
    quat : array_like, shape (T, 4), a Motion, or a list of these
    min_clearance, up, scalar_first, facing, lateral
        As in :func:`motion_direction`.

    Returns
    -------
    ClearanceReport or list of ClearanceReport
        ``print(report)`` shows the table (degrees); ``report.to_dict()`` gives plain data.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> quat = [[0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]]   # root X straight up
    >>> rep = dirinv.clearance_report(quat)
    >>> [(r.name, round(r.clearance_deg, 1)) for r in rep.rows]   # doctest: +NORMALIZE_WHITESPACE
    [('root +X', 0.0), ('root +Y', 90.0), ('root +Z', 90.0), ('auto (lateral)', 90.0),
     ('exact optimum', 90.0)]
    """
    threshold = _threshold(min_clearance)
    listed, clips = _clips(quat, up, scalar_first, facing, lateral)
    results = _search(clips, listed, "report", 1, threshold, "tree")
    out = []
    for rows, c in zip(results, clips):
        names = ["root +X", "root +Y", "root +Z", f"auto ({rows[3].rule})", "exact optimum"]
        table = tuple(
            ReportRow(n, r.direction, r.clearance, r.worst_frame) for n, r in zip(names, rows)
        )
        out.append(
            ClearanceReport(
                rows=table,
                auto=_direction_of(rows[3], "auto", c, None),
                exact=_direction_of(rows[4], "exact", c, None),
                frames=c.frames,
                min_clearance=threshold,
                name=c.name,
            )
        )
    return out if listed else out[0]
