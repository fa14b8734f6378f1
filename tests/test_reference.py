"""The Rust path of every public function against the pure-NumPy ``dirinv.reference``.

Tolerances: float64 to ~1e-12 and float32 to ~1e-5 for well-conditioned values. The yaw of a
frame is ill-conditioned near its singularity (error ~ eps / clearance), so yaw-dependent
values get ``TOL + 16 eps / sin(clearance)`` and float32 frames with clearance < 1e-3 are
left out of those comparisons (they are checked for finiteness separately).
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from helpers import (
    AXES,
    DIRECTIONS,
    TOL,
    VECTORS,
    angle_distance,
    assert_rotations_close,
    random_quats,
    rotation_distance,
    to_layout,
    yaw_about_up,
)

import dirinv
from dirinv import reference

SIZES = [0, 1, 7, 10_001]
DTYPES = [np.float64, np.float32]
ROW_FUNCS = ["yaw_angle", "yaw_quat", "canonicalize", "clearance"]


def _rng(*key) -> np.random.Generator:
    """A generator seeded from the test's parameters (stable across runs and processes)."""
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def _cond_tol(dtype, clearance) -> np.ndarray:
    """Tolerance of yaw-dependent values: base + 16 eps / sin(clearance)."""
    eps = float(np.finfo(dtype).eps)
    return TOL[dtype] + 16 * eps / np.maximum(np.sin(clearance), 1e-300)


def _mask(dtype, clearance) -> np.ndarray:
    """Frames compared closely: all of them in float64, clearance >= 1e-3 in float32."""
    if dtype == np.float32:
        return clearance >= 1e-3
    return np.ones(np.shape(clearance), bool)


def _check_within(err, tol, mask, what) -> None:
    err = np.broadcast_to(err, np.shape(mask))[mask]
    tol = np.broadcast_to(tol, np.shape(mask))[mask]
    if err.size:
        i = int(np.argmax(err - tol))
        assert np.all(err <= tol), f"{what}: error {err[i]:.3g} > tolerance {tol[i]:.3g}"


# ----------------------------------------------------------------------------- row functions


