"""All figures of one clip as PNG files: what ``dirinv analyze --plot DIR`` writes.

Examples
--------
>>> from dirinv.plot.report import file_stem
>>> file_stem("walk / run #2")
'walk_run_2'
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Dict, Optional

from ._inputs import Clip
from ._inputs import directions as parse_directions
from ._mpl import DEFAULT_DPI, PathLike, check_dpi
from .clearance import plot_clearance
from .features import plot_feature_dif_dim
from .sphere import plot_sphere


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
    up: Optional[str] = None,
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
        DIM direction of the feature plot. Default: "auto" (the motion direction that
        :func:`dirinv.motion_direction` picks).
    vectors, joint, component : as in :func:`plot_feature_dif_dim`
    up : {"y", "z"}, optional
        World vertical of bare quaternions, "y" if None; a Motion brings its own.
    scalar_first, frame_time, threshold, dpi : as in the plots.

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
    dpi = check_dpi(dpi)
    clip = Clip(motion_or_quat, up, scalar_first, frame_time)
    stem = file_stem(name if name is not None else (clip.name or "clip"))
    out_dir = Path(out_dir)
    dirs = parse_directions(directions, clip)  # resolve once, reuse for every plot
    paths = {kind: out_dir / f"{stem}_{kind}.png" for kind in ("sphere", "clearance", "features")}
    conventions: Dict[str, Any] = dict(up=up, scalar_first=scalar_first, frame_time=frame_time)
    # Each figure is closed once saved: one at a time in memory.
    plot_sphere(motion_or_quat, dirs, path=paths["sphere"], dpi=dpi, **conventions).clear()
    plot_clearance(motion_or_quat, dirs, threshold=threshold, path=paths["clearance"], dpi=dpi,
                   **conventions).clear()  # fmt: skip
    plot_feature_dif_dim(
        motion_or_quat, vectors, "auto" if dim_direction is None else dim_direction,
        joint=joint, component=component, threshold=threshold, path=paths["features"], dpi=dpi,
        **conventions,
    ).clear()  # fmt: skip
    return paths


def file_stem(name: str) -> str:
    """``name`` as a safe file stem: runs of other characters than word characters, dots and
    dashes become one underscore; "clip" if nothing is left."""
    return re.sub(r"[^\w.\-]+", "_", str(name)).strip("._") or "clip"
