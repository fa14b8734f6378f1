"""Drop-ins for IsaacLab's yaw helpers (``isaaclab.utils.math``): ``yaw_quat`` and
``quat_apply_yaw``.

IsaacLab's ``yaw_quat(q)`` *returns the yaw* (the heading rotation about +Z), where
:func:`dirinv.torch.yaw_quat` returns the rotation that *removes* it; IsaacLab is Z-up, where
:mod:`dirinv.torch` defaults to Y-up; and IsaacLab 3 orders quaternions (x, y, z, w), IsaacLab
2 (w, x, y, z). Three silent differences under one name: these functions carry IsaacLab's
meaning, and ``scalar_first`` picks the version.

Its yaw is that of the Z-Y-X Euler angles, ``atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``, the
heading of ``q(+X)``; the result is ``(0, 0, sin(yaw/2), cos(yaw/2))`` normalised (+0 in x and
y, w >= 0). The functions here give it element for element (up to the last bits of
rounding) on the normalised input, in any batch shape, and:

- are guarded: where ``q(+X)`` is vertical (pitch of +-90 degrees) theirs take ``atan2`` of
  rounding errors or zeros; here the yaw is 0 on such a frame, with finite gradients;
- take ``direction=`` (default ``"x"``, theirs): the yaw of the heading of ``q(direction)``
  minus that of ``direction``, for a motion direction (``"auto"``, a 3-vector, a
  :class:`dirinv.MotionDirection`) that stays clear of the vertical;
- take ``on_invalid`` as :func:`dirinv.torch.yaw_angle` (on a device, a device-side check).

Pure torch on every device, differentiable, ``torch.compile(fullgraph=True)``.

Examples
--------
>>> import math, torch
>>> from dirinv.torch.isaaclab import yaw_quat
>>> q = torch.tensor([0.0, 0.0, math.sin(0.3), math.cos(0.3)], dtype=torch.float64)
>>> (yaw_quat(q) - q).abs().max() < 1e-15          # IsaacLab 3: (x, y, z, w)
tensor(True)
>>> wxyz = q[[3, 0, 1, 2]]
>>> (yaw_quat(wxyz, scalar_first=True) - wxyz).abs().max() < 1e-15   # IsaacLab 2
tensor(True)
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from . import _heading
from ._dropin import finish, prepare
from ._tensors import as_input, bad_rows, check_rows, nan_where

__all__ = ["yaw_quat", "quat_apply_yaw"]

_HALF = (torch.float16, torch.bfloat16)


def yaw_quat(
    quat: Any,
    direction: Any = "x",
    *,
    scalar_first: bool = False,
    up: str = "z",
    on_invalid: str = "raise",
) -> Tensor:
    """The yaw of each orientation as a quaternion: the rotation about +up by the heading of
    ``quat(direction)``, as IsaacLab's ``yaw_quat``.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
        Orientations (need not be unit), any device.
    direction : str, 3-vector, or MotionDirection
        Root-frame direction, ``"x"`` (IsaacLab's) by default; any value of
        :func:`dirinv.torch.yaw_angle`.
    scalar_first : bool
        False: (x, y, z, w), IsaacLab 3; True: (w, x, y, z), IsaacLab 2.
    up : {"z", "y"}
        World vertical, "z" as IsaacLab.
    on_invalid : {"raise", "nan"}
        As in :func:`dirinv.torch.yaw_angle`.

    Returns
    -------
    Tensor, shape (..., 4)
        ``(0, 0, sin(yaw/2), cos(yaw/2))`` normalised, layout of ``quat`` (w >= 0, +0 in the
        other two components); identity on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaaclab import yaw_quat
    >>> yaw_quat(torch.tensor([0.0, 0.0, -1.0, 0.0], dtype=torch.float64)).tolist()
    [0.0, 0.0, 1.0, 6.123233995736766e-17]
    """
    p = prepare(quat, direction, up, scalar_first, on_invalid)
    h = _heading.heading(p.q, p.r, p.head, p.z_up, p.scalar_first, "euler")
    return finish(_heading.heading_quat(h, p.z_up, p.scalar_first, "zeros"), p, True)


def quat_apply_yaw(
    quat: Any,
    vec: Any,
    direction: Any = "x",
    *,
    scalar_first: bool = False,
    up: str = "z",
    on_invalid: str = "raise",
) -> Tensor:
    """``vec`` rotated by :func:`yaw_quat` of ``quat``: about +up only, as IsaacLab's
    ``quat_apply_yaw``.

    Parameters
    ----------
    quat : Tensor, shape (..., 4)
    vec : Tensor, shape (..., 3)
        Batch shapes broadcast with ``quat``'s.
    direction, scalar_first, up, on_invalid : see :func:`yaw_quat`

    Returns
    -------
    Tensor, shape (broadcast batch..., 3)
        ``v + w t + u x t`` with ``t = 2 u x v`` for the yaw quaternion ``(u, w)``.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaaclab import quat_apply_yaw
    >>> z90 = torch.tensor([0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    >>> quat_apply_yaw(z90, torch.tensor([1.0, 0.0, 0.0])).round(decimals=6).tolist()
    [0.0, 1.0, 0.0]
    """
    p = prepare(quat, direction, up, scalar_first, on_invalid)
    v = as_input(vec, "vec", 3, p.q.device)
    if p.bad is None:
        check_rows(v, "vec", False)
    dtype = torch.promote_types(p.dtype, v.dtype)
    compute = torch.promote_types(p.q.dtype, torch.float32 if v.dtype in _HALF else v.dtype)
    h = _heading.heading(p.q, p.r, p.head, p.z_up, p.scalar_first, "euler")
    yq = _heading.heading_quat(h, p.z_up, p.scalar_first, "zeros")
    res = _heading.apply(yq.to(compute), v.to(compute), p.scalar_first)
    if p.bad is not None:
        res = nan_where(res, p.bad[..., None] | bad_rows(v, False)[..., None], False)
    return res.to(dtype)
