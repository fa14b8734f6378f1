"""Pure-NumPy reference of dirinv's functions, written from the math for reading, not speed.

Every Rust path of dirinv is cross-tested against these. They follow the same conventions
(see :mod:`dirinv._yaw`) but compute in float64 with plain NumPy broadcasting, heading
angles with ``arctan2`` and the wrap to (-pi, pi] explicitly.

Examples
--------
>>> import numpy as np
>>> from dirinv import reference
>>> q = [0.0, np.sin(0.25), 0.0, np.cos(0.25)]
>>> round(float(reference.yaw_angle(q)), 6)
-0.5
"""

from __future__ import annotations

from typing import Any, Tuple

import numpy as np

__all__ = [
    "heading",
    "yaw_angle",
    "yaw_quat",
    "canonicalize",
    "clearance",
    "rotate",
    "multiply",
    "to_invariant",
    "forward_kinematics",
    "up_in_root",
    "fibonacci_sphere",
    "grid_direction",
    "hull_direction",
]


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def parse_up(up: Any) -> str:
    """ "y" or "z" (case-insensitive, an optional "+"); ``ValueError`` otherwise.

    The reference parses its conventions itself, so that a parsing bug of the package cannot
    hide in both the code and its check.
    """
    key = up.strip().lower().lstrip("+") if isinstance(up, str) else None
    if key not in ("y", "z"):
        raise ValueError(f"`up` must be 'y' or 'z', got {up!r}.")
    return key


def parse_direction(direction: Any) -> np.ndarray:
    """A signed axis name ("x", "-z", "+y") or a non-zero 3-vector, as a float64 unit vector."""
    if isinstance(direction, str):
        key = direction.strip().lower()
        sign = -1.0 if key[:1] == "-" else 1.0
        if key[:1] in ("+", "-"):
            key = key[1:]
        if key not in _AXES:
            raise ValueError(f"unknown direction {direction!r}")
        res: np.ndarray = sign * np.array(_AXES[key]) + 0.0
        return res
    v = np.asarray(direction, dtype=np.float64)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.any(v):
        raise ValueError(f"direction must be a finite non-zero 3-vector, got {direction!r}")
    v = v / np.max(np.abs(v))
    unit: np.ndarray = v / np.linalg.norm(v)
    return unit


def _xyzw(quat: Any, scalar_first: bool) -> np.ndarray:
    """Unit quaternions in (x, y, z, w) order, float64."""
    q = np.asarray(quat, dtype=np.float64)
    if scalar_first:
        q = q[..., [1, 2, 3, 0]]
    # Divide by the largest magnitude first so tiny or huge quaternions do not under/overflow.
    q = q / np.max(np.abs(q), axis=-1, keepdims=True)
    unit: np.ndarray = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return unit


def _layout(q_xyzw: np.ndarray, scalar_first: bool) -> np.ndarray:
    return q_xyzw[..., [3, 0, 1, 2]] if scalar_first else q_xyzw


