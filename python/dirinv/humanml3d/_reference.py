"""The NumPy reference of HumanML3D's 263-dim features, against which the Rust path is tested.

The library never calls this module: :func:`dirinv.humanml3d.features` runs the Rust core
(``_core.hml3d_legacy``, ``hml3d_prepare``, ``hml3d_assemble``), and
``tests/test_humanml3d.py`` checks it against :func:`features64` here, on every mode. What both
need (the layout, rotations about +Y, the skeleton) is in :mod:`._layout` and
:mod:`._skeleton`.

``mode="legacy"`` is HumanML3D's ``process_file``, vectorised over frames, with its steps
exactly as its code does them: uniform skeleton, floor, XZ origin, initial facing +Z from the
across vector of frame 0, foot contacts, root yaw from the Gaussian-smoothed forward direction
of its inverse kinematics (with its across vector quirk and the root of frame 0 set to the
identity), then the 263 features. The yaw-dependent half (:func:`assemble`) is shared with
``mode="dim"``, which only swaps the yaw (:func:`dirinv.humanml3d._dim.dim_place`).
"""

from __future__ import annotations

import numpy as np

from ._dim import dim_place
from ._layout import WIDTH, rotate_y, yaw_matrices
from ._skeleton import (
    F64,
    FACE_JOINTS,
    FEET_LEFT,
    FEET_RIGHT,
    PARENTS,
    RAW_OFFSETS,
    ROTATION_PARENT,
    TARGET_LENGTHS,
    gaussian_smooth,
    uniform_skeleton,
)

_PAR = np.array(PARENTS[1:])
_RPAR = np.array(ROTATION_PARENT[1:])
_EPS = 1e-12


def prepare(joints: F64, lengths: F64 = TARGET_LENGTHS) -> F64:
    """Uniform skeleton (bone ``lengths``), on the floor (lowest joint of the clip at y = 0),
    root XZ of frame 0 at the origin."""
    pos = uniform_skeleton(joints, lengths)
    pos[..., 1] -= pos[..., 1].min()
    pos[..., [0, 2]] -= pos[0, 0, [0, 2]]
    return pos


def facing_angle(across: F64) -> F64:
    """Yaw (radians, about +Y) turning the forward ``cross(+Y, across)`` onto +Z; 0 where the
    across vector is vertical or zero (HumanML3D: NaN)."""
    # forward = (a_z, 0, -a_x); the yaw taking (f_x, 0, f_z) to +Z is atan2(-f_x, f_z).
    return yaw_to_z(across[..., 2], -across[..., 0])


def yaw_to_z(fx: F64, fz: F64) -> F64:
    """Yaw about +Y turning the horizontal direction (fx, 0, fz) onto +Z; 0 if it is zero."""
    ok = np.hypot(fx, fz) > _EPS
    return np.asarray(np.where(ok, np.arctan2(-fx, np.where(ok, fz, 1.0)), 0.0), dtype=np.float64)


def _unit(v: F64) -> F64:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.asarray(np.where(n > _EPS, v / np.where(n > _EPS, n, 1.0), 0.0), dtype=np.float64)


def initial_angle(pos: F64) -> float:
    """HumanML3D's initial facing: the across vector of frame 0, hips then shoulders."""
    r_hip, l_hip, r_sh, l_sh = FACE_JOINTS
    p = pos[0]
    return float(facing_angle(_unit((p[r_hip] - p[l_hip]) + (p[r_sh] - p[l_sh]))))


def legacy_yaw(glob: F64) -> F64:
    """Root yaw per frame of HumanML3D's inverse kinematics (``smooth_forward=True``).

    Its across vector is ``(l_hip - r_hip) + (r_shoulder - l_shoulder)`` (the indices are
    unpacked in a different order there than in the initial facing: the hips enter reversed),
    normalised; forward ``cross(+Y, across)`` is smoothed (sigma 20 frames, edges repeated) and
    the yaw taking it to +Z is the root rotation; frame 0's is the identity.
    """
    r_hip, l_hip, r_sh, l_sh = FACE_JOINTS
    across = _unit((glob[:, l_hip] - glob[:, r_hip]) + (glob[:, r_sh] - glob[:, l_sh]))
    fwd = np.stack([across[:, 2], -across[:, 0]], axis=-1)  # (f_x, f_z)
    fwd = gaussian_smooth(fwd)
    phi = yaw_to_z(fwd[:, 0], fwd[:, 1])
    phi[0] = 0.0
    return np.asarray(phi, dtype=np.float64)


