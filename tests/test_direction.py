"""One resolver of ``direction`` for every function, and one way of recognising a Motion."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_quats

import dirinv
from dirinv._direction import KEYWORDS, parse_direction_spec, resolve_direction


def _motion(T=40, up="y", seed=0):
    rng = np.random.default_rng(seed)
    q = random_quats(rng, (T, 2))
    return dirinv.Motion(
        ["root", "head"],
        [-1, 0],
        [[0, 0, 0], [0, 0.5, 0]],
        1 / 30,
        up,
        rng.normal(size=(T, 3)),
        q,
        facing=(1, 0, 0),
        lateral=(0, 0, 1),
    )


# Every function that takes `direction`, called on a Motion.
MOTION_CALLS = {
    "yaw_angle": lambda m, d: dirinv.yaw_angle(m, d),
    "yaw_quat": lambda m, d: dirinv.yaw_quat(m, d),
    "canonicalize": lambda m, d: dirinv.canonicalize(m, d),
    "clearance": lambda m, d: dirinv.clearance(m, d),
    "to_invariant": lambda m, d: dirinv.to_invariant(m, np.ones((m.num_frames, 3)), d),
    "canonicalize_with_vectors": lambda m, d: dirinv.canonicalize_with_vectors(
        m, np.ones((m.num_frames, 2, 3)), d
    )[1],
    "features": lambda m, d: dirinv.features(m, d, kind="dim")["joint_pos"],
}


def _same_set_of_values(m):
    res = dirinv.motion_direction(m, method="exact")
    return [
        ("x", (1.0, 0.0, 0.0)),
        (" -Z ", (0.0, 0.0, -1.0)),
        ([0.0, 2.0, 0.0], (0.0, 1.0, 0.0)),
        ("facing", tuple(m.facing)),
        ("lateral", tuple(m.lateral)),
        (res, tuple(res.direction)),
        ("exact", tuple(res.direction)),
        ("auto", tuple(dirinv.motion_direction(m, method="auto").direction)),
        ("grid", tuple(dirinv.motion_direction(m, method="grid").direction)),
    ]


@pytest.mark.parametrize("call", list(MOTION_CALLS))
def test_every_function_accepts_the_same_directions(call):
    m = _motion()
    for value, vector in _same_set_of_values(m):
        got = MOTION_CALLS[call](m, value)
        want = MOTION_CALLS[call](m, np.array(vector))
        np.testing.assert_array_equal(got, want, err_msg=f"direction={value!r}")


@pytest.mark.parametrize("call", list(MOTION_CALLS))
def test_every_function_rejects_the_same_directions(call):
    m = _motion()
    for bad in ("w", "", "facing direction", [0, 0, 0], [1.0, np.nan, 0], [1, 2]):
        with pytest.raises(ValueError, match="direction"):
            MOTION_CALLS[call](m, bad)
    with pytest.raises(TypeError, match="direction"):
        MOTION_CALLS[call](m, object())


def test_searches_on_bare_quaternions_take_them_as_one_clip():
    q = random_quats(np.random.default_rng(3), (6, 5))
    for method in ("auto", "exact", "grid"):
        r = dirinv.motion_direction(q.reshape(-1, 4), method=method)
        np.testing.assert_array_equal(dirinv.yaw_angle(q, method), dirinv.yaw_angle(q, r))


def test_rig_axes_need_a_motion():
    q = random_quats(np.random.default_rng(4), (3,))
    for name in ("facing", "lateral"):
        with pytest.raises(ValueError, match="names an axis of a Motion's rig"):
            dirinv.yaw_angle(q, name)
        with pytest.raises(ValueError, match="names an axis of a Motion's rig"):
            resolve_direction(name)
    with pytest.raises(ValueError, match="needs a clip"):
        resolve_direction("auto")


def test_spec_without_a_clip():
    assert parse_direction_spec("+y") == (0.0, 1.0, 0.0)
    for k in KEYWORDS:
        assert parse_direction_spec(k.upper()) == k
    res = dirinv.motion_direction(_motion(), method="exact")
    assert parse_direction_spec(res) == tuple(res.direction)


# ----------------------------------------------------------------------------- Motion


def test_motion_with_a_contradicting_up_raises():
    m = _motion(up="y")
    with pytest.raises(ValueError, match=r"`up='z'` contradicts the Motion's own up='y'"):
        dirinv.yaw_angle(m, up="z")
    with pytest.raises(ValueError, match="contradicts the Motion's own"):
        dirinv.to_invariant(m, np.ones((m.num_frames, 3)), up="z")
    with pytest.raises(ValueError, match="contradicts the Motion's own"):
        dirinv.motion_direction(m, up="z")
    with pytest.raises(ValueError, match="contradicts the Motion's own"):
        dirinv.clearance_report(m, up="z")
    # agreeing or unset: the Motion's own
    np.testing.assert_array_equal(dirinv.yaw_angle(m, up="y"), dirinv.yaw_angle(m))
    mz = _motion(up="z")
    np.testing.assert_array_equal(dirinv.yaw_angle(mz), dirinv.yaw_angle(mz.root_quat, up="z"))


def test_motion_with_scalar_first_raises():
    m = _motion()
    with pytest.raises(ValueError, match=r"`scalar_first=True` contradicts a Motion"):
        dirinv.canonicalize(m, scalar_first=True)
    with pytest.raises(ValueError, match=r"`scalar_first=True` contradicts a Motion"):
        dirinv.motion_direction(m, scalar_first=True)


def test_a_motion_is_recognised_by_type_not_by_attributes():
    class LooksLikeAMotion:
        root_quat = np.array([[0.0, 0.0, 0.0, 1.0]])
        joint_names = ["root"]
        up = "z"

    with pytest.raises((TypeError, ValueError)):
        dirinv.yaw_angle(LooksLikeAMotion())
    with pytest.raises(TypeError, match="must be a dirinv.Motion"):
        dirinv.features(LooksLikeAMotion())


def test_parsed_conventions_are_reused_only_for_the_same_exact_values():
    """Array calls parse their conventions once per spelling (a per-call cost); a cached
    spelling never changes what another value, a Motion or a search gives or raises."""
    from dirinv import _yaw

    rng = np.random.default_rng(3)
    q = random_quats(rng, (300,))  # above the core's small-call path, which parses nothing
    calls = [
        ("x", None, False, "raise"),
        ("x", "z", True, "nan"),
        (" -Z ", "+Y", False, "raise"),
    ]
    for d, up, sf, pol in calls * 2:  # the second round hits the cache
        got = dirinv.canonicalize(q, d, up=up, scalar_first=sf, on_invalid=pol)
        want = dirinv.canonicalize(
            q, np.array(resolve_direction(d)), up=up or "y", scalar_first=sf, on_invalid=pol
        )
        np.testing.assert_array_equal(got, want)
    assert ("x", "z", True, "nan") in _yaw._PARSED
    # Values equal to a cached key but of another type keep their own checks.
    for bad in (1.0, "True"):
        with pytest.raises(TypeError, match="scalar_first"):
            dirinv.canonicalize(q, "x", up="z", scalar_first=bad, on_invalid="nan")
    np.testing.assert_array_equal(
        dirinv.canonicalize(q, "x", up="z", scalar_first=np.True_, on_invalid="nan"),
        dirinv.canonicalize(q, "x", up="z", scalar_first=True, on_invalid="nan"),
    )
    with pytest.raises(ValueError, match="on_invalid"):
        dirinv.canonicalize(q, "x", on_invalid="Raise")
    # A Motion brings its own up, whatever was cached for arrays.
    mz = _motion(up="z")
    np.testing.assert_array_equal(
        dirinv.yaw_angle(mz, "x"), dirinv.yaw_angle(mz.root_quat, "x", up="z")
    )
    # Searches depend on their clip: never cached.
    other = random_quats(np.random.default_rng(4), (30,))
    for clip in (q, other):
        got = dirinv.yaw_angle(clip, "auto")
        want = dirinv.yaw_angle(clip, resolve_direction("auto", clip))
        np.testing.assert_array_equal(got, want)
    assert not any(k[0] == "auto" for k in _yaw._PARSED)
    # Bounded: endless spellings of one axis do not grow it without limit.
    for n in range(3 * _yaw._MAX_PARSED):
        dirinv.yaw_angle(q, " " * n + "x")
    assert len(_yaw._PARSED) <= _yaw._MAX_PARSED
