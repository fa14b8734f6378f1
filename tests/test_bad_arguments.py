"""Bad arguments get a ValueError or TypeError that names the argument: shapes that do not fit
or broadcast, unknown conventions (``direction``, ``up``, ``scalar_first``, ``on_invalid``),
non-numeric types; and never a Rust panic (pyo3's PanicException, a BaseException, must
never reach the caller), whatever the input, ``out=`` aliasing or memory alignment. Bad
*rows* of good arguments are tests/test_bad_rows.py."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from helpers import IDENT, QUAT_CALLS, ROW_FUNCS, arg_name, random_quats

import dirinv
from dirinv import _core
from dirinv._quat import up_in_root

_arg = arg_name


# ----------------------------------------------------------------------- shapes


@pytest.mark.parametrize("call", list(QUAT_CALLS))
@pytest.mark.parametrize("shape", [(3,), (5, 3), (2, 5), (7, 0), (4, 4, 1)], ids=str)
def test_wrong_trailing_dimension(call, shape):
    arg = _arg(call)
    msg = re.escape(f"Expected `{arg}` to have shape (..., 4), got {shape}.")
    with pytest.raises(ValueError, match=msg):
        QUAT_CALLS[call](np.ones(shape))


@pytest.mark.parametrize("fn", ROW_FUNCS, ids=lambda f: f.__name__)
def test_scalar_quaternion(fn):
    with pytest.raises(
        ValueError, match=re.escape("Expected `quat` to have shape (..., 4), got ()")
    ):
        fn(1.0)


def test_wrong_vector_dimension():
    msg = re.escape("Expected `vectors` to have shape (..., 3), got (5, 4).")
    with pytest.raises(ValueError, match=msg):
        dirinv.rotate(np.ones((5, 4)), np.ones((5, 4)))
    with pytest.raises(ValueError, match=msg):
        dirinv.to_invariant(np.ones((5, 4)), np.ones((5, 4)))
    with pytest.raises(
        ValueError, match=re.escape("Expected `b` to have shape (..., 4), got (6, 3)")
    ):
        dirinv.multiply(np.ones((6, 4)), np.ones((6, 3)))
    with pytest.raises(ValueError, match=re.escape("Expected `vectors` to have shape (..., 3)")):
        dirinv.canonicalize_with_vectors(np.ones((5, 4)), np.ones((5, 2, 2)))


@pytest.mark.parametrize(
    "qb,vb", [((4,), (5,)), ((4, 1), (3, 5)), ((2, 3), (3, 2)), ((6,), (6, 5))], ids=str
)
def test_shapes_that_do_not_broadcast(qb, vb):
    msg = re.escape(
        f"Shapes of `quat` (..., 4) with batch {qb} and `vectors` (..., 3) with batch {vb} "
        "do not broadcast."
    )
    for fn in (dirinv.rotate, dirinv.to_invariant):
        with pytest.raises(ValueError, match=msg):
            fn(np.ones(qb + (4,)), np.ones(vb + (3,)))


def test_multiply_shapes_that_do_not_broadcast():
    msg = re.escape("Shapes of `a` (6, 4) and `b` (5, 4) do not broadcast.")
    with pytest.raises(ValueError, match=msg):
        dirinv.multiply(np.ones((6, 4)), np.ones((5, 4)))


def test_canonicalize_with_vectors_needs_one_group_per_quaternion():
    msg = re.escape("Expected `vectors` to have shape (5, 'J', 3) for `quat` of shape (5, 4)")
    for v in (np.ones((5, 3)), np.ones((4, 2, 3)), np.ones((1, 2, 3)), np.ones((5, 1, 2, 3))):
        with pytest.raises(ValueError, match=msg):
            dirinv.canonicalize_with_vectors(np.ones((5, 4)), v)


def test_ragged_lists():
    with pytest.raises(ValueError, match="`quat` is not a rectangular array"):
        dirinv.yaw_angle([IDENT, [0.0, 1.0]])
    with pytest.raises(ValueError, match="`vectors` is not a rectangular array"):
        dirinv.rotate(IDENT, [[1.0, 2.0, 3.0], [1.0]])


# ------------------------------------------------------------------ conventions


DIRECTION_HELP = re.escape("Expected `direction` to be one of 'x', 'y', 'z', '-x', '-y', '-z'")


@pytest.mark.parametrize("fn", ROW_FUNCS, ids=lambda f: f.__name__)
def test_bad_directions(fn):
    with pytest.raises(ValueError, match=re.escape("`direction` must be a non-zero 3-vector")):
        fn(IDENT, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=re.escape("`direction` must be a non-zero 3-vector")):
        fn(IDENT, np.zeros(3, np.float32))
    with pytest.raises(ValueError, match=re.escape("`direction` must be finite")):
        fn(IDENT, [0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match=re.escape("`direction` must be finite")):
        fn(IDENT, [np.inf, 0.0, 0.0])
    for name in ("w", "xx", "", "+-x", "forward", "-"):
        with pytest.raises(ValueError, match=DIRECTION_HELP + ".*got " + re.escape(repr(name))):
            fn(IDENT, name)
    for shape in ((2,), (4,), (1, 3), ()):
        with pytest.raises(ValueError, match=DIRECTION_HELP + ".*got shape"):
            fn(IDENT, np.ones(shape))
    for obj in (object(), {"x": 1}, ["a", "b", "c"]):
        with pytest.raises(TypeError, match=DIRECTION_HELP):
            fn(IDENT, obj)


def test_direction_names_are_forgiving_about_case_and_sign():
    q = np.array([[0.1, 0.7, -0.2, 0.6]])
    assert np.array_equal(dirinv.yaw_angle(q, " X "), dirinv.yaw_angle(q, "x"))
    assert np.array_equal(dirinv.yaw_angle(q, "+z"), dirinv.yaw_angle(q, "z"))
    assert np.array_equal(dirinv.yaw_angle(q, "-Y"), dirinv.yaw_angle(q, [0, -1, 0]))


@pytest.mark.parametrize("up", ["x", "", "yz", 1, "-y", b"y"])
def test_bad_up(up):
    msg = re.escape('`up` must be "y" or "z", got ' + repr(up))
    for call in QUAT_CALLS.values():
        if call is QUAT_CALLS["multiply a"] or call is QUAT_CALLS["rotate"]:
            continue  # no `up` argument
        with pytest.raises(ValueError, match=msg):
            call(np.array([IDENT]), up=up)


def test_up_none_is_y_for_arrays():
    q = np.array([[0.1, 0.7, 0.2, 0.6], [0.5, -0.1, 0.3, 0.8]])
    for call in QUAT_CALLS.values():
        if call is QUAT_CALLS["multiply a"] or call is QUAT_CALLS["rotate"]:
            continue
        want = call(q, up="y")
        for got in (call(q, up=None), call(q)):
            if isinstance(want, tuple):
                for a, b in zip(got, want):
                    np.testing.assert_array_equal(a, b)
            else:
                np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("flag", ["False", "true", None, 2, 0.0, [True]])
def test_bad_scalar_first(flag):
    """Strings and other values are refused: bool("False") would silently be True."""
    msg = re.escape("`scalar_first` must be True or False, got " + repr(flag))
    for call in QUAT_CALLS.values():
        with pytest.raises(TypeError, match=msg):
            call(np.array([IDENT]), scalar_first=flag)


def test_numpy_and_integer_flags_are_fine():
    q = np.array([[0.1, 0.7, -0.2, 0.6]])
    want = dirinv.canonicalize(q, scalar_first=True)
    for flag in (np.True_, 1, np.int64(1)):
        assert np.array_equal(dirinv.canonicalize(q, scalar_first=flag), want)


CALLS = {
    "yaw_angle": lambda **k: dirinv.yaw_angle([0, 0, 0, 1.0], **k),
    "yaw_quat": lambda **k: dirinv.yaw_quat([0, 0, 0, 1.0], **k),
    "canonicalize": lambda **k: dirinv.canonicalize([0, 0, 0, 1.0], **k),
    "clearance": lambda **k: dirinv.clearance([0, 0, 0, 1.0], **k),
    "to_invariant": lambda **k: dirinv.to_invariant([0, 0, 0, 1.0], [1.0, 0, 0], **k),
    "canonicalize_with_vectors": lambda **k: dirinv.canonicalize_with_vectors(
        [[0, 0, 0, 1.0]], [[[1.0, 0, 0]]], **k
    ),
    "rotate": lambda **k: dirinv.rotate([0, 0, 0, 1.0], [1.0, 0, 0], **k),
    "multiply": lambda **k: dirinv.multiply([0, 0, 0, 1.0], [0, 0, 0, 1.0], **k),
    "up_in_root": lambda **k: up_in_root([0, 0, 0, 1.0], **k),
}


@pytest.mark.parametrize("name", sorted(CALLS))
@pytest.mark.parametrize("value", ["NaN", "skip", None, 1])
def test_on_invalid_is_validated(name, value):
    with pytest.raises(ValueError, match=r'`on_invalid` must be "raise" or "nan"'):
        CALLS[name](on_invalid=value)


# ------------------------------------------------------------------------ types


BAD_TYPES = [
    ["a", "b", "c", "d"],
    "abcd",
    np.array([[True, False, True, False]]),
    np.ones((2, 4), complex),
    np.array([IDENT], dtype=object),
    None,
    object(),
]


@pytest.mark.parametrize("bad", BAD_TYPES, ids=lambda b: type(b).__name__)
def test_wrong_types_are_type_errors(bad):
    for call, fn in QUAT_CALLS.items():
        with pytest.raises(TypeError, match=re.escape(f"`{_arg(call)}` must hold real numbers")):
            fn(bad)
    with pytest.raises(TypeError, match=re.escape("`vectors` must hold real numbers")):
        dirinv.rotate(IDENT, bad)
    with pytest.raises(TypeError, match=re.escape("`vectors` must hold real numbers")):
        dirinv.to_invariant(IDENT, bad)
    with pytest.raises(TypeError, match=re.escape("`b` must hold real numbers")):
        dirinv.multiply(IDENT, bad)


# ---------------------------------------------------------------- never a panic


def _nasty_quats():
    q = np.tile(np.array(IDENT), (3, 1))
    yield np.zeros((0, 4))
    yield np.zeros((3, 0, 4))
    yield np.full((3, 4), np.nan)
    yield np.zeros((3, 4))
    yield np.full((3, 4), 1e308)
    yield np.full((3, 4), 5e-324)
    yield np.broadcast_to(np.array(IDENT), (3, 4))  # zero strides, read-only
    yield q[:, ::-1]
    yield q.astype(np.float32)
    yield np.asfortranarray(q)
    yield np.ones((3, 5))
    yield np.ones(4, np.int8)
    yield [[]]
    yield []


def _nasty_vectors():
    yield np.zeros((3, 0, 3))
    yield np.full((3, 2, 3), np.inf)
    yield np.full((3, 2, 3), 1e308)
    yield np.broadcast_to(np.ones(3), (3, 2, 3))
    yield np.ones((3, 2, 3), np.float32)[:, ::-1]
    yield np.ones((3, 2, 4))
    yield np.ones((4, 2, 3))
    yield []


def _must_not_panic(call, allowed=(ValueError, TypeError)) -> None:
    """``call`` returns or raises one of ``allowed``; anything else (a PanicException above
    all) fails the test."""
    try:
        call()
    except allowed:
        pass
    except BaseException as e:  # noqa: BLE001 - the point of the test
        raise AssertionError(f"{type(e).__module__}.{type(e).__name__}: {e}") from None


def test_no_panic_on_nasty_public_input():
    dirs = ["x", "-z", [0.0, 0.0, 0.0], [np.nan, 0, 1], [1e300, 0, 0], "auto?"]
    for q in _nasty_quats():
        for fn in ROW_FUNCS:
            for d in dirs:
                _must_not_panic(lambda fn=fn, q=q, d=d: fn(q, d))
        _must_not_panic(lambda q=q: dirinv.multiply(q, q))
        for v in _nasty_vectors():
            for fn in (dirinv.rotate, dirinv.to_invariant, dirinv.canonicalize_with_vectors):
                _must_not_panic(lambda fn=fn, q=q, v=v: fn(q, v))
                _must_not_panic(lambda fn=fn, q=q, v=v: fn(np.asarray(q)[..., None, :], v))


def test_no_panic_on_aliased_out():
    q = np.tile(np.array(IDENT), (4, 1))
    v = np.ones((4, 2, 3))
    big = np.zeros(100)
    for out in (q, q[:, 0].copy(), big[:16].reshape(4, 4), v[:, 0]):
        for fn in ROW_FUNCS:
            _must_not_panic(lambda fn=fn, out=out: fn(q, out=out))
        _must_not_panic(lambda out=out: dirinv.multiply(q, q, out=out))
    _must_not_panic(lambda: dirinv.to_invariant(q[:, None], v, out=v))
    _must_not_panic(lambda: dirinv.canonicalize_with_vectors(q, v, out=(q, v)))
    # Partial overlap: out starts one row into the input.
    buf = np.tile(np.array(IDENT), 5)
    buf[4:] += np.arange(16) * 0.1
    want = dirinv.canonicalize(buf[:16].reshape(4, 4).copy())
    out = buf[4:].reshape(4, 4)
    dirinv.canonicalize(buf[:16].reshape(4, 4), out=out)
    assert np.array_equal(out, want)
    both = np.zeros(4 * 4 + 4 * 2 * 3)
    overlap = (both[:16].reshape(4, 4), both[:24].reshape(4, 2, 3))
    with pytest.raises(ValueError, match=re.escape("`out[0]` and `out[1]` must not overlap")):
        dirinv.canonicalize_with_vectors(q, v, out=overlap)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_out_an_input_equals_out_of_place(dtype):
    """``out=`` an input (in place, or a view overlapping it) gives the out-of-place result:
    the input is read as it was before the call."""
    rng = np.random.default_rng(7)
    q = rng.normal(size=(5, 4)).astype(dtype)
    v = rng.normal(size=(5, 3, 3)).astype(dtype)
    g0, v0 = dirinv.canonicalize_with_vectors(q, v, up="z")
    qi, vi = q.copy(), v.copy()
    got = dirinv.canonicalize_with_vectors(qi, vi, up="z", out=(qi, vi))
    assert got[0] is qi and got[1] is vi
    assert np.array_equal(qi, g0) and np.array_equal(vi, v0)
    qi, vi = q.copy(), v.copy()
    want = dirinv.to_invariant(q[:, None], v, "z")
    assert dirinv.to_invariant(qi[:, None], vi, "z", out=vi) is vi
    assert np.array_equal(vi, want)
    vi = v.copy()
    assert np.array_equal(dirinv.rotate(q[:, None], vi, out=vi), dirinv.rotate(q[:, None], v))
    qi = q.copy()
    assert np.array_equal(dirinv.multiply(qi, q[::-1], out=qi), dirinv.multiply(q, q[::-1]))
    for fn in ROW_FUNCS[1:3]:  # the (..., 4) outputs
        qi = q.copy()
        assert np.array_equal(fn(qi, out=qi), fn(q))
    # Overlapping outputs of one call stay an error, whatever the inputs.
    buf = np.zeros(5 * 4 + 5 * 3 * 3, dtype)
    outs = (buf[:20].reshape(5, 4), buf[8:53].reshape(5, 3, 3))
    with pytest.raises(ValueError, match=re.escape("`out[0]` and `out[1]` must not overlap")):
        dirinv.canonicalize_with_vectors(q, v, out=outs)
    assert not buf.any()


def _core_buffers():
    f64, f32 = np.ones(8), np.ones(8, np.float32)
    strided = np.ones(16)[::2]  # its own memory: aliasing is test_compiled_layer_aliasing
    yield from (f64, f32, np.ones(7), np.ones(0), strided, np.ones((2, 4)), np.ones(8, int))
    yield from ([1.0] * 8, None, "x")


def test_no_panic_in_the_compiled_layer():
    """``dirinv._core`` is private but reachable: odd buffers and counts are errors too."""
    ks = [0, 1, 2, 3, 2**40, 2**62, 2**64 - 1]
    dirs = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [1.0, 0.0]]
    bufs = list(_core_buffers())
    for a, out in itertools.product(bufs, bufs):
        if a is out:
            continue  # see test_compiled_layer_aliasing_is_an_error
        for fn in (_core.yaw_angle, _core.yaw_quat, _core.canonicalize, _core.clearance):
            for d, up in itertools.product(dirs, ["y", "q"]):
                _must_not_panic(lambda fn=fn, a=a, d=d, up=up, out=out: fn(a, d, up, True, out))
        _must_not_panic(lambda a=a, out=out: _core.multiply(a, a, False, out))
        _must_not_panic(lambda a=a, out=out: _core.multiply(a, np.ones(8), False, out))
        for k in ks:
            _must_not_panic(lambda a=a, k=k, out=out: _core.rotate(a, a, k, False, out))
            _must_not_panic(
                lambda a=a, k=k, out=out: _core.to_invariant(a, a, k, dirs[0], "z", False, out)
            )
            _must_not_panic(
                lambda a=a, k=k, out=out: _core.canonicalize_with_vectors(
                    a, a, k, dirs[0], "y", False, out, np.ones(8)
                )
            )
    for n in (-1, 2**64):  # not representable as usize
        _must_not_panic(lambda n=n: _core.set_num_threads(n), (OverflowError,))
    _core.set_num_threads(0)


def test_compiled_layer_copies_an_input_that_overlaps_its_output():
    """The core never sees overlapping buffers: the binding copies an input that overlaps
    an output (so in place equals out of place), and refuses overlapping outputs before it
    writes anything."""
    d = [1.0, 0.0, 0.0]
    buf = np.tile(np.array(IDENT), 3) + np.arange(12) * 0.1
    want = np.empty(12)
    _core.canonicalize(buf, d, "y", False, want)
    _core.canonicalize(buf, d, "y", False, buf)  # in place
    assert np.array_equal(buf, want)
    both = np.tile(np.array(IDENT), 8) + np.arange(32) * 0.01  # partial overlap, by one value
    want = np.empty(3)
    _core.rotate(both[:4].copy(), both[8:11].copy(), 1, False, want)
    _core.rotate(both[:4], both[8:11], 1, False, both[10:13])
    assert np.array_equal(both[10:13], want)
    before = both.copy()
    outs = (both[16:20], both[19:22])
    with pytest.raises(_core.OverlapError) as info:
        _core.canonicalize_with_vectors(both[:4], both[4:7], 1, d, "y", False, *outs)
    msg = "`out_quat` and `out_vectors` overlap in memory"
    assert info.value.args == (msg, "out_quat", "out_vectors")
    assert isinstance(info.value, ValueError)
    assert np.array_equal(both, before)
    _core.canonicalize_with_vectors(both[:4], both[4:7], 1, d, "y", False, both[16:20], both[20:23])


def test_misaligned_arrays_are_copied_not_refused():
    """A float64 array at an odd address (as a block received over a network can be)."""
    raw = np.zeros(10 * 4 * 8 + 1, dtype=np.uint8)
    q = raw[1:].view(np.float64).reshape(10, 4)
    q[:] = random_quats(np.random.default_rng(5), (10,))
    v = raw.copy()[1:].view(np.float64)[:30].reshape(10, 3)
    assert not q.flags.aligned and not v.flags.aligned
    aligned = q.copy()
    np.testing.assert_array_equal(dirinv.canonicalize(q), dirinv.canonicalize(aligned))
    np.testing.assert_array_equal(dirinv.to_invariant(q, v), dirinv.to_invariant(aligned, v.copy()))
    np.testing.assert_array_equal(dirinv.rotate(q, v), dirinv.rotate(aligned, v.copy()))