@pytest.mark.parametrize("direction", DIRECTIONS, ids=str)
@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("n", SIZES)
def test_row_functions_match_reference(n, dtype, scalar_first, up, direction):
    q = random_quats(_rng(n, dtype, scalar_first, up, direction), (n,), dtype)
    kw = dict(up=up, scalar_first=scalar_first)
    q64 = q.astype(np.float64)
    c_ref = reference.clearance(q64, direction, **kw)
    tol = _cond_tol(dtype, c_ref)
    mask = _mask(dtype, c_ref)

    theta = dirinv.yaw_angle(q, direction, **kw)
    assert theta.dtype == dtype and theta.shape == (n,)
    theta_ref = reference.yaw_angle(q64, direction, **kw)
    _check_within(angle_distance(theta, theta_ref), tol, mask, "yaw_angle")
    pi = dtype(np.pi)
    assert np.all((theta > -pi) & (theta <= pi)), "yaw angle outside (-pi, pi]"

    gy = dirinv.yaw_quat(q, direction, **kw)
    assert gy.dtype == dtype and gy.shape == (n, 4)
    gy_ref = reference.yaw_quat(q64, direction, **kw)
    _check_within(rotation_distance(gy, gy_ref), tol, mask, "yaw_quat")
    w = gy[:, 0] if scalar_first else gy[:, 3]
    assert np.all(w >= 0), "yaw_quat must have w >= 0"
    # A rotation about +up: the two horizontal axis components are exactly zero.
    xyzw = gy[:, [1, 2, 3, 0]] if scalar_first else gy
    off = [0, 2] if up == "y" else [0, 1]
    assert np.all(xyzw[:, off] == 0)
    assert np.allclose(np.linalg.norm(gy.astype(np.float64), axis=-1), 1.0, atol=TOL[dtype])

    g0 = dirinv.canonicalize(q, direction, **kw)
    assert g0.dtype == dtype and g0.shape == (n, 4)
    g0_ref = reference.canonicalize(q64, direction, **kw)
    _check_within(rotation_distance(g0, g0_ref), tol, mask, "canonicalize")
    assert np.allclose(np.linalg.norm(g0.astype(np.float64), axis=-1), 1.0, atol=TOL[dtype])

    c = dirinv.clearance(q, direction, **kw)
    assert c.dtype == dtype and c.shape == (n,)
    # Well conditioned everywhere (atan2 form): no mask.
    np.testing.assert_allclose(c, c_ref, rtol=0, atol=TOL[dtype])
    assert np.all((c >= 0) & (c <= dtype(np.pi / 2)))


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("n", SIZES)
def test_multiply_matches_reference(n, dtype, scalar_first):
    rng = _rng("multiply", n, dtype, scalar_first)
    a, b = random_quats(rng, (n,), dtype), random_quats(rng, (n,), dtype)
    got = dirinv.multiply(a, b, scalar_first=scalar_first)
    assert got.dtype == dtype and got.shape == (n, 4)
    ref = reference.multiply(a.astype(np.float64), b.astype(np.float64), scalar_first=scalar_first)
    # Not a rotation-only check: the product of the normalised inputs is exact up to rounding.
    np.testing.assert_allclose(got, ref, rtol=0, atol=TOL[dtype])


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("n", SIZES)
def test_rotate_matches_reference(n, dtype, scalar_first):
    rng = _rng("rotate", n, dtype, scalar_first)
    q = random_quats(rng, (n,), dtype)
    v = rng.normal(size=(n, 3)).astype(dtype)
    got = dirinv.rotate(q, v, scalar_first=scalar_first)
    assert got.dtype == dtype and got.shape == (n, 3)
    ref = reference.rotate(q.astype(np.float64), v.astype(np.float64), scalar_first=scalar_first)
    scale = 1 + np.linalg.norm(v.astype(np.float64), axis=-1, keepdims=True)
    assert np.all(np.abs(got - ref) <= TOL[dtype] * scale)


@pytest.mark.parametrize("direction", DIRECTIONS, ids=str)
@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("n", SIZES)
def test_vector_functions_match_reference(n, dtype, scalar_first, up, direction):
    """to_invariant and canonicalize_with_vectors, (T, 4) roots with (T, J, 3) vectors."""
    rng = _rng("vectors", n, dtype, scalar_first, up, direction)
    J = 3
    q = random_quats(rng, (n,), dtype)
    v = rng.normal(size=(n, J, 3)).astype(dtype)
    kw = dict(up=up, scalar_first=scalar_first)
    q64, v64 = q.astype(np.float64), v.astype(np.float64)
    c_ref = reference.clearance(q64, direction, **kw)
    tol = _cond_tol(dtype, c_ref)
    mask = _mask(dtype, c_ref)
    scale = 1 + np.linalg.norm(v64, axis=-1)  # (n, J)

    got = dirinv.to_invariant(q[:, None], v, direction, **kw)
    assert got.dtype == dtype and got.shape == (n, J, 3)
    ref = reference.to_invariant(q64[:, None], v64, direction, **kw)
    err = np.abs(got - ref).max(axis=-1) / scale
    _check_within(err, tol[:, None], np.broadcast_to(mask[:, None], err.shape), "to_invariant")
    # The vertical component is untouched, bit for bit.
    k = 1 if up == "y" else 2
    assert np.array_equal(got[..., k], v[..., k])

    g0, v0 = dirinv.canonicalize_with_vectors(q, v, direction, **kw)
    assert g0.dtype == dtype and v0.dtype == dtype
    assert g0.shape == (n, 4) and v0.shape == (n, J, 3)
    g0_ref = reference.canonicalize(q64, direction, **kw)
    _check_within(rotation_distance(g0, g0_ref), tol, mask, "canonicalize_with_vectors quat")
    err = np.abs(v0 - ref).max(axis=-1) / scale
    _check_within(err, tol[:, None], np.broadcast_to(mask[:, None], err.shape), "cwv vectors")
    # The fused pass gives exactly what the separate calls give.
    assert np.array_equal(g0, dirinv.canonicalize(q, direction, **kw))
    assert np.array_equal(v0, got)


