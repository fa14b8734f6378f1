"""Rotation encodings for learning: quaternions, matrices and the continuous 6D representation.

Quaternions are (x, y, z, w) with ``scalar_first=False`` and (w, x, y, z) with
``scalar_first=True``; matrices act on column vectors (``R @ v`` = ``dirinv.rotate(q, v)``);
"sixd" is the first two columns of the matrix, ``(R00, R10, R20, R01, R11, R21)`` (Zhou et al.,
CVPR 2019), or with ``layout="rows"`` its first two rows (pytorch3d's); :func:`quat_to_tan_norm`
is ASE's ``(R[:, 0], R[:, 2])``. Every function keeps the input's dtype (float32 or float64;
other numbers become float64), works on any batch shape and names the first bad row of an
invalid input.

Conversions, named ``<from>_to_<to>``: :func:`quat_to_matrix`, :func:`matrix_to_quat`,
:func:`quat_to_sixd`, :func:`sixd_to_quat`, :func:`matrix_to_sixd`, :func:`sixd_to_matrix`,
:func:`axis_angle_to_quat`, :func:`quat_to_axis_angle` (rotation vectors: the axis scaled
by the angle in radians, as SMPL and AMASS store poses).
Quaternions coming out are unit with ``w >= 0``; 6D vectors going in need not be orthonormal
(Gram-Schmidt, as for a network's prediction).

:func:`sign_continuous` removes ``q -> -q`` flips along a time axis.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._conventions import CORE_FLOATS, float_array, from_xyzw, parse_choice, to_xyzw

__all__ = [
    "axis_angle_to_quat",
    "matrix_to_quat",
    "matrix_to_sixd",
    "quat_to_axis_angle",
    "quat_to_matrix",
    "quat_to_sixd",
    "quat_to_tan_norm",
    "sign_continuous",
    "sixd_to_matrix",
    "sixd_to_quat",
]

#: float32 or float64 arrays: every function here keeps its input's precision.
FloatArray = NDArray[np.floating[Any]]
#: The 6D layouts: the first two columns (Zhou et al., dirinv, HumanML3D, roma) or rows
#: (pytorch3d's ``matrix_to_rotation_6d``) of the matrix.
SIXD_LAYOUTS = ("columns", "rows")


def _first_bad(mask: ArrayLike) -> str:
    """The index of the first True entry of ``mask`` as text, ``"[i, j]"`` (``""`` for 0-d)."""
    mask = np.asarray(mask)
    idx = tuple(int(i) for i in np.unravel_index(int(np.argmax(mask)), mask.shape))
    return "[" + ", ".join(map(str, idx)) + "]" if idx else ""


def _check_finite(arr: FloatArray, name: str) -> None:
    """Raise ``ValueError`` naming the first non-finite row of ``arr`` (rows = last axis):
    one core pass for C-contiguous float32/float64 arrays, NumPy for the others."""
    if arr.ndim and arr.dtype in CORE_FLOATS and arr.flags.c_contiguous:
        found = _core.first_bad_row(arr, False)
        if found is not None:
            idx = np.unravel_index(found[0], arr.shape[:-1])
            where = "[" + ", ".join(str(int(i)) for i in idx) + "]" if idx else ""
            raise ValueError(f"{name}{where} is not finite (NaN or infinity).")
        return
    bad = ~np.isfinite(arr).all(axis=-1)
    if bad.any():
        raise ValueError(f"{name}{_first_bad(bad)} is not finite (NaN or infinity).")


def _matrices(matrix: Any) -> FloatArray:
    """``matrix`` as a finite float array of shape (..., 3, 3)."""
    m = np.asarray(matrix)
    if m.ndim < 2 or m.shape[-2:] != (3, 3):
        raise ValueError(f"Expected `matrix` to have shape (..., 3, 3), got {m.shape}.")
    flat: FloatArray = float_array(m.reshape(m.shape[:-2] + (9,)), "matrix", 9)
    _check_finite(flat, "matrix")
    return flat.reshape(flat.shape[:-1] + (3, 3))


def sign_continuous(quat: Any, axis: int = 0, *, scalar_first: bool = False) -> FloatArray:
    """Flip quaternions ``q -> -q`` so that consecutive ones along ``axis`` never point apart.

    ``q`` and ``-q`` are the same rotation; a network fed raw quaternions sees a jump of
    length 2 wherever a file or an algorithm switches hemispheres. The first quaternion along
    ``axis`` is put in the ``w >= 0`` hemisphere, and each next one is ``q`` or ``-q``,
    whichever has a non-negative dot product with its (already fixed) predecessor. Values
    are not normalised; only signs change.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    axis : int
        The time axis among the batch axes (not the last, component axis).
    scalar_first : bool
        Layout: (w, x, y, z) if True, (x, y, z, w) if False (only used to find ``w``).

    Returns
    -------
    ndarray, same shape and dtype as ``quat``
        ``out[t] = +-quat[t]`` with ``dot(out[t], out[t+1]) >= 0`` along ``axis``.

    Raises
    ------
    ValueError
        Wrong trailing dimension, an ``axis`` out of range, non-finite rows.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = np.array([[0, 0, 0.1, 0.995], [0, 0, -0.2, -0.98], [0, 0, 0.3, 0.954]])
    >>> dirinv.sign_continuous(q)[:, 3].tolist()
    [0.995, 0.98, 0.954]
    """
    q: FloatArray = float_array(quat, "quat", 4)
    nb = q.ndim - 1
    if nb == 0 or not -nb <= axis < nb:
        raise ValueError(
            f"`axis` = {axis} is out of range for `quat` of shape {q.shape} "
            f"({nb} batch axes; the last axis holds the components)."
        )
    _check_finite(q, "quat")
    ax = axis % nb
    if ax == 0 and q.dtype in CORE_FLOATS and q.flags.c_contiguous and q.shape[0]:
        res: FloatArray = np.empty_like(q)  # the core's one pass in memory order
        _core.sign_continuous(q, bool(scalar_first), res)
        return res
    qm = np.moveaxis(q, ax, 0)
    if qm.shape[0] == 0:
        empty: FloatArray = q.copy()
        return empty
    w = qm[0, ..., 0 if scalar_first else 3]
    first = np.where(w < 0, -1, 1).astype(np.int8)
    steps = np.where(np.einsum("...i,...i->...", qm[1:], qm[:-1]) < 0, -1, 1).astype(np.int8)
    signs = np.cumprod(np.concatenate([first[None], steps], axis=0), axis=0, dtype=np.int8)
    out = qm * signs[..., None].astype(q.dtype)
    return np.ascontiguousarray(np.moveaxis(out, 0, ax))


def quat_to_matrix(quat: Any, *, scalar_first: bool = False) -> FloatArray:
    """Rotation matrices of (normalised) quaternions.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    scalar_first : bool
        (w, x, y, z) if True, (x, y, z, w) if False.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``R`` with ``R @ v`` = ``dirinv.rotate(quat, v)``; dtype of ``quat``.

    Raises
    ------
    ValueError
        Wrong trailing dimension, zero-norm or non-finite rows (the first is named).

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> np.round(dirinv.quat_to_matrix(z90), 12).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    q: FloatArray = to_xyzw(float_array(quat, "quat", 4), scalar_first)
    _check_finite(q, "quat")
    n = np.sqrt(np.einsum("...i,...i->...", q, q))
    if (n == 0).any():
        raise ValueError(f"quat{_first_bad(n == 0)} has zero norm.")
    q = q / n[..., None]
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3), dtype=q.dtype)
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quat(matrix: Any, *, scalar_first: bool = False) -> FloatArray:
    """Unit quaternions (``w >= 0``) of rotation matrices (Shepperd's method, stable everywhere).

    Parameters
    ----------
    matrix : array_like, shape (..., 3, 3)
        Rotation matrices (orthonormal, determinant +1; not checked).
    scalar_first : bool
        Layout of the result.

    Returns
    -------
    ndarray, shape (..., 4)
        dtype of ``matrix`` (float32 or float64).

    Raises
    ------
    ValueError
        Wrong trailing shape or non-finite matrices.

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> R = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]   # 90 deg about Z
    >>> np.round(dirinv.matrix_to_quat(R), 6).tolist()
    [0.0, 0.0, 0.707107, 0.707107]
    """
    m = _matrices(matrix)
    diag = np.stack([m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], axis=-1)
    trace = diag.sum(axis=-1)
    choice = np.argmax(np.concatenate([diag, trace[..., None]], axis=-1), axis=-1)
    q = np.empty(m.shape[:-2] + (4,), dtype=m.dtype)
    # Largest of the trace: w is the big component.
    s = choice == 3
    q[s, 3] = 1 + trace[s]
    q[s, 0] = m[s, 2, 1] - m[s, 1, 2]
    q[s, 1] = m[s, 0, 2] - m[s, 2, 0]
    q[s, 2] = m[s, 1, 0] - m[s, 0, 1]
    for i in range(3):  # largest diagonal entry i: component i is the big one
        j, k = (i + 1) % 3, (i + 2) % 3
        s = choice == i
        q[s, i] = 1 - trace[s] + 2 * m[s, i, i]
        q[s, j] = m[s, j, i] + m[s, i, j]
        q[s, k] = m[s, k, i] + m[s, i, k]
        q[s, 3] = m[s, k, j] - m[s, j, k]
    q /= np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    q *= np.where(q[..., 3:] < 0, -1, 1).astype(q.dtype)
    result: FloatArray = from_xyzw(q, scalar_first)
    return result


