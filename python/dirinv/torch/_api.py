"""The public functions of :mod:`dirinv.torch`, dispatching each call to the Rust core (CPU
tensors that need no gradient, through NumPy views) or to the pure-torch math.

Examples
--------
>>> import torch
>>> from dirinv.torch._api import yaw_angle
>>> yaw_angle(torch.tensor([0.0, 0.0, 0.0, 1.0]))
tensor(0.)
"""

from __future__ import annotations

import math
from typing import Any, Optional, Tuple

import torch
from torch import Tensor

from .. import _quat, _yaw, search
from .._batch import frames_plan
from .._docstrings import shared_doc
from . import _core_path, _pure
from ._tensors import (
    as_input,
    bad_rows,
    check_out,
    check_rows,
    conventions,
    deliver,
    direction_of,
    dtypes,
    nan_where,
    policy,
    use_core,
)

__all__ = [
    "yaw_angle",
    "yaw_quat",
    "canonicalize",
    "clearance",
    "rotate",
    "multiply",
    "to_invariant",
    "canonicalize_with_vectors",
    "motion_direction",
]

_ROWS = {
    "yaw_angle": (_yaw.yaw_angle, _pure.yaw_angle, 0),
    "yaw_quat": (_yaw.yaw_quat, _pure.yaw_quat, 4),
    "canonicalize": (_yaw.canonicalize, _pure.canonicalize, 4),
    "clearance": (_yaw.clearance, _pure.clearance, 0),
}


def _rows(
    name: str, quat: Any, direction: Any, up: Any, scalar_first: Any, out: Any, on_invalid: Any
) -> Tensor:
    numpy_fn, kernel, width = _ROWS[name]
    nan = policy(on_invalid) == "nan"
    if use_core(quat, direction, out):
        kw = {"up": up, "scalar_first": scalar_first, "on_invalid": on_invalid}
        return _core_path.call(numpy_fn, (quat, direction), kw, out)
    q = as_input(quat, "quat", 4)
    up, sf = conventions(up, scalar_first)
    r, head = direction_of(direction, q, up, sf, nan)
    dtype, compute = dtypes(q)
    check_out(out, tuple(q.shape[:-1]) + ((width,) if width else ()), dtype, q.device)
    if not nan:
        check_rows(q, "quat", True)
    res = kernel(q.to(compute), r, head, up == "z", sf).to(dtype)
    if nan:
        res = nan_where(res, bad_rows(q, True), bool(width))
    return deliver(res, out)


@shared_doc("torch")
def yaw_angle(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[Tensor] = None,
    on_invalid: str = "raise",
) -> Tensor:
    """Yaw angle theta of each root orientation, as :func:`dirinv.yaw_angle`, on tensors.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
        Root orientations (need not be unit), any device.
    {conventions}
    out : Tensor, shape (...), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    Tensor, shape (...)
        Radians in (-pi, pi], dtype and device of ``quat``; 0 on a singular frame.

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> q = torch.tensor([0.0, math.sin(0.25), 0.0, math.cos(0.25)], dtype=torch.float64)
    >>> dt.yaw_angle(q)
    tensor(-0.5000, dtype=torch.float64)
    """
    return _rows("yaw_angle", quat, direction, up, scalar_first, out, on_invalid)


@shared_doc("torch")
def yaw_quat(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[Tensor] = None,
    on_invalid: str = "raise",
) -> Tensor:
    """The yaw-removing rotation g_y of each root orientation, as :func:`dirinv.yaw_quat`.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
    {conventions}
    out : Tensor, shape (..., 4), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    Tensor, shape (..., 4)
        Rotations about +up with w >= 0, layout, dtype and device of ``quat``.

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> q = torch.tensor([0.0, math.sin(0.25), 0.0, math.cos(0.25)], dtype=torch.float64)
    >>> dt.yaw_quat(q).round(decimals=6).tolist()
    [0.0, -0.247404, 0.0, 0.968912]
    """
    return _rows("yaw_quat", quat, direction, up, scalar_first, out, on_invalid)


