"""The NumPy API of dirinv: yaw removal about a facing (DIF) or motion (DIM) direction.

Every function takes the conventions as keyword arguments:

- ``up="y"`` (the paper, DeepMimic, BVH) or ``up="z"`` (IsaacGym, MimicKit, MuJoCo) is the
  world vertical; world +X is the forward reference in both.
- ``scalar_first=False``: quaternions are (x, y, z, w) like scipy and glam; ``True``:
  (w, x, y, z) like DeepMimic. Outputs keep the layout of the input.
- ``direction``: a root axis name ("x", "y", "z", "-x", ...), any non-zero 3-vector in the
  root frame (normalised), or "auto" (the motion direction chosen for the clip by
  :func:`dirinv.motion_direction`). "x" is the conventional facing direction. When ``quat``
  is a :class:`dirinv.Motion`, "facing" and "lateral" name its rig's axes, and a
  :class:`dirinv.MotionDirection` result may be passed as it is.

Quaternions need not be unit: each is normalised. float32 and float64 are computed natively
and returned in the input dtype; other numbers become float64. Any leading batch shape works,
including empty ones; batch shapes broadcast as in NumPy where two arrays meet.
"""

from __future__ import annotations

import math
from typing import Any, Optional, Tuple

import numpy as np

from . import _core
from ._conventions import float_array, parse_direction, parse_flag, parse_up, result_dtype

__all__ = [
    "yaw_angle",
    "yaw_quat",
    "canonicalize",
    "clearance",
    "rotate",
    "multiply",
    "to_invariant",
    "canonicalize_with_vectors",
]


# ----------------------------------------------------------------------------- helpers


_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))
_UP = ("y", "z")
# Named directions, parsed once: the hot paths look them up instead of parsing each call.
_AXIS_DIRECTIONS = {
    name: parse_direction(name) for name in ("x", "y", "z", "-x", "-y", "-z", "+x", "+y", "+z")
}


def _floats(x: Any, name: str, last: int) -> np.ndarray:
    """:func:`float_array` with a fast path for float32/float64 arrays of the right shape."""
    if type(x) is np.ndarray and x.dtype in _FLOATS and x.ndim and x.shape[-1] == last:
        return x
    return float_array(x, name, last)


def _quat_input(quat: Any, up: Any, scalar_first: bool) -> Tuple[np.ndarray, str, bool]:
    """Unwraps a :class:`dirinv.Motion` (its root orientations, its conventions)."""
    if type(quat) is np.ndarray:  # fast path: an array, not a Motion
        up = up if type(up) is str and up in _UP else parse_up(up)
        sf = scalar_first if type(scalar_first) is bool else parse_flag(scalar_first)
        return _floats(quat, "quat", 4), up, sf
    root = getattr(quat, "root_quat", None)
    if root is not None and hasattr(quat, "joint_names"):
        parse_up(up), parse_flag(scalar_first)  # a Motion's own conventions win; still check
        return float_array(root, "quat", 4), parse_up(getattr(quat, "up", up)), False
    return float_array(quat, "quat", 4), parse_up(up), parse_flag(scalar_first)


def _motion_of(x: Any) -> Any:
    if type(x) is np.ndarray:
        return None
    return x if hasattr(x, "root_quat") and hasattr(x, "joint_names") else None


def _resolve_direction(
    direction: Any, quat: np.ndarray, up: str, scalar_first: bool, source: Any = None
) -> Tuple[float, float, float]:
    if type(direction) is str:
        named = _AXIS_DIRECTIONS.get(direction)
        if named is not None:
            return named
    if isinstance(direction, str) and direction.strip().lower() == "auto":
        from .search import motion_direction  # local: search builds on this module

        clip = source if source is not None else quat.reshape(-1, 4)
        res = motion_direction(clip, method="auto", up=up, scalar_first=scalar_first)
        return tuple(float(c) for c in res.direction)  # type: ignore[return-value]
    if isinstance(direction, str) and direction.strip().lower() in ("facing", "lateral"):
        key = direction.strip().lower()
        if source is None:
            raise ValueError(
                f"`direction={direction!r}` names an axis of a Motion's rig; pass a Motion as "
                "`quat`, or a root axis name / 3-vector."
            )
        return tuple(float(c) for c in getattr(source, key))  # type: ignore[return-value]
    if hasattr(direction, "direction") and hasattr(direction, "clearance"):
        direction = direction.direction  # a MotionDirection result
    return parse_direction(direction)


