"""Figure (a): the clip's vertical in the root frame on the unit sphere, with each direction's
singular points ``+-r`` and a circle of its clearance around them (Ma et al., Figure 7).

Examples
--------
>>> import numpy as np
>>> from dirinv.plot.sphere import plot_sphere
>>> fig = plot_sphere([[0.0, 0.0, 0.0, 1.0]], "x", field=False)   # one upright frame
>>> fig.axes[0].name
'3d'
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple

import numpy as np

from ._camera import View, default_view, great_arc, small_circle
from ._grid import draw_field, draw_grid
from ._inputs import Clip, FloatArray, fmt_vec
from ._inputs import directions as parse_directions
from ._labels import Label, place_labels
from ._mpl import (
    COLORS,
    DEFAULT_DPI,
    FONT,
    PathLike,
    check_dpi,
    line3d_collection,
    new_figure,
    require_matplotlib,
    save,
)

if TYPE_CHECKING:  # for annotations only; imported for real inside the functions
    from matplotlib.colors import Colormap, Normalize
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D


def plot_sphere(
    quat: Any,
    directions: Any = None,
    *,
    up: Optional[str] = None,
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
) -> Figure:
    """The clip's vertical in the root frame on the unit sphere, with each direction's poles.

    Each frame's root orientation ``g_t`` gives ``p_t = g_t^-1(up)``, the world vertical seen
    from the root (:func:`dirinv.up_in_root`); the yaw about a root direction ``r`` is
    undefined where ``p_t = +-r``, and its clearance is the angle from ``+-r`` to the nearest
    ``p_t``. The plot shows the path of ``p_t`` coloured by time, ``+r`` (filled) and ``-r``
    (open) of each direction, and circles of its clearance around them: a circle touches the
    trajectory at the worst frame. The grey arrows are the unit heading field of one
    direction (``field``): at each point ``p``, the direction of ``r`` projected on the plane
    normal to ``p`` — what the heading is measured from; it is singular only at ``+-r``.
    Curves and points on the far side of the sphere are drawn faded and dashed.

    The root frame is drawn with the root's own vertical axis (``up``) pointing up.

    Parameters
    ----------
    quat : array_like, shape (T, 4), or Motion
        Root orientations of one clip.
    directions : dict {label: direction}, list, or None
        Directions to mark: root-frame axis names, 3-vectors, MotionDirection results,
        "facing"/"lateral" (a Motion's rig axes; +X/+Z for bare quaternions) or
        "auto"/"exact"/"grid" (searched by :func:`dirinv.motion_direction`). Default: the
        facing and lateral axes and the exact optimum.
    up : {"y", "z"}, optional
        World vertical of bare quaternions, "y" if None. A Motion brings its own: leave it
        None (an ``up`` that contradicts the Motion's raises ValueError).
    scalar_first : bool
        Layout of ``quat``: (w, x, y, z) if True (False for a Motion).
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
    dpi = check_dpi(dpi)
    clip = Clip(quat, up, scalar_first, frame_time)
    dirs = parse_directions(directions, clip)
    labels = list(dirs)
    field_label: Optional[str]
    if field is True:
        field_label = labels[-1]
    elif field is False or field is None:
        field_label = None
    elif isinstance(field, str) and field in dirs:
        field_label = field
    else:
        raise ValueError(f"`field` must be True, False or one of {labels}, got {field!r}.")
    require_matplotlib()
    from matplotlib import colormaps  # optional dependency, imported on demand
    from matplotlib.cm import ScalarMappable

    legend_ax = None
    if ax is None:
        fig = new_figure((8.0, 8.6))
        gs = fig.add_gridspec(2, 1, height_ratios=[5.0, 1.0])
        ax = fig.add_subplot(gs[0], projection="3d")
        legend_ax = fig.add_subplot(gs[1])
        legend_ax.set_axis_off()
    else:
        fig = ax.figure
        if getattr(ax, "name", "") != "3d":
            raise ValueError('`ax` must be a 3D axes (add_subplot(projection="3d")).')

    p = clip.vertical_in_root()
    view = View(clip.up)
    pp = view.to_plot(p)
    view.look(*default_view(pp, view.to_plot(dirs[labels[-1]]), elev, azim))
    view.apply(ax)
    draw_grid(ax, view)
    if field_label is not None:
        draw_field(ax, view, dirs[field_label])
    cmap = colormaps["viridis"]
    tt, tlabel = clip.times("time")
    norm = _time_norm(tt)
    dense = _draw_trajectory(ax, view, pp, tt, cmap, norm)
    # Text labels are placed at the end, in 2D, pushed outwards from the sphere's centre.
    texts: List[Label] = [(pp[0], "start", dict(color="black", fontsize=FONT - 1))]
    handles, marked = _draw_directions(ax, view, clip, dirs, p, circles, texts)
    _mark_root_axes(ax, view, marked, texts)
    handles += _key(field_label)
    if legend_ax is not None:
        legend_ax.legend(handles=handles, loc="upper center", fontsize=FONT - 1,
                         frameon=False, ncol=1)  # fmt: skip
    else:
        ax.legend(handles=handles, loc="upper left", fontsize=FONT - 2, framealpha=0.9)
    cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.6, pad=0.0,
                      fraction=0.035)  # fmt: skip
    cb.set_label(f"{tlabel} along p_t", fontsize=FONT)
    cb.ax.tick_params(labelsize=FONT - 1)
    head = f"{clip.name}: " if clip.name else ""
    ax.set_title(
        title
        if title is not None
        else f"{head}the vertical seen from the root, p_t = g_t⁻¹(up)\n"
        f"{clip.T} frames; root frame with {view.names[2]} up",
        fontsize=FONT + 1,
    )
    # Labels avoid the markers and the visible part of the trajectory.
    step = max(1, (len(pp) * 6) // 400)
    place_labels(fig, ax, texts, [v for v in dense[::step] if v @ view.eye >= 0])
    if legend_ax is not None:
        # Our own figure: keep the layout just computed rather than redo it on saving.
        fig.set_layout_engine("none")
    save(fig, path, dpi)
    return fig


def _time_norm(tt: FloatArray) -> Normalize:
    from matplotlib.colors import Normalize  # optional dependency, imported on demand

    return Normalize(vmin=float(tt[0]), vmax=float(tt[-1]) if len(tt) > 1 else float(tt[0]) + 1)


def _draw_trajectory(
    ax: Any, view: View, pp: FloatArray, tt: FloatArray, cmap: Colormap, norm: Normalize
) -> FloatArray:
    """The path of p_t (plot axes) coloured by time; returns it densified (what labels avoid)."""
    dense = pp
    if len(pp) > 1:
        # Densify each step along its great circle so that segments hug the sphere.
        w8 = np.linspace(0, 1, 6, endpoint=False)
        a0, a1 = pp[:-1], pp[1:]
        steps = a0[:, None] + w8[None, :, None] * (a1 - a0)[:, None]
        dense = np.concatenate([steps.reshape(-1, 3), pp[-1:]], axis=0)
        nrm = np.linalg.norm(dense, axis=1, keepdims=True)
        dense = np.where(nrm > 1e-9, dense / np.maximum(nrm, 1e-300), dense)
        dt = np.concatenate(
            [(tt[:-1, None] + w8[None] * np.diff(tt)[:, None]).reshape(-1), tt[-1:]]
        )
        segs = np.stack([dense[:-1], dense[1:]], axis=1)
        colors = cmap(norm(0.5 * (dt[:-1] + dt[1:])))
        vis = view.front(0.5 * (segs[:, 0] + segs[:, 1]))
        if np.any(~vis):
            ax.add_collection3d(line3d_collection(
                segs[~vis], zorder=1.5, colors=colors[~vis], linewidths=1.6, alpha=0.35,
                linestyles=(0, (3, 2)),
            ), autolim=False)  # fmt: skip
        if np.any(vis):
            ax.add_collection3d(line3d_collection(
                segs[vis], zorder=6, colors=colors[vis], linewidths=3.0
            ), autolim=False)  # fmt: skip
    fvis = view.front(pp)
    fc = cmap(norm(tt))
    if np.any(fvis):
        ax.scatter(*pp[fvis].T, c=fc[fvis], s=14, depthshade=False, zorder=6.5, edgecolors="none")
    if np.any(~fvis):
        ax.scatter(*pp[~fvis].T, c=fc[~fvis], s=8, alpha=0.35, depthshade=False, zorder=1.5,
                   edgecolors="none")  # fmt: skip
    ax.scatter(*pp[0], marker="o", s=70, facecolors="white", edgecolors="black", zorder=9,
               depthshade=False, linewidths=1.5, alpha=1.0 if fvis[0] else 0.5)  # fmt: skip
    return dense


def _draw_directions(
    ax: Any,
    view: View,
    clip: Clip,
    dirs: Dict[str, FloatArray],
    p: FloatArray,
    circles: bool,
    texts: List[Label],
) -> Tuple[List[Line2D], List[FloatArray]]:
    """Singular points +-r of each direction, their clearance, the worst frame; legend handles
    and the marked points (plot axes).

    A circle of the clearance is drawn around +-r when it is small enough to read, else a
    dotted arc from the nearest pole to the worst frame (its length is the clearance).
    """
    from matplotlib.lines import Line2D  # optional dependency, imported on demand

    handles: List[Line2D] = []
    marked: List[FloatArray] = []
    for k, (label, r) in enumerate(dirs.items()):
        color = COLORS[k % len(COLORS)]
        c = clip.clearance_deg(r)
        cmin, worst = float(c.min()), int(np.argmin(c))
        wp = view.to_plot(p[worst])
        for sign, filled in ((1.0, True), (-1.0, False)):
            pt = view.to_plot(sign * r)
            marked.append(pt)
            vis = bool(view.front(pt[None])[0])
            ax.scatter(
                *pt, marker="*" if filled else "X", s=300 if filled else 130,
                facecolors=color if filled else "white", edgecolors="black" if filled else color,
                linewidths=0.8 if filled else 1.8, alpha=1.0 if vis else 0.4, depthshade=False,
                zorder=10 if vis else 1.6,
            )  # fmt: skip
            sym = "+" if sign > 0 else "−"
            texts.append((pt, f"{sym}{label}", dict(color=color, fontsize=FONT,
                          fontweight="bold", alpha=1.0 if vis else 0.5)))  # fmt: skip
            if circles and 0.3 < cmin <= 45.0:
                circle = view.to_plot(small_circle(sign * r, math.radians(cmin)))
                view.draw_curve(ax, circle, color, 1.8, 7)
        if circles and cmin > 45.0:
            arc = great_arc(r if float(r @ p[worst]) >= 0 else -r, p[worst])
            if arc is not None:
                view.draw_curve(ax, view.to_plot(arc), color, 1.8, 7, dashes=(1.5, 1.5))
        ax.scatter(*wp, marker="o", s=90, facecolors="none", edgecolors=color, linewidths=2.2,
                   zorder=9.5 if view.front(wp[None])[0] else 1.7, depthshade=False)  # fmt: skip
        handles.append(Line2D(
            [], [], color=color, marker="*", ms=14, lw=1.8, mec="black", mew=0.6,
            label=f"{label} = {fmt_vec(r)}: clearance {cmin:.1f}° (worst frame {worst})",
        ))  # fmt: skip
    return handles, marked


def _mark_root_axes(ax: Any, view: View, marked: List[FloatArray], texts: List[Label]) -> None:
    """The plot axes' names at +-x, +-y, +-z in front, where no direction is marked."""
    for i in range(3):
        for sign in (1.0, -1.0):
            v = np.zeros(3)
            v[i] = sign
            if view.front(v[None])[0] and all(np.linalg.norm(v - m) > 0.15 for m in marked):
                ax.scatter(*v, marker="+", s=40, color="#707070", zorder=3, depthshade=False)
                texts.append((v, f"{'+' if sign > 0 else '−'}{view.names[i]}",
                              dict(color="#606060", fontsize=FONT - 1)))  # fmt: skip


def _key(field_label: Optional[str]) -> List[Line2D]:
    """The legend entries that explain the symbols."""
    from matplotlib.lines import Line2D  # optional dependency, imported on demand

    key = [
        Line2D([], [], color="black", marker="X", ms=9, mfc="white", lw=0, label="−r: antipode"),
        Line2D([], [], color="#555555", marker="o", ms=9, mfc="none", lw=0, mew=2,
               label="frame nearest to ±r (circle / dotted arc: the clearance)"),
        Line2D([], [], color="#555555", marker="o", ms=8, mfc="white", mec="black", lw=0,
               label="first frame; dashed, faded: far side of the sphere"),
    ]  # fmt: skip
    if field_label is not None:
        key.append(
            Line2D([], [], color="#9A9A9A", marker=r"$\rightarrow$", ms=14, lw=0,
                   label=f"heading field of {field_label}: r projected normal to p, singular at ±r")
        )  # fmt: skip
    return key