@shared_doc("torch")
def canonicalize(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[Tensor] = None,
    on_invalid: str = "raise",
) -> Tensor:
    """The direction-invariant root orientation ``g_0 = g_y * g``, as :func:`dirinv.canonicalize`.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
    {conventions}
    out : Tensor, shape (..., 4), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    Tensor, shape (..., 4)
        Unit quaternions, layout, dtype and device of ``quat``.

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> q = torch.tensor([0.0, math.sin(0.25), 0.0, math.cos(0.25)], dtype=torch.float64)
    >>> dt.canonicalize(q).round(decimals=12).tolist()   # a pure yaw: nothing is left
    [0.0, 0.0, 0.0, 1.0]
    """
    return _rows("canonicalize", quat, direction, up, scalar_first, out, on_invalid)


@shared_doc("torch")
def clearance(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[Tensor] = None,
    on_invalid: str = "raise",
) -> Tensor:
    """Angle between ``g(r)`` and the vertical line, as :func:`dirinv.clearance`.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
    {conventions}
    out : Tensor, shape (...), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    Tensor, shape (...)
        Radians in [0, pi/2], dtype and device of ``quat``.

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> pitch = torch.tensor([0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    >>> [round(float(dt.clearance(pitch, d)), 4) for d in ("x", "z")]
    [0.0, 1.5708]
    """
    return _rows("clearance", quat, direction, up, scalar_first, out, on_invalid)


@shared_doc("torch")
def multiply(
    a: Any,
    b: Any,
    *,
    scalar_first: bool = False,
    out: Optional[Tensor] = None,
    on_invalid: str = "raise",
) -> Tensor:
    """Quaternion product ``a * b`` of the normalised inputs, as :func:`dirinv.multiply`.

    Parameters
    ----------
    a, b : Tensor, shape (..., 4)
        Batch shapes broadcast.
    scalar_first : bool
        {scalar_first}
    out : Tensor, shape (broadcast batch..., 4), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    Tensor, shape (broadcast batch..., 4)
        float32 only if both inputs are float32.

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> z90 = torch.tensor([0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    >>> dt.multiply(z90, z90).round(decimals=6).tolist()   # 180 degrees about Z
    [0.0, 0.0, 1.0, 0.0]
    """
    nan = policy(on_invalid) == "nan"
    if use_core(a, b, out):
        kw = {"scalar_first": scalar_first, "on_invalid": on_invalid}
        return _core_path.call(_quat.multiply, (a, b), kw, out)
    qa, qb = _pair(a, "a", 4, b, "b", 4)
    sf = conventions(None, scalar_first)[1]
    try:
        batch = torch.broadcast_shapes(qa.shape[:-1], qb.shape[:-1])  # type: ignore[no-untyped-call]
    except RuntimeError:
        raise ValueError(
            f"Shapes of `a` {tuple(qa.shape)} and `b` {tuple(qb.shape)} do not broadcast."
        ) from None
    dtype, compute = dtypes(qa, qb)
    check_out(out, tuple(batch) + (4,), dtype, qa.device)
    if not nan:
        check_rows(qa, "a", True)
        check_rows(qb, "b", True)
    res = _pure.multiply(qa.to(compute), qb.to(compute), sf).to(dtype)
    if nan:
        res = nan_where(res, bad_rows(qa, True) | bad_rows(qb, True))
    return deliver(res, out)


def _pair(x: Any, xn: str, xl: int, y: Any, yn: str, yl: int) -> Tuple[Tensor, Tensor]:
    """Two inputs as tensors on one device (that of the first tensor among them)."""
    device = next((t.device for t in (x, y) if isinstance(t, Tensor)), None)
    return as_input(x, xn, xl, device), as_input(y, yn, yl, device)