# ----------------------------------------------------------------------------- the reference
# itself, against scipy and against the contract's defining sentences


def test_reference_rotate_and_multiply_agree_with_scipy():
    Rotation = pytest.importorskip("scipy.spatial.transform").Rotation
    rng = np.random.default_rng(1)
    a, b = random_quats(rng, (100,)), random_quats(rng, (100,))
    v = rng.normal(size=(100, 3))
    np.testing.assert_allclose(
        reference.rotate(a, v), Rotation.from_quat(a).apply(v), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        dirinv.rotate(a, v), Rotation.from_quat(a).apply(v), rtol=0, atol=1e-12
    )
    prod = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    assert_rotations_close(reference.multiply(a, b), prod, 1e-12)
    assert_rotations_close(dirinv.multiply(a, b), prod, 1e-12)


@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("direction", ["x", "-z", (0.3, -0.2, 0.9)], ids=str)
def test_canonical_frame_puts_direction_in_its_own_half_plane(up, direction):
    """g_y maps the horizontal part of g(r) onto the half-plane of r, i.e. after canonicalize
    the heading of g0(r) is the heading of r; and canonicalize == yaw_quat * g."""
    rng = np.random.default_rng(2)
    q = random_quats(rng, (500,))
    r = np.array(dirinv._conventions.parse_direction(direction))
    g0 = dirinv.canonicalize(q, direction, up=up)
    moved = dirinv.rotate(g0, r)
    assert np.max(angle_distance(reference.heading(moved, up), reference.heading(r, up))) < 1e-9
    assert_rotations_close(g0, dirinv.multiply(dirinv.yaw_quat(q, direction, up=up), q), 1e-12)
    # theta is the angle about +up of g_y: R_up(theta) == yaw_quat.
    theta = dirinv.yaw_angle(q, direction, up=up)
    assert_rotations_close(yaw_about_up(theta, up), dirinv.yaw_quat(q, direction, up=up), 1e-12)


@pytest.mark.parametrize("up", ["y", "z"])
def test_pure_yaw_gives_minus_its_angle(up):
    phi = np.linspace(-3.1, 3.1, 41)
    q = yaw_about_up(phi, up)
    np.testing.assert_allclose(dirinv.yaw_angle(q, "x", up=up), -phi, atol=1e-12)
    assert_rotations_close(dirinv.canonicalize(q, "x", up=up), [0, 0, 0, 1.0], 1e-12)


# ----------------------------------------------------------------------------- shapes


ROW_SHAPES = [(), (1,), (3, 5), (2, 3, 4), (0, 3), (3, 0)]


@pytest.mark.parametrize("batch", ROW_SHAPES, ids=str)
@pytest.mark.parametrize("name", ROW_FUNCS)
def test_multi_dim_batches(name, batch):
    q = random_quats(np.random.default_rng(3), batch)
    fn, ref = getattr(dirinv, name), getattr(reference, name)
    got = fn(q, (0.3, -0.2, 0.9), up="z", scalar_first=True)
    want = ref(q, (0.3, -0.2, 0.9), up="z", scalar_first=True)
    assert np.shape(got) == np.shape(want)
    flat = fn(q.reshape(-1, 4), (0.3, -0.2, 0.9), up="z", scalar_first=True)
    assert np.array_equal(np.reshape(got, -1), np.reshape(flat, -1)), "batch shape changed values"


# (quat batch, vectors batch)
BROADCASTS = [
    ((6, 1), (6, 5)),  # the common case: one root per frame, J joints
    ((), (9,)),  # one quaternion, many vectors
    ((1, 5), (6, 5)),  # per-joint quaternions shared over frames
    ((6, 5), (5,)),  # vectors shared over frames
    ((6, 5), ()),  # one vector
    ((2, 1, 3), (4, 1)),  # both broadcast
    ((3,), (2, 1, 3)),  # quat has fewer dims
    ((0, 1), (0, 5)),
    ((6, 1), (6, 0)),
    ((), ()),
]


