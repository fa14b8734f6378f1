"""The yaw math in pure torch: any device, autograd and ``torch.compile(fullgraph=True)``.

The same arithmetic as the Rust core (``rust/core/src/yaw.rs``), written as batched tensor
expressions with no loop over frames. Every kernel takes unchecked float tensors and the
resolved conventions: ``r`` the unit root-frame direction, ``head`` the unit heading-plane
coordinates of ``r`` (``(1, 0)`` when ``r`` is vertical), ``z_up`` and ``scalar_first``.

Guards, as in the core: on a singular frame (``g(r)`` vertical, its horizontal part exactly
0) theta is 0. Every square root and division whose argument can be 0 there is fed a safe
value through ``torch.where`` first and the result selected by a second ``torch.where``
(the "double where"), so neither values nor gradients become NaN on such frames; the
``atan2`` of theta is taken of ``(cos, sin)`` with ``cos^2 + sin^2 = 1``, never of (0, 0).

Examples
--------
>>> import math, torch
>>> from dirinv.torch import _pure
>>> q = torch.tensor([0.0, math.sin(0.25), 0.0, math.cos(0.25)], dtype=torch.float64)
>>> round(float(_pure.yaw_angle(q, [1.0, 0.0, 0.0], [1.0, 0.0], False, False)), 6)
-0.5
"""

from __future__ import annotations

import math
from typing import List, Tuple

import torch
from torch import Tensor

__all__ = [
    "unit_xyzw",
    "rotate_parts",
    "yaw_cs",
    "yaw_angle",
    "yaw_quat",
    "canonicalize",
    "clearance",
    "multiply",
    "rotate",
    "to_invariant",
    "canonicalize_with_vectors",
]

Parts = Tuple[Tensor, Tensor, Tensor, Tensor]


def unit_xyzw(q: Tensor, scalar_first: bool) -> Parts:
    """The (x, y, z, w) parts of the normalised quaternions ``q`` (..., 4).

    Divides by the largest magnitude first, as the core's careful path, so tiny and huge
    (finite, non-zero) quaternions are fine in float32 too.
    """
    if scalar_first:
        w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    else:
        x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = q.abs().amax(-1)
    m = torch.where(m > 0, m, torch.ones_like(m))  # zero rows are rejected before; no NaN
    x, y, z, w = x / m, y / m, z / m, w / m
    n2 = x * x + y * y + z * z + w * w
    inv = torch.rsqrt(n2)
    return x * inv, y * inv, z * inv, w * inv


def _pack(x: Tensor, y: Tensor, z: Tensor, w: Tensor, scalar_first: bool) -> Tensor:
    if scalar_first:
        return torch.stack([w, x, y, z], -1)
    return torch.stack([x, y, z, w], -1)


def rotate_parts(
    x: Tensor, y: Tensor, z: Tensor, w: Tensor, vx: Tensor, vy: Tensor, vz: Tensor
) -> Tuple[Tensor, Tensor, Tensor]:
    """``v`` rotated by the unit quaternion (x, y, z, w), in the order of glam's
    ``mul_vec3``: ``v (w^2 - |u|^2) + 2 u (u . v) + 2 w (u x v)``."""
    k0 = w * w - (x * x + y * y + z * z)
    dot2 = (vx * x + vy * y + vz * z) * 2.0
    w2 = w * 2.0
    px = (vx * k0 + x * dot2) + (y * vz - vy * z) * w2
    py = (vy * k0 + y * dot2) + (z * vx - vz * x) * w2
    pz = (vz * k0 + z * dot2) + (x * vy - vx * y) * w2
    return px, py, pz


def _rotate_r(
    x: Tensor, y: Tensor, z: Tensor, w: Tensor, r: List[float]
) -> Tuple[Tensor, Tensor, Tensor]:
    """``g(r)`` for a constant direction ``r`` (the same expression as :func:`rotate_parts`)."""
    rx, ry, rz = r[0], r[1], r[2]
    k0 = w * w - (x * x + y * y + z * z)
    dot2 = (x * rx + y * ry + z * rz) * 2.0
    w2 = w * 2.0
    px = (k0 * rx + x * dot2) + (y * rz - z * ry) * w2
    py = (k0 * ry + y * dot2) + (z * rx - x * rz) * w2
    pz = (k0 * rz + z * dot2) + (x * ry - y * rx) * w2
    return px, py, pz


