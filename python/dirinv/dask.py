"""dirinv's batch functions over Dask arrays chunked along frames (``pip install "dirinv[dask]"``).

Each function takes a :class:`dask.array.Array` whose first axis is frames (any chunks along
it; the other axes are made single chunks) and returns a lazy Dask array computed block by
block with the NumPy API (``map_blocks``): the values of the NumPy call on the whole array,
on any chunking (to the last bit, which the Rust core's vector and scalar loops may round
differently at block edges).

Per-frame only (each output frame depends on its input frame alone): :func:`yaw_angle`,
:func:`yaw_quat`, :func:`canonicalize`, :func:`clearance`, :func:`to_invariant`.
Across frames: :func:`yaw_rate` and :func:`velocity` are forward differences
(``T - 1`` rows, as in :func:`dirinv.features`), taken after the per-frame step with Dask's
own slicing, so the difference that spans two chunks is there and correct.

Bad rows are handled as in the NumPy API (``on_invalid="raise"`` or ``"nan"``), lazily:
"raise" raises when the chunk holding the bad row is computed, naming the row's index in
the whole array. There is no ``out=``: results are lazy arrays (``dask.array.store``
writes them into one).

The direction must be known up front: an axis name (``"x"``, ``"-z"``) or a 3-vector. The
searches (``"auto"``, ``"exact"``, ``"grid"``) look at the whole clip and "facing"/"lateral"
need a Motion: resolve them first (``dirinv.motion_direction(motion).direction``).

Running the corpus job itself on a cluster is ``dirinv features ... --scheduler ADDRESS``
(or :func:`dirinv._job.run_job` with ``scheduler=``).

Examples
--------
>>> import numpy as np, dask.array as da, dirinv, dirinv.dask
>>> q = np.random.default_rng(0).normal(size=(1000, 4))
>>> d = dirinv.dask.canonicalize(da.from_array(q, chunks=300), "x", up="z")
>>> bool((d.compute() == dirinv.canonicalize(q, "x", up="z")).all())
True
"""

from __future__ import annotations

import re
from typing import Any, Callable, Optional

import numpy as np

from ._conventions import ON_INVALID, parse_choice, wrap
from ._direction import SEARCHES, parse_direction_spec, resolve_direction
from ._docstrings import shared_doc
from ._yaw import canonicalize as _canonicalize
from ._yaw import clearance as _clearance
from ._yaw import to_invariant as _to_invariant
from ._yaw import yaw_angle as _yaw_angle
from ._yaw import yaw_quat as _yaw_quat

try:  # optional dependency: this module is the opt-in Dask layer
    import dask.array as _dask_array
except ImportError:  # pragma: no cover - exercised in an environment without dask
    raise ImportError('dirinv.dask needs Dask: pip install "dirinv[dask]"') from None

da: Any = _dask_array  # partly typed: used as untyped

__all__ = [
    "canonicalize",
    "clearance",
    "to_invariant",
    "velocity",
    "yaw_angle",
    "yaw_quat",
    "yaw_rate",
]


def _direction(direction: Any, up: Optional[str], scalar_first: bool) -> Any:
    """``direction`` as a unit 3-tuple, known without the data (see the module Notes)."""
    spec = parse_direction_spec(direction)
    if isinstance(spec, str) and spec in SEARCHES + ("facing", "lateral"):
        raise ValueError(
            f"`direction`={direction!r} depends on the whole clip; with Dask arrays give an "
            "axis name or a 3-vector (e.g. dirinv.motion_direction(motion).direction)."
        )
    return resolve_direction(spec, up=up or "y", scalar_first=scalar_first)


def _frames(x: Any, name: str, width: int) -> Any:
    """``x`` as a Dask array of shape (T, ..., width), one chunk on every axis but frames."""
    a = x if isinstance(x, da.Array) else da.asarray(x)
    if a.ndim < 2 or a.shape[-1] != width:
        raise ValueError(f"Expected `{name}` of shape (T, ..., {width}), got {a.shape}.")
    return a.rechunk({i: -1 for i in range(1, a.ndim)})


def _aligned(b: np.ndarray) -> np.ndarray:
    """A block as the Rust core takes it: C-contiguous and aligned (a block unpickled on a
    distributed worker can be misaligned, which the core refuses)."""
    return np.require(b, requirements=["C", "A"])


#: The row a NumPy-API error names, at the start of its message: ``quat[3, 1] has ...``.
_ROW = re.compile(r"^(?P<arg>[a-z_]+)\[(?P<frame>\d+)")


