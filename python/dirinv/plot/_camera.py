"""The sphere figure's camera: root frame to plot axes, the view, front and back.

The root frame is drawn with the root's vertical axis (``up``) as the plot's z, keeping it
right-handed: for Y-up the plot's (x, y, z) are the root's (z, x, y). The view is
orthographic; a point of the unit sphere is in front when it faces the eye. Curves on the
sphere are drawn solid in front and dashed, faded behind.

Examples
--------
>>> import numpy as np
>>> from dirinv.plot._camera import View
>>> view = View("y", elev=90.0, azim=0.0)   # looking down the root's +y
>>> view.names, view.to_plot(np.array([1.0, 2.0, 3.0])).tolist()
(['z', 'x', 'y'], [3.0, 1.0, 2.0])
>>> view.front(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])).tolist()
[True, False]
"""

from __future__ import annotations

import math
from typing import Any, Optional, Tuple

import numpy as np

from ._inputs import FloatArray, runs


class View:
    """Plot axes of the root frame and an orthographic eye at (elev, azim) degrees."""

    def __init__(self, up: str, elev: float = 30.0, azim: float = -60.0) -> None:
        self.perm = [2, 0, 1] if up == "y" else [0, 1, 2]
        self.names = ["xyz"[i] for i in self.perm]
        self.look(elev, azim)

    def look(self, elev: float, azim: float) -> View:
        """Point the eye at (elev, azim) degrees (matplotlib's 3D convention)."""
        self.elev, self.azim = float(elev), float(azim)
        e, a = math.radians(elev), math.radians(azim)
        self.eye = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        return self

    def to_plot(self, v: FloatArray) -> FloatArray:
        """Root-frame vectors (..., 3) in plot axes."""
        return np.asarray(v, dtype=np.float64)[..., self.perm]

    def front(self, pts: FloatArray) -> Any:
        """Which of these points (plot axes, (N, 3)) face the eye."""
        return pts @ self.eye >= 0

    def apply(self, ax: Any) -> None:
        """Set the view, the unit cube and a bare 3D axes."""
        ax.view_init(elev=self.elev, azim=self.azim)
        ax.set_proj_type("ortho")
        ax.computed_zorder = False
        ax.set_xlim(-1.0, 1.0)
        ax.set_ylim(-1.0, 1.0)
        ax.set_zlim(-1.0, 1.0)
        ax.set_box_aspect((1, 1, 1), zoom=1.42)
        ax.set_axis_off()

    def draw_curve(
        self, ax: Any, pts: FloatArray, color: Any, lw: float, z_front: float, **kw: Any
    ) -> None:
        """A polyline on the sphere (plot axes): solid in front, dashed and faded behind."""
        vis = self.front(pts)
        for lo, hi in runs(vis):
            seg = pts[max(lo - 1, 0) : hi + 1]
            ax.plot(*seg.T, color=color, lw=lw, zorder=z_front, solid_capstyle="round", **kw)
        for lo, hi in runs(~vis):
            seg = pts[lo : hi + 1]
            ax.plot(*seg.T, color=color, lw=lw * 0.8, alpha=0.3, ls=(0, (3, 2)), zorder=1, **kw)


def default_view(
    pp: FloatArray, towards: FloatArray, elev: Optional[float], azim: Optional[float]
) -> Tuple[float, float]:
    """Elevation and azimuth (degrees) of a camera oblique to the trajectory ``pp``.

    50 degrees from the normal n of the great circle that best fits ``pp`` (plot axes; the
    least-variance axis) towards their mean, so that a circle-like trajectory is seen
    obliquely (neither edge-on nor on the rim) and a cluster lies in front. ``towards``
    (plot axes) breaks the sign tie of a horizontal n. A given ``elev`` or ``azim`` is kept.
    """
    if elev is not None and azim is not None:
        return float(elev), float(azim)
    _, evecs = np.linalg.eigh(pp.T @ pp / len(pp))
    n = evecs[:, 0]
    if n[2] < -1e-9 or (abs(n[2]) <= 1e-9 and n @ towards < 0):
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
    return float(elev), float(azim)


def basis(r: FloatArray) -> Tuple[FloatArray, FloatArray]:
    """Two unit vectors completing the unit vector r to an orthonormal basis."""
    a = np.array([1.0, 0.0, 0.0]) if abs(r[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(r, a)
    u /= np.linalg.norm(u)
    return u, np.cross(r, u)


def small_circle(r: FloatArray, angle: float, n: int = 181) -> FloatArray:
    """The circle of points at ``angle`` (radians) from the unit vector r, (n, 3)."""
    u, v = basis(r)
    phi = np.linspace(0, 2 * math.pi, n)
    out: FloatArray = math.cos(angle) * r[None] + math.sin(angle) * (
        np.cos(phi)[:, None] * u[None] + np.sin(phi)[:, None] * v[None]
    )
    return out


def great_arc(a: FloatArray, b: FloatArray, n: int = 60) -> Optional[FloatArray]:
    """The shorter great-circle arc from unit a to unit b, (n, 3); None if they coincide."""
    ang = math.acos(max(-1.0, min(1.0, float(a @ b))))
    if ang <= 1e-6:
        return None
    ts = np.linspace(0, 1, n)[:, None]
    arc: FloatArray = (np.sin((1 - ts) * ang) * a[None] + np.sin(ts * ang) * b[None]) / math.sin(
        ang
    )
    return arc