@shared_doc("torch")
def rotate(
    quat: Any,
    vectors: Any,
    *,
    scalar_first: bool = False,
    out: Optional[Tensor] = None,
    on_invalid: str = "raise",
) -> Tensor:
    """Vectors rotated by (normalised) quaternions, as :func:`dirinv.rotate`.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
    vectors : Tensor or array_like, shape (..., 3)
        Batch shapes broadcast with ``quat``'s.
    scalar_first : bool
        {scalar_first}
    out : Tensor, shape (broadcast batch..., 3), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    Tensor, shape (broadcast batch..., 3)

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> z90 = torch.tensor([0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    >>> dt.rotate(z90, torch.tensor([1.0, 0.0, 0.0])).round(decimals=6).tolist()
    [0.0, 1.0, 0.0]
    """
    nan = policy(on_invalid) == "nan"
    if use_core(quat, vectors, out):
        kw = {"scalar_first": scalar_first, "on_invalid": on_invalid}
        return _core_path.call(_quat.rotate, (quat, vectors), kw, out)
    q, v = _pair(quat, "quat", 4, vectors, "vectors", 3)
    sf = conventions(None, scalar_first)[1]
    full = frames_plan(tuple(q.shape[:-1]), tuple(v.shape[:-1]))[0]
    dtype, compute = dtypes(q, v)
    check_out(out, tuple(full) + (3,), dtype, q.device)
    if not nan:
        check_rows(q, "quat", True)
        check_rows(v, "vectors", False)
    res = _pure.rotate(q.to(compute), v.to(compute), sf).to(dtype)
    if nan:
        res = nan_where(res, bad_rows(q, True) | bad_rows(v, False))
    return deliver(res, out)


@shared_doc("torch")
def to_invariant(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[Tensor] = None,
    on_invalid: str = "raise",
) -> Tensor:
    """Vectors rotated by the yaw-removing rotation g_y of ``quat``, as
    :func:`dirinv.to_invariant`.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
    vectors : Tensor or array_like, shape (..., 3)
        Batch shapes broadcast with ``quat``'s: (T, 1, 4) with (T, J, 3) is the usual use.
    {conventions}
    out : Tensor, shape (broadcast batch..., 3), optional
        {out}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    Tensor, shape (broadcast batch..., 3)
        float32 only if both inputs are float32.

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> q = torch.tensor([0.0, math.sin(0.25), 0.0, math.cos(0.25)], dtype=torch.float64)
    >>> ahead = dt.rotate(q, torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64))
    >>> dt.to_invariant(q, ahead).round(decimals=12).tolist()
    [1.0, 0.0, 0.0]
    """
    nan = policy(on_invalid) == "nan"
    if use_core(quat, vectors, direction, out):
        kw = {"up": up, "scalar_first": scalar_first, "on_invalid": on_invalid}
        return _core_path.call(_yaw.to_invariant, (quat, vectors, direction), kw, out)
    q, v = _pair(quat, "quat", 4, vectors, "vectors", 3)
    up, sf = conventions(up, scalar_first)
    r, head = direction_of(direction, q, up, sf, nan)
    full = frames_plan(tuple(q.shape[:-1]), tuple(v.shape[:-1]))[0]
    dtype, compute = dtypes(q, v)
    check_out(out, tuple(full) + (3,), dtype, q.device)
    if not nan:
        check_rows(q, "quat", True)
        check_rows(v, "vectors", False)
    res = _pure.to_invariant(q.to(compute), v.to(compute), r, head, up == "z", sf).to(dtype)
    if nan:
        res = nan_where(res, bad_rows(q, True) | bad_rows(v, False))
    return deliver(res, out)


