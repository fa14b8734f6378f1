"""Plots that show where the facing direction breaks and a motion direction does not.

Three figures, after Ma et al. (PG 2019), each returned as a :class:`matplotlib.figure.Figure`
and optionally saved (PNG by default, written atomically):

- :func:`plot_sphere`: the unit sphere of the root frame with the clip's trajectory
  ``p_t = g_t^-1(up)`` (the world vertical seen from the root), the singular points ``+-r`` of
  each direction and a circle of its clearance around them (the paper's Figure 7 idea);
- :func:`plot_feature_dif_dim`: one invariant feature over the clip under DIF (the facing
  direction) and DIM (a motion direction); DIF jumps where the facing axis nears the vertical
  (the paper's Figures 9 and 10);
- :func:`plot_clearance`: each direction's clearance over time against a threshold.

:func:`plot_report` writes all three for one clip (the command line's ``--plot DIR``).

matplotlib is imported only when a function is called (``pip install dirinv[plot]``); no
global backend is set: figures are built with :class:`matplotlib.figure.Figure` and rendered
by Agg, so this works headless, in threads and in notebooks alike.

Conventions as everywhere in dirinv: ``up="y"`` or ``"z"``; quaternions (x, y, z, w) unless
``scalar_first=True``; a :class:`dirinv.Motion` carries its own ``up``, ``facing`` and
``lateral`` axes and ``frame_time``. Directions are root-frame axis names ("x", "-z"), unit
3-vectors, "facing"/"lateral" (the Motion's axes; "x"/"z" for bare arrays), or "auto",
"exact", "grid" (resolved by :func:`dirinv.motion_direction` when that is available).
"""

from __future__ import annotations

import io
import math
import re
from collections import OrderedDict
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._conventions import float_array, parse_direction, parse_up
from ._quat import rotate
from ._yaw import clearance, to_invariant

__all__ = ["plot_sphere", "plot_feature_dif_dim", "plot_clearance", "plot_report"]

PathLike = Union[str, Path]

DEFAULT_DPI = 130
_FONT = 11
# Okabe-Ito colours (colour-blind safe), in the order directions are given.
_COLORS = ["#D55E00", "#0072B2", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"]
_INSTALL_HINT = (
    "dirinv's plots need matplotlib: pip install dirinv[plot]  (or: pip install matplotlib)"
)


# ----------------------------------------------------------------------------- matplotlib


def _mpl():
    """Import matplotlib lazily; raise an ImportError that says how to install it."""
    try:
        import matplotlib
        from matplotlib.figure import Figure
    except ImportError as e:
        raise ImportError(_INSTALL_HINT) from e
    return matplotlib, Figure


def _new_figure(figsize: Tuple[float, float]):
    _, Figure = _mpl()
    return Figure(figsize=figsize, dpi=DEFAULT_DPI, layout="constrained")


def _save(fig: Any, path: Optional[PathLike], dpi: int) -> Optional[Path]:
    """Render ``fig`` (format from the suffix, PNG if none) and write it atomically."""
    if path is None:
        return None
    from ._files import atomic_write_bytes

    path = Path(path)
    fmt = path.suffix[1:].lower() or "png"
    if not path.suffix:
        path = path.with_suffix(".png")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, facecolor="white")
    return atomic_write_bytes(path, buf.getvalue())


def _check_dpi(dpi: Any) -> int:
    if not isinstance(dpi, (int, np.integer)) or isinstance(dpi, bool) or not 20 <= dpi <= 1200:
        raise ValueError(f"`dpi` must be an integer in [20, 1200], got {dpi!r}.")
    return int(dpi)


# ----------------------------------------------------------------------------- inputs


class _Clip:
    """Root orientations (T, 4) as float64 (x, y, z, w) plus what a Motion knows about them."""

    def __init__(
        self,
        source: Any,
        up: Any,
        scalar_first: bool,
        frame_time: Optional[float] = None,
        name: Optional[str] = None,
    ):
        motion = source if hasattr(source, "root_quat") and hasattr(source, "joint_names") else None
        self.motion = motion
        if motion is not None:
            q = float_array(motion.root_quat, "quat", 4)
            self.up = parse_up(motion.up)
            self.facing = tuple(float(c) for c in motion.facing)
            self.lateral = tuple(float(c) for c in motion.lateral)
            ft = motion.frame_time if frame_time is None else frame_time
            self.name = name if name is not None else (motion.name or "")
        else:
            q = float_array(source, "quat", 4)
            if scalar_first:
                q = q[..., [1, 2, 3, 0]]
            self.up = parse_up(up)
            self.facing = (1.0, 0.0, 0.0)
            self.lateral = (0.0, 0.0, 1.0)
            ft = frame_time
            self.name = name or ""
        if q.ndim != 2:
            raise ValueError(f"Expected `quat` to have shape (T, 4) (one clip), got {q.shape}.")
        if q.shape[0] == 0:
            raise ValueError("`quat` is empty: a clip needs at least one frame.")
        q = np.asarray(q, dtype=np.float64)
        if not np.all(np.isfinite(q)):
            bad = int(np.nonzero(~np.all(np.isfinite(q), axis=1))[0][0])
            raise ValueError(f"quat[{bad}] is not finite (NaN or infinity).")
        norms = np.linalg.norm(q, axis=1)
        if np.any(norms == 0):
            raise ValueError(f"quat[{int(np.argmin(norms))}] has zero norm.")
        self.quat = q / norms[:, None]
        if ft is not None:
            ft = float(ft)
            if not (ft > 0 and math.isfinite(ft)):
                raise ValueError(f"`frame_time` must be positive, got {ft}.")
        self.frame_time = ft

    @property
    def T(self) -> int:
        return int(self.quat.shape[0])

    def times(self, phase: str = "time") -> Tuple[np.ndarray, str]:
        """The x axis of a time plot and its label."""
        t = np.arange(self.T, dtype=np.float64)
        if phase == "frame" or (phase == "time" and self.frame_time is None):
            return t, "frame"
        if phase == "time":
            return t * self.frame_time, "time (s)"
        if phase == "phase":
            return (t / max(self.T - 1, 1)), "phase (normalised time)"
        raise ValueError(f'`phase` must be "time", "phase" or "frame", got {phase!r}.')

    def vertical_in_root(self) -> np.ndarray:
        """p_t = g_t^-1(up), (T, 3): the world vertical seen from the root."""
        conj = self.quat * np.array([-1.0, -1.0, -1.0, 1.0])
        upv = np.zeros(3)
        upv["xyz".index(self.up)] = 1.0
        return np.asarray(rotate(conj, upv), dtype=np.float64)

    def direction_source(self) -> Any:
        return self.motion if self.motion is not None else self.quat


