"""The sphere figure's grid: parallels and meridians, the silhouette, the heading field.

Parallels and meridians are drawn every 30 degrees in plot axes (the root's axes' circles
darker), as one collection in front and one behind. The heading field of a direction ``r``
is drawn on the lattice :func:`dirinv.fibonacci_sphere`, the one the grid search scores.

Examples
--------
>>> from dirinv.plot._grid import rings
>>> [ring.shape for ring in rings()[:2]], len(rings())
([(241, 3), (241, 3)], 11)
"""

from __future__ import annotations

import math
from typing import Any, List, Tuple

import numpy as np

from ..search import fibonacci_sphere
from ._camera import View, basis
from ._inputs import FloatArray, runs
from ._mpl import line3d_collection

GRID_COLOR = "#BDBDBD"
_S = np.linspace(0, 2 * math.pi, 241)


def rings() -> List[FloatArray]:
    """Parallels (latitudes -60..60) then meridians (longitudes 0..150), plot axes."""
    s = _S
    out = []
    for lat in range(-60, 90, 30):
        la = math.radians(lat)
        out.append(
            np.stack([math.cos(la) * np.cos(s), math.cos(la) * np.sin(s), math.sin(la) + 0 * s], 1)
        )
    for lon in range(0, 180, 30):
        lo = math.radians(lon)
        out.append(np.stack([np.cos(s) * math.cos(lo), np.cos(s) * math.sin(lo), np.sin(s)], 1))
    return out


def _widths() -> List[float]:
    lats = [1.0 if lat == 0 else 0.5 for lat in range(-60, 90, 30)]
    return lats + [1.0 if lon % 90 == 0 else 0.5 for lon in range(0, 180, 30)]


def draw_grid(ax: Any, view: View) -> None:
    """Parallels, meridians (front solid, back dashed and faded) and the silhouette."""
    # One collection for the front and one for the back: far fewer artists to draw.
    front: Tuple[List[FloatArray], List[float]] = ([], [])
    back: Tuple[List[FloatArray], List[float]] = ([], [])
    for ring, lw in zip(rings(), _widths()):
        vis = view.front(ring)
        for lo, hi in runs(vis):
            front[0].append(ring[max(lo - 1, 0) : hi + 1])
            front[1].append(lw)
        for lo, hi in runs(~vis):
            back[0].append(ring[lo : hi + 1])
            back[1].append(lw * 0.8)
    if front[0]:
        coll = line3d_collection(front[0], zorder=2, colors=GRID_COLOR, linewidths=front[1])
        ax.add_collection3d(coll, autolim=False)
    if back[0]:
        coll = line3d_collection(
            back[0], zorder=1, colors=GRID_COLOR, linewidths=back[1], alpha=0.3,
            linestyles=(0, (3, 2)),
        )  # fmt: skip
        ax.add_collection3d(coll, autolim=False)
    u, v = basis(view.eye)
    sil = np.cos(_S)[:, None] * u + np.sin(_S)[:, None] * v
    ax.plot(*sil.T, color="#707070", lw=1.3, zorder=2)


def draw_field(ax: Any, view: View, r: FloatArray, n: int = 130) -> None:
    """The unit heading field of ``r`` (root frame): ``r`` projected normal to each point."""
    pts = fibonacci_sphere(n)
    # Front side only, and not where the arrows would be seen end-on (near the rim).
    keep = (np.abs(pts @ r) < math.cos(math.radians(15))) & (view.to_plot(pts) @ view.eye > 0.25)
    pts = pts[keep]
    vec = r[None] - (pts @ r)[:, None] * pts
    vec /= np.linalg.norm(vec, axis=1, keepdims=True)
    base, tip = view.to_plot(pts - 0.06 * vec), view.to_plot(pts + 0.06 * vec)
    ax.quiver(
        *base.T, *(tip - base).T, length=1.0, normalize=False, arrow_length_ratio=0.4,
        color="#8A8A8A", linewidth=1.1, zorder=3,
    )  # fmt: skip
