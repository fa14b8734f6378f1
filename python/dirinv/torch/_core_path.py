"""CPU tensors through the Rust core, without copies: NumPy views in, NumPy views out.

Tensors become NumPy arrays with ``Tensor.numpy()`` (a view of the same memory) and the
NumPy API of :mod:`dirinv._yaw` / :mod:`dirinv._quat` does the rest (every check, the
``out=`` handling, one contiguous copy of a non-contiguous input); its results come back
with ``torch.from_numpy`` (a view again), ``out=`` tensors are written in place.

Examples
--------
>>> import math, torch, dirinv
>>> from dirinv.torch import _core_path
>>> q = torch.tensor([0.0, math.sin(0.25), 0.0, math.cos(0.25)], dtype=torch.float64)
>>> _core_path.call(dirinv.yaw_angle, (q,), {})
tensor(-0.5000, dtype=torch.float64)
"""

from __future__ import annotations

from typing import Any, Callable, Dict, Optional, Sequence, Tuple

import numpy as np
import torch
from torch import Tensor

__all__ = ["view", "out_view", "call", "call_pair"]


def view(x: Any) -> Any:
    """A tensor as a NumPy view of its memory (any strides); anything else as given."""
    if isinstance(x, Tensor):
        return x.detach().resolve_conj().resolve_neg().numpy()
    return x


def out_view(out: Any, name: str = "out") -> Optional[np.ndarray]:
    """An ``out=`` tensor as a NumPy view (the NumPy API checks shape, dtype, contiguity)."""
    if out is None:
        return None
    if not isinstance(out, Tensor):
        raise TypeError(f"`{name}` must be a torch.Tensor, got {type(out).__name__}.")
    arr: np.ndarray = out.detach().numpy()
    return arr


def _tensor(res: Any) -> Tensor:
    return torch.from_numpy(np.asarray(res))


def call(
    fn: Callable[..., Any], args: Sequence[Any], kwargs: Dict[str, Any], out: Any = None
) -> Tensor:
    """``fn(*views, **kwargs, out=view of out)`` as a tensor (``out`` itself when given)."""
    res = fn(*(view(a) for a in args), **kwargs, out=out_view(out))
    return out if out is not None else _tensor(res)


def call_pair(
    fn: Callable[..., Any], args: Sequence[Any], kwargs: Dict[str, Any], out: Any = None
) -> Tuple[Tensor, Tensor]:
    """:func:`call` for functions returning two arrays, with ``out=(a, b)``."""
    outs = None
    if out is not None:
        if not isinstance(out, tuple) or len(out) != 2:
            raise TypeError("`out` must be a tuple (quat_out, vectors_out).")
        outs = (out_view(out[0], "out[0]"), out_view(out[1], "out[1]"))
    a, b = fn(*(view(x) for x in args), **kwargs, out=outs)
    if out is not None:
        return out[0], out[1]
    return _tensor(a), _tensor(b)