def _motion_direction_fn():
    import dirinv

    return getattr(dirinv, "motion_direction", None)


def _resolve(spec: Any, clip: _Clip, what: str) -> np.ndarray:
    """A direction spec as a float64 unit 3-vector in the root frame."""
    if hasattr(spec, "direction") and not isinstance(spec, (str, np.ndarray)):
        spec = spec.direction  # a motion_direction result
    if isinstance(spec, str):
        key = spec.strip().lower()
        if key == "facing":
            return np.array(clip.facing)
        if key == "lateral":
            return np.array(clip.lateral)
        if key in ("auto", "exact", "grid"):
            fn = _motion_direction_fn()
            if fn is None:
                raise ValueError(
                    f"`{what}`={spec!r} needs dirinv.motion_direction, which this build of "
                    "dirinv does not have; pass a root-frame 3-vector instead."
                )
            res = fn(clip.direction_source(), method=key, up=clip.up)
            return np.asarray(res.direction, dtype=np.float64)
    return np.array(parse_direction(spec, what))


_AXIS_NAMES = {(1, 0, 0): "x", (0, 1, 0): "y", (0, 0, 1): "z"}


def _axis_label(r: np.ndarray) -> Optional[str]:
    for v, n in _AXIS_NAMES.items():
        if np.allclose(r, v, atol=1e-12):
            return "+" + n
        if np.allclose(r, -np.array(v), atol=1e-12):
            return "-" + n
    return None


def _default_directions(clip: _Clip) -> OrderedDict[str, Any]:
    d: OrderedDict[str, Any] = OrderedDict()
    fl, ll = _axis_label(np.array(clip.facing)), _axis_label(np.array(clip.lateral))
    d[f"facing {fl.upper()[1:] if fl else ''}".strip()] = "facing"
    d[f"lateral {ll.upper()[1:] if ll else ''}".strip()] = "lateral"
    if _motion_direction_fn() is not None:
        d["optimum"] = "exact"
    return d


def _directions(directions: Any, clip: _Clip) -> OrderedDict[str, np.ndarray]:
    """Label -> unit root-frame vector, in the order given."""
    if directions is None:
        items = list(_default_directions(clip).items())
    elif isinstance(directions, Mapping):
        items = [(str(k), v) for k, v in directions.items()]
    elif (
        isinstance(directions, str)
        or hasattr(directions, "direction")
        or (isinstance(directions, np.ndarray) and directions.ndim == 1)
        or (
            isinstance(directions, (list, tuple))
            and len(directions) == 3
            and all(isinstance(c, (int, float, np.number)) for c in directions)
        )
    ):
        items = [(_spec_label(directions), directions)]
    elif isinstance(directions, Sequence) or isinstance(directions, np.ndarray):
        items = [(_spec_label(v), v) for v in directions]
    else:
        raise TypeError(
            "`directions` must be a dict {label: direction}, a list of directions or one "
            f"direction, got {type(directions).__name__}."
        )
    if not items:
        raise ValueError("`directions` is empty: give at least one direction.")
    out: OrderedDict[str, np.ndarray] = OrderedDict()
    for label, spec in items:
        if label in out:
            raise ValueError(f"`directions` has the label {label!r} twice.")
        out[label] = _resolve(spec, clip, f"directions[{label!r}]")
    return out


def _spec_label(spec: Any) -> str:
    if isinstance(spec, str):
        return spec
    v = np.asarray(getattr(spec, "direction", spec), dtype=np.float64).reshape(-1)
    return "(" + ", ".join(f"{c:.2f}" for c in v) + ")"


def _clearance_deg(clip: _Clip, r: np.ndarray) -> np.ndarray:
    return np.degrees(np.asarray(clearance(clip.quat, r, up=clip.up), dtype=np.float64))


def _check_threshold(threshold: Any) -> float:
    try:
        t = float(threshold)
    except (TypeError, ValueError):
        raise TypeError(f"`threshold` must be a number of degrees, got {threshold!r}.") from None
    if not 0 <= t <= 90:
        raise ValueError(f"`threshold` must be in [0, 90] degrees, got {t}.")
    return t


def _fmt_vec(r: np.ndarray) -> str:
    lab = _axis_label(r)
    if lab is not None:
        return lab
    return "(" + ", ".join(f"{c:+.2f}" for c in r) + ")"


