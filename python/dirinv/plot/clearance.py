"""Figure (c): each direction's clearance over the clip, against a threshold.

Examples
--------
>>> from dirinv.plot.clearance import plot_clearance
>>> fig = plot_clearance([[0.0, 0.0, 0.0, 1.0]], "z")   # one upright frame: z is horizontal
>>> fig.axes[0].get_lines()[1].get_ydata().tolist()
[90.0]
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, List, Optional, Tuple

import numpy as np

from ._inputs import Clip, FloatArray, check_threshold, fmt_vec
from ._inputs import directions as parse_directions
from ._mpl import (
    COLORS,
    DEFAULT_DPI,
    FONT,
    PathLike,
    check_dpi,
    figure_and_axes,
    require_matplotlib,
    save,
    style_time_axes,
)

if TYPE_CHECKING:  # for annotations only; imported for real inside the functions
    from matplotlib.figure import Figure


def plot_clearance(
    quat: Any,
    directions: Any = None,
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    frame_time: Optional[float] = None,
    phase: str = "time",
    threshold: float = 30.0,
    ax: Any = None,
    path: Optional[PathLike] = None,
    title: Optional[str] = None,
    dpi: int = DEFAULT_DPI,
) -> Figure:
    """Each direction's clearance (degrees from the vertical line) over the clip.

    Clearance 0 is a singular frame (the yaw about that direction is undefined there); the
    dashed line is ``threshold`` (the "auto" policy's ``min_clearance``), and each curve's
    minimum is marked.

    Parameters
    ----------
    quat : array_like, shape (T, 4), or Motion
    directions : dict {label: direction}, list, or None
        As in :func:`plot_sphere`.
    up : {"y", "z"}, optional
        World vertical of bare quaternions, "y" if None. A Motion brings its own: leave it
        None (an ``up`` that contradicts the Motion's raises ValueError).
    scalar_first : bool
        Layout of bare quaternions: (w, x, y, z) if True (False for a Motion).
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
    dpi = check_dpi(dpi)
    thr = check_threshold(threshold)
    clip = Clip(quat, up, scalar_first, frame_time)
    dirs = parse_directions(directions, clip)
    x, xlabel = clip.times(phase)
    require_matplotlib()
    fig, ax = figure_and_axes(ax, (9.0, 5.4))
    ax.axhspan(0, thr, color="#D55E00", alpha=0.07, lw=0)
    ax.axhline(thr, color="#444444", ls="--", lw=1.2, label=f"threshold {thr:g}°")
    placed: List[Tuple[float, float]] = []  # (x, text height in degrees) of the min labels
    for k, (label, r) in enumerate(dirs.items()):
        color = COLORS[k % len(COLORS)]
        c = clip.clearance_deg(r)
        i = int(np.argmin(c))
        ax.plot(x, c, color=color, lw=2.0, label=f"{label} = {fmt_vec(r)}: min {c[i]:.1f}°")
        ax.plot([x[i]], [c[i]], marker="v", color=color, ms=10, mec="black", mew=0.7, zorder=5)
        _label_minimum(ax, x, float(x[i]), float(c[i]), color, placed)
    ax.set_ylim(0, 92)
    ax.set_yticks(range(0, 91, 15))
    ax.legend(fontsize=FONT - 1, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
              frameon=False)  # fmt: skip
    head = f"{clip.name}: " if clip.name else ""
    if title is None:
        title = f"{head}angle between each root direction (in the world) and the vertical"
    style_time_axes(ax, xlabel, "clearance (degrees)", title)
    save(fig, path, dpi)
    return fig


def _label_minimum(
    ax: Any, x: FloatArray, xi: float, ci: float, color: str, placed: List[Tuple[float, float]]
) -> None:
    """The value beside a minimum's marker (left of it near the right edge); stacked downwards
    (upwards near 0) where an earlier label sits. ``placed`` collects the labels drawn."""
    xr = float(x[-1] - x[0]) or 1.0
    right = (xi - x[0]) / xr < 0.85
    yl = ci
    for _ in range(len(placed) + 1):
        near = [py for px, py in placed if abs(px - xi) < 0.12 * xr and abs(py - yl) < 5.5]
        if not near:
            break
        yl = yl - 6.0 if ci > 15 else yl + 6.0
    placed.append((xi, yl))
    ax.annotate(
        f"{ci:.1f}°",
        xy=(xi, ci),
        xytext=(xi + (0.015 if right else -0.015) * xr, yl),
        textcoords="data",
        ha="left" if right else "right",
        va="center",
        fontsize=FONT - 1,
        color=color,
        fontweight="bold",
    )
