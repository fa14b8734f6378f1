"""Numerical edges of good input: clearance ~1e-12, quaternion norms from 1e-300 to 1e300,
vectors and directions from zero or denormal to huge, q versus -q, directions a hair from
vertical, float32 near singular frames. All of it is valid input: results are finite,
invariant where the maths says so and continuous wherever the maths is."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import IDENT, random_quats

import dirinv
from dirinv._quat import rotation_about_up

DTYPES = [np.float64, np.float32]

TOL = {np.float64: 1e-9, np.float32: 2e-4}

SCALES = [1e-30, 1e-20, 1e-8, 1.0, 1e8, 1e20, 1e30]


def _angle_diff(a, b):
    """a - b wrapped to (-pi, pi]."""
    return np.angle(np.exp(1j * (np.asarray(a, np.float64) - np.asarray(b, np.float64))))


def _same_rotation(p, q, tol):
    """p and q are the same rotation: equal up to sign, row by row."""
    p, q = np.asarray(p, np.float64), np.asarray(q, np.float64)
    err = np.minimum(np.abs(p - q).max(axis=-1), np.abs(p + q).max(axis=-1))
    assert err.max() < tol, err.max()


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("up", ["y", "z"])
def test_results_do_not_depend_on_the_quaternion_norm(dtype, scale, up):
    """Norms 1e-30..1e30 (float32 too: its squares would under/overflow) give the unit
    quaternion's answers."""
    q = random_quats(np.random.default_rng(1), (200,), np.float64)
    qs = (q * scale).astype(dtype)
    q = q.astype(dtype)
    v = np.random.default_rng(2).normal(size=(200, 3, 3)).astype(dtype)
    tol = TOL[dtype]
    for f in (dirinv.yaw_angle, dirinv.clearance):
        a, b = f(q, "x", up=up), f(qs, "x", up=up)
        assert np.isfinite(b).all()
        assert np.abs(_angle_diff(a, b)).max() < tol
    for f in (dirinv.yaw_quat, dirinv.canonicalize):
        a, b = f(q, "x", up=up), f(qs, "x", up=up)
        assert np.isfinite(b).all()
        np.testing.assert_allclose(np.linalg.norm(b, axis=-1), 1, atol=tol)
        _same_rotation(a, b, tol)
    a, b = (
        dirinv.to_invariant(q[:, None], v, "x", up=up),
        dirinv.to_invariant(qs[:, None], v, "x", up=up),
    )
    np.testing.assert_allclose(b, a, atol=10 * tol)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("direction", ["x", "z", (0.3, -0.2, 0.9), (1e-9, 1.0, 0.0)])
def test_q_and_minus_q_are_the_same_rotation(dtype, direction):
    q = random_quats(np.random.default_rng(3), (500,), dtype)
    v = np.random.default_rng(4).normal(size=(500, 2, 3)).astype(dtype)
    tol = TOL[dtype]
    assert (
        np.abs(_angle_diff(dirinv.yaw_angle(q, direction), dirinv.yaw_angle(-q, direction))).max()
        < tol
    )
    np.testing.assert_allclose(
        dirinv.clearance(-q, direction), dirinv.clearance(q, direction), atol=tol
    )
    _same_rotation(dirinv.yaw_quat(-q, direction), dirinv.yaw_quat(q, direction), tol)
    _same_rotation(dirinv.canonicalize(-q, direction), dirinv.canonicalize(q, direction), tol)
    np.testing.assert_allclose(
        dirinv.to_invariant(-q[:, None], v, direction),
        dirinv.to_invariant(q[:, None], v, direction),
        atol=10 * tol,
    )


@pytest.mark.parametrize("eps", [1e-6, 1e-12, 1e-17, 1e-30, 1e-300, 5e-324])
@pytest.mark.parametrize("up", ["y", "z"])
def test_direction_a_hair_from_vertical_keeps_yaw_invariance(eps, up):
    """r = up + eps * x: a yaw about up moves the yaw angle by exactly the turn's yaw, and the
    canonical quaternion does not move (Direction::new scales before squaring)."""
    r = (eps, 1.0, 0.0) if up == "y" else (eps, 0.0, 1.0)
    q = random_quats(np.random.default_rng(5), (300,), np.float64)
    theta = np.linspace(-3, 3, 300)
    turn = rotation_about_up(theta, up)
    turned = dirinv.multiply(turn, q)
    a0, a1 = dirinv.yaw_angle(q, r, up=up), dirinv.yaw_angle(turned, r, up=up)
    assert np.isfinite(a0).all() and np.isfinite(a1).all()
    # The turn's own yaw (r's heading is +x: the exact direction "x" measures it).
    assert np.abs(_angle_diff(a1 - a0, dirinv.yaw_angle(turn, "x", up=up))).max() < 1e-9
    _same_rotation(dirinv.canonicalize(turned, r, up=up), dirinv.canonicalize(q, r, up=up), 1e-9)


def test_yaw_is_continuous_in_a_direction_approaching_vertical():
    """The answers for r = (eps, 1, 0) converge as eps -> 0 (to r's heading limit +x)."""
    q = random_quats(np.random.default_rng(6), (100,), np.float64)
    ref = dirinv.canonicalize(q, (1e-12, 1.0, 0.0))
    for eps in (1e-14, 1e-17, 1e-30, 1e-300, 5e-324):
        _same_rotation(dirinv.canonicalize(q, (eps, 1.0, 0.0)), ref, 1e-9)