@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("qb,vb", BROADCASTS, ids=str)
def test_broadcasting_rotate_and_to_invariant(qb, vb, scalar_first):
    rng = np.random.default_rng(4)
    q = random_quats(rng, qb)
    v = rng.normal(size=vb + (3,))
    full = np.broadcast_shapes(qb, vb)
    got = dirinv.rotate(q, v, scalar_first=scalar_first)
    assert got.shape == full + (3,)
    np.testing.assert_allclose(
        got, reference.rotate(q, v, scalar_first=scalar_first), rtol=0, atol=1e-12
    )
    kw = dict(up="y", scalar_first=scalar_first)
    got = dirinv.to_invariant(q, v, "z", **kw)
    assert got.shape == full + (3,)
    np.testing.assert_allclose(got, reference.to_invariant(q, v, "z", **kw), rtol=0, atol=1e-12)
    # Same as materialising the broadcast first.
    qq = np.broadcast_to(q, full + (4,))
    vv = np.broadcast_to(v, full + (3,))
    assert np.array_equal(got, dirinv.to_invariant(qq, vv, "z", **kw))


@pytest.mark.parametrize("ab", [((5,), (5,)), ((), (5,)), ((5, 1), (1, 3)), ((0,), ())], ids=str)
def test_broadcasting_multiply(ab):
    rng = np.random.default_rng(5)
    a, b = random_quats(rng, ab[0]), random_quats(rng, ab[1])
    got = dirinv.multiply(a, b, scalar_first=True)
    assert got.shape == np.broadcast_shapes(*ab) + (4,)
    np.testing.assert_allclose(got, reference.multiply(a, b, scalar_first=True), atol=1e-12)


def test_non_contiguous_inputs_and_lists():
    rng = np.random.default_rng(6)
    big = random_quats(rng, (40, 2))  # (40, 2, 4)
    q = big[::2, 1, :]  # (20, 4), strided
    assert not q.flags.c_contiguous
    qf = np.asfortranarray(random_quats(rng, (20,)))
    qrev = random_quats(rng, (20,))[::-1, ::-1]  # negative strides, components reversed
    vt = np.ascontiguousarray(rng.normal(size=(20, 3, 3)).transpose(1, 0, 2)).transpose(1, 0, 2)
    assert vt.shape == (20, 3, 3) and not vt.flags.c_contiguous
    v = rng.normal(size=(20, 3, 3)).transpose(0, 2, 1)  # (20, 3, 3) transposed view
    for qq in (q, qf, qrev):
        for name in ROW_FUNCS:
            fn = getattr(dirinv, name)
            want = fn(np.ascontiguousarray(qq), "x")
            assert np.array_equal(fn(qq, "x"), want)
            assert np.array_equal(fn(qq.tolist(), "x"), want)
            assert np.array_equal(fn([list(map(float, r)) for r in qq], "x"), want)
        for vv in (vt, v):
            qv = qq[:, None, :]
            want = dirinv.to_invariant(np.ascontiguousarray(qv), np.ascontiguousarray(vv), "y")
            assert np.array_equal(dirinv.to_invariant(qv, vv, "y"), want)
            assert np.array_equal(dirinv.to_invariant(qv.tolist(), vv.tolist(), "y"), want)
            want = dirinv.rotate(np.ascontiguousarray(qv), np.ascontiguousarray(vv))
            assert np.array_equal(dirinv.rotate(qv, vv), want)
            g0, v0 = dirinv.canonicalize_with_vectors(qq, vv, "z")
            g1, v1 = dirinv.canonicalize_with_vectors(
                np.ascontiguousarray(qq), np.ascontiguousarray(vv), "z"
            )
            assert np.array_equal(g0, g1) and np.array_equal(v0, v1)
        want = dirinv.multiply(np.ascontiguousarray(qq), np.ascontiguousarray(qf))
        assert np.array_equal(dirinv.multiply(qq, qf), want)
        assert np.array_equal(dirinv.multiply(qq.tolist(), qf.tolist()), want)


