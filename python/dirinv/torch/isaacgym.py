"""Drop-ins for the heading helpers of IsaacGymEnvs, ASE, PHC, ProtoMotions and MimicKit.

Their ``calc_heading(q)`` is ``atan2(v_y, v_x)`` of ``v = q(+X)`` (Z-up, (x, y, z, w),
facing axis +X), ``calc_heading_quat(q)`` the rotation about +Z by that heading and
``calc_heading_quat_inv(q)`` the rotation by minus it. With no guard: where ``q(+X)`` is
vertical (a backflip's top, a crawl, a get-up) ``atan2(0, 0)`` silently gives 0 and the
heading jumps on the frames around it. The functions here equal theirs on every frame
where the facing axis is not vertical, accept any batch shape (theirs need (N, 4)) and
quaternions that are not unit, and take:

- ``direction=`` (default ``"x"``, theirs): the root-frame direction whose heading is
  taken; a motion direction (``"auto"``, a 3-vector, a :class:`dirinv.MotionDirection`)
  keeps the heading well defined through those frames (Ma et al. 2019);
- ``up="z"`` (theirs) or ``"y"``;
- ``scalar_first=False`` (theirs; ProtoMotions' ``w_last=True``), ``True`` for (w, x, y, z).

The one-line change: ``from dirinv.torch import calc_heading_quat_inv`` in place of theirs,
then ``calc_heading_quat_inv(root_rot, direction=r)`` with ``r`` the clip's motion
direction. In general, for the angle theta of :func:`dirinv.torch.yaw_angle`,
``calc_heading = -theta`` (wrapped to (-pi, pi]), ``calc_heading_quat_inv = yaw_quat`` and
``calc_heading_quat`` is its inverse.

Examples
--------
>>> import math, torch
>>> from dirinv.torch.isaacgym import calc_heading
>>> z30 = torch.tensor([[0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)]])
>>> round(math.degrees(float(calc_heading(z30))), 4)
30.0
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import Tensor

from ._api import yaw_angle, yaw_quat
from ._tensors import conventions

__all__ = ["calc_heading", "calc_heading_quat", "calc_heading_quat_inv"]


def calc_heading(
    q: Any, direction: Any = "x", *, up: str = "z", scalar_first: bool = False
) -> Tensor:
    """The heading of ``q(direction)``: the angle about +up from world +X to its horizontal
    part, minus that of ``direction`` itself (0 for +X); 0 on a singular frame.

    Parameters
    ----------
    q : Tensor, shape (..., 4)
        Root orientations (need not be unit), any device.
    direction : str, 3-vector, or MotionDirection
        Root-frame direction, ``"x"`` (their facing axis) by default; any value of
        :func:`dirinv.torch.yaw_angle`.
    up : {"z", "y"}
        World vertical, "z" as theirs.
    scalar_first : bool
        (x, y, z, w) when False, as theirs (ProtoMotions' ``w_last=True``).

    Returns
    -------
    Tensor, shape (...)
        Radians in (-pi, pi]: ``atan2(v_y, v_x)`` of ``v = q(+X)`` for the defaults.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaacgym import calc_heading
    >>> up90 = torch.tensor([0.0, -math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)])
    >>> float(calc_heading(up90))   # +X points straight up: guarded, no jump from atan2(0, 0)
    0.0
    """
    theta = yaw_angle(q, direction, up=up, scalar_first=scalar_first)
    h = -theta + 0.0  # + 0.0: a singular frame's heading is +0, not -0
    return torch.where(h <= -math.pi, torch.full_like(h, math.pi), h)


def calc_heading_quat_inv(
    q: Any, direction: Any = "x", *, up: str = "z", scalar_first: bool = False
) -> Tensor:
    """The rotation about +up by ``-calc_heading(q, direction)``: it removes the heading.

    Parameters
    ----------
    q : Tensor, shape (..., 4)
    direction, up, scalar_first : see :func:`calc_heading`

    Returns
    -------
    Tensor, shape (..., 4)
        Unit quaternions with w >= 0, layout of ``q``; identity on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaacgym import calc_heading_quat_inv
    >>> z30 = torch.tensor([0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)])
    >>> (calc_heading_quat_inv(z30) - torch.tensor([0.0, 0.0, -z30[2], z30[3]])).abs().max() < 1e-6
    tensor(True)
    """
    res: Tensor = yaw_quat(q, direction, up=up, scalar_first=scalar_first)
    return res


def calc_heading_quat(
    q: Any, direction: Any = "x", *, up: str = "z", scalar_first: bool = False
) -> Tensor:
    """The rotation about +up by ``calc_heading(q, direction)``.

    Parameters
    ----------
    q : Tensor, shape (..., 4)
    direction, up, scalar_first : see :func:`calc_heading`

    Returns
    -------
    Tensor, shape (..., 4)
        Unit quaternions with w >= 0, layout of ``q``; identity on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaacgym import calc_heading_quat
    >>> z30 = torch.tensor([0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)])
    >>> (calc_heading_quat(z30) - z30).abs().max() < 1e-6
    tensor(True)
    """
    inv = calc_heading_quat_inv(q, direction, up=up, scalar_first=scalar_first)
    up, sf = conventions(up, scalar_first)
    axis = (2 if up == "z" else 1) + (1 if sf else 0)
    sign = torch.ones(4, dtype=inv.dtype, device=inv.device)
    sign[axis] = -1.0
    return inv * sign