def bone_rotations(glob: F64) -> F64:
    """(T, 21, 3, 3): per bone, the smallest rotation taking its rest axis to its direction
    (HumanML3D's ``qbetween``); a reversed bone gets a half turn about an axis normal to its
    rest axis, a zero-length one the identity."""
    u = RAW_OFFSETS[1:]
    v = _unit(glob[:, 1:] - glob[:, _PAR])
    k = np.cross(u, v)
    c = np.einsum("jk,tjk->tj", u, v)
    zero = np.linalg.norm(v, axis=-1) == 0
    c = np.where(zero, 1.0, c)
    denom = 1.0 + c
    flip = denom < 1e-9
    eye = np.eye(3)
    kx = np.zeros(k.shape + (3,))
    kx[..., 0, 1], kx[..., 0, 2], kx[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    kx[..., 1, 0], kx[..., 2, 0], kx[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    safe = np.where(flip, 1.0, denom)[..., None, None]
    w = c[..., None, None] * eye + kx + k[..., :, None] * k[..., None, :] / safe
    if flip.any():
        a = _unit(np.cross(u, np.ones(3)))  # normal to every coordinate axis
        half = 2.0 * a[:, :, None] * a[:, None, :] - eye
        w = np.where(flip[..., None, None], np.broadcast_to(half, w.shape), w)
    return np.asarray(w, dtype=np.float64)


def assemble(glob: F64, phi: F64, feet_threshold: float, fold: bool) -> F64:
    """The (T - 1, 263) vectors of globally placed joints ``glob`` (T, 22, 3) under root yaws
    ``phi`` (T,) (radians about +Y turning the body to face +Z). ``fold``: HumanML3D's yaw
    rate ``arcsin(sin(dphi / 2))``; else the plain half difference ``dphi / 2``."""
    t = len(glob)
    out = np.empty((t - 1, WIDTH), dtype=np.float64)
    half = 0.5 * np.diff(phi)
    out[:, 0] = np.arcsin(np.sin(half)) if fold else half
    step = glob[1:] - glob[:-1]
    out[:, 1:3] = rotate_y(phi[1:], step[:, 0])[:, [0, 2]]
    out[:, 3] = glob[:-1, 0, 1]
    rel = glob[:-1, 1:] - glob[:-1, :1] * np.array([1.0, 0.0, 1.0])
    out[:, 4:67] = rotate_y(phi[:-1, None], rel).reshape(t - 1, 63)
    w = bone_rotations(glob[:-1])
    r = np.concatenate([yaw_matrices(phi[:-1])[:, None], w], axis=1)[:, _RPAR]
    local = np.einsum("tjki,tjkl->tjil", r, w[..., :2])  # R_parent^T W, first two columns
    out[:, 67:193] = local.transpose(0, 1, 3, 2).reshape(t - 1, 126)
    out[:, 193:259] = rotate_y(phi[:-1, None], step).reshape(t - 1, 66)
    sq = (step**2).sum(axis=-1)
    out[:, 259:261] = sq[:, list(FEET_LEFT)] < feet_threshold
    out[:, 261:263] = sq[:, list(FEET_RIGHT)] < feet_threshold
    return out


def legacy_features(joints: F64, feet_threshold: float, lengths: F64 = TARGET_LENGTHS) -> F64:
    """HumanML3D's ``process_file`` vectors, (T - 1, 263), float64."""
    pos = prepare(joints, lengths)
    glob = rotate_y(np.float64(initial_angle(pos)), pos)
    return assemble(glob, legacy_yaw(glob), feet_threshold, fold=True)


def features64(joints: F64, mode: str, feet_threshold: float, lengths: F64 = TARGET_LENGTHS) -> F64:
    """The (T - 1, 263) float64 vectors of checked float64 joints (T, 22, 3) in ``mode``
    ("legacy" or "dim"), in NumPy: what ``dirinv.humanml3d._api._features64`` computes in Rust.

    >>> import numpy as np
    >>> from dirinv.humanml3d import _api
    >>> j = np.cumsum(np.random.default_rng(0).normal(scale=0.1, size=(30, 22, 3)), axis=0)
    >>> bool(np.allclose(features64(j, "dim", 0.002), _api._features64(j, "dim", 0.002)))
    True
    """
    if mode == "legacy":
        return legacy_features(joints, feet_threshold, lengths)
    glob, phi, _ = dim_place(prepare(joints, lengths))
    return assemble(glob, phi, feet_threshold, fold=False)