# ----------------------------------------------------------------------------- dtypes


def _all_calls(q, v):
    """Every public function on quaternions ``q`` (..., 4) and vectors ``v`` (..., 3)."""
    out = {name: getattr(dirinv, name)(q, "x") for name in ROW_FUNCS}
    out["multiply"] = dirinv.multiply(q, q)
    out["rotate"] = dirinv.rotate(q, v)
    out["to_invariant"] = dirinv.to_invariant(q, v)
    g0, v0 = dirinv.canonicalize_with_vectors(q, np.asarray(v)[..., None, :])
    out["cwv quat"], out["cwv vectors"] = g0, v0
    return out


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_float_dtype_is_preserved(dtype):
    rng = np.random.default_rng(7)
    q = random_quats(rng, (5,), dtype)
    v = rng.normal(size=(5, 3)).astype(dtype)
    for name, res in _all_calls(q, v).items():
        assert res.dtype == dtype, name


@pytest.mark.parametrize(
    "qtype,vtype", [(np.int64, np.int64), (np.int32, np.float32), (np.float16, np.float16)]
)
def test_other_numbers_become_float64(qtype, vtype):
    q = np.array([[0, 0, 0, 1], [1, 0, 0, 0], [0, 2, 0, 2], [1, 1, 1, 1]], qtype)
    v = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 2, 3]], vtype)
    ref = _all_calls(q.astype(np.float64), v.astype(np.float64))
    for name, res in _all_calls(q, v).items():
        assert res.dtype == np.float64, name
        assert np.array_equal(res, ref[name]), name


def test_mixed_float32_and_float64_give_float64():
    rng = np.random.default_rng(8)
    q32, q64 = random_quats(rng, (5,), np.float32), random_quats(rng, (5,))
    v32, v64 = rng.normal(size=(5, 3)).astype(np.float32), rng.normal(size=(5, 3))
    assert dirinv.multiply(q32, q64).dtype == np.float64
    assert dirinv.multiply(q64, q32).dtype == np.float64
    for q, v in ((q32, v64), (q64, v32)):
        assert dirinv.rotate(q, v).dtype == np.float64
        assert dirinv.to_invariant(q, v).dtype == np.float64
        g0, v0 = dirinv.canonicalize_with_vectors(q, v[:, None])
        assert g0.dtype == np.float64 and v0.dtype == np.float64
    # The float32 quaternion is promoted exactly: same result as converting it first.
    assert np.array_equal(dirinv.rotate(q32, v64), dirinv.rotate(q32.astype(np.float64), v64))


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("name", ["yaw_angle", "clearance"])
def test_single_quaternion_gives_a_scalar(name, dtype):
    q = np.array([0.1, 0.7, -0.2, 0.6], dtype)
    res = getattr(dirinv, name)(q, "x")
    assert np.ndim(res) == 0 and not isinstance(res, np.ndarray)
    assert isinstance(res, np.generic) and res.dtype == dtype
    assert float(res) == float(getattr(dirinv, name)(q[None], "x")[0])
    assert dirinv.yaw_quat(q).shape == (4,)
    assert dirinv.canonicalize(q).shape == (4,)
    assert dirinv.rotate(q, [1.0, 0.0, 0.0]).shape == (3,)
    assert dirinv.multiply(q, q).shape == (4,)
    # A list works too and gives a float64 scalar.
    lres = getattr(dirinv, name)(q.astype(np.float64).tolist(), "x")
    assert np.ndim(lres) == 0 and lres.dtype == np.float64