def _check_out(out: Any, shape: Tuple[int, ...], dtype: np.dtype, name: str = "out") -> np.ndarray:
    if out is None:
        return np.empty(shape, dtype)
    if type(out) is np.ndarray and out.shape == shape and out.dtype is dtype:
        flags = out.flags  # fast path: the right array
        if flags.c_contiguous and flags.writeable:
            return out
    if not isinstance(out, np.ndarray):
        raise TypeError(f"`{name}` must be a NumPy array, got {type(out).__name__}.")
    if out.shape != shape:
        raise ValueError(f"Expected `{name}` to have shape {shape}, got {out.shape}.")
    if out.dtype != dtype:
        raise ValueError(f"Expected `{name}` to have dtype {dtype}, got {out.dtype}.")
    if not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError(f"`{name}` must be a writeable C-contiguous array.")
    return out


def _apart(arr: np.ndarray, *outs: np.ndarray) -> np.ndarray:
    """``arr``, copied if it may share memory with an output (``out=`` an input, in place):
    the core borrows inputs and outputs separately and must never see them overlap."""
    for o in outs:  # a plain loop: this runs on every call, so no generator
        if np.may_share_memory(arr, o):
            return arr.copy()
    return arr


def _padded(prefix: Tuple[int, ...], full: Tuple[int, ...]) -> Tuple[int, ...]:
    """The quaternions' materialised batch ``prefix`` with the trailing broadcast axes they
    are constant over as 1s, so a flat row maps back to a full index into ``quat``."""
    return tuple(prefix) + (1,) * (len(full) - len(prefix))


def _index_text(flat: int, materialised: Tuple[int, ...], original: Tuple[int, ...]) -> str:
    """Maps a flat row of a broadcast batch back to an index into the user's own array."""
    if len(materialised) == 0:
        full: Tuple[int, ...] = ()
    else:
        full = tuple(int(i) for i in np.unravel_index(flat, materialised))
    own = full[len(full) - len(original) :] if original else ()
    own = tuple(0 if n == 1 else i for i, n in zip(own, original))
    if not own:
        return ""
    return "[" + ", ".join(str(i) for i in own) + "]"


class _Rows:
    """Runs a core call and rewrites its row errors in terms of the caller's arrays."""

    def __init__(self, **shapes: Tuple[Tuple[int, ...], Tuple[int, ...]]):
        self.shapes = shapes  # arg -> (materialised batch shape, original batch shape)

    def __enter__(self) -> _Rows:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None and issubclass(exc_type, _core.RowError):
            _raise_row_error(exc, self.shapes)
        return False


def _raise_row_error(exc: BaseException, shapes: dict) -> None:
    """Rewrites a core row error in terms of the caller's arrays (what :class:`_Rows` does;
    the hot paths call it from a plain ``except``, which costs nothing when nothing fails)."""
    _msg, arg, row, kind = exc.args
    mat, orig = shapes.get(arg, ((), ()))
    where = _index_text(row, mat, orig)
    if kind == "zero norm":
        text = f"{arg}{where} has zero norm"
    else:
        text = f"{arg}{where} is not finite (NaN or infinity)"
    what = "finite vector" if arg == "vectors" else "finite, non-zero quaternion"
    raise ValueError(f"{text}; every row of `{arg}` must be a {what}.") from None


