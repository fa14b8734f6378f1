"""The heading math of the drop-ins (:mod:`.isaacgym`, :mod:`.isaaclab`, :mod:`.protomotions`),
in pure torch, element for element as the originals' published formulas.

The yaw functions of :mod:`dirinv.torch` compute theta their own way (the core's guarded
half-angle formulas, ``w >= 0``); a code base that migrates compares outputs element by
element, sign of the quaternion and signed zeros included. These kernels follow the order of
operations of the formulas the drop-ins replace, on the normalised input:

- the heading ``h = atan2(h_y, h_x)`` of ``v = q(r)``, with ``v`` from the rotation formula
  ``v = r (2 w^2 - 1) + 2 w (u x r) + 2 u (u . r)`` (``"rotate"``: IsaacGym, ASE, PHC,
  ProtoMotions, MimicKit), or, for ``r = +X`` and Z up, from the yaw of the Z-Y-X Euler
  angles ``atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))`` (``"euler"``: IsaacLab);
- for another direction ``r``, minus the heading of ``r`` itself: ``atan2`` of the heading
  plane coordinates of ``v`` turned by ``-atan2(a_y, a_x)`` (``a``: the unit heading-plane
  coordinates of ``r``), so the heading of a frame whose ``v`` lies along ``r``'s own
  heading is 0;
- the rotation about +up by an angle ``a`` as ``(axis sin(a/2), cos(a/2))`` normalised by its
  norm: ``"scaled"`` multiplies the unit axis by the sine, so its zero components carry the
  sine's sign (IsaacGym's ``quat_from_angle_axis``); ``"zeros"`` writes +0 there
  (IsaacLab's ``yaw_quat``).

On a singular frame (``v``'s horizontal part 0 to within rounding, ``|h|^2 <= (4 eps)^2``,
where theirs take ``atan2`` of two rounding errors or signed zeros) the heading is 0,
through a "double where": ``atan2`` is fed (1, 0) there, so values and gradients stay
finite.

Examples
--------
>>> import math, torch
>>> from dirinv.torch._heading import heading
>>> q = torch.tensor([0.0, 0.0, 1.0, 0.0], dtype=torch.float64)   # 180 degrees about Z
>>> float(heading(q, [1.0, 0.0, 0.0], [1.0, 0.0], True, False, "rotate")) == math.pi
True
"""

from __future__ import annotations

from typing import List

import torch
from torch import Tensor

from ._pure import unit_xyzw

__all__ = ["heading", "heading_quat", "apply"]


def _rotated(q: Tensor, r: List[float], z_up: bool, scalar_first: bool, formula: str) -> Tensor:
    """``(h_x, h_y)`` of ``q(r)`` stacked on a last axis of 2."""
    x, y, z, w = unit_xyzw(q, scalar_first)
    if formula == "euler" and z_up and r == [1.0, 0.0, 0.0]:
        hy = 2 * (w * z + x * y)
        hx = 1 - 2 * (y * y + z * z)
        return torch.stack([hx, hy], -1)
    rx, ry, rz = r[0], r[1], r[2]
    k = 2.0 * w**2 - 1.0
    # u x r, as torch.cross orders its terms, then times w and 2 (the published order).
    cx, cy, cz = y * rz - z * ry, z * rx - x * rz, x * ry - y * rx
    dot = x * rx + y * ry + z * rz
    vx = rx * k + cx * w * 2.0 + x * dot * 2.0
    vy = ry * k + cy * w * 2.0 + y * dot * 2.0
    vz = rz * k + cz * w * 2.0 + z * dot * 2.0
    if z_up:
        return torch.stack([vx, vy], -1)
    return torch.stack([vx, -vz], -1)


def heading(
    q: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool, formula: str
) -> Tensor:
    """The heading in [-pi, pi] (``atan2``'s range; -pi where theirs gives it) of every
    quaternion of ``q`` (..., 4) for the root-frame direction ``r``: shape (...); 0 on a
    singular frame."""
    hv = _rotated(q, r, z_up, scalar_first, formula)
    hx, hy = hv[..., 0], hv[..., 1]
    if head != [1.0, 0.0]:
        ax, ay = head[0], head[1]
        hx, hy = hx * ax + hy * ay, hy * ax - hx * ay
    # Singular: |h| within rounding of 0 (|v| is 1), where theirs take atan2 of rounding
    # errors (a pitch of exactly 90 degrees leaves 2w^2 - 1 = +-2e-16 in float64).
    tiny = (4.0 * torch.finfo(hx.dtype).eps) ** 2
    sing = hx * hx + hy * hy <= tiny
    safe_x = torch.where(sing, torch.ones_like(hx), hx)
    safe_y = torch.where(sing, torch.zeros_like(hy), hy)
    h = torch.atan2(safe_y, safe_x)
    return torch.where(sing, torch.zeros_like(h), h)


def heading_quat(angle: Tensor, z_up: bool, scalar_first: bool, zeros: str) -> Tensor:
    """The rotation about +up by ``angle`` (...): (..., 4) in the layout ``scalar_first``
    names, normalised by its norm (clamped at 1e-9) as theirs; ``zeros`` is "scaled" (the
    axis times the sine: signed zeros) or "zeros" (+0)."""
    half = (angle / 2).unsqueeze(-1)
    s, c = half.sin(), half.cos()
    zero = s * 0.0 if zeros == "scaled" else torch.zeros_like(s)
    xyz = [zero, zero, s] if z_up else [zero, s, zero]
    parts = [c] + xyz if scalar_first else xyz + [c]
    quat = torch.cat(parts, -1)
    res: Tensor = quat / quat.norm(p=2, dim=-1).clamp(min=1e-9).unsqueeze(-1)
    return res


def apply(quat: Tensor, v: Tensor, scalar_first: bool) -> Tensor:
    """``v`` (..., 3) rotated by the unit ``quat`` (..., 4), broadcasting, as
    ``v + w t + u x t`` with ``t = 2 (u x v)`` (IsaacLab's ``quat_apply``)."""
    if scalar_first:
        w, u = quat[..., 0:1], quat[..., 1:4]
    else:
        w, u = quat[..., 3:4], quat[..., 0:3]
    shape = torch.broadcast_shapes(u.shape, v.shape)  # type: ignore[no-untyped-call]
    u, v = u.expand(shape), v.expand(shape)
    t = torch.linalg.cross(u, v, dim=-1) * 2
    res: Tensor = v + w * t + torch.linalg.cross(u, t, dim=-1)
    return res