def _blockwise(fn: Callable[..., Any], block_info: Any) -> Callable[..., Any]:
    """``fn`` on a block, with the first bad row (``on_invalid="raise"``) named by its index
    in the whole array: the NumPy API names it within the block, which starts at frame
    ``block_info[0]["array-location"][0][0]``."""
    start = block_info[0]["array-location"][0][0] if block_info else 0

    def call(*blocks: np.ndarray) -> Any:
        try:
            return fn(*(_aligned(b) for b in blocks))
        except ValueError as e:
            m = _ROW.match(str(e))
            if m is None or not start:
                raise
            frame = int(m.group("frame")) + start
            text = f"{m.group('arg')}[{frame}" + str(e)[m.end() :]
            raise ValueError(text) from None

    return call


def _per_frame(fn: Callable[..., Any], quat: Any, width: int, **kw: Any) -> Any:
    q = _frames(quat, "quat", 4)
    chunks = q.chunks[:-1] + (((width,),) if width else ())
    drop = () if width else (q.ndim - 1,)

    def block(b: np.ndarray, block_info: Any = None) -> Any:
        return _blockwise(lambda x: fn(x, **kw), block_info)(b)

    return da.map_blocks(block, q, dtype=q.dtype, chunks=chunks, drop_axis=drop or None)


def _policy(on_invalid: Any) -> str:
    """``on_invalid`` checked when the graph is built (the rows only when it is computed)."""
    return parse_choice(on_invalid, "on_invalid", ON_INVALID)