def _rotate_xyzw(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v' = v + 2 w (u x v) + 2 u x (u x v) for unit q = (u, w)."""
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    res: np.ndarray = v + w * t + np.cross(u, t)
    return res


def _hamilton(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def heading(v: Any, up: str = "y") -> np.ndarray:
    """Angle about +up from world +X to the horizontal part of ``v``.

    Y-up: ``atan2(-v_z, v_x)``; Z-up: ``atan2(v_y, v_x)``; 0 for a vertical ``v``.
    """
    v = np.asarray(v, dtype=np.float64)
    angle: np.ndarray
    if parse_up(up) == "y":
        angle = np.arctan2(-v[..., 2], v[..., 0])
    else:
        angle = np.arctan2(v[..., 1], v[..., 0])
    res: np.ndarray = angle
    return res


def _horizontal_norm(v: np.ndarray, up: str) -> np.ndarray:
    h = (0, 2) if up == "y" else (0, 1)
    norm: np.ndarray = np.hypot(v[..., h[0]], v[..., h[1]])
    return norm


def _wrap(a: np.ndarray) -> np.ndarray:
    """Wrap angles to (-pi, pi]."""
    res: np.ndarray = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return res


def yaw_angle(
    quat: Any, direction: Any = "x", *, up: str = "y", scalar_first: bool = False
) -> np.ndarray:
    """theta = wrap(heading(r) - heading(g(r))), 0 where g(r) is vertical."""
    up = parse_up(up)
    r = parse_direction(direction)
    rp = _rotate_xyzw(_xyzw(quat, scalar_first), r)
    theta = _wrap(heading(r, up) - heading(rp, up))
    return np.where(_horizontal_norm(rp, up) == 0.0, 0.0, theta)


def yaw_quat(
    quat: Any, direction: Any = "x", *, up: str = "y", scalar_first: bool = False
) -> np.ndarray:
    """g_y: rotation about +up by yaw_angle, w >= 0, in the input's layout."""
    up = parse_up(up)
    half = 0.5 * yaw_angle(quat, direction, up=up, scalar_first=scalar_first)
    zero = np.zeros_like(half)
    if up == "y":
        q = np.stack([zero, np.sin(half), zero, np.cos(half)], axis=-1)
    else:
        q = np.stack([zero, zero, np.sin(half), np.cos(half)], axis=-1)
    return _layout(q, scalar_first)


def canonicalize(
    quat: Any, direction: Any = "x", *, up: str = "y", scalar_first: bool = False
) -> np.ndarray:
    """g_0 = g_y * g, in the input's layout."""
    gy = _xyzw(yaw_quat(quat, direction, up=up, scalar_first=scalar_first), scalar_first)
    return _layout(_hamilton(gy, _xyzw(quat, scalar_first)), scalar_first)


def clearance(
    quat: Any, direction: Any = "x", *, up: str = "y", scalar_first: bool = False
) -> np.ndarray:
    """``arccos(|g(r) . up|)``, evaluated as ``atan2(|horizontal|, |vertical|)``."""
    up = parse_up(up)
    r = parse_direction(direction)
    rp = _rotate_xyzw(_xyzw(quat, scalar_first), r)
    vertical = rp[..., 1] if up == "y" else rp[..., 2]
    angle: np.ndarray = np.arctan2(_horizontal_norm(rp, up), np.abs(vertical))
    return angle


def rotate(quat: Any, vectors: Any, *, scalar_first: bool = False) -> np.ndarray:
    """Vectors rotated by unit quaternions, NumPy broadcasting of the batches."""
    return _rotate_xyzw(_xyzw(quat, scalar_first), np.asarray(vectors, dtype=np.float64))


def multiply(a: Any, b: Any, *, scalar_first: bool = False) -> np.ndarray:
    """a * b of the normalised inputs, in the inputs' layout."""
    return _layout(_hamilton(_xyzw(a, scalar_first), _xyzw(b, scalar_first)), scalar_first)


def to_invariant(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: str = "y",
    scalar_first: bool = False,
) -> np.ndarray:
    """Vectors rotated by g_y of quat."""
    gy = yaw_quat(quat, direction, up=up, scalar_first=scalar_first)
    return rotate(gy, vectors, scalar_first=scalar_first)


# ----------------------------------------------------------------------------- search


def up_in_root(quat: Any, *, up: str = "y", scalar_first: bool = False) -> np.ndarray:
    """p_t = g_t^{-1}(up): the world vertical seen from the root, shape (..., 3)."""
    q = _xyzw(quat, scalar_first)
    conj = q * np.array([-1.0, -1.0, -1.0, 1.0])
    u = np.array([0.0, 1.0, 0.0]) if parse_up(up) == "y" else np.array([0.0, 0.0, 1.0])
    return _rotate_xyzw(conj, u)


def fibonacci_sphere(n: int) -> np.ndarray:
    """The symmetric spherical Fibonacci lattice of :func:`dirinv.fibonacci_sphere`.

    Upper half i < ceil(n/2): z = 1 - (2i+1)/n, phi = 2 pi frac(i psi); lower half mirrored.
    (Here with NumPy's sin/cos, so equal to dirinv's points to about 1e-16.)
    """
    h = (n + 1) // 2
    i = np.arange(h, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / n
    rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = 2.0 * np.pi * np.modf(i * 0.6180339887498949)[0]
    upper = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
    lower = -upper[: n - h][::-1]
    return np.concatenate([upper, lower]) if n else np.zeros((0, 3))


def _worst(p: np.ndarray, r: np.ndarray) -> Tuple[float, int, float]:
    """(``max_t |r . p_t|``, lowest t attaining it, clearance at that frame)."""
    d = np.abs(p @ r)
    t = int(np.argmax(d))
    clearance = float(np.arctan2(np.linalg.norm(np.cross(r, p[t])), d[t]))
    return float(d[t]), t, clearance


def grid_direction(
    quat: Any,
    samples: int = 4096,
    *,
    up: str = "y",
    scalar_first: bool = False,
    lattice: Any = None,
    block: int = 64,
) -> Tuple[int, np.ndarray, float, int, float]:
    """Algorithm 1 of Ma et al. (2019), plainly: score every lattice direction by its worst
    frame, ``max_t |r . p_t|``, and keep the lowest score (ties: lowest index).

    Returns ``(index, direction, max_dot, worst_frame, clearance)``. ``lattice`` replaces
    :func:`fibonacci_sphere` (e.g. dirinv's own points); ``block`` candidates are scored per
    matrix product to bound memory.
    """
    p = up_in_root(np.asarray(quat).reshape(-1, 4), up=up, scalar_first=scalar_first)
    dirs = fibonacci_sphere(samples) if lattice is None else np.asarray(lattice, np.float64)
    scores = np.empty(len(dirs))
    for s in range(0, len(dirs), block):
        scores[s : s + block] = np.abs(p @ dirs[s : s + block].T).max(axis=0)
    i = int(np.argmin(scores))  # first minimum: ties go to the lowest index
    m, t, c = _worst(p, dirs[i])
    return i, dirs[i], m, t, c


def hull_direction(
    quat: Any, *, up: str = "y", scalar_first: bool = False, points: Any = None
) -> Tuple[np.ndarray, float, int, float]:
    """The exact optimum through scipy.spatial.ConvexHull (Qhull) of {+-p_t}.

    ``max_t |r . p_t|`` is the support function of ``K = conv{+-p_t}``; its minimum over unit r is
    the distance from the origin to K's nearest facet, attained at that facet's normal.
    Returns ``(direction, max_dot, worst_frame, clearance)``. Needs scipy; the clip must not
    be degenerate (all p_t on one great circle or on one line). ``points`` gives p_t directly.
    """
    from scipy.spatial import ConvexHull  # optional dependency: scipy

    if points is None:
        p = up_in_root(np.asarray(quat).reshape(-1, 4), up=up, scalar_first=scalar_first)
    else:
        p = np.asarray(points, dtype=np.float64)
    hull = ConvexHull(np.concatenate([p, -p]))
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]  # n . x + offset = 0
    f = int(np.argmin(-offsets))
    r = normals[f] / np.linalg.norm(normals[f])
    m, t, c = _worst(p, r)
    return r, m, t, c


def forward_kinematics(
    local_quat: Any, parents: Any, offsets: Any, root_pos: Any, *, local_pos: Any = None
) -> Tuple[np.ndarray, np.ndarray]:
    """Global joint rotations and positions, joint by joint down the tree.

    ``Q[j] = Q[parents[j]] * L[j]`` with ``L[j]`` normalised (``Q[0] = L[0]``), and
    ``P[j] = P[parents[j]] + Q[parents[j]](offsets[j])`` (``P[0] = root_pos``), with
    ``local_pos[:, j]`` in place of ``offsets[j]`` when given. Shapes: ``local_quat`` (T, J, 4)
    (x, y, z, w), ``parents`` (J,) with ``parents[0] == -1`` and ``parents[j] < j``,
    ``offsets`` (J, 3), ``root_pos`` (T, 3), ``local_pos`` (T, J, 3). Returns
    ``(Q (T, J, 4), P (T, J, 3))`` in float64.

    >>> import numpy as np
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> q, p = forward_kinematics([[z90, [0, 0, 0, 1.0]]], [-1, 0], [[0, 0, 0], [1, 0, 0]],
    ...                           [[0.0, 0, 0]])
    >>> np.round(p[0, 1], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    lq = np.asarray(local_quat, dtype=np.float64)
    lq = lq / np.linalg.norm(lq, axis=-1, keepdims=True)
    root = np.asarray(root_pos, dtype=np.float64)
    T, J = lq.shape[:2]
    q = np.empty((T, J, 4))
    p = np.empty((T, J, 3))
    q[:, 0] = lq[:, 0]
    p[:, 0] = root
    for j in range(1, J):
        parent = int(parents[j])
        q[:, j] = _hamilton(q[:, parent], lq[:, j])
        if local_pos is None:
            offset = np.broadcast_to(np.asarray(offsets, dtype=np.float64)[j], (T, 3))
        else:
            offset = np.asarray(local_pos, dtype=np.float64)[:, j]
        p[:, j] = p[:, parent] + _rotate_xyzw(q[:, parent], offset)
    return q, p