# ----------------------------------------------------------------------------- geometry


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = i * math.pi * (3 - math.sqrt(5))
    s = np.sqrt(1 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def _basis(r: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing r to an orthonormal basis."""
    a = np.array([1.0, 0.0, 0.0]) if abs(r[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(r, a)
    u /= np.linalg.norm(u)
    return u, np.cross(r, u)


def _small_circle(r: np.ndarray, angle: float, n: int = 181) -> np.ndarray:
    u, v = _basis(r)
    phi = np.linspace(0, 2 * math.pi, n)
    return math.cos(angle) * r[None] + math.sin(angle) * (
        np.cos(phi)[:, None] * u[None] + np.sin(phi)[:, None] * v[None]
    )


def _runs(mask: np.ndarray) -> List[Tuple[int, int]]:
    """[start, stop) index runs where mask is True."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist()))


# ----------------------------------------------------------------------------- (a) sphere


def plot_sphere(
    quat: Any,
    directions: Any = None,
    *,
    up: str = "y",
    scalar_first: bool = False,
    frame_time: Optional[float] = None,
    field: Any = True,
    circles: bool = True,
    elev: Optional[float] = None,
    azim: Optional[float] = None,
    ax: Any = None,
    path: Optional[PathLike] = None,
    title: Optional[str] = None,
    dpi: int = DEFAULT_DPI,
):
    """The clip's vertical in the root frame on the unit sphere, with each direction's poles.

    Each frame's root orientation ``g_t`` gives ``p_t = g_t^-1(up)``, the world vertical seen
    from the root; the yaw about a root direction ``r`` is undefined where ``p_t = +-r``, and
    its clearance is the angle from ``+-r`` to the nearest ``p_t``. The plot shows the path of
    ``p_t`` coloured by time, ``+r`` (filled) and ``-r`` (open) of each direction, and circles
    of its clearance around them: a circle touches the trajectory at the worst frame. The grey
    arrows are the unit heading field of the first DIM-like direction (``field``): at each
    point ``p``, the direction of ``r`` projected on the plane normal to ``p`` — what the
    heading is measured from; it is singular only at ``+-r``. Curves and points on the far
    side of the sphere are drawn faded and dashed.

    The root frame is drawn with the root's own vertical axis (``up``) pointing up.

    Parameters
    ----------
    quat : array_like, shape (T, 4), or Motion
        Root orientations of one clip.
    directions : dict {label: direction}, list, or None
        Directions to mark (root-frame axis names, 3-vectors, "facing", "lateral", or
        "auto"/"exact"/"grid" via :func:`dirinv.motion_direction`). Default: the facing and
        lateral axes, plus the exact optimum when :func:`dirinv.motion_direction` exists.
    up : {"y", "z"}
        World vertical (ignored for a Motion, which carries its own).
    scalar_first : bool
        Layout of ``quat``: (w, x, y, z) if True.
    frame_time : float, optional
        Seconds per frame, for the colour bar (a Motion's own by default; frames otherwise).
    field : bool or str
        Draw the heading field of the last direction (True), of the direction with this
        label (str), or not at all (False).
    circles : bool
        Draw each direction's clearance circles.
    elev, azim : float, optional
        Camera elevation and azimuth in degrees (matplotlib 3D convention, in plot axes where
        the root's ``up`` axis is vertical). Default: oblique to the trajectory's plane,
        towards its mean.
    ax : matplotlib 3D Axes, optional
        Draw into this axes (``projection="3d"``) instead of a new figure.
    path : str or Path, optional
        Save the figure here (format from the suffix, ``.png`` if none), atomically.
    title : str, optional
    dpi : int
        Resolution of the saved image.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ImportError
        matplotlib is not installed.
    ValueError, TypeError
        Bad ``quat`` (shape, empty, NaN, zero norm), ``directions`` or options.

    Examples
    --------
    >>> import numpy as np, dirinv.plot
    >>> t = np.linspace(0, 2 * np.pi, 50)   # a flip about the root z axis
    >>> q = np.stack([0 * t, 0 * t, np.sin(t / 2), np.cos(t / 2)], axis=1)
    >>> fig = dirinv.plot.plot_sphere(q, {"X": "x", "Z": "z"})
    >>> len(fig.axes) >= 1
    True
    """
    dpi = _check_dpi(dpi)
    clip = _Clip(quat, up, scalar_first, frame_time)
    dirs = _directions(directions, clip)
    labels = list(dirs)
    if field is True:
        field_label: Optional[str] = labels[-1]
    elif field is False or field is None:
        field_label = None
    elif isinstance(field, str) and field in dirs:
        field_label = field
    else:
        raise ValueError(f"`field` must be True, False or one of {labels}, got {field!r}.")
    p = clip.vertical_in_root()
    _mpl()
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d import proj3d
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    legend_ax = None
    if ax is None:
        fig = _new_figure((8.0, 8.6))
        gs = fig.add_gridspec(2, 1, height_ratios=[5.0, 1.0])
        ax = fig.add_subplot(gs[0], projection="3d")
        legend_ax = fig.add_subplot(gs[1])
        legend_ax.set_axis_off()
    else:
        fig = ax.figure
        if getattr(ax, "name", "") != "3d":
            raise ValueError('`ax` must be a 3D axes (add_subplot(projection="3d")).')

    # Root frame -> plot axes: the root's vertical axis (up) becomes plot z, right-handed.
    perm = [2, 0, 1] if clip.up == "y" else [0, 1, 2]  # Y-up: plot (X, Y, Z) = root (z, x, y)
    plot_names = ["xyz"[i] for i in perm]

    def P(v: np.ndarray) -> np.ndarray:
        return np.asarray(v)[..., perm]

    pp = P(p)
    # Camera: 50 degrees from the normal n of the great circle that best fits p_t (the
    # least-variance axis of the p_t) towards their mean, so that a circle-like trajectory
    # is seen obliquely (neither edge-on nor on the rim) and a cluster lies in front.
    if elev is None or azim is None:
        evals, evecs = np.linalg.eigh(pp.T @ pp / len(pp))
        n = evecs[:, 0]
        if n[2] < -1e-9 or (abs(n[2]) <= 1e-9 and n @ P(dirs[labels[-1]]) < 0):
            n = -n
        w = pp.mean(axis=0)
        w = w - (w @ n) * n
        if np.linalg.norm(w) < 0.1:
            w = evecs[:, 2] if evecs[2, 2] >= 0 else -evecs[:, 2]
        w = w / np.linalg.norm(w)
        cam = math.cos(math.radians(50)) * n + math.sin(math.radians(50)) * w
        if elev is None:
            elev = math.degrees(math.asin(max(-1.0, min(1.0, float(cam[2])))))
        if azim is None:
            azim = math.degrees(math.atan2(cam[1], cam[0]))
    ax.view_init(elev=elev, azim=azim)
    ax.set_proj_type("ortho")
    e, a = math.radians(elev), math.radians(azim)
    eye = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    ax.computed_zorder = False
    lim = 1.0
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_box_aspect((1, 1, 1), zoom=1.42)
    ax.set_axis_off()

    def front(pts: np.ndarray) -> np.ndarray:
        return pts @ eye >= 0  # pts in plot coordinates

    def draw_curve(pts: np.ndarray, color: Any, lw: float, z_front: float, **kw: Any) -> None:
        """A polyline on the sphere: solid in front, dashed and faded behind."""
        vis = front(pts)
        for lo, hi in _runs(vis):
            seg = pts[max(lo - 1, 0) : hi + 1]
            ax.plot(*seg.T, color=color, lw=lw, zorder=z_front, solid_capstyle="round", **kw)
        for lo, hi in _runs(~vis):
            seg = pts[lo : hi + 1]
            ax.plot(*seg.T, color=color, lw=lw * 0.8, alpha=0.3, ls=(0, (3, 2)), zorder=1, **kw)

    # Sphere: parallels and meridians every 30 degrees (the root's axes' circles darker),
    # and the silhouette.
    grid_color = "#BDBDBD"
    s = np.linspace(0, 2 * math.pi, 241)
    rings, widths = [], []
    for lat in range(-60, 90, 30):
        la = math.radians(lat)
        rings.append(
            np.stack([math.cos(la) * np.cos(s), math.cos(la) * np.sin(s), math.sin(la) + 0 * s], 1)
        )
        widths.append(1.0 if lat == 0 else 0.5)
    for lon in range(0, 180, 30):
        lo = math.radians(lon)
        rings.append(np.stack([np.cos(s) * math.cos(lo), np.cos(s) * math.sin(lo), np.sin(s)], 1))
        widths.append(1.0 if lon % 90 == 0 else 0.5)
    # One collection for the front and one for the back: far fewer artists to draw.
    front_segs: List[np.ndarray] = []
    front_w: List[float] = []
    back_segs: List[np.ndarray] = []
    back_w: List[float] = []
    for ring, lw in zip(rings, widths):
        vis = front(ring)
        for lo_, hi_ in _runs(vis):
            front_segs.append(ring[max(lo_ - 1, 0) : hi_ + 1])
            front_w.append(lw)
        for lo_, hi_ in _runs(~vis):
            back_segs.append(ring[lo_ : hi_ + 1])
            back_w.append(lw * 0.8)
    for segs_, ws_, z_, style_ in (
        (front_segs, front_w, 2, dict()),
        (back_segs, back_w, 1, dict(alpha=0.3, linestyles=(0, (3, 2)))),
    ):
        if segs_:
            coll = Line3DCollection(segs_, colors=grid_color, linewidths=ws_, **style_)
            coll.set_zorder(z_)
            ax.add_collection3d(coll, autolim=False)
    u_s, v_s = _basis(eye)
    sil = np.cos(s)[:, None] * u_s + np.sin(s)[:, None] * v_s
    ax.plot(*sil.T, color="#707070", lw=1.3, zorder=2)

    # Text labels are placed at the end, in 2D, pushed outwards from the sphere's centre.
    texts: List[Tuple[np.ndarray, str, Dict[str, Any]]] = []

    # Heading field of one direction: the unit tangent towards +r, singular at +-r.
    if field_label is not None:
        r = dirs[field_label]
        pts = _fibonacci_sphere(130)
        # Front side only, and not where the arrows would be seen end-on (near the rim).
        keep = (np.abs(pts @ r) < math.cos(math.radians(15))) & (P(pts) @ eye > 0.25)
        pts = pts[keep]
        vec = r[None] - (pts @ r)[:, None] * pts
        vec /= np.linalg.norm(vec, axis=1, keepdims=True)
        base, tip = P(pts - 0.06 * vec), P(pts + 0.06 * vec)
        ax.quiver(
            *base.T, *(tip - base).T, length=1.0, normalize=False, arrow_length_ratio=0.4,
            color="#8A8A8A", linewidth=1.1, zorder=3,
        )  # fmt: skip

    # Trajectory p_t coloured by time.
    cmap = colormaps["viridis"]
    tt, tlabel = clip.times("time")
    norm = Normalize(vmin=float(tt[0]), vmax=float(tt[-1]) if clip.T > 1 else float(tt[0]) + 1)
    if clip.T > 1:
        # Densify each step along its great circle so that segments hug the sphere.
        sub = 6
        w8 = np.linspace(0, 1, sub, endpoint=False)
        a0, a1 = pp[:-1], pp[1:]
        dense = a0[:, None] + w8[None, :, None] * (a1 - a0)[:, None]
        dense = np.concatenate([dense.reshape(-1, 3), pp[-1:]], axis=0)
        nrm = np.linalg.norm(dense, axis=1, keepdims=True)
        dense = np.where(nrm > 1e-9, dense / np.maximum(nrm, 1e-300), dense)
        dt = np.concatenate(
            [(tt[:-1, None] + w8[None] * np.diff(tt)[:, None]).reshape(-1), tt[-1:]]
        )
        segs = np.stack([dense[:-1], dense[1:]], axis=1)
        colors = cmap(norm(0.5 * (dt[:-1] + dt[1:])))
        vis = front(0.5 * (segs[:, 0] + segs[:, 1]))
        if np.any(~vis):
            back = Line3DCollection(
                segs[~vis], colors=colors[~vis], linewidths=1.6, alpha=0.35,
                linestyles=(0, (3, 2)),
            )  # fmt: skip
            back.set_zorder(1.5)
            ax.add_collection3d(back, autolim=False)
        if np.any(vis):
            fr = Line3DCollection(segs[vis], colors=colors[vis], linewidths=3.0)
            fr.set_zorder(6)
            ax.add_collection3d(fr, autolim=False)
    fvis = front(pp)
    fc = cmap(norm(tt))
    if np.any(fvis):
        ax.scatter(*pp[fvis].T, c=fc[fvis], s=14, depthshade=False, zorder=6.5, edgecolors="none")
    if np.any(~fvis):
        ax.scatter(*pp[~fvis].T, c=fc[~fvis], s=8, alpha=0.35, depthshade=False, zorder=1.5,
                   edgecolors="none")  # fmt: skip
    ax.scatter(*pp[0], marker="o", s=70, facecolors="white", edgecolors="black", zorder=9,
               depthshade=False, linewidths=1.5, alpha=1.0 if fvis[0] else 0.5)  # fmt: skip
    texts.append((pp[0], "start", dict(color="black", fontsize=_FONT - 1)))

    # Singular points +-r; a circle of the clearance around them when it is small enough to
    # read, else a dotted arc from the nearest pole to the worst frame (its length is the
    # clearance).
    handles = []
    marked: List[np.ndarray] = []
    for k, (label, r) in enumerate(dirs.items()):
        color = _COLORS[k % len(_COLORS)]
        c = _clearance_deg(clip, r)
        cmin, worst = float(c.min()), int(np.argmin(c))
        wp = pp[worst]
        for sign, filled in ((1.0, True), (-1.0, False)):
            pt = P(sign * r)
            marked.append(pt)
            vis = bool(front(pt[None])[0])
            ax.scatter(
                *pt,
                marker="*" if filled else "X",
                s=300 if filled else 130,
                facecolors=color if filled else "white",
                edgecolors="black" if filled else color,
                linewidths=0.8 if filled else 1.8,
                alpha=1.0 if vis else 0.4,
                depthshade=False,
                zorder=10 if vis else 1.6,
            )
            sym = "+" if sign > 0 else "−"
            texts.append((pt, f"{sym}{label}", dict(color=color, fontsize=_FONT,
                          fontweight="bold", alpha=1.0 if vis else 0.5)))  # fmt: skip
            if circles and 0.3 < cmin <= 45.0:
                draw_curve(P(_small_circle(sign * r, math.radians(cmin))), color, 1.8, 7)
        if circles and cmin > 45.0:
            pole = r if float(r @ p[worst]) >= 0 else -r
            ang = math.acos(max(-1.0, min(1.0, float(pole @ p[worst]))))
            if ang > 1e-6:
                ts = np.linspace(0, 1, 60)[:, None]
                arc = np.sin((1 - ts) * ang) * pole[None] + np.sin(ts * ang) * p[worst][None]
                draw_curve(P(arc / math.sin(ang)), color, 1.8, 7, dashes=(1.5, 1.5))
        ax.scatter(*wp, marker="o", s=90, facecolors="none", edgecolors=color, linewidths=2.2,
                   zorder=9.5 if front(wp[None])[0] else 1.7, depthshade=False)  # fmt: skip
        handles.append(
            Line2D(
                [],
                [],
                color=color,
                marker="*",
                ms=14,
                lw=1.8,
                mec="black",
                mew=0.6,
                label=f"{label} = {_fmt_vec(r)}: clearance {cmin:.1f}° (worst frame {worst})",
            )  # fmt: skip
        )

    # Root axis names, where no direction is marked.
    for i in range(3):
        for sign in (1.0, -1.0):
            v = np.zeros(3)
            v[i] = sign
            if front(v[None])[0] and all(np.linalg.norm(v - m) > 0.15 for m in marked):
                ax.scatter(*v, marker="+", s=40, color="#707070", zorder=3, depthshade=False)
                texts.append((v, f"{'+' if sign > 0 else '−'}{plot_names[i]}",
                              dict(color="#606060", fontsize=_FONT - 1)))  # fmt: skip

    handles.append(
        Line2D([], [], color="black", marker="X", ms=9, mfc="white", lw=0, label="−r: antipode")
    )
    handles.append(
        Line2D(
            [],
            [],
            color="#555555",
            marker="o",
            ms=9,
            mfc="none",
            lw=0,
            mew=2,
            label="frame nearest to ±r (circle / dotted arc: the clearance)",
        )  # fmt: skip
    )
    handles.append(
        Line2D(
            [],
            [],
            color="#555555",
            marker="o",
            ms=8,
            mfc="white",
            mec="black",
            lw=0,
            label="first frame; dashed, faded: far side of the sphere",
        )  # fmt: skip
    )
    if field_label is not None:
        handles.append(
            Line2D([], [], color="#9A9A9A", marker=r"$\rightarrow$", ms=14, lw=0,
                   label=f"heading field of {field_label}: r projected normal to p, singular at ±r")
        )  # fmt: skip
    if legend_ax is not None:
        legend_ax.legend(handles=handles, loc="upper center", fontsize=_FONT - 1,
                         frameon=False, ncol=1)  # fmt: skip
    else:
        ax.legend(handles=handles, loc="upper left", fontsize=_FONT - 2, framealpha=0.9)
    sm = ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, shrink=0.6, pad=0.0, fraction=0.035)
    cb.set_label(f"{tlabel} along p_t", fontsize=_FONT)
    cb.ax.tick_params(labelsize=_FONT - 1)
    head = f"{clip.name}: " if clip.name else ""
    ax.set_title(
        title
        if title is not None
        else f"{head}the vertical seen from the root, p_t = g_t⁻¹(up)\n"
        f"{clip.T} frames; root frame with {plot_names[2]} up",
        fontsize=_FONT + 1,
    )
    # Place the labels once the layout is final: project to display pixels, then put each
    # label outwards from the sphere's centre, else turned, else further out, so that no
    # two overlap and none covers a marker.
    fig.draw_without_rendering()
    M = ax.get_proj()

    def to_px(v: np.ndarray) -> np.ndarray:
        x2, y2, _ = proj3d.proj_transform(float(v[0]), float(v[1]), float(v[2]), M)
        return np.asarray(ax.transData.transform((x2, y2)), dtype=np.float64)

    px_per_pt = fig.dpi / 72.0
    c0 = to_px(np.zeros(3))
    anchors = [to_px(pt) for pt, _, _ in texts]
    # Labels avoid the markers and the visible part of the trajectory.
    step = max(1, (len(pp) * 6) // 400)
    traj = [to_px(v) for v in (dense if clip.T > 1 else pp)[::step] if v @ eye >= 0]
    obstacles = anchors + traj
    boxes: List[Tuple[float, float, float, float]] = []  # centre x, y, half width, half height
    (x0, y0), (x1, y1) = ax.bbox.get_points()

    def clashes(cx: float, cy: float, hw: float, hh: float) -> bool:
        for bx, by, bw, bh in boxes:
            if abs(cx - bx) < hw + bw and abs(cy - by) < hh + bh:
                return True
        if not (x0 + hw < cx < x1 - hw and y0 + hh < cy < y1 - hh):
            return True
        for ax_, ay_ in obstacles:
            if abs(cx - ax_) < hw + 3 * px_per_pt and abs(cy - ay_) < hh + 3 * px_per_pt:
                return True
        return False

    for (_pt, txt, style), xy in zip(texts, anchors):
        fs = float(style.get("fontsize", _FONT))
        hw = 0.5 * 0.62 * fs * len(txt) * px_per_pt + 2
        hh = 0.5 * 1.15 * fs * px_per_pt + 1
        d = xy - c0
        nd = float(np.linalg.norm(d))
        out = d / nd if nd > 1e-6 else np.array([0.0, 1.0])
        choice = None
        for dist in (14.0, 24.0, 36.0, 50.0):
            for turn in (0, 45, -45, 90, -90, 135, -135, 180):
                ct, st = math.cos(math.radians(turn)), math.sin(math.radians(turn))
                dvec = np.array([ct * out[0] - st * out[1], st * out[0] + ct * out[1]])
                # Distance from the anchor to the box edge along dvec, plus the gap.
                reach = (
                    min(hw / max(abs(dvec[0]), 1e-9), hh / max(abs(dvec[1]), 1e-9))
                    + dist * px_per_pt
                )
                cx, cy = xy + dvec * reach
                if not clashes(cx, cy, hw, hh):
                    choice = (cx, cy)
                    break
            if choice is not None:
                break
        if choice is None:
            choice = tuple(xy + out * (hw + 14.0 * px_per_pt))
        boxes.append((choice[0], choice[1], hw, hh))
        off_pt = (np.asarray(choice) - xy) / px_per_pt
        ann = ax.annotate(
            txt, xy=tuple(ax.transData.inverted().transform(xy)), xycoords="data",
            xytext=tuple(off_pt), textcoords="offset points", ha="center", va="center",
            zorder=12, annotation_clip=False, **style,
        )  # fmt: skip
        ann.set_in_layout(False)
    if legend_ax is not None:
        # Our own figure: keep the layout just computed rather than redo it on saving.
        fig.set_layout_engine("none")
    _save(fig, path, dpi)
    return fig


# ----------------------------------------------------------------------------- (b) features


def _pick_joint(joint: Any, names: Optional[List[str]], J: int, rel: np.ndarray) -> int:
    if joint is None:
        if names:
            low = [n.lower() for n in names]
            for pref in ("head", "neck"):
                for i, n in enumerate(low):
                    if re.search(rf"(^|[^a-z]){pref}", n):
                        return i
        dist = np.linalg.norm(rel, axis=-1).mean(axis=0)
        return int(np.argmax(dist))
    if isinstance(joint, str):
        if not names:
            raise ValueError(
                f"`joint`={joint!r} is a name, but no joint names are known; pass an index."
            )
        if joint not in names:
            raise ValueError(f"No joint {joint!r}; joints are: {', '.join(names)}.")
        return names.index(joint)
    if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool):
        j = int(joint)
        if not -J <= j < J:
            raise ValueError(f"`joint`={j} is out of range for {J} joints.")
        return j % J
    raise TypeError(f"`joint` must be a joint name or index, got {type(joint).__name__}.")


def plot_feature_dif_dim(
    motion_or_quat: Any,
    vectors: Any = None,
    dim_direction: Any = "auto",
    *,
    joint: Any = None,
    component: Any = "x",
    dif_direction: Any = "facing",
    joint_names: Optional[Sequence[str]] = None,
    up: str = "y",
    scalar_first: bool = False,
    frame_time: Optional[float] = None,
    phase: str = "time",
    threshold: float = 30.0,
    ax: Any = None,
    path: Optional[PathLike] = None,
    title: Optional[str] = None,
    dpi: int = DEFAULT_DPI,
):
    """One direction-invariant feature over the clip, under DIF and under DIM.

    The feature is component ``component`` of ``to_invariant(quat, vectors[:, joint], r)``:
    a joint's root-relative position (world axes) with the root's yaw about ``r`` removed.
    DIF uses the facing direction, DIM ``dim_direction``. Where the facing axis comes near the
    vertical its yaw swings fast (by up to 180 degrees in one frame), and so does the DIF
    feature: the jumps of the paper's Figures 9 and 10. Frames where the DIF direction's
    clearance is below ``threshold`` are shaded.

    Parameters
    ----------
    motion_or_quat : Motion or array_like, shape (T, 4)
        A Motion (its joint positions relative to the root are used when ``vectors`` is None)
        or root orientations.
    vectors : array_like, shape (T, J, 3) or (T, 3), optional
        Per-frame vectors in world axes, typically joint positions minus the root position.
        Default for a Motion: ``motion.global_positions() - root``; for bare quaternions:
        the root's own vertical axis seen in the world (the torso's tilt).
    dim_direction : direction
        The DIM direction: a root-frame axis name or 3-vector, a motion_direction result,
        or "auto"/"exact"/"grid" (needs :func:`dirinv.motion_direction`).
    joint : str or int, optional
        Which of the J vectors (name needs ``joint_names`` or a Motion). Default: a joint
        named like "head" or "neck", else the one farthest from the root on average.
    component : {"x", "y", "z"} or int
        World-axis component of the invariant vector. The vertical one is the same under
        every direction; the horizontal ones show the difference.
    dif_direction : direction
        The DIF direction, "facing" by default (a Motion's ``facing``, +X otherwise).
    joint_names : sequence of str, optional
        Names for ``vectors``' joints (a Motion's own by default).
    up, scalar_first : conventions of bare quaternions (see :func:`dirinv.yaw_angle`).
    frame_time : float, optional
        Seconds per frame (a Motion's own by default).
    phase : {"time", "phase", "frame"}
        x axis: seconds (frames if no frame time), normalised phase in [0, 1], or frames.
    threshold : float
        Degrees; DIF frames with less clearance are shaded.
    ax : matplotlib Axes, optional
    path : str or Path, optional
        Save here (``.png`` unless another suffix is given), atomically.
    title : str, optional
    dpi : int

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ImportError
        matplotlib is not installed.
    ValueError, TypeError
        Bad shapes (``vectors`` must have the clip's T frames), unknown joint or component.

    Examples
    --------
    >>> import numpy as np, dirinv, dirinv.plot
    >>> t = np.linspace(0, 2 * np.pi, 60)   # a flip about the root z axis
    >>> q = np.stack([0 * t, 0 * t, np.sin(t / 2), np.cos(t / 2)], axis=1)
    >>> head = dirinv.rotate(q, [0.1, 0.5, 0.0])   # a point on the torso, root-relative
    >>> fig = dirinv.plot.plot_feature_dif_dim(q, head, "z")
    >>> fig.axes[0].get_ylabel()
    'x (invariant frame)'
    """
    dpi = _check_dpi(dpi)
    thr = _check_threshold(threshold)
    clip = _Clip(motion_or_quat, up, scalar_first, frame_time)
    x, xlabel = clip.times(phase)
    names = list(joint_names) if joint_names is not None else None
    what = "joint"
    if vectors is None:
        if clip.motion is not None:
            pos = np.asarray(clip.motion.global_positions(), dtype=np.float64)
            v = pos - pos[:, :1]
            if names is None:
                names = list(clip.motion.joint_names)
        else:
            upv = np.zeros(3)
            upv["xyz".index(clip.up)] = 1.0
            v = np.asarray(rotate(clip.quat, upv), dtype=np.float64)[:, None]
            names = [f"root {clip.up} axis"]
            what = "vector"
    else:
        v = np.asarray(float_array(vectors, "vectors", 3), dtype=np.float64)
        if v.ndim == 2:
            v = v[:, None]
        if v.ndim != 3 or v.shape[0] != clip.T:
            raise ValueError(
                f"Expected `vectors` to have shape ({clip.T}, J, 3) or ({clip.T}, 3) for a clip "
                f"of {clip.T} frames, got {np.shape(vectors)}."
            )
        if not np.all(np.isfinite(v)):
            raise ValueError("`vectors` must be finite (found NaN or infinity).")
    J = v.shape[1]
    if names is not None and len(names) != J:
        raise ValueError(f"`joint_names` has {len(names)} names for {J} joints.")
    if names is None and clip.motion is not None and J == clip.motion.num_joints:
        names = list(clip.motion.joint_names)
    j = _pick_joint(joint, names, J, v)
    if isinstance(component, str) and component.strip().lower() in ("x", "y", "z"):
        ci = "xyz".index(component.strip().lower())
    elif (
        isinstance(component, (int, np.integer))
        and not isinstance(component, bool)
        and 0 <= component < 3
    ):
        ci = int(component)
    else:
        raise ValueError(f'`component` must be "x", "y", "z" or 0..2, got {component!r}.')
    cname = "xyz"[ci]
    r_dif = _resolve(dif_direction, clip, "dif_direction")
    r_dim = _resolve(dim_direction, clip, "dim_direction")

    vj = v[:, j]
    f_dif = np.asarray(to_invariant(clip.quat, vj, r_dif, up=clip.up))[:, ci]
    f_dim = np.asarray(to_invariant(clip.quat, vj, r_dim, up=clip.up))[:, ci]
    c_dif = _clearance_deg(clip, r_dif)
    c_dim = _clearance_deg(clip, r_dim)

    if ax is None:
        fig = _new_figure((9.0, 5.6))
        ax = fig.add_subplot()
    else:
        fig = ax.figure

    for lo, hi in _runs(c_dif < thr):
        x0 = x[lo] - 0.5 * (x[1] - x[0]) if clip.T > 1 else x[lo] - 0.5
        x1 = x[hi - 1] + 0.5 * (x[1] - x[0]) if clip.T > 1 else x[lo] + 0.5
        ax.axvspan(x0, x1, color="#D55E00", alpha=0.12, lw=0)

    def jump(f: np.ndarray) -> Tuple[float, int]:
        if len(f) < 2:
            return 0.0, 0
        d = np.abs(np.diff(f))
        return float(d.max()), int(np.argmax(d))

    jd, jdi = jump(f_dif)
    jm, _ = jump(f_dim)
    # DIM wide underneath, DIF narrow on top: both stay visible where they agree.
    mk = dict(marker="o", ms=3.5) if clip.T <= 200 else {}
    ax.plot(x, f_dif, color="#D55E00", lw=1.8, zorder=3, **mk,
            label=f"DIF, r = {_fmt_vec(r_dif)} (min clearance {c_dif.min():.1f}°): "
                  f"largest step {jd:.3g} per frame")  # fmt: skip
    ax.plot(x, f_dim, color="#009E73", lw=3.4, alpha=0.85, zorder=2, **mk,
            label=f"DIM, r = {_fmt_vec(r_dim)} (min clearance {c_dim.min():.1f}°): "
                  f"largest step {jm:.3g} per frame")  # fmt: skip
    if clip.T > 1 and jd > 2 * jm:
        ax.annotate(
            "largest DIF step",
            xy=(0.5 * (x[jdi] + x[jdi + 1]), 0.5 * (f_dif[jdi] + f_dif[jdi + 1])),
            xytext=(12, 18),
            textcoords="offset points",
            fontsize=_FONT - 1,
            color="#A04000",
            arrowprops=dict(arrowstyle="->", color="#A04000"),
        )
    handles, labels = ax.get_legend_handles_labels()
    if np.any(c_dif < thr):
        from matplotlib.patches import Patch

        handles.append(Patch(color="#D55E00", alpha=0.12))
        labels.append(f"DIF clearance < {thr:g}° (facing axis near vertical)")
    ax.legend(handles, labels, fontsize=_FONT - 1, loc="upper center",
              bbox_to_anchor=(0.5, -0.14), frameon=False)  # fmt: skip
    ax.set_xlabel(xlabel, fontsize=_FONT)
    ax.set_ylabel(f"{cname} (invariant frame)", fontsize=_FONT)
    ax.tick_params(labelsize=_FONT - 1)
    ax.grid(True, alpha=0.3)
    ax.margins(x=0.01)
    jname = names[j] if names else f"{what} {j}"
    head = f"{clip.name}: " if clip.name else ""
    ax.set_title(
        title
        if title is not None
        else f"{head}{jname} relative to the root, {cname} component, with yaw removed",
        fontsize=_FONT + 1,
    )
    _save(fig, path, dpi)
    return fig


# ----------------------------------------------------------------------------- (c) clearance


def plot_clearance(
    quat: Any,
    directions: Any = None,
    *,
    up: str = "y",
    scalar_first: bool = False,
    frame_time: Optional[float] = None,
    phase: str = "time",
    threshold: float = 30.0,
    ax: Any = None,
    path: Optional[PathLike] = None,
    title: Optional[str] = None,
    dpi: int = DEFAULT_DPI,
):
    """Each direction's clearance (degrees from the vertical line) over the clip.

    Clearance 0 is a singular frame (the yaw about that direction is undefined there); the
    dashed line is ``threshold`` (the "auto" policy's ``min_clearance``), and each curve's
    minimum is marked.

    Parameters
    ----------
    quat : array_like, shape (T, 4), or Motion
    directions : dict {label: direction}, list, or None
        As in :func:`plot_sphere`.
    up, scalar_first : conventions of bare quaternions.
    frame_time : float, optional
    phase : {"time", "phase", "frame"}
    threshold : float
        Degrees, in [0, 90].
    ax : matplotlib Axes, optional
    path : str or Path, optional
    title : str, optional
    dpi : int

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np, dirinv.plot
    >>> t = np.linspace(0, 2 * np.pi, 50)
    >>> q = np.stack([0 * t, 0 * t, np.sin(t / 2), np.cos(t / 2)], axis=1)
    >>> fig = dirinv.plot.plot_clearance(q, {"X": "x", "Z": "z"}, threshold=30)
    >>> fig.axes[0].get_ylabel()
    'clearance (degrees)'
    """
    dpi = _check_dpi(dpi)
    thr = _check_threshold(threshold)
    clip = _Clip(quat, up, scalar_first, frame_time)
    dirs = _directions(directions, clip)
    x, xlabel = clip.times(phase)
    _mpl()
    if ax is None:
        fig = _new_figure((9.0, 5.4))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    ax.axhspan(0, thr, color="#D55E00", alpha=0.07, lw=0)
    ax.axhline(thr, color="#444444", ls="--", lw=1.2, label=f"threshold {thr:g}°")
    xr = float(x[-1] - x[0]) or 1.0
    placed: List[Tuple[float, float]] = []  # (x, text height in degrees) of the min labels
    for k, (label, r) in enumerate(dirs.items()):
        color = _COLORS[k % len(_COLORS)]
        c = _clearance_deg(clip, r)
        i = int(np.argmin(c))
        ax.plot(x, c, color=color, lw=2.0, label=f"{label} = {_fmt_vec(r)}: min {c[i]:.1f}°")
        ax.plot([x[i]], [c[i]], marker="v", color=color, ms=10, mec="black", mew=0.7, zorder=5)
        # The value beside the marker (left of it near the right edge); stacked downwards
        # (upwards near 0) where an earlier label sits.
        right = (x[i] - x[0]) / xr < 0.85
        yl = float(c[i])
        for _ in range(len(placed) + 1):
            near = [py for px, py in placed if abs(px - x[i]) < 0.12 * xr and abs(py - yl) < 5.5]
            if not near:
                break
            yl = yl - 6.0 if c[i] > 15 else yl + 6.0
        placed.append((float(x[i]), yl))
        ax.annotate(
            f"{c[i]:.1f}°",
            xy=(x[i], c[i]),
            xytext=(x[i] + (0.015 if right else -0.015) * xr, yl),
            textcoords="data",
            ha="left" if right else "right",
            va="center",
            fontsize=_FONT - 1,
            color=color,
            fontweight="bold",
        )
    ax.set_ylim(0, 92)
    ax.set_yticks(range(0, 91, 15))
    ax.margins(x=0.01)
    ax.set_xlabel(xlabel, fontsize=_FONT)
    ax.set_ylabel("clearance (degrees)", fontsize=_FONT)
    ax.tick_params(labelsize=_FONT - 1)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=_FONT - 1, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
              frameon=False)  # fmt: skip
    head = f"{clip.name}: " if clip.name else ""
    ax.set_title(
        title
        if title is not None
        else f"{head}angle between each root direction (in the world) and the vertical",
        fontsize=_FONT + 1,
    )
    _save(fig, path, dpi)
    return fig


