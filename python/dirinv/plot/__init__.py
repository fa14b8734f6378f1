"""Plots that show where the facing direction breaks and a motion direction does not.

Three figures, after Ma et al. (PG 2019), each returned as a :class:`matplotlib.figure.Figure`
and optionally saved (PNG by default, written atomically), one module each:

- :func:`plot_sphere` (:mod:`dirinv.plot.sphere`): the unit sphere of the root frame with the
  clip's trajectory ``p_t = g_t^-1(up)`` (the world vertical seen from the root,
  :func:`dirinv.up_in_root`), the singular points ``+-r`` of each direction and a circle of
  its clearance around them (the paper's Figure 7 idea);
- :func:`plot_feature_dif_dim` (:mod:`dirinv.plot.features`): one invariant feature over the
  clip under DIF (the facing direction) and DIM (a motion direction); DIF jumps where the
  facing axis nears the vertical (the paper's Figures 9 and 10);
- :func:`plot_clearance` (:mod:`dirinv.plot.clearance`): each direction's clearance over
  time against a threshold.

:func:`plot_report` (:mod:`dirinv.plot.report`) writes all three for one clip (the command
line's ``--plot DIR``). The private modules hold the helpers: ``_inputs`` (the clip and its
directions), ``_mpl`` (matplotlib on demand, figures, saving), and for the sphere
``_camera`` (plot axes and view), ``_grid`` (parallels, meridians, heading field) and
``_labels`` (label placement).

matplotlib is imported only when a function is called (``pip install dirinv[plot]``); no
global backend is set: figures are built with :class:`matplotlib.figure.Figure` and rendered
by Agg, so this works headless, in threads and in notebooks alike.

Conventions as everywhere in dirinv: ``up=None`` is "y" for bare quaternions (or give "z"),
and a :class:`dirinv.Motion` brings its own ``up`` (a contradicting ``up`` raises
ValueError), ``facing`` and ``lateral`` axes and ``frame_time``; quaternions are
(x, y, z, w) unless ``scalar_first=True``. Directions are whatever
:func:`dirinv._direction.resolve_direction` takes: root-frame axis names ("x", "-z"), unit
3-vectors, a :class:`dirinv.MotionDirection`, "facing"/"lateral" (the Motion's axes; +X/+Z
for bare quaternions), or "auto", "exact", "grid" (searched by
:func:`dirinv.motion_direction`).

Examples
--------
>>> import dirinv.plot
>>> fig = dirinv.plot.plot_clearance([[0.0, 0.0, 0.0, 1.0]], {"X": "x"})
>>> fig.axes[0].get_xlabel()
'frame'
"""

from ._mpl import DEFAULT_DPI
from .clearance import plot_clearance
from .features import plot_feature_dif_dim
from .report import plot_report
from .sphere import plot_sphere

__all__ = ["DEFAULT_DPI", "plot_clearance", "plot_feature_dif_dim", "plot_report", "plot_sphere"]
