"""The 263-wide HumanML3D vector: its width, the slices of its groups (the table in
:mod:`dirinv.humanml3d`'s docstring), and rotations about +Y, which take vectors into the root
yaw frame every group but the root height is expressed in. Used by the real path and the NumPy
reference (:mod:`._reference`) alike.
"""

from __future__ import annotations

import numpy as np

from ._skeleton import F64

__all__ = ["LAYOUT", "WIDTH", "rotate_y", "yaw_matrices"]

#: Feature width and the layout of one vector.
WIDTH = 263
LAYOUT = {
    "root_yaw_rate": slice(0, 1),
    "root_xz_velocity": slice(1, 3),
    "root_height": slice(3, 4),
    "ric": slice(4, 67),
    "rotations": slice(67, 193),
    "local_velocity": slice(193, 259),
    "foot_contacts": slice(259, 263),
}


def rotate_y(phi: F64, v: F64) -> F64:
    """Vectors ``v`` (..., 3) rotated about +Y by ``phi`` (broadcast against ``v[..., 0]``).

    >>> import numpy as np
    >>> rotate_y(np.pi / 2, np.array([0.0, 0.0, 1.0])).round(12)  # +Z turns to +X
    array([1., 0., 0.])
    """
    c, s = np.cos(phi), np.sin(phi)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([c * x + s * z, y, c * z - s * x], axis=-1)


def yaw_matrices(phi: F64) -> F64:
    """(T, 3, 3) rotations about +Y by ``phi``."""
    c, s = np.cos(phi), np.sin(phi)
    m = np.zeros(phi.shape + (3, 3))
    m[..., 0, 0] = c
    m[..., 0, 2] = s
    m[..., 1, 1] = 1.0
    m[..., 2, 0] = -s
    m[..., 2, 2] = c
    return m