# ----------------------------------------------------------------------------- edge cases


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("up", ["y", "z"])
def test_yaw_angle_interval_includes_pi_not_minus_pi(up, scalar_first, dtype):
    """Half turns about up (with signed zeros in every slot) give +pi, never -pi."""
    k = 1 if up == "y" else 2
    rows = []
    for s in (1.0, -1.0, 2.0):
        for zero in (0.0, -0.0):
            q = np.full(4, zero)
            q[k] = s
            rows.append(q)
    q = to_layout(np.array(rows), scalar_first).astype(dtype)
    kw = dict(up=up, scalar_first=scalar_first)
    theta = dirinv.yaw_angle(q, "x", **kw)
    assert np.all(theta == dtype(np.pi)), theta
    ref = reference.yaw_angle(q, "x", **kw)
    assert np.all(ref == np.pi), ref
    # Many random values near the cut, and a large random batch, stay in (-pi, pi].
    eps = np.array([1e-3, 1e-7, 1e-12, 0.0, -1e-12, -1e-7, -1e-3])
    near = yaw_about_up(np.pi + eps, up)
    theta = dirinv.yaw_angle(to_layout(near, scalar_first).astype(dtype), "x", **kw)
    pi = dtype(np.pi)
    assert np.all((theta > -pi) & (theta <= pi)), theta
    big = random_quats(np.random.default_rng(9), (10_001,), dtype)
    theta = dirinv.yaw_angle(big, (1.0, 2.0, -3.0), **kw)
    assert np.all((theta > -pi) & (theta <= pi))


def _exact_singular(up: str):
    """(quat (x, y, z, w), direction) pairs whose g(r) is exactly vertical in floating point."""
    k = 1 if up == "y" else 2
    axis = "xyz"[k]
    others = [i for i in range(3) if i != k]
    half_turns = []
    for i in others:
        q = np.zeros(4)
        q[i] = 1.0
        half_turns.append(q)
    cases = []
    for d in (axis, "-" + axis, [0.0, 0.0, 0.0]):
        if isinstance(d, list):
            d = [0.0, 0.0, 0.0]
            d[k] = 2.5  # a non-unit vertical vector
        cases.append((np.array([0.0, 0, 0, 1]), d))  # identity
        cases.append((np.array([0.0, 0, 0, 3]), d))  # identity, not unit
        for q in half_turns:  # up -> down
            cases.append((q, d))
        yaw = np.zeros(4)
        yaw[k], yaw[3] = 0.6, 0.8  # a pure yaw keeps up vertical
        cases.append((yaw, d))
    return cases


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("up", ["y", "z"])
def test_exact_singular_frames_give_zero(up, scalar_first, dtype):
    kw = dict(up=up, scalar_first=scalar_first)
    ident = to_layout(np.array([0.0, 0, 0, 1]), scalar_first)
    for q, d in _exact_singular(up):
        ql = to_layout(q, scalar_first).astype(dtype)
        theta = dirinv.yaw_angle(ql, d, **kw)
        clear = dirinv.clearance(ql, d, **kw)
        assert theta == 0 and clear == 0, (q, d, theta, clear)
        assert reference.yaw_angle(ql, d, **kw) == 0 and reference.clearance(ql, d, **kw) == 0
        assert np.array_equal(dirinv.yaw_quat(ql, d, **kw), ident)
        g0 = dirinv.canonicalize(ql, d, **kw)
        np.testing.assert_allclose(g0, ql / np.linalg.norm(ql), rtol=0, atol=TOL[dtype])
        v = np.array([[0.3, -1.0, 2.0]], dtype)
        assert np.array_equal(dirinv.to_invariant(ql, v, d, **kw), v)


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("direction", ["x", "-z", (0.3, -0.2, 0.9)], ids=str)
def test_near_singular_frames_are_finite(direction, up, dtype):
    """Tilt g(r) to within eps of the vertical, for eps from 0.1 down to below rounding."""
    r = np.array(dirinv._conventions.parse_direction(direction))
    upv = np.eye(3)[1 if up == "y" else 2]
    rng = np.random.default_rng(10)
    rows, eps_all = [], []
    for target in (upv, -upv):
        # The rotation taking r onto target, then tilted back by eps about a random axis.
        axis = np.cross(r, target)
        if np.linalg.norm(axis) < 1e-12:
            axis = np.cross(r, [0.3, 0.5, 0.7])
        axis /= np.linalg.norm(axis)
        ang = np.arccos(np.clip(r @ target, -1, 1))
        for eps in np.r_[np.logspace(-1, -17, 33), 0.0]:
            a = ang - eps
            q = np.r_[axis * np.sin(a / 2), np.cos(a / 2)]
            # a random yaw in front, so the frames do not all share one heading
            q = reference.multiply(yaw_about_up(rng.uniform(-np.pi, np.pi), up), q)
            rows.append(q)
            eps_all.append(eps)
    q = np.array(rows).astype(dtype)
    eps_all = np.array(eps_all)
    v = rng.normal(size=(len(q), 2, 3)).astype(dtype)
    theta = dirinv.yaw_angle(q, direction, up=up)
    clear = dirinv.clearance(q, direction, up=up)
    gy = dirinv.yaw_quat(q, direction, up=up)
    g0 = dirinv.canonicalize(q, direction, up=up)
    vi = dirinv.to_invariant(q[:, None], v, direction, up=up)
    g1, v1 = dirinv.canonicalize_with_vectors(q, v, direction, up=up)
    for name, a in dict(theta=theta, clear=clear, gy=gy, g0=g0, vi=vi, g1=g1, v1=v1).items():
        assert np.all(np.isfinite(a)), name
    pi = dtype(np.pi)
    assert np.all((theta > -pi) & (theta <= pi))
    np.testing.assert_allclose(np.linalg.norm(gy.astype(float), axis=-1), 1, atol=TOL[dtype])
    np.testing.assert_allclose(np.linalg.norm(g0.astype(float), axis=-1), 1, atol=TOL[dtype])
    # Yaw only rotates: vector lengths are kept.
    np.testing.assert_allclose(
        np.linalg.norm(vi.astype(float), axis=-1),
        np.linalg.norm(v.astype(float), axis=-1),
        rtol=10 * TOL[dtype],
    )
    # The clearance follows the tilt while it is above rounding.
    ok = eps_all >= (1e-6 if dtype == np.float64 else 1e-2)
    np.testing.assert_allclose(clear[ok], eps_all[ok], rtol=1e-3)
    assert np.all(clear[eps_all < 1e-9] < (1e-7 if dtype == np.float64 else 1e-3))