def _scalar_or_array(res: np.ndarray, out: Any) -> Any:
    if out is None and res.ndim == 0:
        return res[()]
    return res


def _rows_call(fn, quat, direction, up, scalar_first, width, out):
    q, up, sf = _quat_input(quat, up, scalar_first)
    d = _resolve_direction(direction, q, up, sf, source=_motion_of(quat))
    batch = q.shape[:-1]
    shape = batch + ((width,) if width else ())
    res = _check_out(out, shape, q.dtype)
    qc = _apart(np.ascontiguousarray(q), res)
    try:
        fn(qc.reshape(-1), d, up, sf, res.reshape(-1))
    except _core.RowError as e:
        _raise_row_error(e, {"quat": (batch, batch)})
    return _scalar_or_array(res, out)


def _frames_plan(qbatch: Tuple[int, ...], vbatch: Tuple[int, ...]):
    """How quaternions (qbatch) meet vectors (vbatch): the broadcast shape S split as P + K,
    where the quaternions vary only over P and are constant over the trailing K part."""
    try:
        full = np.broadcast_shapes(qbatch, vbatch)
    except ValueError:
        raise ValueError(
            f"Shapes of `quat` (..., 4) with batch {qbatch} and `vectors` (..., 3) with "
            f"batch {vbatch} do not broadcast."
        ) from None
    qpad = (1,) * (len(full) - len(qbatch)) + tuple(qbatch)
    split = len(full)
    while split > 0 and qpad[split - 1] == 1:
        split -= 1
    return full, qpad, split


def _frames_inputs(q: np.ndarray, v: np.ndarray, dtype: np.dtype):
    qb, vb = q.shape[:-1], v.shape[:-1]
    if len(qb) >= 2 and qb[-1] == 1 and qb[-2] != 1 and qb[:-1] == vb[:-1]:
        # Fast path of the common case, quat (..., T, 1, 4) with vectors (..., T, J, 3): the
        # plan below gives prefix (..., T) and k = J for it.
        qq = np.ascontiguousarray(q.reshape(qb[:-1] + (4,)), dtype=dtype)
        vv = np.ascontiguousarray(v, dtype=dtype)
        return qq, vv, vb[-1], vb, qb[:-1]
    full, qpad, split = _frames_plan(qb, vb)
    prefix = full[:split]
    k = math.prod(full[split:])
    qq = q.reshape(qpad[:split] + (4,))
    if qq.shape[:-1] != prefix:
        qq = np.broadcast_to(qq, prefix + (4,))
    qq = np.ascontiguousarray(qq, dtype=dtype)
    vv = v
    if vv.shape[:-1] != full:
        vv = np.broadcast_to(vv, full + (3,))
    vv = np.ascontiguousarray(vv, dtype=dtype)
    return qq, vv, k, full, prefix


# ----------------------------------------------------------------------------- public API


