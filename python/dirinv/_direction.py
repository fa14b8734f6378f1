"""The one resolver of ``direction``: every function that takes a direction calls it.

``direction`` is the root-frame direction ``r`` whose yaw is removed. Accepted values, the
same for every function (names are case-insensitive and may carry spaces around them):

================================  ==============================================  ===========
value                             meaning                                         needs
================================  ==============================================  ===========
"x", "y", "z", "-x", "+y", ...    a signed root axis ("x" is the facing, DIF)     --
a 3-vector (list, tuple, array)   that root-frame direction, normalised (DIM)     --
a :class:`MotionDirection`        its ``direction`` (a search's result)           --
"facing", "lateral"               the rig axes of the Motion                      a Motion
"auto"                            ``motion_direction(clip, method="auto")``       a clip
"exact", "grid"                   ``motion_direction(clip, method=...)``          a clip
================================  ==============================================  ===========

A *clip* is the Motion, or the quaternions given (all rows taken as one clip's frames).
:func:`parse_direction_spec` checks a value without a clip (for the command line, or to
fail early); :func:`resolve_direction` turns it into a unit 3-vector for one clip.
"""

from __future__ import annotations

from typing import Any, Optional, Union

import numpy as np

from ._conventions import Vector3, parse_direction
from .motion import Motion
from .search import MotionDirection, motion_direction

__all__ = ["KEYWORDS", "SEARCHES", "parse_direction_spec", "resolve_direction"]

#: Direction names that depend on the clip: rig axes of a Motion, and searches.
RIG_AXES = ("facing", "lateral")
SEARCHES = ("auto", "exact", "grid")
KEYWORDS = RIG_AXES + SEARCHES

# Axis names parsed once: the hot paths look them up instead of parsing on each call.
_AXES = {
    name: parse_direction(name) for name in ("x", "y", "z", "-x", "-y", "-z", "+x", "+y", "+z")
}

_HELP = (
    "one of 'x', 'y', 'z', '-x', '-y', '-z' (a root axis), 'auto', 'exact', 'grid', "
    "'facing'/'lateral' (a Motion's rig axes), a MotionDirection, or a non-zero 3-vector "
    "in the root frame"
)


def parse_direction_spec(direction: Any, what: str = "direction") -> Union[Vector3, str]:
    """A direction checked without a clip: a unit 3-tuple, or a keyword of :data:`KEYWORDS`.

    Parameters
    ----------
    direction : str, array_like of shape (3,), or MotionDirection
        Any value of the table in this module's docstring.
    what : str
        The argument's name in error messages.

    Returns
    -------
    tuple of 3 floats, or str
        The unit vector, or the lower-case keyword ("auto", "facing", ...) still to be
        resolved against a clip.

    Raises
    ------
    ValueError
        Unknown names, wrong shapes, zero or non-finite vectors.
    TypeError
        Values that are neither strings, numbers nor a MotionDirection.

    Examples
    --------
    >>> from dirinv._direction import parse_direction_spec
    >>> parse_direction_spec("-Z"), parse_direction_spec(" Auto ")
    ((0.0, 0.0, -1.0), 'auto')
    >>> parse_direction_spec([3, 0, 4])
    (0.6, 0.0, 0.8)
    """
    if type(direction) is str:
        named = _AXES.get(direction)
        if named is not None:
            return named
        key = direction.strip().lower()
        if key in KEYWORDS:
            return key
        named = _AXES.get(key)
        if named is not None:
            return named
        raise ValueError(f"Expected `{what}` to be {_HELP}, got {direction!r}.")
    if isinstance(direction, MotionDirection):
        return parse_direction(direction.direction, what)
    if isinstance(direction, str):  # a str subclass
        return parse_direction_spec(str(direction), what)
    return parse_direction(direction, what)


def resolve_direction(
    direction: Any,
    clip: Optional[Any] = None,
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    what: str = "direction",
    invalid: str = "raise",
) -> Vector3:
    """The root-frame direction ``r`` that ``direction`` names for ``clip``, as a unit 3-tuple.

    Parameters
    ----------
    direction : str, array_like of shape (3,), or MotionDirection
        Any value of the table in this module's docstring.
    clip : Motion or array_like of shape (..., 4), optional
        What "facing"/"lateral" (a Motion only) and the searches ("auto", "exact", "grid")
        refer to; quaternion rows are taken as one clip's frames.
    up, scalar_first : conventions of ``clip`` when it is an array (a Motion brings its own).
    what : str
        The argument's name in error messages.
    invalid : {"raise", "skip"}
        What a search does with unusable frames of ``clip`` (see
        :func:`dirinv.motion_direction`).

    Returns
    -------
    tuple of 3 floats
        A unit vector in the root frame.

    Raises
    ------
    ValueError
        As :func:`parse_direction_spec`; a keyword that needs a Motion or a clip without one.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv._direction import resolve_direction
    >>> resolve_direction("z")
    (0.0, 0.0, 1.0)
    >>> pitch = np.array([[0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]])  # +X to +Y
    >>> np.round(resolve_direction("exact", pitch), 6).tolist()   # X is vertical, Z is not
    [0.0, 0.0, 1.0]
    """
    spec = parse_direction_spec(direction, what)
    if type(spec) is tuple:
        return spec
    if spec in RIG_AXES:
        if not isinstance(clip, Motion):
            raise ValueError(
                f"`{what}={direction!r}` names an axis of a Motion's rig; pass a Motion "
                "(not bare quaternions), or give a root axis name / 3-vector."
            )
        return parse_direction(getattr(clip, str(spec)), str(spec))
    if clip is None:
        raise ValueError(
            f"`{what}={direction!r}` asks for a motion-direction search, which needs a clip: "
            "pass its quaternions or a Motion, or give a root axis name / 3-vector."
        )
    source = clip if isinstance(clip, Motion) else np.asarray(clip).reshape(-1, 4)
    res = motion_direction(
        source, method=str(spec), up=up, scalar_first=scalar_first, invalid=invalid
    )
    return parse_direction(res.direction, what)
