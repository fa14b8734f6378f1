"""Parsing of the conventions every dirinv function takes: ``up``, ``direction``, layouts.

World vertical ``up="y"`` (the paper, DeepMimic, BVH) or ``up="z"`` (IsaacGym, MimicKit,
MuJoCo); the world forward reference is +X in both. Quaternions are (x, y, z, w) with
``scalar_first=False`` (scipy, glam) and (w, x, y, z) with ``scalar_first=True`` (DeepMimic).
"""

from __future__ import annotations

import math
from typing import Any, Tuple, Union

import numpy as np

Vector3 = Tuple[float, float, float]
DirectionLike = Union[str, "np.typing.ArrayLike"]

AXES = {
    "x": (1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
}

_DIRECTION_HELP = (
    "one of 'x', 'y', 'z', '-x', '-y', '-z' (a root axis), 'auto', "
    "or a non-zero 3-vector in the root frame"
)


def parse_up(up: Any) -> str:
    """Return ``"y"`` or ``"z"``; raise ``ValueError`` naming ``up`` otherwise."""
    if isinstance(up, str) and up.strip().lower().lstrip("+") in ("y", "z"):
        return up.strip().lower().lstrip("+")
    raise ValueError(f'`up` must be "y" or "z", got {up!r}.')


def parse_flag(value: Any, name: str = "scalar_first") -> bool:
    """``True``/``False`` (NumPy booleans and 0/1 too); ``TypeError`` naming ``name`` otherwise.

    Strict on purpose: ``bool("False")`` is ``True``, so a string must not slip through.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise TypeError(f"`{name}` must be True or False, got {value!r}.")


#: The values of ``on_invalid`` (batch functions) and ``invalid`` (searches, features).
ON_INVALID = ("raise", "nan")
#: The dtypes the core computes in natively.
CORE_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))
INVALID = ("raise", "skip")


def parse_choice(value: Any, name: str, allowed: Tuple[str, ...]) -> str:
    """``value`` if it is one of ``allowed``; ``ValueError`` naming ``name`` and them otherwise.

    >>> parse_choice("nan", "on_invalid", ON_INVALID)
    'nan'
    """
    if isinstance(value, str) and value in allowed:
        return value
    choices = " or ".join(f'"{a}"' for a in allowed)
    raise ValueError(f"`{name}` must be {choices}, got {value!r}.")


def parse_axis(name: str, what: str = "direction") -> Vector3:
    """A signed root-axis name ("x", "-z", "+y") as a unit vector."""
    key = name.strip().lower()
    sign = 1.0
    if key[:1] in "+-" and key:
        sign = -1.0 if key[0] == "-" else 1.0
        key = key[1:]
    if key not in AXES:
        raise ValueError(f"Expected `{what}` to be {_DIRECTION_HELP}, got {name!r}.")
    x, y, z = AXES[key]
    return (sign * x + 0.0, sign * y + 0.0, sign * z + 0.0)


def parse_direction(direction: Any, what: str = "direction") -> Vector3:
    """A direction (axis name or 3-vector) as a unit float 3-tuple; ``"auto"`` is not handled here.

    Raises ``ValueError`` for unknown names, wrong shapes, zero or non-finite vectors and
    ``TypeError`` for values that are neither strings nor numbers.
    """
    if isinstance(direction, str):
        return parse_axis(direction, what)
    if type(direction) is tuple and len(direction) == 3:
        x, y, z = direction
        if type(x) is float and type(y) is float and type(z) is float:
            m = max(abs(x), abs(y), abs(z))  # NaN compares false: the general path says so
            if 0.0 < m < math.inf:
                return _unit(x / m, y / m, z / m)
    try:
        v = np.asarray(direction, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"Expected `{what}` to be {_DIRECTION_HELP}, got {type(direction).__name__}."
        ) from None
    if v.shape != (3,):
        raise ValueError(f"Expected `{what}` to be {_DIRECTION_HELP}, got shape {v.shape}.")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"`{what}` must be finite, got {v.tolist()}.")
    m = float(np.max(np.abs(v)))
    if m == 0.0:
        raise ValueError(f"`{what}` must be a non-zero 3-vector, got {v.tolist()}.")
    v = v / m  # largest magnitude first: tiny or huge vectors must not under/overflow
    return _unit(float(v[0]), float(v[1]), float(v[2]))


def _unit(x: float, y: float, z: float) -> Vector3:
    """(x, y, z) over its norm, the one formula of both paths of :func:`parse_direction`."""
    n = math.sqrt(x * x + y * y + z * z)
    return (x / n, y / n, z / n)


def float_array(x: Any, name: str, last: int) -> np.ndarray:
    """``x`` as a float32/float64 array of shape (..., last); other numbers become float64.

    The array is returned as given when it already is float32/float64 and aligned (no copy;
    a misaligned one is copied); callers make it contiguous where the core needs it.
    """
    if isinstance(x, np.ndarray) and x.dtype in (np.float32, np.float64):
        arr = x
    else:
        try:
            arr = np.asarray(x)
        except ValueError as e:  # ragged nested lists
            raise ValueError(f"`{name}` is not a rectangular array: {e}") from None
        if arr.dtype.kind in "iu":
            arr = arr.astype(np.float64)
        elif arr.dtype.kind == "f":
            if arr.dtype not in (np.float32, np.float64):
                arr = arr.astype(np.float64)
        else:
            raise TypeError(
                f"`{name}` must hold real numbers (float32 or float64), got dtype {arr.dtype}."
            )
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise ValueError(f"Expected `{name}` to have shape (..., {last}), got {arr.shape}.")
    if not arr.flags.aligned:  # e.g. a block received over a network: the core needs alignment
        arr = arr.copy()
    return arr


def result_dtype(*arrays: np.ndarray) -> np.dtype:
    """float32 only when every input is float32; float64 otherwise."""
    if all(a.dtype == np.float32 for a in arrays):
        return np.dtype(np.float32)
    return np.dtype(np.float64)


def up_index(up: str) -> Tuple[int, Tuple[int, int]]:
    """Index of the vertical component of a 3-vector and of the two horizontal ones.

    Y-up: ``(1, (0, 2))``; Z-up: ``(2, (0, 1))``.
    """
    return (1, (0, 2)) if parse_up(up) == "y" else (2, (0, 1))


def wrap(a: Any) -> np.ndarray:
    """Angles (radians) wrapped to (-pi, pi]: -pi becomes pi."""
    res: np.ndarray = np.pi - np.mod(np.pi - np.asarray(a), 2.0 * np.pi)
    return res


def to_xyzw(q: np.ndarray, scalar_first: bool) -> np.ndarray:
    """Quaternions in (x, y, z, w) from the layout ``scalar_first`` names (a copy if swapped)."""
    return q[..., [1, 2, 3, 0]] if scalar_first else q


def from_xyzw(q: np.ndarray, scalar_first: bool) -> np.ndarray:
    """(x, y, z, w) quaternions in the layout ``scalar_first`` names (a copy if swapped)."""
    return q[..., [3, 0, 1, 2]] if scalar_first else q