def yaw_angle(
    quat: Any,
    direction: Any = "x",
    *,
    up: str = "y",
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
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
    direction : str or array_like, shape (3,)
        "x" (facing, DIF), another axis name, a root-frame 3-vector (DIM), or "auto".
    up : {"y", "z"}
        World vertical.
    scalar_first : bool
        Quaternion layout: (w, x, y, z) if True, (x, y, z, w) if False.
    out : ndarray, shape (...), optional
        Preallocated C-contiguous result of the input's dtype.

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
    return _rows_call(_core.yaw_angle, quat, direction, up, scalar_first, 0, out)


def yaw_quat(
    quat: Any,
    direction: Any = "x",
    *,
    up: str = "y",
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
) -> np.ndarray:
    """The yaw-removing rotation g_y of each root orientation, as a quaternion.

    ``g_y`` is the rotation about +up by :func:`yaw_angle`, returned with ``w >= 0`` in the
    input's layout. ``g_y`` maps the horizontal part of ``g(r)`` onto the half-plane of ``r``
    (the paper's "rotate r' onto the plane Y x r").

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
    direction, up, scalar_first : see :func:`yaw_angle`
    out : ndarray, shape (..., 4), optional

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
    return _rows_call(_core.yaw_quat, quat, direction, up, scalar_first, 4, out)


def canonicalize(
    quat: Any,
    direction: Any = "x",
    *,
    up: str = "y",
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
) -> np.ndarray:
    """The direction-invariant root orientation ``g_0 = g_y * g`` of each frame.

    For every rotation ``R`` about the vertical, ``canonicalize(R * g)`` equals
    ``canonicalize(g)`` (as rotations: ``q`` and ``-q`` are the same), except on a thin band
    around frames where ``g(r)`` is vertical.

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
    direction, up, scalar_first : see :func:`yaw_angle`
    out : ndarray, shape (..., 4), optional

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
    return _rows_call(_core.canonicalize, quat, direction, up, scalar_first, 4, out)


def clearance(
    quat: Any,
    direction: Any = "x",
    *,
    up: str = "y",
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
) -> Any:
    """Angle between ``g(r)`` and the vertical line: ``arccos(|g(r) . up|)`` in [0, pi/2].

    0 means the frame sits on a singularity of this direction (its heading is undefined);
    pi/2 means ``g(r)`` is horizontal. Computed as ``atan2(|horizontal|, |vertical|)``, which
    stays accurate near 0 where ``arccos`` does not.

    Parameters
    ----------
    quat : array_like, shape (..., 4), or Motion
    direction, up, scalar_first : see :func:`yaw_angle`
    out : ndarray, shape (...), optional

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
    return _rows_call(_core.clearance, quat, direction, up, scalar_first, 0, out)


def multiply(
    a: Any, b: Any, *, scalar_first: bool = False, out: Optional[np.ndarray] = None
) -> np.ndarray:
    """Quaternion product ``a * b`` (apply ``b``, then ``a``) of the normalised inputs.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Batch shapes broadcast as in NumPy.
    scalar_first : bool
        Layout of both inputs and of the result.
    out : ndarray, shape (broadcast batch..., 4), optional

    Returns
    -------
    ndarray, shape (broadcast batch..., 4)
        Unit quaternions; float32 only if both inputs are float32.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> np.round(dirinv.multiply(z90, z90), 12).tolist()   # 180 deg about Z
    [0.0, 0.0, 1.0, 0.0]
    """
    qa = float_array(a, "a", 4)
    qb = float_array(b, "b", 4)
    dtype = result_dtype(qa, qb)
    try:
        batch = np.broadcast_shapes(qa.shape[:-1], qb.shape[:-1])
    except ValueError:
        raise ValueError(f"Shapes of `a` {qa.shape} and `b` {qb.shape} do not broadcast.") from None
    res = _check_out(out, batch + (4,), dtype)
    aa = _apart(np.ascontiguousarray(np.broadcast_to(qa, batch + (4,)), dtype=dtype), res)
    bb = _apart(np.ascontiguousarray(np.broadcast_to(qb, batch + (4,)), dtype=dtype), res)
    with _Rows(a=(batch, qa.shape[:-1]), b=(batch, qb.shape[:-1])):
        _core.multiply(aa.reshape(-1), bb.reshape(-1), parse_flag(scalar_first), res.reshape(-1))
    return res


def rotate(
    quat: Any, vectors: Any, *, scalar_first: bool = False, out: Optional[np.ndarray] = None
) -> np.ndarray:
    """Rotate vectors by quaternions (normalised), with NumPy broadcasting of the batches.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    vectors : array_like, shape (..., 3)
        Batch shapes broadcast: ``quat`` (T, 1, 4) with ``vectors`` (T, J, 3) rotates the J
        vectors of frame t by ``quat[t]`` without copying the quaternions.
    scalar_first : bool
    out : ndarray, shape (broadcast batch..., 3), optional

    Returns
    -------
    ndarray, shape (broadcast batch..., 3)

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> np.round(dirinv.rotate(z90, [1.0, 0.0, 0.0]), 12).tolist()
    [0.0, 1.0, 0.0]
    """
    q = float_array(quat, "quat", 4)
    v = float_array(vectors, "vectors", 3)
    dtype = result_dtype(q, v)
    qq, vv, k, full, prefix = _frames_inputs(q, v, dtype)
    res = _check_out(out, full + (3,), dtype)
    qq, vv = _apart(qq, res), _apart(vv, res)
    with _Rows(quat=(_padded(prefix, full), q.shape[:-1]), vectors=(full, v.shape[:-1])):
        _core.rotate(qq.reshape(-1), vv.reshape(-1), k, parse_flag(scalar_first), res.reshape(-1))
    return res


def to_invariant(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: str = "y",
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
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
    direction, up, scalar_first : see :func:`yaw_angle`
    out : ndarray, shape (broadcast batch..., 3), optional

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
    q, up, sf = _quat_input(quat, up, scalar_first)
    v = _floats(vectors, "vectors", 3)
    d = _resolve_direction(direction, q, up, sf, source=_motion_of(quat))
    dtype = q.dtype if q.dtype is v.dtype else result_dtype(q, v)
    qq, vv, k, full, prefix = _frames_inputs(q, v, dtype)
    res = _check_out(out, full + (3,), dtype)
    qq, vv = _apart(qq, res), _apart(vv, res)
    try:
        _core.to_invariant(qq.reshape(-1), vv.reshape(-1), k, d, up, sf, res.reshape(-1))
    except _core.RowError as e:
        _raise_row_error(
            e, {"quat": (_padded(prefix, full), q.shape[:-1]), "vectors": (full, v.shape[:-1])}
        )
    return res


def canonicalize_with_vectors(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: str = "y",
    scalar_first: bool = False,
    out: Optional[Tuple[np.ndarray, np.ndarray]] = None,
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
    direction, up, scalar_first : see :func:`yaw_angle`
    out : (ndarray, ndarray), optional
        Preallocated ``(quat_out (T..., 4), vectors_out (T..., J, 3))``.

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
    q, up, sf = _quat_input(quat, up, scalar_first)
    v = _floats(vectors, "vectors", 3)
    d = _resolve_direction(direction, q, up, sf, source=_motion_of(quat))
    batch = q.shape[:-1]
    if v.ndim < 2 or v.shape[:-2] != batch:
        raise ValueError(
            f"Expected `vectors` to have shape {batch + ('J', 3)} for `quat` of shape "
            f"{q.shape}, got {v.shape}."
        )
    dtype = q.dtype if q.dtype is v.dtype else result_dtype(q, v)
    k = v.shape[-2]
    if out is None:
        oq = np.empty(batch + (4,), dtype)
        ov = np.empty(v.shape, dtype)
    else:
        if not isinstance(out, tuple) or len(out) != 2:
            raise TypeError("`out` must be a tuple (quat_out, vectors_out).")
        oq = _check_out(out[0], batch + (4,), dtype, "out[0]")
        ov = _check_out(out[1], v.shape, dtype, "out[1]")
        if np.may_share_memory(oq, ov):
            raise ValueError("`out[0]` and `out[1]` must not overlap.")
    qc = _apart(np.ascontiguousarray(q, dtype=dtype), oq, ov)
    vc = _apart(np.ascontiguousarray(v, dtype=dtype), oq, ov)
    try:
        _core.canonicalize_with_vectors(
            qc.reshape(-1), vc.reshape(-1), k, d, up, sf, oq.reshape(-1), ov.reshape(-1)
        )
    except _core.RowError as e:
        _raise_row_error(e, {"quat": (batch, batch), "vectors": (v.shape[:-1], v.shape[:-1])})
    return oq, ov
