"""Label placement on the sphere figure: in display pixels, outwards, without overlaps.

Once the layout is final, each label's 3D anchor is projected to display pixels; the label is
put outwards from the sphere's centre, else turned (by 45, 90, 135 and 180 degrees), else
further out, so that no two labels overlap, none leaves the axes and none covers a marker or
the visible trajectory.

Examples
--------
>>> from dirinv.plot._labels import text_box
>>> [round(h, 2) for h in text_box("+x", 11.0, 1.0)]   # half width, half height at 72 dpi
[8.82, 7.32]
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ._inputs import FloatArray
from ._mpl import FONT, proj_transform

#: A label: its 3D anchor (plot axes), its text and its matplotlib text style.
Label = Tuple[FloatArray, str, Dict[str, Any]]
_Box = Tuple[float, float, float, float]  # centre x, y, half width, half height


def text_box(txt: str, fontsize: float, px_per_pt: float) -> Tuple[float, float]:
    """An estimate of a one-line label's half width and half height, in pixels."""
    return 0.5 * 0.62 * fontsize * len(txt) * px_per_pt + 2, 0.5 * 1.15 * fontsize * px_per_pt + 1


class _Placer:
    def __init__(self, ax: Any, obstacles: List[FloatArray], px_per_pt: float) -> None:
        self.boxes: List[_Box] = []
        self.obstacles = obstacles
        self.pad = 3 * px_per_pt
        (self.x0, self.y0), (self.x1, self.y1) = ax.bbox.get_points()

    def clashes(self, cx: float, cy: float, hw: float, hh: float) -> bool:
        for bx, by, bw, bh in self.boxes:
            if abs(cx - bx) < hw + bw and abs(cy - by) < hh + bh:
                return True
        if not (self.x0 + hw < cx < self.x1 - hw and self.y0 + hh < cy < self.y1 - hh):
            return True
        for ox, oy in self.obstacles:
            if abs(cx - ox) < hw + self.pad and abs(cy - oy) < hh + self.pad:
                return True
        return False

    def place(
        self, xy: FloatArray, out: FloatArray, hw: float, hh: float, px_per_pt: float
    ) -> Tuple[float, float]:
        choice: Optional[Tuple[float, float]] = None
        for dist in (14.0, 24.0, 36.0, 50.0):
            for turn in (0, 45, -45, 90, -90, 135, -135, 180):
                ct, st = math.cos(math.radians(turn)), math.sin(math.radians(turn))
                dvec = np.array([ct * out[0] - st * out[1], st * out[0] + ct * out[1]])
                # Distance from the anchor to the box edge along dvec, plus the gap.
                reach = (
                    min(hw / max(abs(dvec[0]), 1e-9), hh / max(abs(dvec[1]), 1e-9))
                    + dist * px_per_pt
                )
                cx, cy = (float(c) for c in xy + dvec * reach)
                if not self.clashes(cx, cy, hw, hh):
                    choice = (cx, cy)
                    break
            if choice is not None:
                break
        if choice is None:
            fx, fy = (float(c) for c in xy + out * (hw + 14.0 * px_per_pt))
            choice = (fx, fy)
        self.boxes.append((choice[0], choice[1], hw, hh))
        return choice


def place_labels(fig: Any, ax: Any, labels: Sequence[Label], avoid: Sequence[FloatArray]) -> None:
    """Annotate ``ax`` (3D) with ``labels``, avoiding each other, their anchors and ``avoid``
    (plot-axes points, such as the visible trajectory). Lays the figure out first."""
    fig.draw_without_rendering()
    projection = ax.get_proj()

    def to_px(v: FloatArray) -> FloatArray:
        return np.asarray(ax.transData.transform(proj_transform(v, projection)), np.float64)

    px_per_pt = fig.dpi / 72.0
    c0 = to_px(np.zeros(3))
    anchors = [to_px(pt) for pt, _, _ in labels]
    placer = _Placer(ax, anchors + [to_px(v) for v in avoid], px_per_pt)
    for (_pt, txt, style), xy in zip(labels, anchors):
        hw, hh = text_box(txt, float(style.get("fontsize", FONT)), px_per_pt)
        d = xy - c0
        nd = float(np.linalg.norm(d))
        out = d / nd if nd > 1e-6 else np.array([0.0, 1.0])
        choice = placer.place(xy, out, hw, hh, px_per_pt)
        off_pt = (np.asarray(choice) - xy) / px_per_pt
        ann = ax.annotate(
            txt, xy=tuple(ax.transData.inverted().transform(xy)), xycoords="data",
            xytext=tuple(off_pt), textcoords="offset points", ha="center", va="center",
            zorder=12, annotation_clip=False, **style,
        )  # fmt: skip
        ann.set_in_layout(False)