# ----------------------------------------------------------------------------- report


def plot_report(
    motion_or_quat: Any,
    out_dir: PathLike,
    *,
    name: Optional[str] = None,
    directions: Any = None,
    dim_direction: Any = None,
    vectors: Any = None,
    joint: Any = None,
    component: Any = "x",
    up: str = "y",
    scalar_first: bool = False,
    frame_time: Optional[float] = None,
    threshold: float = 30.0,
    dpi: int = DEFAULT_DPI,
) -> Dict[str, Path]:
    """Write the sphere, clearance and feature plots of one clip into ``out_dir``.

    Files: ``<name>_sphere.png``, ``<name>_clearance.png``, ``<name>_features.png``, each
    written atomically; figures are closed after saving.

    Parameters
    ----------
    motion_or_quat : Motion or array_like, shape (T, 4)
    out_dir : str or Path
        Created if missing.
    name : str, optional
        File stem; default the Motion's name, else "clip".
    directions : as in :func:`plot_sphere`
    dim_direction : direction, optional
        DIM direction of the feature plot. Default: "auto" when
        :func:`dirinv.motion_direction` exists, else the last of ``directions``.
    vectors, joint, component : as in :func:`plot_feature_dif_dim`
    up, scalar_first, frame_time, threshold, dpi : as in the plots.

    Returns
    -------
    dict {"sphere", "clearance", "features"} -> Path

    Examples
    --------
    >>> import numpy as np, tempfile, dirinv.plot
    >>> t = np.linspace(0, 2 * np.pi, 40)
    >>> q = np.stack([0 * t, 0 * t, np.sin(t / 2), np.cos(t / 2)], axis=1)
    >>> out = dirinv.plot.plot_report(q, tempfile.mkdtemp(), name="flip",
    ...                               directions={"X": "x", "Z": "z"})
    >>> sorted(p.name for p in out.values())
    ['flip_clearance.png', 'flip_features.png', 'flip_sphere.png']
    """
    dpi = _check_dpi(dpi)
    clip = _Clip(motion_or_quat, up, scalar_first, frame_time)
    stem = name if name is not None else (clip.name or "clip")
    stem = re.sub(r"[^\w.\-]+", "_", str(stem)).strip("._") or "clip"
    out_dir = Path(out_dir)
    dirs = _directions(directions, clip)  # resolve once, reuse for every plot
    if dim_direction is None:
        dim_direction = "auto" if _motion_direction_fn() is not None else list(dirs.values())[-1]
    kw = dict(up=up, scalar_first=scalar_first, frame_time=frame_time, dpi=dpi)
    src = motion_or_quat
    paths: Dict[str, Path] = {}
    jobs = [
        ("sphere", lambda p: plot_sphere(src, dirs, path=p, **kw)),
        ("clearance", lambda p: plot_clearance(src, dirs, threshold=threshold, path=p, **kw)),
        (
            "features",
            lambda p: plot_feature_dif_dim(
                src,
                vectors,
                dim_direction,
                joint=joint,
                component=component,
                threshold=threshold,
                path=p,
                **kw,
            ),  # fmt: skip
        ),
    ]
    for kind, make in jobs:
        target = out_dir / f"{stem}_{kind}.png"
        fig = make(target)
        fig.clear()
        paths[kind] = target
    return paths
