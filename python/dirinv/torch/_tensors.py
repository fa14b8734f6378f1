"""Tensor plumbing of :mod:`dirinv.torch`: which path a call takes, inputs, outputs, checks.

A call goes through the Rust core (:mod:`dirinv.torch._core_path`) when every tensor is on
the CPU in a dtype NumPy holds, none needs a gradient (``requires_grad`` under grad mode) and
no ``torch.compile`` tracing is running; otherwise through the pure-torch math
(:mod:`dirinv.torch._pure`), whose inputs, outputs and rows are checked here with the
messages of the NumPy API (:mod:`dirinv._batch`).

Examples
--------
>>> import torch
>>> from dirinv.torch._tensors import use_core
>>> use_core(torch.zeros(3, 4)), use_core(torch.zeros(3, 4, requires_grad=True))
(True, False)
"""

from __future__ import annotations

import math
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np
import torch
from torch import Tensor

from .._batch import raise_row_error
from .._conventions import ON_INVALID, float_array, parse_choice, parse_flag, parse_up
from .._direction import KEYWORDS, parse_direction_spec, resolve_direction

__all__ = [
    "use_core",
    "as_input",
    "dtypes",
    "conventions",
    "direction_of",
    "check_out",
    "check_rows",
    "device_side",
    "deliver",
]

_HALF = (torch.float16, torch.bfloat16)
_NATIVE = (torch.float32, torch.float64)


def _tracing() -> bool:
    return bool(torch.compiler.is_compiling() or torch.jit.is_scripting())  # type: ignore[attr-defined]


def use_core(*xs: Any) -> bool:
    """True when the Rust core can take every argument as a NumPy view: CPU tensors of a
    dtype other than float16/bfloat16 that need no gradient (non-tensors always can)."""
    if _tracing():
        return False
    grad = torch.is_grad_enabled()
    for x in xs:
        if isinstance(x, Tensor):
            if x.device.type != "cpu" or x.dtype in _HALF or (grad and x.requires_grad):
                return False
        elif isinstance(x, tuple):
            if not use_core(*x):
                return False
    return True


def _dtype_name(dtype: torch.dtype) -> str:
    return str(dtype).replace("torch.", "")


def as_input(x: Any, name: str, last: int, device: Optional[torch.device] = None) -> Tensor:
    """``x`` as a float tensor of shape (..., last): floats kept, integers become float64,
    other types raise ``TypeError``, the wrong shape ``ValueError`` (the NumPy API's texts).
    Non-tensors are read as the NumPy API reads them and moved to ``device``."""
    if not isinstance(x, Tensor):
        t: Tensor = torch.from_numpy(np.ascontiguousarray(float_array(x, name, last)))
        return t if device is None else t.to(device)
    if x.dtype not in _NATIVE and x.dtype not in _HALF:
        if x.dtype.is_floating_point or (not x.dtype.is_complex and x.dtype != torch.bool):
            x = x.to(torch.float64)
        else:
            raise TypeError(
                f"`{name}` must hold real numbers (float32 or float64), got dtype "
                f"{_dtype_name(x.dtype)}."
            )
    if x.ndim == 0 or x.shape[-1] != last:
        raise ValueError(f"Expected `{name}` to have shape (..., {last}), got {tuple(x.shape)}.")
    res: Tensor = x
    return res


def dtypes(*ts: Tensor) -> Tuple[torch.dtype, torch.dtype]:
    """(result dtype, compute dtype): one shared dtype is kept, float32 if every input is
    float32 (float16/bfloat16 alike), float64 otherwise; half precisions compute in float32."""
    first = ts[0].dtype
    if all(t.dtype == first for t in ts):
        out = first
    elif all(t.dtype in _HALF + (torch.float32,) for t in ts):
        out = torch.float32
    else:
        out = torch.float64
    return out, (torch.float32 if out in _HALF else out)


def conventions(up: Any, scalar_first: Any) -> Tuple[str, bool]:
    """``up`` ("y" when None) and ``scalar_first``, checked as the NumPy API checks them."""
    return parse_up("y" if up is None else up), parse_flag(scalar_first)


def _plain(direction: Any) -> Any:
    if isinstance(direction, Tensor):
        return direction.detach().cpu().numpy()
    return direction


def direction_of(
    direction: Any, quat: Optional[Tensor], up: str, scalar_first: bool, skip: bool = False
) -> Tuple[List[float], List[float]]:
    """``(r, head)``: the unit root-frame direction that ``direction`` names (a search over a
    CPU NumPy copy of ``quat`` for "auto", "exact", "grid"; ``skip``: leaving its unusable
    rows out) and its unit heading-plane coordinates, ``(1, 0)`` for a vertical ``r`` (as
    the core's ``Direction::new``).

    While ``torch.compile`` traces, a named axis or a sequence of numbers is resolved in plain
    Python at trace time, a constant of the graph (no NumPy in the graph, no graph break); a
    search keyword, a tensor or a :class:`dirinv.MotionDirection` is read as in eager mode,
    which breaks the graph: pass ``tuple(result.direction)`` to a compiled function.
    """
    if _tracing() and _constant_spec(direction):
        r_c, head_c = _unit_and_head(_traced_spec(direction), up)
        return list(r_c), list(head_c)
    spec = parse_direction_spec(_plain(direction))
    if isinstance(spec, tuple):
        r = spec
    else:
        clip = None
        if quat is not None:
            cpu = quat.detach().to("cpu", torch.float64 if quat.dtype in _HALF else quat.dtype)
            clip = cpu.numpy()
        invalid = "skip" if skip else "raise"
        r = resolve_direction(
            _plain(direction), clip, up=up, scalar_first=scalar_first, invalid=invalid
        )
    r_u, head = _unit_and_head(r, up)
    return list(r_u), list(head)