def matrix_to_sixd(matrix: Any, *, layout: str = "columns") -> FloatArray:
    """The 6D representation of rotation matrices: their first two columns, concatenated.

    Parameters
    ----------
    matrix : array_like, shape (..., 3, 3)
        Rotation matrices (not checked for orthonormality).
    layout : {"columns", "rows"}
        "columns": ``(R[:, 0], R[:, 1])`` (Zhou et al., HumanML3D's ``cont6d``, roma);
        "rows": ``(R[0, :], R[1, :])``, pytorch3d's ``matrix_to_rotation_6d``.

    Returns
    -------
    ndarray, shape (..., 6)
        ``(R00, R10, R20, R01, R11, R21)`` ("rows": ``(R00, R01, R02, R10, R11, R12)``),
        dtype of ``matrix`` (float32 or float64); a wrong trailing shape or a non-finite
        matrix raises ``ValueError``.

    Examples
    --------
    >>> import dirinv
    >>> dirinv.matrix_to_sixd([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]).tolist()
    [1.0, 0.0, 0.0, 0.0, -1.0, 0.0]
    """
    m = _matrices(matrix)
    if parse_choice(layout, "layout", SIXD_LAYOUTS) == "rows":
        return np.concatenate([m[..., 0, :], m[..., 1, :]], axis=-1)
    return np.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1)


