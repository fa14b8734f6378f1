"""Figure (b): one direction-invariant feature over the clip under DIF and under DIM.

DIF removes the yaw about the facing direction, DIM about a motion direction; where the
facing axis nears the vertical, the DIF feature jumps (Ma et al., Figures 9 and 10).

Examples
--------
>>> from dirinv.plot.features import component_index
>>> component_index("Z"), component_index(1)
(2, 1)
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .._conventions import float_array, up_index
from .._quat import rotate
from .._yaw import to_invariant
from ._inputs import Clip, FloatArray, check_threshold, fmt_vec, resolve, runs
from ._mpl import (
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


def _pick_joint(joint: Any, names: Optional[List[str]], J: int, rel: FloatArray) -> int:
    """The index of ``joint`` (a name, an index or None for a head-like or the farthest joint)."""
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
        The DIM direction: a root-frame axis name or 3-vector, a MotionDirection, "lateral",
        or "auto"/"exact"/"grid" (searched by :func:`dirinv.motion_direction`).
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
    up : {"y", "z"}, optional
        World vertical of bare quaternions, "y" if None. A Motion brings its own: leave it
        None (an ``up`` that contradicts the Motion's raises ValueError).
    scalar_first : bool
        Layout of bare quaternions: (w, x, y, z) if True (False for a Motion).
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
    dpi = check_dpi(dpi)
    thr = check_threshold(threshold)
    clip = Clip(motion_or_quat, up, scalar_first, frame_time)
    x, xlabel = clip.times(phase)
    v, names, what = _vectors(clip, vectors, joint_names)
    j = _pick_joint(joint, names, v.shape[1], v)
    ci = component_index(component)
    cname = "xyz"[ci]
    r_dif = resolve(dif_direction, clip, "dif_direction")
    r_dim = resolve(dim_direction, clip, "dim_direction")

    vj = v[:, j]
    f_dif = np.asarray(to_invariant(clip.quat, vj, r_dif, up=clip.up))[:, ci]
    f_dim = np.asarray(to_invariant(clip.quat, vj, r_dim, up=clip.up))[:, ci]
    c_dif = clip.clearance_deg(r_dif)
    c_dim = clip.clearance_deg(r_dim)

    require_matplotlib()
    from matplotlib.patches import Patch  # optional dependency, imported on demand

    fig, ax = figure_and_axes(ax, (9.0, 5.6))

    for lo, hi in runs(c_dif < thr):
        x0 = x[lo] - 0.5 * (x[1] - x[0]) if clip.T > 1 else x[lo] - 0.5
        x1 = x[hi - 1] + 0.5 * (x[1] - x[0]) if clip.T > 1 else x[lo] + 0.5
        ax.axvspan(x0, x1, color="#D55E00", alpha=0.12, lw=0)

    jd, jdi = _largest_step(f_dif)
    jm, _ = _largest_step(f_dim)
    # DIM wide underneath, DIF narrow on top: both stay visible where they agree.
    mk: Dict[str, Any] = dict(marker="o", ms=3.5) if clip.T <= 200 else {}
    ax.plot(x, f_dif, color="#D55E00", lw=1.8, zorder=3, **mk,
            label=f"DIF, r = {fmt_vec(r_dif)} (min clearance {c_dif.min():.1f}°): "
                  f"largest step {jd:.3g} per frame")  # fmt: skip
    ax.plot(x, f_dim, color="#009E73", lw=3.4, alpha=0.85, zorder=2, **mk,
            label=f"DIM, r = {fmt_vec(r_dim)} (min clearance {c_dim.min():.1f}°): "
                  f"largest step {jm:.3g} per frame")  # fmt: skip
    if clip.T > 1 and jd > 2 * jm:
        ax.annotate(
            "largest DIF step",
            xy=(0.5 * (x[jdi] + x[jdi + 1]), 0.5 * (f_dif[jdi] + f_dif[jdi + 1])),
            xytext=(12, 18),
            textcoords="offset points",
            fontsize=FONT - 1,
            color="#A04000",
            arrowprops=dict(arrowstyle="->", color="#A04000"),
        )
    handles, labels = ax.get_legend_handles_labels()
    if np.any(c_dif < thr):
        handles.append(Patch(color="#D55E00", alpha=0.12))
        labels.append(f"DIF clearance < {thr:g}° (facing axis near vertical)")
    ax.legend(handles, labels, fontsize=FONT - 1, loc="upper center",
              bbox_to_anchor=(0.5, -0.14), frameon=False)  # fmt: skip
    jname = names[j] if names else f"{what} {j}"
    head = f"{clip.name}: " if clip.name else ""
    if title is None:
        title = f"{head}{jname} relative to the root, {cname} component, with yaw removed"
    style_time_axes(ax, xlabel, f"{cname} (invariant frame)", title)
    save(fig, path, dpi)
    return fig


def _largest_step(f: FloatArray) -> Tuple[float, int]:
    """The largest absolute change between two frames and the frame before it."""
    if len(f) < 2:
        return 0.0, 0
    d = np.abs(np.diff(f))
    return float(d.max()), int(np.argmax(d))


def _vectors(
    clip: Clip, vectors: Any, joint_names: Optional[Sequence[str]]
) -> Tuple[FloatArray, Optional[List[str]], str]:
    """The (T, J, 3) vectors of the feature, their names, and what one is called."""
    names = list(joint_names) if joint_names is not None else None
    motion = clip.motion
    if vectors is None:
        if motion is not None:
            pos = np.asarray(motion.global_positions(), dtype=np.float64)
            v = pos - pos[:, :1]
            names = names if names is not None else list(motion.joint_names)
        else:
            upv = np.zeros(3)
            upv[up_index(clip.up)[0]] = 1.0
            v = np.asarray(rotate(clip.quat, upv), dtype=np.float64)[:, None]
            return v, [f"root {clip.up} axis"], "vector"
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
    if names is None and motion is not None and J == motion.num_joints:
        names = list(motion.joint_names)
    return v, names, "joint"


def component_index(component: Any) -> int:
    """A world-axis component ("x", "y", "z" or 0..2) as an index."""
    if isinstance(component, str) and component.strip().lower() in ("x", "y", "z"):
        return "xyz".index(component.strip().lower())
    if (
        isinstance(component, (int, np.integer))
        and not isinstance(component, bool)
        and 0 <= component < 3
    ):
        return int(component)
    raise ValueError(f'`component` must be "x", "y", "z" or 0..2, got {component!r}.')
