"""HumanML3D's 22-joint skeleton (SMPL order) and its uniform-skeleton retargeting.

The kinematic tree, the unit "raw offset" axes and the joint indices are HumanML3D's
(``paramUtil.py``, ``motion_representation.ipynb``, MIT licence, Chuan Guo 2022); the target
bone lengths are those of its target skeleton (clip ``000021``), read off the published clip
``012314`` (already on that skeleton: every bone keeps its length there to 2e-6 m).
"""

from __future__ import annotations

from typing import Tuple

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

#: Number of joints HumanML3D uses (SMPL's first 22: body without hands).
NUM_JOINTS = 22
#: Joint names in SMPL order.
JOINT_NAMES: Tuple[str, ...] = (
    "pelvis", "l_hip", "r_hip", "spine1", "l_knee", "r_knee", "spine2", "l_ankle", "r_ankle",
    "spine3", "l_foot", "r_foot", "neck", "l_collar", "r_collar", "head", "l_shoulder",
    "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist",
)  # fmt: skip
#: HumanML3D's kinematic chains (``t2m_kinematic_chain``): right leg, left leg, spine, arms.
CHAINS: Tuple[Tuple[int, ...], ...] = (
    (0, 2, 5, 8, 11),
    (0, 1, 4, 7, 10),
    (0, 3, 6, 9, 12, 15),
    (9, 14, 17, 19, 21),
    (9, 13, 16, 18, 20),
)
#: Parent of every joint (-1 for the pelvis), from the chains.
PARENTS: Tuple[int, ...] = (
    -1,
    0,
    0,
    0,
    1,
    2,
    3,
    4,
    5,
    6,
    7,
    8,
    9,
    9,
    9,
    12,
    13,
    14,
    16,
    17,
    18,
    19,
)
#: Joints whose rotation HumanML3D's inverse kinematics takes relative to the root's yaw,
#: not to their parent: the first joint of every chain (so the collars too, not spine3).
ROOT_RELATIVE: Tuple[int, ...] = tuple(c[1] for c in CHAINS)
#: Parent frame of each joint's local rotation: 0 = the root yaw, else the parent joint.
ROTATION_PARENT: Tuple[int, ...] = tuple(
    0 if j in ROOT_RELATIVE else PARENTS[j] for j in range(NUM_JOINTS)
)
#: Unit rest direction of each bone from its parent (``t2m_raw_offsets``).
RAW_OFFSETS: F64 = np.array(
    [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0],
     [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0],
     [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
     [0, -1, 0]],
    dtype=np.float64,
)  # fmt: skip
#: Bone lengths of HumanML3D's target skeleton, metres (joint j's bone from its parent).
TARGET_LENGTHS: F64 = np.array(
    [0.0, 0.10307397, 0.10988336, 0.13156823, 0.39362319, 0.39018822, 0.14319022,
     0.43243300, 0.42564340, 0.05736474, 0.14338179, 0.14941905, 0.21936005, 0.13748679,
     0.14338281, 0.10303921, 0.13161396, 0.12298439, 0.25683990, 0.26309186, 0.26601182,
     0.26987629],
    dtype=np.float64,
)  # fmt: skip
#: The two bones whose lengths give the scale ratio (right thigh and shin: ``l_idx1, l_idx2``).
LEG_BONES: Tuple[int, int] = (5, 8)
#: Foot joints of the contact labels: left (ankle, foot), right (ankle, foot).
FEET_LEFT: Tuple[int, int] = (7, 10)
FEET_RIGHT: Tuple[int, int] = (8, 11)
#: Joints of the initial facing: right hip, left hip, right shoulder, left shoulder.
FACE_JOINTS: Tuple[int, int, int, int] = (2, 1, 17, 16)
#: Standard deviation, in frames, of HumanML3D's Gaussian smoothing of the forward direction.
SMOOTH_SIGMA = 20.0
#: Child joints in an order where every parent comes first (the pelvis excluded).
_TOPO = tuple(range(1, NUM_JOINTS))  # SMPL order already lists parents before children
_PAR = np.array(PARENTS[1:])


def bone_lengths(joints: F64) -> F64:
    """Length of every bone, (..., 22): 0 for the pelvis."""
    out = np.zeros(joints.shape[:-1], dtype=np.float64)
    out[..., 1:] = np.linalg.norm(joints[..., 1:, :] - joints[..., _PAR, :], axis=-1)
    return out


def uniform_skeleton(joints: F64, lengths: F64 = TARGET_LENGTHS) -> F64:
    """HumanML3D's ``uniform_skeleton``: the clip on the target skeleton.

    Root positions are scaled by the ratio of target to source leg length (right thigh plus
    shin on frame 0); every bone keeps its direction and takes the target length. This is
    what HumanML3D's inverse-then-forward kinematics amount to, computed directly (so an
    exactly reversed bone, where its quaternion between the rest and bone axes is 0/0, comes
    out right instead of NaN). A zero-length bone keeps its rest axis.

    Parameters
    ----------
    joints : ndarray, shape (T, 22, 3), float64
    lengths : ndarray, shape (22,), float64
        Target bone lengths (default HumanML3D's, :data:`TARGET_LENGTHS`).

    Returns
    -------
    ndarray, shape (T, 22, 3), float64
    """
    src = bone_lengths(joints[0])
    leg = float(src[LEG_BONES[0]] + src[LEG_BONES[1]])
    if not leg > 0.0:
        raise ValueError("the right leg (hip, knee, ankle) of frame 0 has zero length")
    scale = float(lengths[LEG_BONES[0]] + lengths[LEG_BONES[1]]) / leg
    bones = joints[:, 1:] - joints[:, _PAR]
    norm = np.linalg.norm(bones, axis=-1, keepdims=True)
    ok = norm > 0
    unit = np.where(ok, bones / np.where(ok, norm, 1.0), RAW_OFFSETS[1:])
    step = unit * lengths[1:, None]
    out = np.empty_like(joints)
    out[:, 0] = joints[:, 0] * scale
    for j in _TOPO:
        out[:, j] = out[:, PARENTS[j]] + step[:, j - 1]
    return out


def gaussian_kernel(sigma: float) -> F64:
    """SciPy's ``gaussian_filter1d`` kernel: radius ``int(4 sigma + 0.5)``, sums to 1.

    >>> k = gaussian_kernel(20.0)
    >>> len(k), round(float(k.sum()), 12)
    (161, 1.0)
    """
    radius = int(4.0 * sigma + 0.5)
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    w = np.exp(-0.5 * (x / sigma) ** 2)
    return np.asarray(w / w.sum(), dtype=np.float64)


def gaussian_smooth(x: F64, sigma: float = SMOOTH_SIGMA) -> F64:
    """Gaussian smoothing along axis 0 with edge values repeated (SciPy's ``mode='nearest'``).

    Parameters
    ----------
    x : ndarray, shape (T, ...), float64
    sigma : float
        Standard deviation in samples.

    Returns
    -------
    ndarray, same shape

    Examples
    --------
    >>> import numpy as np
    >>> gaussian_smooth(np.ones(5), 2.0)
    array([1., 1., 1., 1., 1.])
    """
    k = gaussian_kernel(sigma)
    r = len(k) // 2
    flat = x.reshape(len(x), -1)
    padded = np.pad(flat, ((r, r), (0, 0)), mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(padded, len(k), axis=0)
    return np.asarray(win @ k, dtype=np.float64).reshape(x.shape)