def _tilt_to_vertical(c: float, dtype) -> np.ndarray:
    """A rotation carrying r = x to within angle c of the up axis y (about -z by pi/2 - c),
    then a yaw about y, so that clearance(q, "x") is exactly c."""
    a = np.pi / 2 - c
    tilt = np.array([0, 0, np.sin(a / 2), np.cos(a / 2)])
    yaws = rotation_about_up(np.linspace(-3, 3, 7), "y")
    return dirinv.multiply(yaws, np.broadcast_to(tilt, yaws.shape)).astype(dtype)


@pytest.mark.parametrize("c", [1e-3, 1e-6, 1e-9, 1e-12])
def test_clearance_near_1e_12_is_accurate_and_yaw_finite(c):
    q = _tilt_to_vertical(c, np.float64)
    cl = dirinv.clearance(q, "x")
    np.testing.assert_allclose(cl, c, rtol=1e-3)  # atan2 form: relative accuracy
    yaw = dirinv.yaw_angle(q, "x")
    assert np.isfinite(yaw).all()
    # The frames differ only by a yaw about up: canonical forms agree, to the conditioning
    # of the problem (the heading of a horizontal part of length c carries the inputs'
    # rounding, ~1e-16, magnified by 1/c).
    can = dirinv.canonicalize(q, "x")
    assert np.isfinite(can).all()
    _same_rotation(can, np.broadcast_to(can[0], can.shape), 1e-9 + 1e-14 / c)


@pytest.mark.parametrize("c", [1e-2, 1e-4, 1e-6, 0.0])
def test_float32_frames_near_the_singularity_give_finite_unit_answers(c):
    q = _tilt_to_vertical(c, np.float32)
    for f in (dirinv.yaw_angle, dirinv.clearance):
        out = f(q, "x")
        assert out.dtype == np.float32 and np.isfinite(out).all()
    for f in (dirinv.yaw_quat, dirinv.canonicalize):
        out = f(q, "x")
        assert out.dtype == np.float32 and np.isfinite(out).all()
        np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1, atol=1e-5)
    assert np.abs(dirinv.clearance(q, "x") - c).max() < 1e-3


def test_yaw_is_continuous_along_a_smooth_path_away_from_the_singularity():
    """Small steps of the rotation make small steps of the yaw (mod 2 pi)."""
    t = np.linspace(0, 2 * np.pi, 20_001)
    axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    q = np.concatenate([np.sin(t / 2)[:, None] * axis, np.cos(t / 2)[:, None]], axis=1)
    cl = dirinv.clearance(q, "x")
    yaw = dirinv.yaw_angle(q, "x")
    far = (cl[1:] > 0.2) & (cl[:-1] > 0.2)
    step = np.abs(_angle_diff(yaw[1:], yaw[:-1]))[far]
    assert far.sum() > 1000 and step.max() < 5 * (t[1] - t[0]) / 0.2


@pytest.mark.parametrize("dtype", DTYPES)
def test_denormal_and_huge_components_in_one_quaternion(dtype):
    """A quaternion mixing a denormal and a normal component is that normal axis's
    rotation; no intermediate overflow for components near the type's maximum."""
    tiny = np.finfo(dtype).smallest_subnormal
    big = np.finfo(dtype).max / 2
    q = np.array([[tiny, 0, 0, 1], [0, big, 0, big], [big, big, big, big]], dtype)
    h = np.sqrt(0.5)
    unit = np.array([[0, 0, 0, 1], [0, h, 0, h], [0.5, 0.5, 0.5, 0.5]])
    for f in (dirinv.yaw_quat, dirinv.canonicalize):
        out = f(q, "x")
        assert np.isfinite(out).all()
        _same_rotation(out, f(unit.astype(dtype), "x"), TOL[dtype])
    assert np.isfinite(dirinv.yaw_angle(q, "x")).all()
    assert np.isfinite(dirinv.clearance(q, "x")).all()


# ----------------------------------------------------- extreme but valid values


def test_zero_and_large_vectors_are_fine():
    """Vectors are not normalised: zero ones are valid, so are large finite ones."""
    q = np.array([IDENT, [0.0, 1.0, 0.0, 1.0]])
    v = np.array([[0.0, 0.0, 0.0], [1e308, -1e308, 1e308]])
    assert np.array_equal(dirinv.to_invariant(q[:1], v[:1]), v[:1])
    res = dirinv.to_invariant(q[:1], v[1:])
    assert np.array_equal(res, v[1:])
    v32 = np.array([[3e38, 3e38, -3e38]], np.float32)
    assert np.array_equal(dirinv.to_invariant(np.float32(IDENT), v32), v32)


def test_tiny_and_huge_quaternions_are_fine():
    """Quaternions are normalised: a finite non-zero one is valid whatever its scale."""
    q = np.array([0.1, 0.7, -0.2, 0.6])
    want = dirinv.canonicalize(q)
    for s in (1e-150, 1e-200, 1e150, 1e300):
        np.testing.assert_allclose(dirinv.canonicalize(q * s), want, rtol=0, atol=1e-14)
    want32 = dirinv.canonicalize(q.astype(np.float32))
    for s in (1e-20, 1e-30, 1e20, 1e37):
        got = dirinv.canonicalize((q * s).astype(np.float32))
        np.testing.assert_allclose(got, want32, rtol=0, atol=1e-6)


def test_tiny_and_huge_directions_are_fine():
    q = np.array([[0.1, 0.7, -0.2, 0.6]])
    want = dirinv.yaw_angle(q, [1.0, 0.0, 1.0])
    for s in (1e-300, 1e-320, 1e300):
        np.testing.assert_allclose(dirinv.yaw_angle(q, [s, 0.0, s]), want, atol=1e-14)
