"""Drop-ins for the heading helpers of IsaacGymEnvs, ASE, PHC and MimicKit (``torch_utils``).

Their ``calc_heading(q)`` is ``atan2(v_y, v_x)`` of ``v = q(+X)`` (Z-up, (x, y, z, w),
facing axis +X), ``calc_heading_quat(q)`` the rotation about +Z by that heading and
``calc_heading_quat_inv(q)`` the rotation by minus it, each built as
``(axis sin(a/2), cos(a/2))`` and normalised. The functions here give their outputs element
for element, the quaternion's sign and signed zeros included (a heading of exactly 180
degrees gives (0, 0, 1, 6.1e-17), as theirs; (-0, -0, -1, 6.1e-17) for the inverse), up to
the last bits of rounding, and also:

- accept any batch shape (theirs need (N, 4)) and quaternions that are not unit (each is
  normalised first; theirs assume unit ones);
- are guarded: where ``q(+X)`` is vertical (a backflip's top, a crawl, a get-up) theirs take
  ``atan2`` of two rounding errors or zeros and the heading jumps; here the heading is 0 on
  such a frame, with finite gradients;
- take ``direction=`` (default ``"x"``, theirs): the root-frame direction whose heading is
  taken; a motion direction (``"auto"``, a 3-vector, a :class:`dirinv.MotionDirection`)
  keeps the heading well defined through those frames (Ma et al. 2019);
- ``up="z"`` (theirs) or ``"y"``, ``scalar_first=False`` (theirs) or ``True`` for
  (w, x, y, z), and ``on_invalid`` as in :func:`dirinv.torch.yaw_angle`.

They always run in pure torch (any device, autograd, ``torch.compile(fullgraph=True)``; no
host synchronisation on a device). ProtoMotions' own signatures (``w_last``) are in
:mod:`dirinv.torch.protomotions`, IsaacLab's ``yaw_quat`` in :mod:`dirinv.torch.isaaclab`.

The one-line change: ``from dirinv.torch.isaacgym import calc_heading_quat_inv`` in place
of theirs, then ``calc_heading_quat_inv(root_rot, direction=r)`` with ``r`` the clip's
motion direction. For the angle theta of :func:`dirinv.torch.yaw_angle`,
``calc_heading = -theta`` and ``calc_heading_quat_inv`` is the rotation
:func:`dirinv.torch.yaw_quat` gives, up to the quaternion's sign.

Examples
--------
>>> import math, torch
>>> from dirinv.torch.isaacgym import calc_heading, calc_heading_quat
>>> z30 = torch.tensor([[0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)]])
>>> round(math.degrees(float(calc_heading(z30))), 4)
30.0
>>> calc_heading_quat(torch.tensor([0.0, 0.0, 1.0, 0.0], dtype=torch.float64)).tolist()
[0.0, 0.0, 1.0, 6.123233995736766e-17]
"""

from __future__ import annotations

from typing import Any

from torch import Tensor

from . import _heading
from ._dropin import finish, prepare

__all__ = ["calc_heading", "calc_heading_quat", "calc_heading_quat_inv"]


def calc_heading(
    q: Any,
    direction: Any = "x",
    *,
    up: str = "z",
    scalar_first: bool = False,
    on_invalid: str = "raise",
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
        (x, y, z, w) when False, as theirs.
    on_invalid : {"raise", "nan"}
        As in :func:`dirinv.torch.yaw_angle` (on a device: a device-side assert, no sync).

    Returns
    -------
    Tensor, shape (...)
        Radians in [-pi, pi], ``atan2(v_y, v_x)`` of ``v = q(+X)`` for the defaults (-pi
        where theirs gives it: ``v_y`` is -0).

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaacgym import calc_heading
    >>> up90 = torch.tensor([0.0, -math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)])
    >>> float(calc_heading(up90))   # +X points straight up: guarded, no jump from atan2(0, 0)
    0.0
    """
    p = prepare(q, direction, up, scalar_first, on_invalid)
    h = _heading.heading(p.q, p.r, p.head, p.z_up, p.scalar_first, "rotate")
    return finish(h, p, False)


def calc_heading_quat_inv(
    q: Any,
    direction: Any = "x",
    *,
    up: str = "z",
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Tensor:
    """The rotation about +up by ``-calc_heading(q, direction)``: it removes the heading.

    Parameters
    ----------
    q : Tensor, shape (..., 4)
    direction, up, scalar_first, on_invalid : see :func:`calc_heading`

    Returns
    -------
    Tensor, shape (..., 4)
        ``(axis sin(-h/2), cos(-h/2))`` normalised, layout of ``q``: w >= 0, the zero
        components signed as the sine; identity on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaacgym import calc_heading_quat_inv
    >>> z30 = torch.tensor([0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)])
    >>> (calc_heading_quat_inv(z30) - torch.tensor([0.0, 0.0, -z30[2], z30[3]])).abs().max() < 1e-6
    tensor(True)
    """
    p = prepare(q, direction, up, scalar_first, on_invalid)
    h = _heading.heading(p.q, p.r, p.head, p.z_up, p.scalar_first, "rotate")
    return finish(_heading.heading_quat(-h, p.z_up, p.scalar_first, "scaled"), p, True)


def calc_heading_quat(
    q: Any,
    direction: Any = "x",
    *,
    up: str = "z",
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Tensor:
    """The rotation about +up by ``calc_heading(q, direction)``.

    Parameters
    ----------
    q : Tensor, shape (..., 4)
    direction, up, scalar_first, on_invalid : see :func:`calc_heading`

    Returns
    -------
    Tensor, shape (..., 4)
        ``(axis sin(h/2), cos(h/2))`` normalised, layout of ``q``: w >= 0, the zero
        components signed as the sine; identity on a singular frame.

    Examples
    --------
    >>> import math, torch
    >>> from dirinv.torch.isaacgym import calc_heading_quat
    >>> z30 = torch.tensor([0.0, 0.0, math.sin(math.pi / 12), math.cos(math.pi / 12)])
    >>> (calc_heading_quat(z30) - z30).abs().max() < 1e-6
    tensor(True)
    """
    p = prepare(q, direction, up, scalar_first, on_invalid)
    h = _heading.heading(p.q, p.r, p.head, p.z_up, p.scalar_first, "rotate")
    return finish(_heading.heading_quat(h, p.z_up, p.scalar_first, "scaled"), p, True)