def quat_to_sixd(quat: Any, *, scalar_first: bool = False, layout: str = "columns") -> FloatArray:
    """The continuous 6D rotation representation (Zhou et al., CVPR 2019) of quaternions.

    The first two columns of the rotation matrix, ``(R[:, 0], R[:, 1])`` concatenated:
    ``(R00, R10, R20, R01, R11, R21)``. Unlike quaternions (q ~ -q) or Euler angles it is
    continuous and one-to-one; :func:`sixd_to_quat` maps it (or a network's unnormalised
    prediction of it) back by Gram-Schmidt.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
        Need not be unit (each is normalised).
    scalar_first : bool
        (w, x, y, z) if True, (x, y, z, w) if False.
    layout : {"columns", "rows"}
        "rows" gives pytorch3d's 6D (``matrix_to_rotation_6d``: the first two rows, the
        columns of the inverse rotation); see :func:`matrix_to_sixd`.

    Returns
    -------
    ndarray, shape (..., 6)
        dtype of ``quat``; bad rows raise as in :func:`quat_to_matrix` (``ValueError``).

    Examples
    --------
    >>> import dirinv
    >>> dirinv.quat_to_sixd([1.0, 0.0, 0.0, 0.0]).tolist()   # half a turn about X
    [1.0, 0.0, 0.0, 0.0, -1.0, 0.0]
    >>> z90 = [0.0, 0.0, 2 ** -0.5, 2 ** -0.5]
    >>> (dirinv.quat_to_sixd(z90).round(6) + 0.0).tolist()   # 90 degrees about Z
    [0.0, 1.0, 0.0, -1.0, 0.0, 0.0]
    >>> (dirinv.quat_to_sixd(z90, layout="rows").round(6) + 0.0).tolist()   # pytorch3d's
    [0.0, -1.0, 0.0, 1.0, 0.0, 0.0]
    """
    return matrix_to_sixd(quat_to_matrix(quat, scalar_first=scalar_first), layout=layout)


