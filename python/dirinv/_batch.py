"""Batch plumbing shared by every NumPy entry point: inputs, outputs, errors, broadcasting.

Inputs become float32/float64 arrays of shape (..., last) (:func:`floats`); outputs are
checked or allocated (:func:`check_out`; the binding copies an input that overlaps an
output, ``out=`` an input, since the core borrows them separately); a core ``RowError``
about a flat row is rewritten as an index into the caller's own array
(:func:`raise_row_error`, :class:`Rows`), through any broadcasting (:func:`frames_inputs`
plans how (..., 4) quaternions meet (..., 3) vectors).
"""

from __future__ import annotations

import math
from types import TracebackType
from typing import Any, Dict, Literal, NoReturn, Optional, Tuple, Type

import numpy as np

from . import _core
from ._conventions import float_array

Shape = Tuple[int, ...]
_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)
#: Inputs of the core whose rows are vectors (the others hold quaternions).
_VECTOR_ARGS = ("vectors", "vec", "root_pos", "local_pos", "offsets")


def floats(x: Any, name: str, last: int) -> np.ndarray:
    """:func:`float_array` with a fast path for float32/float64 arrays of the right shape."""
    if type(x) is np.ndarray and x.ndim and x.shape[-1] == last:
        dt = x.dtype  # `is`: the native dtypes are singletons; others take the general path
        if (dt is _F64 or dt is _F32) and x.flags.aligned:
            return x
    return float_array(x, name, last)


def check_out(out: Any, shape: Tuple[int, ...], dtype: np.dtype, name: str = "out") -> np.ndarray:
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


def padded(prefix: Tuple[int, ...], full: Tuple[int, ...]) -> Tuple[int, ...]:
    """The quaternions' materialised batch ``prefix`` with the trailing broadcast axes they
    are constant over as 1s, so a flat row maps back to a full index into ``quat``."""
    return tuple(prefix) + (1,) * (len(full) - len(prefix))


def index_text(flat: int, materialised: Tuple[int, ...], original: Tuple[int, ...]) -> str:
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


class Rows:
    """Runs a core call and rewrites its row errors in terms of the caller's arrays."""

    def __init__(self, **shapes: Tuple[Tuple[int, ...], Tuple[int, ...]]):
        self.shapes = shapes  # arg -> (materialised batch shape, original batch shape)

    def __enter__(self) -> Rows:
        return self

    def __exit__(
        self,
        exc_type: Optional[Type[BaseException]],
        exc: Optional[BaseException],
        tb: Optional[TracebackType],
    ) -> Literal[False]:
        if exc is not None and isinstance(exc, _core.RowError):
            raise_row_error(exc, self.shapes)
        return False


def raise_row_error(exc: BaseException, shapes: Dict[str, Tuple[Shape, Shape]]) -> NoReturn:
    """Rewrites a core row error in terms of the caller's arrays (what :class:`Rows` does;
    the hot paths call it from a plain ``except``, which costs nothing when nothing fails)."""
    _msg, arg, row, kind = exc.args
    mat, orig = shapes.get(arg, ((), ()))
    where = index_text(row, mat, orig)
    if kind == "zero norm":
        text = f"{arg}{where} has zero norm"
    else:
        text = f"{arg}{where} is not finite (NaN or infinity)"
    what = "finite vector" if arg in _VECTOR_ARGS else "finite, non-zero quaternion"
    raise ValueError(f"{text}; every row of `{arg}` must be a {what}.") from None


def scalar_or_array(res: np.ndarray, out: Any) -> Any:
    if out is None and res.ndim == 0:
        return res[()]
    return res


def frames_plan(qbatch: Shape, vbatch: Shape) -> Tuple[Shape, Shape, int]:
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


def contiguous(x: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """``np.ascontiguousarray(x, dtype)``, without its call when ``x`` already is."""
    if x.dtype is dtype and x.flags.c_contiguous:
        return x
    return np.ascontiguousarray(x, dtype=dtype)


def frames_inputs(
    q: np.ndarray, v: np.ndarray, dtype: np.dtype
) -> Tuple[np.ndarray, np.ndarray, int, Shape, Shape]:
    qs, vs = q.shape, v.shape
    if qs[:-1] == vs[:-1]:
        # Fast path of one vector per quaternion, (..., 4) with (..., 3): nothing broadcasts,
        # k = 1 (np.broadcast_shapes alone costs more than a one-frame call's work).
        qq = contiguous(q, dtype)
        vv = contiguous(v, dtype)
        vb = vs[:-1]
        return qq, vv, 1, vb, vb
    if len(qs) >= 3 and qs[-2] == 1 and qs[:-2] == vs[:-2]:
        # Fast path of the common case, quat (..., T, 1, 4) with vectors (..., T, J, 3): the
        # plan below gives prefix (..., T) and k = J for it (the core reads quat flat, the
        # same as (..., T, 4)).
        qq = contiguous(q, dtype)
        vv = contiguous(v, dtype)
        vb = vs[:-1]
        return qq, vv, vs[-2], vb, vb[:-1]
    qb, vb = qs[:-1], vs[:-1]
    full, qpad, split = frames_plan(qb, vb)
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


def valid_rows(q: np.ndarray) -> np.ndarray:
    """Which quaternion rows of ``q`` (..., 4) the core accepts: finite with a non-zero norm
    (the rows ``on_invalid="nan"`` turns into NaN and ``invalid="skip"`` leaves out).

    >>> valid_rows(np.array([[0, 0, 0, 1.0], [0, 0, 0, 0], [np.nan, 0, 0, 1]])).tolist()
    [True, False, False]
    """
    finite: np.ndarray = np.isfinite(q).all(axis=-1)
    nonzero: np.ndarray = (q != 0).any(axis=-1)
    res: np.ndarray = finite & nonzero
    return res
