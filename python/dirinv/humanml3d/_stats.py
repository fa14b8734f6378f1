"""Normalisation of HumanML3D vectors (263, or 272 for HumanML3D-272) with a corpus Mean/Std
pair."""

from __future__ import annotations

from typing import Any, Tuple

import numpy as np

from .._conventions import float_array


def _pair(vecs: Any, mean: Any, std: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    width = np.shape(mean)[-1] if np.ndim(mean) == 1 else 263
    if width not in (263, 272):
        raise ValueError(f"mean must have shape (263,) or (272,) (HumanML3D-272), got "
                         f"{np.shape(mean)}")  # fmt: skip
    v = float_array(vecs, "vecs", width)
    m = float_array(mean, "mean", width)
    s = float_array(std, "std", width)
    for name, a in (("mean", m), ("std", s)):
        if a.ndim != 1:
            raise ValueError(f"{name} must have shape ({width},), got {a.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ValueError(f"{name}[{bad[0]}] is not finite ({a[bad[0]]})")
    zero = np.flatnonzero(s <= 0)
    if zero.size:
        raise ValueError(f"std[{zero[0]}] is {s[zero[0]]}: every entry must be positive")
    dtype = np.result_type(v.dtype, np.float32)
    if v.dtype == np.float32:
        m, s = m.astype(np.float32), s.astype(np.float32)
    return v.astype(dtype, copy=False), m, s


def normalize(vecs: Any, mean: Any, std: Any) -> np.ndarray:
    """HumanML3D vectors normalised with a corpus Mean/Std pair: ``(vecs - mean) / std``.

    Parameters
    ----------
    vecs : array_like, shape (..., 263) or (..., 272)
        Feature vectors (:func:`dirinv.humanml3d.features`, or
        :func:`dirinv.humanml3d.features272`: the width follows ``mean``).
    mean, std : array_like, shape (263,) or (272,)
        The corpus statistics (HumanML3D's ``Mean.npy``/``Std.npy``); ``std`` all positive.

    Returns
    -------
    ndarray, shape of ``vecs``
        float32 for float32 ``vecs`` (the statistics are cast), float64 otherwise.

    Raises
    ------
    ValueError
        Wrong shapes, non-finite statistics, a ``std`` entry that is not positive (named).

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv.humanml3d import normalize, denormalize
    >>> v = np.ones((2, 263)); mean = np.full(263, 0.5); std = np.full(263, 2.0)
    >>> normalize(v, mean, std)[0, :3]
    array([0.25, 0.25, 0.25])
    >>> np.allclose(denormalize(normalize(v, mean, std), mean, std), v)
    True
    """
    v, m, s = _pair(vecs, mean, std)
    return np.asarray((v - m) / s)


def denormalize(vecs: Any, mean: Any, std: Any) -> np.ndarray:
    """The inverse of :func:`normalize`: ``vecs * std + mean``.

    Parameters
    ----------
    vecs : array_like, shape (..., 263) or (..., 272)
        Normalised vectors (a model's output, say).
    mean, std : array_like, shape (263,) or (272,)
        The statistics they were normalised with.

    Returns
    -------
    ndarray, shape of ``vecs``
        float32 for float32 ``vecs``, float64 otherwise.

    Raises
    ------
    ValueError
        As :func:`normalize`.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv.humanml3d import denormalize
    >>> denormalize(np.zeros((1, 263)), np.full(263, 3.0), np.ones(263))[0, 0]
    np.float64(3.0)
    """
    v, m, s = _pair(vecs, mean, std)
    return np.asarray(v * s + m)
