"""Forward kinematics of a kinematic tree in the core: one pass per frame over all joints.

Conventions (those of :class:`dirinv.Motion`): ``J`` joints, joint 0 the root
(``parents[0] == -1``), every other joint's parent before it (``0 <= parents[j] < j``);
quaternions are (x, y, z, w) and each local one is normalised. Joint ``j``'s global rotation is
``Q[j] = Q[parents[j]] * L[j]`` (``Q[0] = L[0]``) and its position
``P[j] = P[parents[j]] + Q[parents[j]](offsets[j])`` (``P[0] = root_pos``), with the frame's
``local_pos[:, j]`` in place of ``offsets[j]`` when given (BVH position channels).
"""

from __future__ import annotations

from typing import Any, Dict, NamedTuple, Optional, Tuple

import numpy as np

from . import _core
from ._batch import raise_row_error
from ._conventions import ON_INVALID, float_array, parse_choice, result_dtype

__all__ = ["ForwardKinematics", "forward_kinematics"]


class ForwardKinematics(NamedTuple):
    """The result of :func:`dirinv.forward_kinematics`.

    Attributes
    ----------
    global_quat : ndarray, shape (T, J, 4)
        Global joint rotations, unit (x, y, z, w) quaternions.
    global_positions : ndarray, shape (T, J, 3)
        Global joint positions, in the units of ``offsets`` and ``root_pos``.
    """

    global_quat: np.ndarray
    global_positions: np.ndarray


def _parents(parents: Any) -> np.ndarray:
    p = np.asarray(parents)
    if p.ndim != 1 or p.dtype.kind not in "iu":
        raise ValueError(
            f"`parents` must be a 1-D array of integer joint indices, got dtype {p.dtype} "
            f"and shape {p.shape}."
        )
    return np.ascontiguousarray(p, dtype=np.int64)


def _shaped(x: Any, name: str, shape: Tuple[Optional[int], ...], dtype: np.dtype) -> np.ndarray:
    """``x`` as a C-contiguous ``dtype`` array of ``shape`` (None: any length), else a
    ValueError naming it."""
    a = float_array(x, name, shape[-1] or 0)
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape)):
        want = "(" + ", ".join("T" if n is None else str(n) for n in shape) + ")"
        raise ValueError(f"Expected `{name}` to have shape {want}, got {a.shape}.")
    return np.ascontiguousarray(a, dtype=dtype)


def _rows(T: int, J: int) -> Dict[str, Tuple[Tuple[int, ...], Tuple[int, ...]]]:
    """How a core row error maps back to the caller's arrays."""
    return {
        "local_quat": ((T, J), (T, J)),
        "global_quat": ((T, J), (T, J)),
        "local_pos": ((T, J), (T, J)),
        "root_pos": ((T,), (T,)),
        "offsets": ((J,), (J,)),
    }


def _inputs(
    parents: Any, offsets: Any, quat: Any, root_pos: Any, local_pos: Any, quat_name: str
) -> Tuple[np.ndarray, ...]:
    p = _parents(parents)
    J = p.shape[0]
    q = float_array(quat, quat_name, 4)
    if q.ndim != 3 or q.shape[1] != J:
        raise ValueError(
            f"Expected `{quat_name}` to have shape (T, {J}, 4) for {J} joints "
            f"(len(parents)), got {q.shape}."
        )
    T = q.shape[0]
    r = float_array(root_pos, "root_pos", 3)
    lp = None if local_pos is None else float_array(local_pos, "local_pos", 3)
    dtype = result_dtype(q, r) if lp is None else result_dtype(q, r, lp)
    q = np.ascontiguousarray(q, dtype=dtype)
    r = _shaped(r, "root_pos", (T, 3), dtype)
    off = _shaped(offsets, "offsets", (J, 3), dtype)
    lp = None if lp is None else _shaped(lp, "local_pos", (T, J, 3), dtype)
    return p, off, q, r, lp  # type: ignore[return-value]