@shared_doc("dask")
def yaw_angle(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Any:
    """:func:`dirinv.yaw_angle` per frame: (T, ..., 4) quaternions -> (T, ...) radians.

    Parameters
    ----------
    quat : dask array, shape (T, ..., 4)
    {conventions}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    dask array, shape (T, ...)

    Examples
    --------
    >>> import numpy as np, dask.array as da, dirinv, dirinv.dask
    >>> q = np.tile([0.0, np.sin(0.25), 0.0, np.cos(0.25)], (4, 1))  # 0.5 rad about +Y
    >>> dirinv.dask.yaw_angle(da.from_array(q, chunks=2)).compute().round(6).tolist()
    [-0.5, -0.5, -0.5, -0.5]
    """
    d = _direction(direction, up, scalar_first)
    kw = {"direction": d, "up": up, "scalar_first": scalar_first, "on_invalid": _policy(on_invalid)}
    return _per_frame(_yaw_angle, quat, 0, **kw)


@shared_doc("dask")
def clearance(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Any:
    """:func:`dirinv.clearance` per frame: (T, ..., 4) -> (T, ...) radians.

    Parameters
    ----------
    quat : dask array, shape (T, ..., 4)
    {conventions}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    dask array, shape (T, ...)

    Examples
    --------
    >>> import numpy as np, dask.array as da, dirinv.dask
    >>> q = np.tile([0.0, 0, 0, 1.0], (6, 1))
    >>> float(dirinv.dask.clearance(da.from_array(q, chunks=4), "x").min().compute())
    1.5707963267948966
    """
    d = _direction(direction, up, scalar_first)
    kw = {"direction": d, "up": up, "scalar_first": scalar_first, "on_invalid": _policy(on_invalid)}
    return _per_frame(_clearance, quat, 0, **kw)


@shared_doc("dask")
def yaw_quat(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Any:
    """:func:`dirinv.yaw_quat` per frame: (T, ..., 4) -> (T, ..., 4).

    Parameters
    ----------
    quat : dask array, shape (T, ..., 4)
    {conventions}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    dask array, shape (T, ..., 4)

    Examples
    --------
    >>> import numpy as np, dask.array as da, dirinv, dirinv.dask
    >>> q = np.random.default_rng(1).normal(size=(10, 4))
    >>> y = dirinv.dask.yaw_quat(da.from_array(q, chunks=3), "z")
    >>> bool((y.compute() == dirinv.yaw_quat(q, "z")).all())
    True
    """
    d = _direction(direction, up, scalar_first)
    kw = {"direction": d, "up": up, "scalar_first": scalar_first, "on_invalid": _policy(on_invalid)}
    return _per_frame(_yaw_quat, quat, 4, **kw)


@shared_doc("dask")
def canonicalize(
    quat: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Any:
    """:func:`dirinv.canonicalize` per frame: (T, ..., 4) -> (T, ..., 4) yaw-free rotations.

    Parameters
    ----------
    quat : dask array, shape (T, ..., 4)
    {conventions}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    dask array, shape (T, ..., 4)

    Examples
    --------
    >>> import numpy as np, dask.array as da, dirinv, dirinv.dask
    >>> q = np.random.default_rng(2).normal(size=(7, 4))
    >>> c = dirinv.dask.canonicalize(da.from_array(q, chunks=2), [1.0, 0.0, 1.0])
    >>> bool((c.compute() == dirinv.canonicalize(q, [1.0, 0.0, 1.0])).all())
    True
    """
    d = _direction(direction, up, scalar_first)
    kw = {"direction": d, "up": up, "scalar_first": scalar_first, "on_invalid": _policy(on_invalid)}
    return _per_frame(_canonicalize, quat, 4, **kw)


@shared_doc("dask")
def to_invariant(
    quat: Any,
    vectors: Any,
    direction: Any = "x",
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Any:
    """:func:`dirinv.to_invariant` per frame: vectors (T, ..., 3) by the yaw of quat.

    Parameters
    ----------
    quat : dask array, shape (T, ..., 4)
        Same number of axes as ``vectors``, broadcasting on the middle ones (``q[:, None]``
        for (T, J, 3) vectors); rechunked along frames to the chunks of ``vectors``.
    vectors : dask array, shape (T, ..., 3)
    {conventions}
    on_invalid : {"raise", "nan"}
        {on_invalid}

    Returns
    -------
    dask array, shape of ``vectors``

    Examples
    --------
    >>> import numpy as np, dask.array as da, dirinv, dirinv.dask
    >>> rng = np.random.default_rng(3)
    >>> q, v = rng.normal(size=(9, 1, 4)), rng.normal(size=(9, 5, 3))
    >>> r = dirinv.dask.to_invariant(da.from_array(q, 4), da.from_array(v, 3), "x")
    >>> bool((r.compute() == dirinv.to_invariant(q, v, "x")).all())
    True
    """
    d = _direction(direction, up, scalar_first)
    policy = _policy(on_invalid)
    v = _frames(vectors, "vectors", 3)
    q = _frames(quat, "quat", 4)
    if q.ndim != v.ndim or q.shape[0] != v.shape[0]:
        raise ValueError(
            f"Expected `quat` (T, ..., 4) with the axes of `vectors` {v.shape}, got {q.shape}."
        )
    q = q.rechunk({0: v.chunks[0]})

    def pair(qb: np.ndarray, vb: np.ndarray) -> np.ndarray:
        return _to_invariant(qb, vb, d, up=up, scalar_first=scalar_first, on_invalid=policy)

    def block(qb: np.ndarray, vb: np.ndarray, block_info: Any = None) -> np.ndarray:
        res: np.ndarray = _blockwise(pair, block_info)(qb, vb)
        return res

    return da.map_blocks(block, q, v, dtype=np.result_type(q.dtype, v.dtype), chunks=v.chunks)


@shared_doc("dask")
def yaw_rate(
    quat: Any,
    direction: Any,
    frame_time: float,
    *,
    up: Optional[str] = None,
    scalar_first: bool = False,
    on_invalid: str = "raise",
) -> Any:
    """The ``yaw_rate`` feature of :func:`dirinv.features`: ``wrap(theta[t] - theta[t+1]) / dt``.

    Parameters
    ----------
    quat : dask array, shape (T, 4)
        Root orientations, any chunks along frames.
    direction : str or array_like of 3 floats
        {direction}
    frame_time : float
        ``dt`` in seconds.
    up : {"y", "z"} or None
        {up}
    scalar_first : bool
        {scalar_first}
    on_invalid : {"raise", "nan"}
        {on_invalid}
        A NaN frame makes both differences it is part of NaN.

    Returns
    -------
    dask array, shape (T - 1,)
        rad/s; the differences across chunk boundaries included.

    Examples
    --------
    >>> import numpy as np, dask.array as da, dirinv.dask
    >>> a = 0.1 * np.arange(6)  # turning 0.1 rad per frame about +Y
    >>> q = np.c_[np.zeros(6), np.sin(a / 2), np.zeros(6), np.cos(a / 2)]
    >>> dirinv.dask.yaw_rate(da.from_array(q, chunks=2), "x", 0.5).compute().round(9).tolist()
    [0.2, 0.2, 0.2, 0.2, 0.2]
    """
    theta = yaw_angle(quat, direction, up=up, scalar_first=scalar_first, on_invalid=on_invalid)
    diff = theta[:-1] - theta[1:]  # Dask slicing: pairs that span two chunks are kept
    return diff.map_blocks(lambda b: wrap(b) / float(frame_time), dtype=theta.dtype)


def velocity(x: Any, frame_time: float) -> Any:
    """Forward differences over frames, ``(x[t+1] - x[t]) / dt`` (the velocities of
    :func:`dirinv.features`, in whatever frame ``x`` is expressed).

    Parameters
    ----------
    x : dask array, shape (T, ...)
    frame_time : float

    Returns
    -------
    dask array, shape (T - 1, ...)

    Examples
    --------
    >>> import numpy as np, dask.array as da, dirinv.dask
    >>> p = da.from_array(np.arange(5.0)[:, None] ** 2, chunks=2)
    >>> dirinv.dask.velocity(p, 0.5).compute()[:, 0].tolist()
    [2.0, 6.0, 10.0, 14.0]
    """
    a = x if isinstance(x, da.Array) else da.asarray(x)
    return (a[1:] - a[:-1]) / float(frame_time)
