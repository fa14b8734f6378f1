"""Synthetic clips for the feature, reconstruction and rotation tests.

Random skeletons with smooth random motion carry most of those tests, so that they do not
depend on the file readers; the shared DeepMimic clips come from ``dirinv.read_deepmimic``.
"""

from __future__ import annotations

import numpy as np

import dirinv
from dirinv import Motion


def axis_angle_quat(axis_angle: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 4) unit quaternions (x, y, z, w)."""
    angle = np.linalg.norm(axis_angle, axis=-1, keepdims=True)
    safe = np.where(angle == 0, 1.0, angle)
    xyz = np.where(angle == 0, 0.0, axis_angle / safe * np.sin(angle / 2))
    return np.concatenate([xyz, np.cos(angle / 2)], axis=-1)


def yaw_quat_about(phi, up: str) -> np.ndarray:
    phi = np.asarray(phi, dtype=np.float64)
    q = np.zeros(phi.shape + (4,))
    q[..., 1 if up == "y" else 2] = np.sin(phi / 2)
    q[..., 3] = np.cos(phi / 2)
    return q


def smooth(rng: np.random.Generator, T: int, dims: int, amp: float, waves: int = 3):
    """Sum of a few random sinusoids over T frames: a smooth (T, dims) signal."""
    t = np.linspace(0, 1, T)[:, None]
    out = np.zeros((T, dims))
    for _ in range(waves):
        f = rng.uniform(0.3, 3.0, dims)
        ph = rng.uniform(0, 2 * np.pi, dims)
        out += rng.uniform(0.3, 1.0, dims) * np.sin(2 * np.pi * f * t + ph)
    return amp * out / waves


def synthetic_motion(
    seed: int = 0, T: int = 120, J: int = 9, up: str = "y", tilt: float = 0.5, turns: float = 3.0
) -> Motion:
    """A random skeleton with smooth random motion: the root walks a curve, turns about the
    vertical by up to ``turns`` radians, tilts by up to ``tilt`` radians."""
    rng = np.random.default_rng(seed)
    parents = [-1] + [int(rng.integers(0, j)) for j in range(1, J)]
    offsets = rng.normal(scale=0.3, size=(J, 3))
    offsets[0] = 0
    ui = 1 if up == "y" else 2
    local = axis_angle_quat(smooth(rng, T, 3 * J, 0.8).reshape(T, J, 3))
    tilt_aa = smooth(rng, T, 3, tilt)
    tilt_aa[:, ui] = 0
    yaw = np.cumsum(smooth(rng, T, 1, 1.0)[:, 0]) * turns / T * 4
    root = dirinv.multiply(yaw_quat_about(yaw, up), axis_angle_quat(tilt_aa))
    local[:, 0] = root
    pos = np.cumsum(smooth(rng, T, 3, 0.05), axis=0)
    pos[:, ui] = 1.0 + smooth(rng, T, 1, 0.1)[:, 0]
    facing = (1.0, 0.0, 0.0)
    lateral = (0.0, 0.0, 1.0) if up == "y" else (0.0, -1.0, 0.0)
    return Motion(
        [f"j{j}" for j in range(J)], parents, offsets, 1 / 30, up, pos, local,
        facing=facing, lateral=lateral, name=f"synthetic{seed}",
    )  # fmt: skip


def rotated_about_vertical(m: Motion, phi: float, shift=(0.0, 0.0, 0.0)) -> Motion:
    """The whole clip turned by ``phi`` about the vertical through the origin, then shifted
    horizontally."""
    r = yaw_quat_about(phi, m.up)
    lq = m.local_quat.copy()
    lq[:, 0] = dirinv.multiply(r, m.local_quat[:, 0]).astype(lq.dtype)
    pos = dirinv.rotate(r, np.asarray(m.root_pos, dtype=np.float64))
    shift = np.array(shift, dtype=np.float64)
    shift[1 if m.up == "y" else 2] = 0
    pos = (pos + shift).astype(m.root_pos.dtype)
    return Motion(
        m.joint_names, m.parents, m.offsets, m.frame_time, m.up, pos, lq,
        facing=m.facing, lateral=m.lateral, name=m.name,
    )  # fmt: skip


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    """q ~ -q: |dot| = 1 for unit quaternions."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return bool(np.all(1 - np.abs(np.sum(a * b, axis=-1)) <= atol))


def unit_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random unit quaternions (x, y, z, w), shape (n, 4)."""
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
