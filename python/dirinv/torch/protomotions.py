"""Drop-ins for ProtoMotions' heading helpers (``protomotions.utils.rotations``), with its
signatures: ``calc_heading(q, w_last)``, ``calc_heading_quat(q, w_last)`` and
``calc_heading_quat_inv(q, w_last=False)``.

ProtoMotions names the layout by ``w_last``: True is (x, y, z, w) (IsaacGym's), False is
(w, x, y, z) (and is the default of ``calc_heading_quat_inv``: a call without it reads
(w, x, y, z)). Its formulas are IsaacGym's (Z-up, facing axis +X, the heading quaternion as
``(axis sin(a/2), cos(a/2))`` normalised): these functions are those of
:mod:`dirinv.torch.isaacgym` with ``scalar_first = not w_last``, element for element as
ProtoMotions' outputs (the quaternion's sign and signed zeros included), guarded on
singular frames, with ``direction=``, ``up=`` and ``on_invalid=`` keywords.

Examples
--------
>>> import torch
>>> from dirinv.torch.protomotions import calc_heading_quat_inv
>>> q = torch.tensor([[6.123233995736766e-17, 0.0, 0.0, 1.0]], dtype=torch.float64)  # w first
>>> calc_heading_quat_inv(q).tolist()           # w_last=False: (w, x, y, z) in and out
[[6.123233995736766e-17, -0.0, -0.0, -1.0]]
"""

from __future__ import annotations

from typing import Any

from torch import Tensor

from . import isaacgym

__all__ = ["calc_heading", "calc_heading_quat", "calc_heading_quat_inv"]


def calc_heading(
    q: Any, w_last: bool, direction: Any = "x", *, up: str = "z", on_invalid: str = "raise"
) -> Tensor:
    """The heading of ``q(direction)`` about +up, as ProtoMotions' ``calc_heading``.

    Parameters
    ----------
    q : Tensor, shape (..., 4)
        Root orientations (need not be unit), any device.
    w_last : bool
        True: (x, y, z, w); False: (w, x, y, z).
    direction, up, on_invalid : see :func:`dirinv.torch.isaacgym.calc_heading`

    Returns
    -------
    Tensor, shape (...)
        Radians in [-pi, pi]; 0 on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.protomotions import calc_heading
    >>> z30 = torch.tensor([0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)])
    >>> round(math.degrees(float(calc_heading(z30, True))), 4)
    30.0
    """
    return isaacgym.calc_heading(
        q, direction, up=up, scalar_first=_scalar_first(w_last), on_invalid=on_invalid
    )


def calc_heading_quat(
    q: Any, w_last: bool, direction: Any = "x", *, up: str = "z", on_invalid: str = "raise"
) -> Tensor:
    """The rotation about +up by :func:`calc_heading`, as ProtoMotions' ``calc_heading_quat``.

    Parameters
    ----------
    q : Tensor, shape (..., 4)
    w_last : bool
    direction, up, on_invalid : see :func:`calc_heading`

    Returns
    -------
    Tensor, shape (..., 4)
        Layout of ``q`` (``w_last``); identity on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.protomotions import calc_heading_quat
    >>> z30 = torch.tensor([math.cos(math.pi / 12), 0.0, 0.0, math.sin(math.pi / 12)])
    >>> (calc_heading_quat(z30, False) - z30).abs().max() < 1e-6
    tensor(True)
    """
    return isaacgym.calc_heading_quat(
        q, direction, up=up, scalar_first=_scalar_first(w_last), on_invalid=on_invalid
    )


def calc_heading_quat_inv(
    q: Any,
    w_last: bool = False,
    direction: Any = "x",
    *,
    up: str = "z",
    on_invalid: str = "raise",
) -> Tensor:
    """The rotation about +up by ``-calc_heading``, as ProtoMotions' ``calc_heading_quat_inv``
    (``w_last`` False by default, as theirs).

    Parameters
    ----------
    q : Tensor, shape (..., 4)
    w_last : bool
    direction, up, on_invalid : see :func:`calc_heading`

    Returns
    -------
    Tensor, shape (..., 4)
        Layout of ``q`` (``w_last``); identity on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.protomotions import calc_heading_quat_inv
    >>> z30 = torch.tensor([0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)])
    >>> inv = calc_heading_quat_inv(z30, w_last=True)
    >>> (inv - torch.tensor([0.0, 0.0, -z30[2], z30[3]])).abs().max() < 1e-6
    tensor(True)
    """
    return isaacgym.calc_heading_quat_inv(
        q, direction, up=up, scalar_first=_scalar_first(w_last), on_invalid=on_invalid
    )


def _scalar_first(w_last: Any) -> bool:
    if not isinstance(w_last, bool):
        raise TypeError(f"`w_last` must be True or False, got {w_last!r}.")
    return not w_last
