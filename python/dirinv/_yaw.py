"""The yaw functions: removal of the root's yaw about a facing (DIF) or motion (DIM) direction.

Every function takes the conventions as keyword arguments:

- ``up="y"`` (the paper, DeepMimic, BVH) or ``up="z"`` (IsaacGym, MimicKit, MuJoCo) is the
  world vertical; world +X is the forward reference in both. ``up=None`` (the default) is
  "y" for arrays and a :class:`dirinv.Motion`'s own ``up`` for a Motion; an explicit ``up``
  that contradicts a Motion's raises ``ValueError``.
- ``scalar_first=False``: quaternions are (x, y, z, w) like scipy and glam; ``True``:
  (w, x, y, z) like DeepMimic. Outputs keep the layout of the input.
- ``on_invalid="raise"`` (the default): a zero-norm or non-finite quaternion row, or a
  non-finite vector, raises ``ValueError`` naming the first one; ``"nan"``: its output row
  is NaN and the call goes on (a bad quaternion makes all of its frame's outputs NaN, a bad
  vector only that vector). A direction search (``direction="auto"``...) then skips the
  bad frames.
- ``direction``: anything :func:`dirinv._direction.resolve_direction` accepts (one table for
  every function): a root axis name, a root-frame 3-vector, a MotionDirection, "auto",
  "exact" or "grid" (a search over the quaternions given), "facing"/"lateral" for a Motion.

Quaternions need not be unit: each is normalised. float32 and float64 are computed natively
and returned in the input dtype; other numbers become float64. Any leading batch shape works,
including empty ones; batch shapes broadcast as in NumPy where two arrays meet.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import numpy as np

from . import _core
from ._batch import (
    check_out,
    floats,
    frames_inputs,
    padded,
    raise_row_error,
    scalar_or_array,
)
from ._conventions import ON_INVALID, Vector3, parse_choice, result_dtype
from ._direction import KEYWORDS, resolve_direction
from ._docstrings import shared_doc
from .motion import quat_source

__all__ = [
    "yaw_angle",
    "yaw_quat",
    "canonicalize",
    "clearance",
    "to_invariant",
    "canonicalize_with_vectors",
]


#: The parsed conventions of calls on arrays, by the exact values given:
#: (direction, up, scalar_first, on_invalid) -> (unit direction, up, scalar_first, policy).
#: Only root-axis names are kept (a search depends on its clip), only str/None/bool values
#: (``1 == True``, but ``scalar_first=1.0`` is an error), and at most _MAX_PARSED spellings.
_PARSED: Dict[Tuple[str, Optional[str], bool, str], Tuple[Vector3, str, bool, str]] = {}
_MAX_PARSED = 64

#: The operations of ``_core.yaw_small``, the core's path for small calls in plain form
#: (axis-name direction, ``up`` None/"y"/"z", bool ``scalar_first``, ``out`` None or the
#: right array apart from the input): it returns None for anything else, and for bad
#: rows, which the Python path then names.
_YAW_ANGLE, _YAW_QUAT, _CANONICALIZE, _CLEARANCE = 0, 1, 2, 3
#: The operations of ``_core.yaw_vectors_small``, the same path for the vector functions.
_TO_INVARIANT, _WITH_VECTORS = 0, 1


def _setup(
    quat: Any, direction: Any, up: Any, scalar_first: Any, on_invalid: Any
) -> Tuple[np.ndarray, Any, str, bool, Any, str]:
    """The quaternions, the resolved direction, the conventions and the policy of a call."""
    key = None
    if (
        type(direction) is str
        and type(scalar_first) is bool
        and type(on_invalid) is str
        and (up is None or type(up) is str)
    ):
        key = (direction, up, scalar_first, on_invalid)
        if type(quat) is np.ndarray:
            hit = _PARSED.get(key)
            if hit is not None:  # the conventions parsed before: only the array is checked
                return floats(quat, "quat", 4), hit[0], hit[1], hit[2], None, hit[3]
    policy = parse_choice(on_invalid, "on_invalid", ON_INVALID)
    q, up, sf, motion = quat_source(quat, up, scalar_first)
    clip = motion if motion is not None else q
    invalid = "skip" if policy == "nan" else "raise"
    d = resolve_direction(direction, clip, up=up, scalar_first=sf, invalid=invalid)
    if key is not None and motion is None and direction.strip().lower() not in KEYWORDS:
        if len(_PARSED) >= _MAX_PARSED:
            _PARSED.clear()
        _PARSED[key] = (d, up, sf, policy)
    return q, d, up, sf, motion, policy


def _rows_call(
    fn: Any,
    quat: Any,
    direction: Any,
    up: Any,
    scalar_first: Any,
    width: int,
    out: Any,
    on_invalid: Any,
) -> Any:
    q, d, up, sf, _, policy = _setup(quat, direction, up, scalar_first, on_invalid)
    batch = q.shape[:-1]
    shape = q.shape if width == 4 else batch + ((width,) if width else ())
    res = check_out(out, shape, q.dtype)
    try:
        fn(np.ascontiguousarray(q), d, up, sf, res, policy)  # copies q if it overlaps out
    except _core.RowError as e:
        raise_row_error(e, {"quat": (batch, batch)})
    return scalar_or_array(res, out)


@shared_doc("numpy")
def yaw_angle(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
    on_invalid: str = "raise",
) -> Any:
    """Yaw angle theta of each root orientation: the rotation about +up that removes it.

    With ``r' = g(r)`` the motion direction seen in the world,
    ``theta = wrap(heading(r) - heading(r'))`` in (-pi, pi], where ``heading(v)`` is the angle
    about +up from world +X to the horizontal part of ``v`` (Y-up: ``atan2(-v_z, v_x)``,
    Z-up: ``atan2(v_y, v_x)``; ``heading(r) = 0`` if ``r`` is vertical). For ``r = +X`` and
    Y-up this is DeepMimic's ``CalcHeadingRot`` angle, for Z-up IsaacGym's
    ``calc_heading_quat_inv``. At an exact singularity (``g(r)`` vertical) theta is 0.

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
        Root orientations (need not be unit).
    {conventions}
    out : ndarray, shape (...), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    theta : ndarray, shape (...)
        Radians in (-pi, pi], dtype of ``quat``; a scalar for a single quaternion.

    Raises
    ------
    ValueError
        Wrong trailing dimension, zero-norm or non-finite rows (the first is named), bad
        ``direction`` or ``up``.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = [0.0, np.sin(0.25), 0.0, np.cos(0.25)]   # 0.5 rad about +Y, (x, y, z, w)
    >>> round(float(dirinv.yaw_angle(q)), 6)
    -0.5
    """
    if type(quat) is np.ndarray:  # a few frames in plain form: the whole call in the core
        r = _core.yaw_small(_YAW_ANGLE, quat, direction, up, scalar_first, out, on_invalid)
        if r is not None:
            return r
    return _rows_call(_core.yaw_angle, quat, direction, up, scalar_first, 0, out, on_invalid)


@shared_doc("numpy")
def yaw_quat(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
    on_invalid: str = "raise",
) -> np.ndarray:
    """The yaw-removing rotation g_y of each root orientation, as a quaternion.

    ``g_y`` is the rotation about +up by :func:`yaw_angle`, returned with ``w >= 0`` in the
    input's layout. ``g_y`` maps the horizontal part of ``g(r)`` onto the half-plane of ``r``
    (the paper's "rotate r' onto the plane Y x r").

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
    {conventions}
    out : ndarray, shape (..., 4), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions, dtype and layout of ``quat``.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = [0.0, np.sin(0.25), 0.0, np.cos(0.25)]
    >>> np.round(dirinv.yaw_quat(q), 6).tolist()   # -0.5 rad about +Y
    [0.0, -0.247404, 0.0, 0.968912]
    """
    if type(quat) is np.ndarray:
        r = _core.yaw_small(_YAW_QUAT, quat, direction, up, scalar_first, out, on_invalid)
        if r is not None:
            fast: np.ndarray = r
            return fast
    res: np.ndarray = _rows_call(
        _core.yaw_quat, quat, direction, up, scalar_first, 4, out, on_invalid
    )
    return res


@shared_doc("numpy")
def canonicalize(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
    on_invalid: str = "raise",
) -> np.ndarray:
    """The direction-invariant root orientation ``g_0 = g_y * g`` of each frame.

    For every rotation ``R`` about the vertical, ``canonicalize(R * g)`` equals
    ``canonicalize(g)`` (as rotations: ``q`` and ``-q`` are the same), except on a thin band
    around frames where ``g(r)`` is vertical.

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
    {conventions}
    out : ndarray, shape (..., 4), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions in the input's dtype and layout.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = [0.0, np.sin(0.25), 0.0, np.cos(0.25)]   # pure yaw: nothing is left
    >>> np.round(dirinv.canonicalize(q), 12).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    if type(quat) is np.ndarray:
        r = _core.yaw_small(_CANONICALIZE, quat, direction, up, scalar_first, out, on_invalid)
        if r is not None:
            fast: np.ndarray = r
            return fast
    res: np.ndarray = _rows_call(
        _core.canonicalize, quat, direction, up, scalar_first, 4, out, on_invalid
    )
    return res


@shared_doc("numpy")
def clearance(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
    on_invalid: str = "raise",
) -> Any:
    """Angle between ``g(r)`` and the vertical line: ``arccos(|g(r) . up|)`` in [0, pi/2].

    0 means the frame sits on a singularity of this direction (its heading is undefined);
    pi/2 means ``g(r)`` is horizontal. Computed as ``atan2(|horizontal|, |vertical|)``, which
    stays accurate near 0 where ``arccos`` does not.

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
    {conventions}
    out : ndarray, shape (...), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    ndarray, shape (...)
        Radians, dtype of ``quat``; a scalar for a single quaternion.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> pitch = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]   # +X turned to +Y
    >>> c = dirinv.clearance(pitch, "x"), dirinv.clearance(pitch, "z")
    >>> [round(float(a), 6) for a in c]   # X is (up to rounding) vertical, Z horizontal
    [0.0, 1.570796]
    """
    if type(quat) is np.ndarray:
        r = _core.yaw_small(_CLEARANCE, quat, direction, up, scalar_first, out, on_invalid)
        if r is not None:
            return r
    return _rows_call(_core.clearance, quat, direction, up, scalar_first, 0, out, on_invalid)


@shared_doc("numpy")
def to_invariant(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
    on_invalid: str = "raise",
) -> np.ndarray:
    """Vectors rotated by the yaw-removing rotation ``g_y`` of ``quat``, in one fused pass.

    Equivalent to ``rotate(yaw_quat(quat, direction), vectors)`` without the intermediate
    array: each quaternion's yaw is computed once and applied to the vectors it broadcasts
    over. Typical use: root-relative joint positions or velocities, world axes, (T, J, 3),
    with root orientations ``quat[:, None, :]`` (T, 1, 4).

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
    vectors : array_like, shape (..., 3)
        Batch shapes broadcast with ``quat``'s.
    {conventions}
    out : ndarray, shape (broadcast batch..., 3), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    ndarray, shape (broadcast batch..., 3)
        float32 only if both inputs are float32.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = [0.0, np.sin(0.25), 0.0, np.cos(0.25)]   # facing turned 0.5 rad about +Y
    >>> ahead = dirinv.rotate(q, [1.0, 0.0, 0.0])    # a step straight ahead, in the world
    >>> np.round(dirinv.to_invariant(q, ahead), 12).tolist()
    [1.0, 0.0, 0.0]
    """
    if type(quat) is np.ndarray:  # a few frames in plain form: the whole call in the core
        r = _core.yaw_vectors_small(
            _TO_INVARIANT, quat, vectors, direction, up, scalar_first, out, on_invalid
        )
        if r is not None:
            res0: np.ndarray = r
            return res0
    q, d, up, sf, _, policy = _setup(quat, direction, up, scalar_first, on_invalid)
    v = floats(vectors, "vectors", 3)
    dtype = q.dtype if q.dtype is v.dtype else result_dtype(q, v)
    qq, vv, k, full, prefix = frames_inputs(q, v, dtype)
    res = check_out(out, vv.shape, dtype)  # full + (3,)
    try:
        _core.to_invariant(qq, vv, k, d, up, sf, res, policy)  # copies inputs overlapping out
    except _core.RowError as e:
        raise_row_error(
            e, {"quat": (padded(prefix, full), q.shape[:-1]), "vectors": (full, v.shape[:-1])}
        )
    return res


@shared_doc("numpy")
def canonicalize_with_vectors(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[Tuple[np.ndarray, np.ndarray]] = None,
    on_invalid: str = "raise",
) -> Tuple[np.ndarray, np.ndarray]:
    """:func:`canonicalize` and :func:`to_invariant` of per-frame vectors in one pass.

    The preprocessing step of most pipelines: root orientations (T, 4) become yaw-free,
    and each frame's J vectors (T, J, 3) are rotated by the same ``g_y``. Every input byte
    is read once and every output byte written once.

    Parameters
    ----------
    quat : array_like, shape (T..., 4), or Motion
    vectors : array_like, shape (T..., J, 3)
        One group of J vectors per quaternion (the batch of ``quat`` plus one axis).
    {conventions}
    out : (ndarray, ndarray), optional
        Preallocated ``(quat_out (T..., 4), vectors_out (T..., J, 3))``.
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    (ndarray, ndarray)
        Canonical quaternions (input layout) and invariant vectors.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = np.array([[0.0, np.sin(0.25), 0.0, np.cos(0.25)]])
    >>> g0, v0 = dirinv.canonicalize_with_vectors(q, dirinv.rotate(q[:, None], [[1.0, 0, 0]]))
    >>> np.round(g0, 12).tolist(), np.round(v0, 12).tolist()
    ([[0.0, 0.0, 0.0, 1.0]], [[[1.0, 0.0, 0.0]]])
    """
    if type(quat) is np.ndarray:  # a few frames in plain form: the whole call in the core
        r = _core.yaw_vectors_small(
            _WITH_VECTORS, quat, vectors, direction, up, scalar_first, out, on_invalid
        )
        if r is not None:
            pair: Tuple[np.ndarray, np.ndarray] = r
            return pair
    q, d, up, sf, _, policy = _setup(quat, direction, up, scalar_first, on_invalid)
    v = floats(vectors, "vectors", 3)
    batch = q.shape[:-1]
    if v.ndim < 2 or v.shape[:-2] != batch:
        raise ValueError(
            f"Expected `vectors` to have shape {batch + ('J', 3)} for `quat` of shape "
            f"{q.shape}, got {v.shape}."
        )
    dtype = q.dtype if q.dtype is v.dtype else result_dtype(q, v)
    k = v.shape[-2]
    if out is None:
        oq = np.empty(q.shape, dtype)
        ov = np.empty(v.shape, dtype)
    else:
        if not isinstance(out, tuple) or len(out) != 2:
            raise TypeError("`out` must be a tuple (quat_out, vectors_out).")
        oq = check_out(out[0], q.shape, dtype, "out[0]")
        ov = check_out(out[1], v.shape, dtype, "out[1]")
    qc = np.ascontiguousarray(q, dtype=dtype)
    vc = np.ascontiguousarray(v, dtype=dtype)
    try:  # the binding copies an input that overlaps an output, refuses overlapping outputs
        _core.canonicalize_with_vectors(qc, vc, k, d, up, sf, oq, ov, policy)
    except _core.OverlapError:
        raise ValueError("`out[0]` and `out[1]` must not overlap.") from None
    except _core.RowError as e:
        raise_row_error(e, {"quat": (batch, batch), "vectors": (v.shape[:-1], v.shape[:-1])})
    return oq, ov