# ----------------------------------------------------------------------------- out=


def _out_cases(dtype):
    rng = np.random.default_rng(11)
    q = random_quats(rng, (6,), dtype)
    q1 = random_quats(rng, (6, 1), dtype)
    v = rng.normal(size=(6, 5, 3)).astype(dtype)
    return [
        ("yaw_angle", (q, "z"), (6,)),
        ("yaw_quat", (q, "z"), (6, 4)),
        ("canonicalize", (q, "z"), (6, 4)),
        ("clearance", (q, "z"), (6,)),
        ("multiply", (q, q[::-1]), (6, 4)),
        ("rotate", (q1, v), (6, 5, 3)),
        ("to_invariant", (q1, v, "z"), (6, 5, 3)),
        ("yaw_angle", (q[0], "z"), ()),
    ]


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_out_is_filled_and_returned(dtype):
    for name, args, shape in _out_cases(dtype):
        fn = getattr(dirinv, name)
        want = np.asarray(fn(*args))
        out = np.full(shape, np.nan, dtype)
        res = fn(*args, out=out)
        assert res is out, name
        assert np.array_equal(out, want), name
    rng = np.random.default_rng(12)
    q = random_quats(rng, (6,), dtype)
    v = rng.normal(size=(6, 5, 3)).astype(dtype)
    want = dirinv.canonicalize_with_vectors(q, v)
    out = (np.empty((6, 4), dtype), np.empty((6, 5, 3), dtype))
    res = dirinv.canonicalize_with_vectors(q, v, out=out)
    assert res[0] is out[0] and res[1] is out[1]
    assert np.array_equal(out[0], want[0]) and np.array_equal(out[1], want[1])