def _constant_spec(direction: Any) -> bool:
    """A direction that resolves without a clip or a tensor: a named axis, or numbers."""
    if isinstance(direction, str):
        return direction.strip().lower() not in KEYWORDS
    if isinstance(direction, (tuple, list)):
        return all(type(x) in (int, float) for x in direction)
    return False


def _unit_and_head(
    r: Sequence[float], up: str
) -> Tuple[Tuple[float, float, float], Tuple[float, float]]:
    inv = 1.0 / math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    rx, ry, rz = r[0] * inv, r[1] * inv, r[2] * inv
    hx, hy = (rx, ry) if up == "z" else (rx, -rz)
    h2 = hx * hx + hy * hy
    if h2 == 0.0:
        return (rx, ry, rz), (1.0, 0.0)
    i = 1.0 / math.sqrt(h2)
    return (rx, ry, rz), (hx * i, hy * i)


def _traced_spec(direction: Any) -> Sequence[float]:
    """A :func:`_constant_spec` direction as a 3-vector in plain Python (no NumPy, whose
    arrays dynamo would put in the graph); anything invalid goes to
    :func:`parse_direction_spec`, which raises its error."""
    if isinstance(direction, str):
        spec = parse_direction_spec(direction)
        assert isinstance(spec, tuple)
        return spec
    vals = [float(x) for x in direction]
    # Comparisons only: under dynamic=True dynamo may trace the floats symbolically, and
    # math.isfinite takes no symbolic float.
    ok = len(vals) == 3 and all(-math.inf < x < math.inf for x in vals) and any(vals)
    if not ok:
        parse_direction_spec(direction)  # raises the NumPy API's error
    return vals


def check_out(
    out: Any, shape: Sequence[int], dtype: torch.dtype, device: torch.device, name: str = "out"
) -> None:
    """An ``out=`` tensor of the right shape, dtype and device, contiguous."""
    if out is None:
        return
    if not isinstance(out, Tensor):
        raise TypeError(f"`{name}` must be a torch.Tensor, got {type(out).__name__}.")
    if tuple(out.shape) != tuple(shape):
        raise ValueError(f"Expected `{name}` to have shape {tuple(shape)}, got {tuple(out.shape)}.")
    if out.dtype != dtype:
        raise ValueError(
            f"Expected `{name}` to have dtype {_dtype_name(dtype)}, got {_dtype_name(out.dtype)}."
        )
    if out.device != device:
        raise ValueError(f"Expected `{name}` on device {device}, got {out.device}.")
    if not out.is_contiguous():
        raise ValueError(f"`{name}` must be a contiguous tensor.")


def policy(on_invalid: Any) -> str:
    """``on_invalid`` checked as the NumPy API checks it: "raise" or "nan"."""
    return parse_choice(on_invalid, "on_invalid", ON_INVALID)


def bad_rows(t: Tensor, quaternion: bool) -> Tensor:
    """Boolean tensor of ``t``'s batch shape: rows that are not finite (or, for quaternions,
    zero), the rows ``on_invalid="nan"`` turns into NaN."""
    with torch.no_grad():
        bad = ~torch.isfinite(t).all(-1)
        if quaternion:
            bad = bad | (t == 0).all(-1)
    return bad


def nan_where(res: Tensor, bad: Tensor, rows: bool = True) -> Tensor:
    """``res`` with NaN wherever ``bad`` (broadcast over ``res``'s batch; ``rows``: ``res``
    has a trailing row axis that ``bad`` lacks)."""
    mask = bad[..., None] if rows else bad
    return torch.where(mask, torch.full_like(res, math.nan), res)


def device_side(t: Tensor) -> bool:
    """True when rows of ``t`` are checked on its device (no value read back to the host): a
    tensor that is not on the CPU, or any tensor while ``torch.compile`` traces the call."""
    return t.device.type != "cpu" or _tracing()


def check_rows(t: Tensor, name: str, quaternion: bool) -> None:
    """Raises when a row of ``t`` is not finite (or, for quaternions, is zero).

    - On the CPU, eagerly: the NumPy API's ``ValueError`` naming the first bad row by its
      index, ``quat[3, 7] has zero norm`` (the flag is read on the host, which costs nothing
      there).
    - On any other device (CUDA, ...) and under ``torch.compile``: one reduction to a flag
      and ``torch._assert_async`` on it, queued on the device like any other kernel; no value
      is read back, so the call does not synchronise and can be captured in a CUDA graph or
      compiled with ``fullgraph=True``. A bad row fails the stream with a ``RuntimeError``
      naming the argument (on CUDA, at the next synchronisation, as a device assert) instead
      of the row; ``on_invalid="nan"`` is the mode to use where rows can be bad.
    """
    with torch.no_grad():
        flat = t.reshape(-1, t.shape[-1])
        finite = torch.isfinite(flat).all(-1)
        bad = ~finite
        if quaternion:
            bad = bad | (flat == 0).all(-1)
        if device_side(t):
            what = "finite, non-zero quaternion" if quaternion else "finite vector"
            torch._assert_async(
                ~bad.any(),
                f"every row of `{name}` must be a {what} (on_invalid='raise'; "
                "on_invalid='nan' gives NaN rows instead)",
            )
            return
        if not bool(bad.any()):
            return
        row = int(bad.nonzero()[0, 0])
        kind = "not finite" if not bool(finite[row]) else "zero norm"
    batch = tuple(t.shape[:-1])
    raise_row_error(ValueError("", name, row, kind), {name: (batch, batch)})


def deliver(res: Tensor, out: Optional[Tensor]) -> Tensor:
    """``res``, or ``out`` with ``res`` copied in (autograd records the copy)."""
    if out is None:
        return res
    out.copy_(res)
    return out
