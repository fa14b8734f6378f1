"""The defining property (hypothesis): a world rotation about the vertical changes nothing.

For any R = R_up(phi): canonicalize(R * g) == canonicalize(g) as rotations (q ~ -q), and
to_invariant(R * g, R v) == to_invariant(g, v), everywhere except a thin band around singular
frames (clearance below 1e-6 in float64, 1e-2 in float32 are skipped). The yaw itself moves
by -phi and the clearance does not move at all.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import AXES, angle_distance, rotation_distance, to_layout, yaw_about_up
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import dirinv
from dirinv import reference

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much]
)

unit = st.floats(-1.0, 1.0, allow_nan=False)
quats = (
    st.tuples(unit, unit, unit, unit)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 0.05)
    .map(lambda q: q * 3.0)  # not unit
)
vec_dirs = st.tuples(unit, unit, unit).filter(lambda v: np.linalg.norm(v) > 0.05)
directions = st.one_of(st.sampled_from(AXES), vec_dirs)
angles = st.floats(-10.0, 10.0, allow_nan=False)
features = st.lists(st.tuples(unit, unit, unit), min_size=1, max_size=4).map(
    lambda v: 5.0 * np.array(v)
)
ups = st.sampled_from(["y", "z"])
dtypes = st.sampled_from([np.float64, np.float32])

MIN_CLEARANCE = {np.float64: 1e-6, np.float32: 1e-2}


def _tol(dtype, clearance: float) -> float:
    eps = float(np.finfo(dtype).eps)
    base = 1e-11 if dtype == np.float64 else 1e-5
    return base + 64 * eps / np.sin(clearance)


def _turned(g_xyzw: np.ndarray, phi: float, up: str) -> np.ndarray:
    """R_up(phi) * g, in float64, (x, y, z, w)."""
    return reference.multiply(yaw_about_up(phi, up), g_xyzw)


@SETTINGS
@given(g=quats, phi=angles, direction=directions, up=ups, sf=st.booleans(), dtype=dtypes)
def test_canonicalize_is_invariant_under_world_yaw(g, phi, direction, up, sf, dtype):
    c = float(reference.clearance(g, direction, up=up))
    assume(c >= MIN_CLEARANCE[dtype])
    kw = dict(up=up, scalar_first=sf)
    q0 = to_layout(g, sf).astype(dtype)
    q1 = to_layout(_turned(g, phi, up), sf).astype(dtype)
    tol = _tol(dtype, c)
    g0, g1 = dirinv.canonicalize(q0, direction, **kw), dirinv.canonicalize(q1, direction, **kw)
    assert rotation_distance(g0, g1) <= tol
    # The yaw absorbs the turn, the clearance does not see it.
    t0, t1 = dirinv.yaw_angle(q0, direction, **kw), dirinv.yaw_angle(q1, direction, **kw)
    assert angle_distance(t1, t0 - phi) <= tol
    c0, c1 = dirinv.clearance(q0, direction, **kw), dirinv.clearance(q1, direction, **kw)
    assert abs(float(c0) - float(c1)) <= (1e-12 if dtype == np.float64 else 1e-5)


@SETTINGS
@given(
    g=quats,
    phi=angles,
    direction=directions,
    up=ups,
    sf=st.booleans(),
    dtype=dtypes,
    v=features,
)
def test_to_invariant_is_invariant_under_world_yaw(g, phi, direction, up, sf, dtype, v):
    c = float(reference.clearance(g, direction, up=up))
    assume(c >= MIN_CLEARANCE[dtype])
    kw = dict(up=up, scalar_first=sf)
    R = yaw_about_up(phi, up)
    q0 = to_layout(g, sf).astype(dtype)
    q1 = to_layout(_turned(g, phi, up), sf).astype(dtype)
    v0 = v.astype(dtype)
    v1 = reference.rotate(R, v).astype(dtype)  # the features, seen in the turned world
    tol = _tol(dtype, c) * (1.0 + np.abs(v).max())
    f0 = dirinv.to_invariant(q0, v0, direction, **kw)
    f1 = dirinv.to_invariant(q1, v1, direction, **kw)
    assert np.abs(f0.astype(float) - f1.astype(float)).max() <= tol
    # The fused pass has the same property.
    h0 = dirinv.canonicalize_with_vectors(q0[None], v0[None], direction, **kw)
    h1 = dirinv.canonicalize_with_vectors(q1[None], v1[None], direction, **kw)
    assert rotation_distance(h0[0], h1[0]).max() <= _tol(dtype, c)
    assert np.abs(h0[1].astype(float) - h1[1].astype(float)).max() <= tol


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), direction=directions, up=ups, sf=st.booleans())
def test_invariance_on_batches(seed, direction, up, sf):
    """Batches (T, J): one turn per frame, root (T, 1, 4) with (T, J, 3) features."""
    rng = np.random.default_rng(seed)
    T, J = 257, 5
    g = rng.normal(size=(T, 4))
    phi = rng.uniform(-np.pi, np.pi, size=T)
    v = rng.normal(size=(T, J, 3))
    c = reference.clearance(g, direction, up=up)
    keep = c >= 1e-6
    kw = dict(up=up, scalar_first=sf)
    R = yaw_about_up(phi, up)
    q0, q1 = to_layout(g, sf), to_layout(reference.multiply(R, g), sf)
    v1 = reference.rotate(R[:, None], v)
    tol = 1e-11 + 64 * np.finfo(float).eps / np.sin(c)
    d = rotation_distance(
        dirinv.canonicalize(q0, direction, **kw), dirinv.canonicalize(q1, direction, **kw)
    )
    assert np.all(d[keep] <= tol[keep])
    f0 = dirinv.to_invariant(q0[:, None], v, direction, **kw)
    f1 = dirinv.to_invariant(q1[:, None], v1, direction, **kw)
    err = np.abs(f0 - f1).max(axis=(1, 2)) / (1 + np.abs(v).max(axis=(1, 2)))
    assert np.all(err[keep] <= tol[keep])


@SETTINGS
@given(g=quats, direction=directions, up=ups)
def test_a_yaw_about_the_direction_itself_leaves_clearance(g, direction, up):
    """Turning the root about r (a rotation in the root frame: g * R_r(a)) leaves g(r), so
    the yaw and the clearance of the frame, unchanged."""
    r = np.array(dirinv._conventions.parse_direction(direction))
    a = 0.7
    Rr = np.r_[r * np.sin(a / 2), np.cos(a / 2)]
    g2 = reference.multiply(g, Rr)
    c = float(reference.clearance(g, direction, up=up))
    assume(c >= 1e-6)
    tol = _tol(np.float64, c)
    assert (
        angle_distance(
            dirinv.yaw_angle(g2, direction, up=up), dirinv.yaw_angle(g, direction, up=up)
        )
        <= tol
    )
    assert abs(dirinv.clearance(g2, direction, up=up) - c) <= 1e-12


def test_pure_yaw_is_removed():
    phi = 0.7
    q = np.array([0.0, np.sin(phi / 2), 0.0, np.cos(phi / 2)])
    assert np.isclose(dirinv.yaw_angle(q), -phi)
    assert np.allclose(np.abs(dirinv.canonicalize(q)), [0, 0, 0, 1])


@pytest.mark.parametrize("up", ["y", "z"])
def test_invariance_a_hair_from_vertical(up):
    """A direction whose horizontal part has a subnormal squared norm (found by hypothesis:
    (0, 1, 6e-158)) is as invariant as any other: its heading is a unit vector to the bit."""
    direction = (0.0, 1.0, 6e-158) if up == "y" else (0.0, 6e-158, 1.0)
    rng = np.random.default_rng(7)
    g = rng.normal(size=(257, 4))
    phi = rng.uniform(-np.pi, np.pi, size=257)
    R = yaw_about_up(phi, up)
    q1 = reference.multiply(R, g)
    c = reference.clearance(g, direction, up=up)
    keep = c >= 1e-6
    tol = 1e-11 + 64 * np.finfo(float).eps / np.sin(c)
    d = rotation_distance(
        dirinv.canonicalize(g, direction, up=up), dirinv.canonicalize(q1, direction, up=up)
    )
    assert np.all(d[keep] <= tol[keep])