def test_out_may_be_an_input():
    """In place: ``out`` may be (a view of) an input; the result is as if it were not."""
    rng = np.random.default_rng(13)
    q = random_quats(rng, (6,))
    v = rng.normal(size=(6, 5, 3))
    for name in ("yaw_quat", "canonicalize"):
        fn = getattr(dirinv, name)
        want = fn(q, "z")
        qq = q.copy()
        assert fn(qq, "z", out=qq) is qq
        assert np.array_equal(qq, want), name
    qq = q.copy()
    want = dirinv.multiply(q, q)
    dirinv.multiply(qq, qq, out=qq)
    assert np.array_equal(qq, want)
    for name in ("rotate", "to_invariant"):
        fn = getattr(dirinv, name)
        want = fn(q[:, None], v)
        vv = v.copy()
        fn(q[:, None], vv, out=vv)
        assert np.array_equal(vv, want), name
    want = dirinv.canonicalize_with_vectors(q, v)
    qq, vv = q.copy(), v.copy()
    dirinv.canonicalize_with_vectors(qq, vv, out=(qq, vv))
    assert np.array_equal(qq, want[0]) and np.array_equal(vv, want[1])


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_out_is_validated(dtype):
    other = np.float32 if dtype == np.float64 else np.float64
    for name, args, shape in _out_cases(dtype):
        fn = getattr(dirinv, name)
        wrong = shape[:-1] + (shape[-1] + 1,) if shape else (1,)
        with pytest.raises(ValueError, match=r"Expected `out` to have shape"):
            fn(*args, out=np.empty(wrong, dtype))
        with pytest.raises(ValueError, match=r"Expected `out` to have dtype"):
            fn(*args, out=np.empty(shape, other))
        if shape:
            strided = np.empty(shape[:-1] + (2 * shape[-1],), dtype)[..., ::2]
            with pytest.raises(ValueError, match=r"`out` must be a writeable C-contiguous"):
                fn(*args, out=strided)
        ro = np.empty(shape, dtype)
        ro.flags.writeable = False
        with pytest.raises(ValueError, match=r"`out` must be a writeable C-contiguous"):
            fn(*args, out=ro)
        with pytest.raises(TypeError, match=r"`out` must be a NumPy array"):
            fn(*args, out=np.empty(shape, dtype).tolist())
    q = np.ones((6, 4), dtype)
    v = np.ones((6, 5, 3), dtype)
    good = (np.empty((6, 4), dtype), np.empty((6, 5, 3), dtype))
    with pytest.raises(TypeError, match=r"`out` must be a tuple"):
        dirinv.canonicalize_with_vectors(q, v, out=good[0])
    with pytest.raises(ValueError, match=r"Expected `out\[0\]` to have shape"):
        dirinv.canonicalize_with_vectors(q, v, out=(np.empty((6, 3), dtype), good[1]))
    with pytest.raises(ValueError, match=r"Expected `out\[1\]` to have dtype"):
        dirinv.canonicalize_with_vectors(q, v, out=(good[0], good[1].astype(other)))


def test_axis_names_are_the_unit_axes():
    """ "x", "-z", ... are the same as the matching unit (or scaled) vectors."""
    q = random_quats(np.random.default_rng(14), (50,))
    for name in AXES:
        vec = np.zeros(3)
        vec["xyz".index(name[-1])] = -4.0 if name.startswith("-") else 4.0
        for fn in ROW_FUNCS:
            a = getattr(dirinv, fn)(q, name, up="z")
            b = getattr(dirinv, fn)(q, vec, up="z")
            assert np.array_equal(a, b), (fn, name)
    for vec in VECTORS:
        scaled = 7.0 * np.array(vec)
        for fn in ROW_FUNCS:
            a = getattr(dirinv, fn)(q, vec)
            b = getattr(dirinv, fn)(q, scaled)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("scalar_first", [False, True])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_up_in_root_matches_reference(up, scalar_first, dtype):
    rng = np.random.default_rng(11)
    q = random_quats(rng, (7, 3)).astype(dtype)
    qq = q[..., [3, 0, 1, 2]] if scalar_first else q
    got = dirinv.up_in_root(qq, up=up, scalar_first=scalar_first)
    assert got.dtype == dtype and got.shape == (7, 3, 3)
    want = reference.up_in_root(qq, up=up, scalar_first=scalar_first)
    np.testing.assert_allclose(got, want, atol=TOL[dtype], rtol=0)