@shared_doc("torch")
def canonicalize_with_vectors(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    out: Optional[Tuple[Tensor, Tensor]] = None,
    on_invalid: str = "raise",
) -> Tuple[Tensor, Tensor]:
    """:func:`canonicalize` and :func:`to_invariant` of per-frame vectors in one pass, as
    :func:`dirinv.canonicalize_with_vectors`.

    Parameters
    ----------
    quat : Tensor, shape (T..., 4)
    vectors : Tensor, shape (T..., J, 3)
        One group of J vectors per quaternion.
    {conventions}
    out : (Tensor, Tensor), optional
        ``(quat_out (T..., 4), vectors_out (T..., J, 3))``, written in place.
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    (Tensor, Tensor)
        Canonical quaternions (input layout) and invariant vectors.

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> q = torch.tensor([[0.0, math.sin(0.25), 0.0, math.cos(0.25)]], dtype=torch.float64)
    >>> v = dt.rotate(q[:, None], torch.tensor([[1.0, 0.0, 0.0]], dtype=torch.float64))
    >>> g0, v0 = dt.canonicalize_with_vectors(q, v)
    >>> g0.round(decimals=12).tolist(), v0.round(decimals=12).tolist()
    ([[0.0, 0.0, 0.0, 1.0]], [[[1.0, 0.0, 0.0]]])
    """
    nan = policy(on_invalid) == "nan"
    if use_core(quat, vectors, direction, out):
        kw = {"up": up, "scalar_first": scalar_first, "on_invalid": on_invalid}
        fn = _yaw.canonicalize_with_vectors
        return _core_path.call_pair(fn, (quat, vectors, direction), kw, out)
    q, v = _pair(quat, "quat", 4, vectors, "vectors", 3)
    up, sf = conventions(up, scalar_first)
    r, head = direction_of(direction, q, up, sf, nan)
    batch = tuple(q.shape[:-1])
    if v.ndim < 2 or tuple(v.shape[:-2]) != batch:
        raise ValueError(
            f"Expected `vectors` to have shape {batch + ('J', 3)} for `quat` of shape "
            f"{tuple(q.shape)}, got {tuple(v.shape)}."
        )
    dtype, compute = dtypes(q, v)
    if out is not None:
        if not isinstance(out, tuple) or len(out) != 2:
            raise TypeError("`out` must be a tuple (quat_out, vectors_out).")
        check_out(out[0], batch + (4,), dtype, q.device, "out[0]")
        check_out(out[1], tuple(v.shape), dtype, q.device, "out[1]")
    if not nan:
        check_rows(q, "quat", True)
        check_rows(v, "vectors", False)
    g0, v0 = _pure.canonicalize_with_vectors(q.to(compute), v.to(compute), r, head, up == "z", sf)
    g0, v0 = g0.to(dtype), v0.to(dtype)
    if nan:
        qbad = bad_rows(q, True)
        g0 = nan_where(g0, qbad)
        v0 = nan_where(v0, qbad[..., None] | bad_rows(v, False))
    if out is None:
        return g0, v0
    return deliver(g0, out[0]), deliver(v0, out[1])


@shared_doc("torch")
def motion_direction(
    quat: Any,
    *,
    method: str = "exact",
    samples: int = 4096,
    min_clearance: float = math.radians(30.0),
    up: Optional[str] = None,
    scalar_first: bool = False,
    facing: Any = None,
    lateral: Any = None,
    invalid: str = "raise",
) -> Any:
    """The motion direction of a clip of tensors: :func:`dirinv.motion_direction` of a CPU
    NumPy copy, with the same keywords and the same :class:`dirinv.MotionDirection` result.

    Parameters
    ----------
    quat : Tensor of shape (T, 4), a Motion, or a list of these
        Root orientations of one clip (a list: one result per clip).
    method, samples, min_clearance, facing, lateral, invalid
        As :func:`dirinv.motion_direction`.
    up : {"y", "z"} or None
        {up}
    scalar_first : bool
        {scalar_first}

    Returns
    -------
    MotionDirection, or a list of them for a list of clips

    Examples
    --------
    >>> import math, torch, dirinv.torch as dt
    >>> pitch = torch.tensor([[0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]])
    >>> res = dt.motion_direction(pitch)          # +X is vertical here, the optimum is not
    >>> round(abs(float(res.direction[0])), 6), round(math.degrees(res.clearance))
    (0.0, 90)
    """

    def plain(x: Any) -> Any:
        if isinstance(x, Tensor):
            return x.detach().to("cpu", torch.float64 if x.dtype in _HALFS else x.dtype).numpy()
        return x

    clip = [plain(x) for x in quat] if isinstance(quat, list) else plain(quat)
    return search.motion_direction(
        clip,
        method=method,
        samples=samples,
        min_clearance=min_clearance,
        up=up,
        scalar_first=scalar_first,
        facing=facing,
        lateral=lateral,
        invalid=invalid,
    )


_HALFS = (torch.float16, torch.bfloat16)