def forward_kinematics(
    local_quat: Any,
    parents: Any,
    offsets: Any,
    root_pos: Any,
    *,
    local_pos: Any = None,
    on_invalid: str = "raise",
) -> ForwardKinematics:
    """Global joint rotations and positions of a kinematic tree, one pass per frame in the core.

    Joint ``j``'s global rotation is ``Q[j] = Q[parents[j]] * L[j]`` (apply the local rotation,
    then the parent's) and its position ``P[j] = P[parents[j]] + Q[parents[j]](offsets[j])``;
    the root (joint 0) is at ``root_pos`` with rotation ``L[0]``. This is what
    :meth:`dirinv.Motion.global_quat` and :meth:`dirinv.Motion.global_positions` compute.

    Parameters
    ----------
    local_quat : array_like, shape (T, J, 4)
        Joint rotations relative to the parent, (x, y, z, w), need not be unit (each is
        normalised); ``local_quat[:, 0]`` is the root's world rotation.
    parents : array_like of int, shape (J,)
        ``parents[0] == -1``, ``0 <= parents[j] < j`` for the others (parents first).
    offsets : array_like, shape (J, 3)
        Each joint's translation in its parent's frame (``offsets[0]`` is not used).
    root_pos : array_like, shape (T, 3)
        World position of the root in every frame.
    local_pos : array_like, shape (T, J, 3), optional, keyword-only
        Per-frame joint translations replacing ``offsets`` (BVH position channels).
    on_invalid : {"raise", "nan"}, keyword-only
        A zero-norm or non-finite quaternion, or a non-finite position, raises ``ValueError``
        naming its row ("raise", e.g. ``local_quat[12, 3]``), or makes NaN every output that
        depends on it in its frame ("nan": the joint's rotation and its descendants'
        rotations and positions).

    Returns
    -------
    ForwardKinematics
        ``(global_quat (T, J, 4), global_positions (T, J, 3))``, a named tuple; float32 only
        when every input (``offsets`` aside) is float32.

    Raises
    ------
    ValueError
        Shapes that do not fit, ``parents`` out of order or out of range, a bad row (see
        ``on_invalid``), non-finite ``offsets``.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]   # 90 deg about +Z
    >>> lq = np.array([[z90, [0.0, 0, 0, 1], [0.0, 0, 0, 1]]])    # one frame, 3 joints
    >>> fk = dirinv.forward_kinematics(lq, [-1, 0, 1], [[0, 0, 0], [1, 0, 0], [1, 0, 0]],
    ...                                [[0.0, 0, 0]])
    >>> np.round(fk.global_positions[0], 12).tolist()   # the chain turned onto +Y
    [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]]
    >>> fk.global_quat.shape
    (1, 3, 4)
    """
    policy = parse_choice(on_invalid, "on_invalid", ON_INVALID)
    p, off, q, r, lp = _inputs(parents, offsets, local_quat, root_pos, local_pos, "local_quat")
    T, J = q.shape[:2]
    gq = np.empty((T, J, 4), q.dtype)
    pos = np.empty((T, J, 3), q.dtype)
    try:
        _core.forward_kinematics(p, off, q, r, lp, gq, pos, policy)
    except _core.RowError as e:
        raise_row_error(e, _rows(T, J))
    return ForwardKinematics(gq, pos)


def global_quat(local_quat: np.ndarray, parents: Any, offsets: Any) -> np.ndarray:
    """Global rotations only, (T, J, 4) in the dtype of ``local_quat`` (a Motion's own arrays,
    already checked; a bad row raises ``ValueError`` naming it)."""
    p = _parents(parents)
    q = np.ascontiguousarray(float_array(local_quat, "local_quat", 4))
    off = np.ascontiguousarray(offsets, dtype=q.dtype)
    out = np.empty(q.shape, q.dtype)
    try:
        _core.global_quat(p, off, q, out)
    except _core.RowError as e:
        raise_row_error(e, _rows(*q.shape[:2]))
    return out


def global_positions(
    global_quat: Any, parents: Any, offsets: Any, root_pos: Any, local_pos: Any = None
) -> np.ndarray:
    """Positions (T, J, 3) from global rotations already computed (each normalised), as in
    :func:`forward_kinematics`; dtype float32 only when every input is float32."""
    p, off, q, r, lp = _inputs(parents, offsets, global_quat, root_pos, local_pos, "global_quat")
    out = np.empty(q.shape[:2] + (3,), q.dtype)
    try:
        _core.global_positions(p, off, q, r, lp, out)
    except _core.RowError as e:
        raise_row_error(e, _rows(*q.shape[:2]))
    return out
