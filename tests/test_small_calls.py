"""The core's path for small calls (``_core.yaw_small`` and friends): the same bits, dtypes,
shapes, scalars, ``out=`` semantics and errors as the Python path, for every batch
function; anything it does not take goes the Python way."""

from __future__ import annotations

import numpy as np
import pytest

import dirinv
from dirinv import _core

AXES = ["x", "-x", "y", "-y", "z", "-z"]
VECTORS = {"x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0),
           "-y": (0.0, -1.0, 0.0), "z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0)}  # fmt: skip
ROWS = ["yaw_angle", "yaw_quat", "canonicalize", "clearance"]


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert type(a) is type(b) and a.dtype == b.dtype and a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b))


def _quats(shape, dtype, seed=0):
    q = np.random.default_rng(seed).normal(size=shape + (4,)).astype(dtype)
    q.reshape(-1, 4)[::3] = [0.0, -0.0, 0.0, 1.0]  # signed zeros in the outputs
    return q


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("shape", [(), (1,), (3,), (2, 5)])
@pytest.mark.parametrize("name", ROWS)
def test_row_functions_match_the_python_path(name, shape, dtype):
    fn = getattr(dirinv, name)
    q = _quats(shape, dtype, seed=len(shape))
    for d in AXES:
        for up in (None, "y", "z"):
            for sf in (False, True):
                fast = fn(q, d, up=up, scalar_first=sf)
                slow = fn(q, VECTORS[d], up=up, scalar_first=sf)  # a tuple: the Python path
                if shape == ():
                    assert type(fast) is type(slow)  # a NumPy scalar, or a 0-d-free array
                _same(fast, slow)
    out = np.empty(np.shape(fn(q, "z")), dtype)
    assert fn(q, "z", out=out) is out
    _same(out, fn(q, (0.0, 0.0, 1.0)))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_vector_functions_match_the_python_path(dtype):
    rng = np.random.default_rng(1)
    for qshape, vshape in [((4,), (3,)), ((1, 4), (1, 3)), ((2, 1, 4), (2, 7, 3)),
                           ((3, 2, 4), (3, 2, 3))]:  # fmt: skip
        q = rng.normal(size=qshape).astype(dtype)
        v = rng.normal(size=vshape).astype(dtype)
        for d in ("x", "-z"):
            fast = dirinv.to_invariant(q, v, d, up="z")
            _same(fast, dirinv.to_invariant(q, v, VECTORS[d], up="z"))
        # rotate: the Python path when scalar_first is not a bool (the parsed 0 is False).
        _same(dirinv.rotate(q, v), dirinv.rotate(q, v, scalar_first=0))
        out = np.empty(v.shape, dtype)
        assert dirinv.to_invariant(q, v, out=out) is out
        _same(out, dirinv.to_invariant(q, v, (1.0, 0.0, 0.0)))
    a, b = _quats((5,), dtype, 2), _quats((5,), dtype, 3)
    _same(dirinv.multiply(a, b), dirinv.multiply(a, b, scalar_first=0))
    q, v = _quats((3,), dtype, 4), rng.normal(size=(3, 6, 3)).astype(dtype)
    fast = dirinv.canonicalize_with_vectors(q, v, "z")
    slow = dirinv.canonicalize_with_vectors(q, v, (0.0, 0.0, 1.0))
    assert isinstance(fast, tuple) and len(fast) == 2
    for a, b in zip(fast, slow):
        _same(a, b)
    outs = (np.empty_like(q), np.empty_like(v))
    assert dirinv.canonicalize_with_vectors(q, v, "z", out=outs) is outs
    for a, b in zip(outs, slow):
        _same(a, b)


def test_in_place_and_overlapping_outputs_take_the_python_path():
    q = _quats((4,), np.float64)
    want = dirinv.canonicalize(q, (1.0, 0.0, 0.0))
    assert dirinv.canonicalize(q, out=q) is q  # in place: the Python path copies first
    _same(q, want)
    v = np.random.default_rng(0).normal(size=(4, 3))
    vv = v.copy()
    assert dirinv.to_invariant(q, vv, out=vv) is vv
    _same(vv, dirinv.to_invariant(q, v))
    buf = np.empty(4 * 4 + 4 * 2 * 3)
    with pytest.raises(ValueError, match="must not overlap"):
        dirinv.canonicalize_with_vectors(
            q, np.ones((4, 2, 3)), out=(buf[:16].reshape(4, 4), buf[:24].reshape(4, 2, 3))
        )
    ro = np.empty((4, 4))
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="writeable"):
        dirinv.yaw_quat(q, out=ro)
    with pytest.raises(ValueError, match=r"Expected `out` to have shape \(4,\)"):
        dirinv.yaw_angle(q, out=np.empty(3))


def test_bad_rows_are_named_as_before():
    q = _quats((3,), np.float64)
    q[1] = 0.0
    for name in ROWS:
        with pytest.raises(ValueError, match=r"quat\[1\] has zero norm"):
            getattr(dirinv, name)(q)
        assert np.isnan(np.asarray(getattr(dirinv, name)(q, on_invalid="nan"))[1]).all()
    v = np.ones((3, 3))
    v[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"vectors\[2\] is not finite"):
        dirinv.to_invariant(_quats((3,), np.float64), v)
    with pytest.raises(ValueError, match=r"a\[1\] has zero norm"):
        dirinv.multiply(q, _quats((3,), np.float64))


def test_what_the_fast_path_leaves_to_python():
    q = _quats((2,), np.float64)
    none = dict(up=None, scalar_first=False, out=None, on_invalid="raise")
    leaves = [
        dict(direction="facing"),  # a keyword: the Python path resolves it (and refuses)
        dict(direction="X"),  # another spelling of an axis
        dict(direction="auto"),  # a search
        dict(up="Y"),
        dict(scalar_first=1),
        dict(on_invalid="NaN"),
    ]
    for change in leaves:
        kw = {"direction": "x", **none, **change}
        assert _core.yaw_small(0, q, kw["direction"], kw["up"], kw["scalar_first"], kw["out"],
                               kw["on_invalid"]) is None  # fmt: skip
    assert _core.yaw_small(0, q, "x", None, False, None, "raise") is not None
    for arr in (q.astype(np.float16), np.asfortranarray(np.ones((2, 4))), np.ones((400, 4)),
                np.ones((2, 3))):  # fmt: skip
        assert _core.yaw_small(0, arr, "x", None, False, None, "raise") is None
    # Mixed dtypes and other broadcasts go the Python way, with its results.
    q32 = q.astype(np.float32)
    assert dirinv.to_invariant(q32, np.ones((2, 3))).dtype == np.float64
    assert dirinv.to_invariant(q[:1], np.ones((5, 3))).shape == (5, 3)
    assert dirinv.yaw_angle([0.0, 0.0, 0.0, 1.0]) == 0.0  # a list
    m = dirinv.read_motion(dirinv.sample_path("walk"))
    assert np.shape(dirinv.yaw_angle(m)) == (m.num_frames,)  # a Motion