def quat_to_tan_norm(quat: Any, *, scalar_first: bool = False) -> FloatArray:
    """The "tangent and normal" 6D encoding of ASE, AMP, PHC, MimicKit and ProtoMotions
    (their ``quat_to_tan_norm``): ``q(+X)`` and ``q(+Z)``, i.e. ``(R[:, 0], R[:, 2])``.

    Not :func:`quat_to_sixd`, which is ``(R[:, 0], R[:, 1])``: the second half differs.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
        Need not be unit (each is normalised).
    scalar_first : bool
        (x, y, z, w) if False, as theirs (ProtoMotions' ``w_last=True``).

    Returns
    -------
    ndarray, shape (..., 6)
        ``(R00, R10, R20, R02, R12, R22)``, dtype of ``quat``; bad rows raise as in
        :func:`quat_to_matrix`.

    Examples
    --------
    >>> import dirinv
    >>> dirinv.quat_to_tan_norm([1.0, 0.0, 0.0, 0.0]).tolist()   # half a turn about X
    [1.0, 0.0, 0.0, 0.0, 0.0, -1.0]
    """
    m = quat_to_matrix(quat, scalar_first=scalar_first)
    return np.concatenate([m[..., :, 0], m[..., :, 2]], axis=-1)


def sixd_to_matrix(sixd: Any, *, layout: str = "columns") -> FloatArray:
    """Rotation matrices from 6D vectors by Gram-Schmidt (Zhou et al., CVPR 2019).

    With ``a1 = sixd[..., :3]``, ``a2 = sixd[..., 3:]``: ``b1 = a1 / |a1|``,
    ``b2 = normalise(a2 - (b1 . a2) b1)``, ``b3 = b1 x b2``; the columns of the result are
    ``b1, b2, b3``. Inputs need not be orthonormal (network outputs).

    Parameters
    ----------
    sixd : array_like, shape (..., 6)
    layout : {"columns", "rows"}
        "rows": ``b1, b2, b3`` are the rows, as pytorch3d's ``rotation_6d_to_matrix``.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        dtype of ``sixd`` (float32 or float64).

    Raises
    ------
    ValueError
        Wrong trailing dimension, non-finite rows, or rows whose two halves are zero or
        parallel (the first is named).

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> dirinv.sixd_to_matrix([2.0, 0, 0, 1.0, 3.0, 0]).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    rows = parse_choice(layout, "layout", SIXD_LAYOUTS) == "rows"
    d: FloatArray = float_array(sixd, "sixd", 6)
    _check_finite(d, "sixd")
    a1, a2 = d[..., :3], d[..., 3:]
    n1 = np.sqrt(np.einsum("...i,...i->...", a1, a1))
    if (n1 == 0).any():
        raise ValueError(f"sixd{_first_bad(n1 == 0)} has a zero first column.")
    b1 = a1 / n1[..., None]
    b2 = a2 - np.einsum("...i,...i->...", b1, a2)[..., None] * b1
    n2 = np.sqrt(np.einsum("...i,...i->...", b2, b2))
    n2ref = np.sqrt(np.einsum("...i,...i->...", a2, a2))
    bad = ~(n2 > 64 * np.finfo(d.dtype).eps * n2ref)
    if bad.any():
        raise ValueError(
            f"sixd{_first_bad(bad)}: the second column is zero or parallel to the first."
        )
    b2 = b2 / n2[..., None]
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-2 if rows else -1)


def sixd_to_quat(sixd: Any, *, scalar_first: bool = False, layout: str = "columns") -> FloatArray:
    """Unit quaternions (``w >= 0``) from 6D vectors: :func:`sixd_to_matrix` then
    :func:`matrix_to_quat`.

    Parameters
    ----------
    sixd : array_like, shape (..., 6)
        Need not be orthonormal (network outputs); Gram-Schmidt makes it so.
    scalar_first : bool
        (w, x, y, z) out if True, (x, y, z, w) if False.
    layout : {"columns", "rows"}
        As in :func:`sixd_to_matrix` ("rows": pytorch3d's 6D).

    Returns
    -------
    ndarray, shape (..., 4)
        Float32 for float32 input, float64 otherwise. Errors are those of
        :func:`sixd_to_matrix` (a ``ValueError`` naming the first bad row).

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> q = np.array([0.1, -0.2, 0.3, 0.9]); q /= np.linalg.norm(q)
    >>> bool(np.allclose(dirinv.sixd_to_quat(dirinv.quat_to_sixd(q)), q))
    True
    """
    return matrix_to_quat(sixd_to_matrix(sixd, layout=layout), scalar_first=scalar_first)


def axis_angle_to_quat(axis_angle: Any, *, scalar_first: bool = False) -> FloatArray:
    """Unit quaternions of rotation vectors (axis times angle in radians; SMPL/AMASS poses).

    ``v = theta * n`` (``n`` unit) becomes ``(sin(theta / 2) n, cos(theta / 2))``, with the
    factor ``sin(theta / 2) / theta`` taken through ``np.sinc`` so that tiny and zero vectors
    are exact (the zero vector is the identity). No epsilon is added to the angle.

    Parameters
    ----------
    axis_angle : array_like, shape (..., 3)
        Rotation vectors, any batch shape.
    scalar_first : bool
        Layout of the result: (w, x, y, z) if True, (x, y, z, w) if False.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions; dtype of ``axis_angle`` (float32 or float64). ``w`` is negative
        for angles above pi (the vector's own hemisphere is kept, not folded).

    Raises
    ------
    ValueError
        Wrong trailing dimension or non-finite rows (the first is named).

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> np.round(dirinv.axis_angle_to_quat([0.0, 0.0, np.pi / 2]), 6).tolist()
    [0.0, 0.0, 0.707107, 0.707107]
    >>> dirinv.axis_angle_to_quat([0.0, 0.0, 0.0]).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    v: FloatArray = float_array(axis_angle, "axis_angle", 3)
    _check_finite(v, "axis_angle")
    theta = np.sqrt(np.einsum("...i,...i->...", v, v))
    q = np.empty(v.shape[:-1] + (4,), dtype=v.dtype)
    # sin(theta / 2) / theta = 0.5 * sinc(theta / (2 pi)), exact at 0.
    q[..., :3] = v * (0.5 * np.sinc(theta / (2 * np.pi)))[..., None]
    q[..., 3] = np.cos(theta / 2)
    result: FloatArray = from_xyzw(q, scalar_first)
    return result


def quat_to_axis_angle(quat: Any, *, scalar_first: bool = False) -> FloatArray:
    """Rotation vectors (axis times angle, angle in [0, pi]) of (normalised) quaternions.

    ``q`` and ``-q`` give the same vector: the ``w >= 0`` representative is used, so the
    angle is ``2 atan2(|xyz|, w)`` in [0, pi] (at exactly pi the axis keeps the sign of the
    input's ``xyz``). The inverse of :func:`axis_angle_to_quat` for angles up to pi.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
    scalar_first : bool
        Layout: (w, x, y, z) if True, (x, y, z, w) if False.

    Returns
    -------
    ndarray, shape (..., 3)
        dtype of ``quat`` (float32 or float64).

    Raises
    ------
    ValueError
        Wrong trailing dimension, zero-norm or non-finite rows (the first is named).

    Examples
    --------
    >>> import numpy as np, dirinv
    >>> z90 = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    >>> np.round(dirinv.quat_to_axis_angle(z90), 6).tolist()
    [0.0, 0.0, 1.570796]
    >>> np.round(dirinv.quat_to_axis_angle([0.0, 0.0, -0.6, -0.8]), 6).tolist()  # -q
    [0.0, 0.0, 1.287002]
    """
    q: FloatArray = to_xyzw(float_array(quat, "quat", 4), scalar_first)
    _check_finite(q, "quat")
    n = np.sqrt(np.einsum("...i,...i->...", q, q))
    if (n == 0).any():
        raise ValueError(f"quat{_first_bad(n == 0)} has zero norm.")
    q = q * (np.where(q[..., 3] < 0, -1, 1) / n)[..., None].astype(q.dtype)
    xyz, w = q[..., :3], q[..., 3]
    s = np.sqrt(np.einsum("...i,...i->...", xyz, xyz))
    theta = 2 * np.arctan2(s, w)
    # theta / s, with its limit 2 / w (w ~ 1) where s vanishes.
    small = s < 1e-8
    scale = np.where(small, 2 / np.where(small, w, 1), theta / np.where(small, 1, s))
    out: FloatArray = (xyz * scale[..., None]).astype(q.dtype) + 0.0  # no -0.0
    return out
