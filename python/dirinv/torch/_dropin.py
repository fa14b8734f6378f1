"""The plumbing the drop-ins share: input checks, conventions, direction, ``on_invalid``.

Every drop-in runs the pure-torch kernels of :mod:`._heading` (on every device, with or
without a gradient: the Rust core computes theta its own way, and the drop-ins promise the
originals' elements), with the checks of :mod:`._tensors`: rows checked on the host on the
CPU, by ``torch._assert_async`` on other devices and under ``torch.compile``.

Examples
--------
>>> import torch
>>> from dirinv.torch._dropin import prepare
>>> p = prepare(torch.tensor([0.0, 0.0, 0.0, 2.0]), "x", "z", False, "raise")
>>> p.r, p.head, p.z_up
([1.0, 0.0, 0.0], [1.0, 0.0], True)
"""

from __future__ import annotations

from typing import Any, List, NamedTuple, Optional

import torch
from torch import Tensor

from ._tensors import as_input, bad_rows, check_rows, conventions, direction_of, nan_where, policy

__all__ = ["Prepared", "prepare", "finish"]


class Prepared(NamedTuple):
    """A drop-in's checked input: ``q`` in its compute dtype, the resolved conventions."""

    q: Tensor
    dtype: torch.dtype
    r: List[float]
    head: List[float]
    z_up: bool
    scalar_first: bool
    bad: Optional[Tensor]


def prepare(q: Any, direction: Any, up: Any, scalar_first: Any, on_invalid: Any) -> Prepared:
    """``q`` as a float tensor (..., 4) (half precisions computed in float32), checked by
    ``on_invalid`` ("raise": :func:`._tensors.check_rows`; "nan": the bad rows remembered
    for :func:`finish`), with ``direction``, ``up`` and ``scalar_first`` resolved."""
    nan = policy(on_invalid) == "nan"
    t = as_input(q, "q", 4)
    up, sf = conventions(up, scalar_first)
    r, head = direction_of(direction, t, up, sf, nan)
    if not nan:
        check_rows(t, "q", True)
    dtype = t.dtype
    compute = torch.float32 if dtype in (torch.float16, torch.bfloat16) else dtype
    return Prepared(
        t.to(compute), dtype, r, head, up == "z", sf, bad_rows(t, True) if nan else None
    )


def finish(res: Tensor, p: Prepared, rows: bool) -> Tensor:
    """``res`` in the input's dtype, NaN on the rows :func:`prepare` found bad ("nan")."""
    res = res.to(p.dtype)
    if p.bad is not None:
        res = nan_where(res, p.bad, rows)
    return res
