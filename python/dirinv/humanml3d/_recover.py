"""Joint positions back from HumanML3D vectors (its ``recover_from_ric``), vectorised."""

from __future__ import annotations

import numpy as np

from ._layout import rotate_y
from ._skeleton import F64


def recover_positions(vecs: F64) -> F64:
    """(..., T, 263) -> (..., T, 22, 3): root yaw integrated from its rate (frame 0 faces +Z),
    root XZ from the velocities (frame 0 at the origin), root height as given, the other joints
    from the rotation-invariant coordinates turned back by the root yaw.

    >>> import numpy as np
    >>> recover_positions(np.zeros((4, 263))).shape
    (4, 22, 3)
    """
    rate = vecs[..., 0]
    half = np.zeros_like(rate)
    half[..., 1:] = np.cumsum(rate[..., :-1], axis=-1)
    phi = -2.0 * half  # the inverse of the root yaw, about +Y
    root = np.zeros(vecs.shape[:-1] + (3,))
    step = np.zeros_like(root)
    step[..., 1:, 0] = vecs[..., :-1, 1]
    step[..., 1:, 2] = vecs[..., :-1, 2]
    root = np.cumsum(rotate_y(phi, step), axis=-2)
    root[..., 1] = vecs[..., 3]
    ric = vecs[..., 4:67].reshape(vecs.shape[:-1] + (21, 3))
    joints = rotate_y(phi[..., None], ric)
    joints[..., 0] += root[..., None, 0]
    joints[..., 2] += root[..., None, 2]
    return np.concatenate([root[..., None, :], joints], axis=-2)
