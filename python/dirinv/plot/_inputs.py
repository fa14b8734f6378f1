"""What the plots are given: one clip's root orientations, its directions and thresholds.

:class:`Clip` reads a Motion or bare quaternions through :func:`dirinv.search.clip_of`,
the search's own clip (``up=None`` means "y" for arrays and the Motion's own for a Motion;
a contradicting ``up`` raises), and adds what plots need: unit float64 rows, frame times.
Directions are resolved by :func:`dirinv._direction.resolve_direction`, the one resolver of
dirinv; the plots add one default of their own: for bare quaternions "facing" is +X and
"lateral" is +Z, the clip's rig axes (a Motion's defaults).

Examples
--------
>>> import numpy as np
>>> from dirinv.plot._inputs import Clip, resolve, runs
>>> clip = Clip(np.array([[0.0, 0.0, 0.0, 1.0]]), None, False)
>>> clip.up, resolve("lateral", clip, "direction").tolist()
('y', [0.0, 0.0, 1.0])
>>> runs(np.array([True, True, False, True]))
[(0, 2), (3, 4)]
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from .._conventions import to_xyzw
from .._direction import RIG_AXES, parse_direction_spec, resolve_direction
from .._quat import up_in_root
from .._yaw import clearance
from ..motion import Motion
from ..search import MotionDirection, clip_of

FloatArray = NDArray[np.float64]


class Clip:
    """Root orientations (T, 4) as unit float64 (x, y, z, w), plus what a Motion knows."""

    def __init__(
        self,
        source: Any,
        up: Any,
        scalar_first: Any,
        frame_time: Optional[float] = None,
        name: Optional[str] = None,
    ) -> None:
        base = clip_of(source, "", up, scalar_first)  # conventions and rig axes, checked
        self.motion = source if isinstance(source, Motion) else None
        self.up, self.facing, self.lateral = base.up, base.facing, base.lateral
        self.name = name if name is not None else base.name
        ft: Optional[float] = frame_time
        if ft is None and self.motion is not None:
            ft = self.motion.frame_time
        q = np.asarray(source.root_quat if self.motion is not None else source)
        sf = base.scalar_first
        q = np.asarray(to_xyzw(q, sf), dtype=np.float64)
        if q.ndim != 2:
            raise ValueError(f"Expected `quat` to have shape (T, 4) (one clip), got {q.shape}.")
        if not np.all(np.isfinite(q)):
            bad = int(np.nonzero(~np.all(np.isfinite(q), axis=1))[0][0])
            raise ValueError(f"quat[{bad}] is not finite (NaN or infinity).")
        norms = np.linalg.norm(q, axis=1)
        if np.any(norms == 0):
            raise ValueError(f"quat[{int(np.argmin(norms))}] has zero norm.")
        self.quat: FloatArray = q / norms[:, None]
        if ft is not None:
            ft = float(ft)
            if not (ft > 0 and math.isfinite(ft)):
                raise ValueError(f"`frame_time` must be positive, got {ft}.")
        self.frame_time = ft

    @property
    def T(self) -> int:
        return int(self.quat.shape[0])

    def times(self, phase: str = "time") -> Tuple[FloatArray, str]:
        """The x axis of a time plot and its label."""
        t = np.arange(self.T, dtype=np.float64)
        if phase == "frame" or (phase == "time" and self.frame_time is None):
            return t, "frame"
        if phase == "time" and self.frame_time is not None:
            return t * self.frame_time, "time (s)"
        if phase == "phase":
            return (t / max(self.T - 1, 1)), "phase (normalised time)"
        raise ValueError(f'`phase` must be "time", "phase" or "frame", got {phase!r}.')

    def vertical_in_root(self) -> FloatArray:
        """p_t = g_t^-1(up), (T, 3): the world vertical seen from the root."""
        return np.asarray(up_in_root(self.quat, up=self.up), dtype=np.float64)

    def clearance_deg(self, r: FloatArray) -> FloatArray:
        """The clearance of ``r`` at each frame, in degrees."""
        return np.degrees(np.asarray(clearance(self.quat, r, up=self.up), dtype=np.float64))


def resolve(spec: Any, clip: Clip, what: str) -> FloatArray:
    """A direction spec as a float64 unit 3-vector in the root frame."""
    source: Any = clip.motion
    if source is None:
        key = parse_direction_spec(spec, what)
        if isinstance(key, str) and key in RIG_AXES:
            return np.array(clip.facing if key == "facing" else clip.lateral)
        source = clip.quat
    return np.array(resolve_direction(spec, source, up=clip.up, what=what))


def _is_one_direction(d: Any) -> bool:
    return (
        isinstance(d, (str, MotionDirection))
        or (isinstance(d, np.ndarray) and d.ndim == 1)
        or (
            isinstance(d, (list, tuple))
            and len(d) == 3
            and all(isinstance(c, (int, float, np.number)) for c in d)
        )
    )


def directions(spec: Any, clip: Clip) -> OrderedDict[str, FloatArray]:
    """Label -> unit root-frame vector, in the order given (default: facing, lateral,
    the exact optimum)."""
    items: List[Tuple[str, Any]]
    if spec is None:
        fl, ll = axis_label(np.array(clip.facing)), axis_label(np.array(clip.lateral))
        items = [
            (f"facing {fl.upper()[1:] if fl else ''}".strip(), "facing"),
            (f"lateral {ll.upper()[1:] if ll else ''}".strip(), "lateral"),
            ("optimum", "exact"),
        ]
    elif isinstance(spec, Mapping):
        items = [(str(k), v) for k, v in spec.items()]
    elif _is_one_direction(spec):
        items = [(spec_label(spec), spec)]
    elif isinstance(spec, (Sequence, np.ndarray)):
        items = [(spec_label(v), v) for v in spec]
    else:
        raise TypeError(
            "`directions` must be a dict {label: direction}, a list of directions or one "
            f"direction, got {type(spec).__name__}."
        )
    if not items:
        raise ValueError("`directions` is empty: give at least one direction.")
    out: OrderedDict[str, FloatArray] = OrderedDict()
    for label, d in items:
        if label in out:
            raise ValueError(f"`directions` has the label {label!r} twice.")
        out[label] = resolve(d, clip, f"directions[{label!r}]")
    return out


def spec_label(spec: Any) -> str:
    """The label of a direction given without one."""
    if isinstance(spec, str):
        return spec
    v = spec.direction if isinstance(spec, MotionDirection) else spec
    v = np.asarray(v, dtype=np.float64).reshape(-1)
    return "(" + ", ".join(f"{c:.2f}" for c in v) + ")"


_AXIS_NAMES = {(1, 0, 0): "x", (0, 1, 0): "y", (0, 0, 1): "z"}


def axis_label(r: FloatArray) -> Optional[str]:
    """ "+x", "-z", ... when ``r`` is a signed root axis, else None."""
    for v, n in _AXIS_NAMES.items():
        if np.allclose(r, v, atol=1e-12):
            return "+" + n
        if np.allclose(r, -np.array(v), atol=1e-12):
            return "-" + n
    return None


def fmt_vec(r: FloatArray) -> str:
    """A direction for a legend: its axis name, else its components."""
    lab = axis_label(r)
    if lab is not None:
        return lab
    return "(" + ", ".join(f"{c:+.2f}" for c in r) + ")"


def check_threshold(threshold: Any) -> float:
    """A clearance threshold in degrees, in [0, 90]."""
    try:
        t = float(threshold)
    except (TypeError, ValueError):
        raise TypeError(f"`threshold` must be a number of degrees, got {threshold!r}.") from None
    if not 0 <= t <= 90:
        raise ValueError(f"`threshold` must be in [0, 90] degrees, got {t}.")
    return t


def runs(mask: NDArray[np.bool_]) -> List[Tuple[int, int]]:
    """[start, stop) index runs where mask is True."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist()))
