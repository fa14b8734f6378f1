"""The matplotlib plumbing of the plots: the import on demand, new figures, styles, saving.

matplotlib is optional (``pip install dirinv[plot]``): it is imported inside these functions
only, never when :mod:`dirinv` or :mod:`dirinv.plot` is imported. No global backend is set:
figures are :class:`matplotlib.figure.Figure` objects rendered by Agg, so the plots work
headless, in threads and in notebooks alike, and never touch ``pyplot``.

Examples
--------
>>> from dirinv.plot._mpl import check_dpi
>>> check_dpi(300)
300
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Sequence, Tuple, Union

import numpy as np

from .._atomic import atomic_write_bytes

if TYPE_CHECKING:  # for annotations only; imported for real inside the functions
    from matplotlib.figure import Figure

PathLike = Union[str, Path]

DEFAULT_DPI = 130
FONT = 11
# Okabe-Ito colours (colour-blind safe), in the order directions are given.
COLORS = ["#D55E00", "#0072B2", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"]
INSTALL_HINT = (
    "dirinv's plots need matplotlib: pip install dirinv[plot]  (or: pip install matplotlib)"
)


def require_matplotlib() -> None:
    """Import matplotlib; raise an ImportError that says how to install it."""
    try:
        import matplotlib  # noqa: F401  (optional dependency, imported on demand)
        import matplotlib.figure  # noqa: F401
    except ImportError as e:
        raise ImportError(INSTALL_HINT) from e


def new_figure(figsize: Tuple[float, float]) -> Figure:
    """A new Agg figure of that size (inches), with the constrained layout."""
    require_matplotlib()
    from matplotlib.figure import Figure  # optional dependency, imported on demand

    return Figure(figsize=figsize, dpi=DEFAULT_DPI, layout="constrained")


def figure_and_axes(ax: Any, figsize: Tuple[float, float]) -> Tuple[Figure, Any]:
    """``ax``'s figure and ``ax``, or a new figure of that size with one 2D axes."""
    if ax is not None:
        return ax.figure, ax
    fig = new_figure(figsize)
    return fig, fig.add_subplot()


def style_time_axes(ax: Any, xlabel: str, ylabel: str, title: str) -> None:
    """Labels, ticks, grid and title of a plot over the clip's frames."""
    ax.margins(x=0.01)
    ax.set_xlabel(xlabel, fontsize=FONT)
    ax.set_ylabel(ylabel, fontsize=FONT)
    ax.tick_params(labelsize=FONT - 1)
    ax.grid(True, alpha=0.3)
    ax.set_title(title, fontsize=FONT + 1)


def save(fig: Figure, path: Optional[PathLike], dpi: int) -> Optional[Path]:
    """Render ``fig`` (format from the suffix, PNG if none) and write it atomically."""
    if path is None:
        return None
    path = Path(path)
    fmt = path.suffix[1:].lower() or "png"
    if not path.suffix:
        path = path.with_suffix(".png")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, facecolor="white")
    return atomic_write_bytes(path, buf.getvalue())


def check_dpi(dpi: Any) -> int:
    """``dpi`` as an int in [20, 1200]; ``ValueError`` naming it otherwise."""
    if not isinstance(dpi, (int, np.integer)) or isinstance(dpi, bool) or not 20 <= dpi <= 1200:
        raise ValueError(f"`dpi` must be an integer in [20, 1200], got {dpi!r}.")
    return int(dpi)


def line3d_collection(
    segments: Sequence[Any], *, zorder: float, **style: Any
) -> Any:  # mpl_toolkits is untyped: an Any, not a made-up type
    """A :class:`~mpl_toolkits.mplot3d.art3d.Line3DCollection` of these polylines."""
    # Optional dependency, imported on demand; mpl_toolkits ships no py.typed marker.
    from mpl_toolkits.mplot3d.art3d import Line3DCollection  # type: ignore[import-untyped]

    coll = Line3DCollection(segments, **style)
    coll.set_zorder(zorder)
    return coll


def proj_transform(v: np.ndarray[Any, Any], projection: Any) -> Tuple[float, float]:
    """A 3D point in data coordinates projected by a 3D axes' ``get_proj()`` matrix."""
    # Optional dependency, imported on demand; mpl_toolkits ships no py.typed marker.
    from mpl_toolkits.mplot3d import proj3d  # type: ignore[import-untyped]

    x2, y2, _ = proj3d.proj_transform(float(v[0]), float(v[1]), float(v[2]), projection)
    return float(x2), float(y2)
