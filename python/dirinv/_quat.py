"""Quaternion algebra on batches: the product and the rotation of vectors, in the core.

Conventions: ``scalar_first=False`` is (x, y, z, w) (scipy, glam), ``True`` is (w, x, y, z)
(DeepMimic); inputs need not be unit (each is normalised); batch shapes broadcast as in
NumPy; float32 only when every input is float32.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from . import _core
from ._batch import check_out, contiguous, floats, frames_inputs, padded, raise_row_error
from ._conventions import (
    ON_INVALID,
    float_array,
    parse_choice,
    parse_flag,
    result_dtype,
    up_index,
)
from ._docstrings import shared_doc

__all__ = ["multiply", "rotate", "up_in_root"]

#: The operations of ``_core.quat_small``, the core's path for calls of a few rows in
#: plain form (bool ``scalar_first``, "raise"/"nan"); None for anything else.
_ROTATE, _MULTIPLY = 0, 1
#: ``on_invalid`` spellings parsed once (the general path gives the errors).
_POLICY = {"raise": "raise", "nan": "nan"}


@shared_doc("numpy")
def multiply(
    a: Any,
    b: Any,
    *,
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
    on_invalid: str = "raise",
) -> np.ndarray:
    """Quaternion product ``a * b`` (apply ``b``, then ``a``) of the normalised inputs.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Batch shapes broadcast as in NumPy.
    scalar_first : bool
        {scalar_first}
    out : ndarray, shape (broadcast batch..., 4), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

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
    if type(a) is np.ndarray and type(b) is np.ndarray:  # a few rows: the call in the core
        r = _core.quat_small(_MULTIPLY, a, b, scalar_first, out, on_invalid)
        if r is not None:
            return r
    qa = floats(a, "a", 4)
    qb = floats(b, "b", 4)
    dtype = qa.dtype if qa.dtype is qb.dtype else result_dtype(qa, qb)
    policy = _POLICY.get(on_invalid) if type(on_invalid) is str else None
    if policy is None:
        policy = parse_choice(on_invalid, "on_invalid", ON_INVALID)
    sf = scalar_first if type(scalar_first) is bool else parse_flag(scalar_first)
    if qa.shape == qb.shape:  # nothing broadcasts (np.broadcast_shapes alone costs ~5 us)
        batch = qa.shape[:-1]
        aa, bb = contiguous(qa, dtype), contiguous(qb, dtype)
    else:
        try:
            batch = np.broadcast_shapes(qa.shape[:-1], qb.shape[:-1])
        except ValueError:
            raise ValueError(
                f"Shapes of `a` {qa.shape} and `b` {qb.shape} do not broadcast."
            ) from None
        aa = np.ascontiguousarray(np.broadcast_to(qa, batch + (4,)), dtype=dtype)
        bb = np.ascontiguousarray(np.broadcast_to(qb, batch + (4,)), dtype=dtype)
    res = check_out(out, batch + (4,), dtype)
    try:  # the binding copies an input that overlaps `res` (out= an input: in place)
        _core.multiply(aa.reshape(-1), bb.reshape(-1), sf, res.reshape(-1), policy)
    except _core.RowError as e:
        raise_row_error(e, {"a": (batch, qa.shape[:-1]), "b": (batch, qb.shape[:-1])})
    return res


@shared_doc("numpy")
def rotate(
    quat: Any,
    vectors: Any,
    *,
    scalar_first: bool = False,
    out: Optional[np.ndarray] = None,
    on_invalid: str = "raise",
) -> np.ndarray:
    """Rotate vectors by quaternions (normalised), with NumPy broadcasting of the batches.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    vectors : array_like, shape (..., 3)
        Batch shapes broadcast: ``quat`` (T, 1, 4) with ``vectors`` (T, J, 3) rotates the J
        vectors of frame t by ``quat[t]`` without copying the quaternions.
    scalar_first : bool
        {scalar_first}
    out : ndarray, shape (broadcast batch..., 3), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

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
    if type(quat) is np.ndarray and type(vectors) is np.ndarray:
        r = _core.quat_small(_ROTATE, quat, vectors, scalar_first, out, on_invalid)
        if r is not None:
            return r
    q = floats(quat, "quat", 4)
    v = floats(vectors, "vectors", 3)
    policy = _POLICY.get(on_invalid) if type(on_invalid) is str else None
    if policy is None:
        policy = parse_choice(on_invalid, "on_invalid", ON_INVALID)
    sf = scalar_first if type(scalar_first) is bool else parse_flag(scalar_first)
    dtype = q.dtype if q.dtype is v.dtype else result_dtype(q, v)
    qq, vv, k, full, prefix = frames_inputs(q, v, dtype)
    res = check_out(out, full + (3,), dtype)  # the binding copies an input overlapping it
    try:
        _core.rotate(qq.reshape(-1), vv.reshape(-1), k, sf, res.reshape(-1), policy)
    except _core.RowError as e:
        raise_row_error(
            e, {"quat": (padded(prefix, full), q.shape[:-1]), "vectors": (full, v.shape[:-1])}
        )
    return res


@shared_doc("numpy")
def up_in_root(
    quat: Any, *, up: str = "y", scalar_first: bool = False, on_invalid: str = "raise"
) -> np.ndarray:
    """``p_t = g_t^-1(up)``: the world vertical seen from the root, one unit 3-vector a frame.

    The yaw about a root direction ``r`` is undefined exactly where ``p_t = +-r``; the
    clearance of ``r`` is the angle between ``r`` and the line of ``p_t``.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
        Root orientations (need not be unit).
    up : {"y", "z"}
        World vertical.
    scalar_first : bool
        {scalar_first}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    ndarray, shape (..., 3)
        Unit vectors, float32 only if ``quat`` is float32.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv._quat import up_in_root
    >>> pitch = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]   # +X turned to +Y
    >>> np.round(up_in_root(pitch), 12).tolist()   # the vertical is the root's +X
    [1.0, 0.0, 0.0]
    """
    q = float_array(quat, "quat", 4)
    vector = np.zeros(3, dtype=q.dtype)
    vector[up_index(up)[0]] = 1.0
    xyz = [1, 2, 3] if parse_flag(scalar_first) else [0, 1, 2]
    conj = q.copy()
    conj[..., xyz] *= -1
    return rotate(conj, vector, scalar_first=scalar_first, on_invalid=on_invalid)


# Helpers of the feature modules (pure NumPy, float64, (x, y, z, w)); not exported.


def rotation_about_up(theta: Any, up: str) -> NDArray[np.float64]:
    """``R_up(theta)``: rotations by ``theta`` radians about +up, as (x, y, z, w) quaternions.

    Shape ``theta.shape + (4,)``, float64, ``w >= 0`` for ``|theta| <= pi``.
    """
    half = 0.5 * np.asarray(theta, dtype=np.float64)
    q = np.zeros(half.shape + (4,))
    q[..., up_index(up)[0]] = np.sin(half)
    q[..., 3] = np.cos(half)
    return q


def conjugate(quat: NDArray[Any]) -> NDArray[Any]:
    """(x, y, z, w) quaternions with the vector part negated (the inverse of unit ones), a copy."""
    out: NDArray[Any] = quat.copy()
    out[..., :3] *= -1.0
    return out