def _horizontal(px: Tensor, py: Tensor, pz: Tensor, z_up: bool) -> Tuple[Tensor, Tensor, Tensor]:
    """Heading-plane coordinates ``(h_x, h_y)`` (``heading = atan2(h_y, h_x)``) and the
    vertical component of a world vector."""
    if z_up:
        return px, py, pz
    return px, -pz, py


def _yaw_frames(
    q: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tuple[Tensor, Tensor, Tensor, Tensor, Parts]:
    """``(c, s, hb2, vertical, unit)`` of every frame: cos and sin of theta, the squared
    horizontal norm and the vertical component of ``g(r)``, and the unit (x, y, z, w) parts."""
    x, y, z, w = unit_xyzw(q, scalar_first)
    px, py, pz = _rotate_r(x, y, z, w, r)
    hx, hy, u = _horizontal(px, py, pz, z_up)
    nb2 = hx * hx + hy * hy
    sing = nb2 == 0
    inv = torch.rsqrt(torch.where(sing, torch.ones_like(nb2), nb2))  # safe where ...
    cb, sb = hx * inv, hy * inv
    ax, ay = head[0], head[1]
    c = torch.where(sing, torch.ones_like(cb), cb * ax + sb * ay)  # ... and the second one
    s = torch.where(sing, torch.zeros_like(sb), cb * ay - sb * ax)
    return c, s, nb2, u, (x, y, z, w)


def yaw_cs(
    q: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tuple[Tensor, Tensor]:
    """``(cos theta, sin theta)`` of every quaternion of ``q`` (..., 4); (1, 0) on a
    singular frame."""
    c, s, _n, _u, _g = _yaw_frames(q, r, head, z_up, scalar_first)
    return c, s


def _half(c: Tensor, s: Tensor) -> Tuple[Tensor, Tensor]:
    """``(cos(theta/2), sin(theta/2))`` from ``(cos theta, sin theta)``, ``cos(theta/2) >= 0``,
    branch-free as the core's ``half_angle`` (the square root's argument is >= 1/2)."""
    pos = c >= 0
    m = torch.sqrt(0.5 * (1.0 + torch.where(pos, c, -c)))
    m = torch.where(~pos & (s < 0), -m, m)
    o = s / (2.0 * m)
    return torch.where(pos, m, o), torch.where(pos, o, m)


def yaw_angle(
    q: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tensor:
    """theta in (-pi, pi] of every quaternion of ``q`` (..., 4): shape (...)."""
    c, s = yaw_cs(q, r, head, z_up, scalar_first)
    t = torch.atan2(s, c)
    return torch.where(t <= -math.pi, torch.full_like(t, math.pi), t)


def _yaw_parts(c: Tensor, s: Tensor, z_up: bool) -> Parts:
    wh, sh = _half(c, s)
    zero = torch.zeros_like(sh)
    if z_up:
        return zero, zero, sh, wh
    return zero, sh, zero, wh


def yaw_quat(
    q: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tensor:
    """``g_y`` (w >= 0) of every quaternion, in the layout of ``q``."""
    c, s = yaw_cs(q, r, head, z_up, scalar_first)
    x, y, z, w = _yaw_parts(c, s, z_up)
    return _pack(x, y, z, w, scalar_first)


def _canonical(c: Tensor, s: Tensor, g: Parts, z_up: bool) -> Parts:
    """``g_0 = g_y * g`` with ``g_y`` about +up by the angle of (c, s)."""
    wh, sh = _half(c, s)
    x, y, z, w = g
    if z_up:
        return wh * x - sh * y, wh * y + sh * x, wh * z + sh * w, wh * w - sh * z
    return wh * x + sh * z, wh * y + sh * w, wh * z - sh * x, wh * w - sh * y


def canonicalize(
    q: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tensor:
    """``g_0 = g_y * g`` of every quaternion, unit, in the layout of ``q``."""
    c, s, _n, _u, g = _yaw_frames(q, r, head, z_up, scalar_first)
    x, y, z, w = _canonical(c, s, g, z_up)
    return _pack(x, y, z, w, scalar_first)


def clearance(
    q: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tensor:
    """``atan2(|horizontal of g(r)|, |vertical of g(r)|)`` in [0, pi/2]."""
    _c, _s, nb2, u, _g = _yaw_frames(q, r, head, z_up, scalar_first)
    sing = nb2 == 0
    nb = torch.where(
        sing, torch.zeros_like(nb2), torch.sqrt(torch.where(sing, torch.ones_like(nb2), nb2))
    )
    return torch.atan2(nb, u.abs())


def multiply(a: Tensor, b: Tensor, scalar_first: bool) -> Tensor:
    """Hamilton product ``a * b`` of the normalised quaternions, broadcasting."""
    ax, ay, az, aw = unit_xyzw(a, scalar_first)
    bx, by, bz, bw = unit_xyzw(b, scalar_first)
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    w = aw * bw - ax * bx - ay * by - az * bz
    return _pack(x, y, z, w, scalar_first)


def rotate(q: Tensor, v: Tensor, scalar_first: bool) -> Tensor:
    """``v`` (..., 3) rotated by the normalised ``q`` (..., 4), broadcasting."""
    x, y, z, w = unit_xyzw(q, scalar_first)
    x, y, z, w = x.unsqueeze(-1), y.unsqueeze(-1), z.unsqueeze(-1), w.unsqueeze(-1)
    px, py, pz = rotate_parts(x, y, z, w, v[..., 0:1], v[..., 1:2], v[..., 2:3])
    return torch.cat([px, py, pz], -1)


def _yaw_rotate(c: Tensor, s: Tensor, v: Tensor, z_up: bool) -> Tensor:
    """``v`` (..., 3) rotated about +up by the angle of (c, s) (shape (..., 1)), broadcasting.

    Eagerly with no gradient to record, the components are written straight into one output
    (no temporaries: this is the memory-bound part of the work); under autograd or while
    ``torch.compile`` traces (dynamo takes no ``out=`` into a strided view; inductor fuses
    the functional form into one loop anyway), functionally.
    """
    vx, vy, vz = v[..., 0:1], v[..., 1:2], v[..., 2:3]
    grad = torch.is_grad_enabled() and (v.requires_grad or c.requires_grad or s.requires_grad)
    if grad or torch.compiler.is_compiling():
        if z_up:
            ox, oy = c * vx - s * vy, s * vx + c * vy
            return torch.cat([ox, oy, vz.expand(ox.shape)], -1)
        ox, oz = c * vx + s * vz, c * vz - s * vx
        return torch.cat([ox, vy.expand(ox.shape), oz], -1)
    shape = torch.broadcast_shapes(c.shape[:-1], v.shape[:-1])  # type: ignore[no-untyped-call]
    out = torch.empty(shape + (3,), dtype=v.dtype, device=v.device)
    o0, o1, o2 = out[..., 0:1], out[..., 1:2], out[..., 2:3]
    if z_up:
        torch.mul(vx, c, out=o0)
        o0.addcmul_(vy, s, value=-1.0)
        torch.mul(vy, c, out=o1)
        o1.addcmul_(vx, s)
        o2.copy_(vz)
    else:
        torch.mul(vx, c, out=o0)
        o0.addcmul_(vz, s)
        torch.mul(vz, c, out=o2)
        o2.addcmul_(vx, s, value=-1.0)
        o1.copy_(vy)
    return out


def to_invariant(
    q: Tensor, v: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tensor:
    """``v`` rotated by ``g_y`` of ``q``, broadcasting their batches."""
    c, s = yaw_cs(q, r, head, z_up, scalar_first)
    return _yaw_rotate(c.unsqueeze(-1), s.unsqueeze(-1), v, z_up)


def canonicalize_with_vectors(
    q: Tensor, v: Tensor, r: List[float], head: List[float], z_up: bool, scalar_first: bool
) -> Tuple[Tensor, Tensor]:
    """``g_0`` of ``q`` (T..., 4) and the vectors ``v`` (T..., J, 3) rotated by ``g_y``."""
    c, s, _n, _u, g = _yaw_frames(q, r, head, z_up, scalar_first)
    x, y, z, w = _canonical(c, s, g, z_up)
    vectors = _yaw_rotate(c[..., None, None], s[..., None, None], v, z_up)
    return _pack(x, y, z, w, scalar_first), vectors
