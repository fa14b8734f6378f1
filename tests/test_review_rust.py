"""Regressions found by reviewing the Rust core and binding: no panic may reach Python,
no silent wrong answer on degenerate clips."""

import threading

import numpy as np
import pytest

import dirinv
from dirinv import _core


def test_fibonacci_sphere_huge_n_is_memory_error_not_panic():
    with pytest.raises(MemoryError, match="too large"):
        _core.fibonacci_sphere(2**62)


def test_grid_huge_samples_is_value_error_not_panic():
    q = np.array([0.0, 0.0, 0.0, 1.0])
    (res,) = _core.search_clips([q], "y", False, "grid", 2**62, [1.0, 0, 0], [0, 0, 1.0], 0.1)
    assert isinstance(res, ValueError) and "at most" in str(res)
    with pytest.raises(ValueError, match="at most"):
        dirinv.motion_direction(q[None], method="grid", samples=2**62)


def test_search_on_array_written_by_another_thread_is_not_a_panic():
    # rust-numpy's `extract` panics when the array is borrowed for writing elsewhere.
    n = 1 << 19
    q = np.tile(np.array([0, 0, 0, 1.0]), n)
    out = np.zeros(n)
    seen = set()

    def writer():
        for _ in range(4):
            _core.yaw_angle(q, [1.0, 0, 0], "y", False, out)

    t = threading.Thread(target=writer)
    t.start()
    while t.is_alive():
        try:
            _core.search_clips([out], "y", False, "score", 64, [1.0, 0, 0], [0, 0, 1.0], 0.1)
            seen.add("ran")
        except ValueError as e:
            assert "already borrowed" in str(e)
            seen.add("busy")
    t.join()
    assert seen


def _quat_with_up_points(p):
    """Quaternions (x, y, z, w) whose g^{-1}(+Y) are the rows of `p` (Y-up)."""
    p = p / np.linalg.norm(p, axis=1, keepdims=True)
    c = np.cross(p, [0.0, 1.0, 0.0])
    q = np.concatenate([c, 1.0 + p[:, 1:2]], axis=1)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_exact_not_fooled_by_near_duplicate_frames():
    # A few distinct poses, each repeated with 1e-12 jitter: `exact` returned clearance
    # ~1e-12 (a sliver facet of the hull) where the grid finds about 1 rad.
    rng = np.random.default_rng(3)
    for k in (2, 3, 4, 5):
        base = rng.normal(size=(k, 3))
        p = base[rng.integers(0, k, 400)] + 1e-12 * rng.normal(size=(400, 3))
        q = _quat_with_up_points(p)
        ex = dirinv.motion_direction(q, method="exact")
        gr = dirinv.motion_direction(q, method="grid", samples=2048)
        assert ex.clearance >= gr.clearance - 1e-9, (k, ex, gr)


def test_bvh_without_channels_and_huge_frame_count_is_an_error():
    s = (
        b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\n"
        b"Frames: 1000000000\nFrame Time: 0.1\n"
    )
    with pytest.raises(_core.BvhParseError, match="too large") as e:
        _core.parse_bvh(s)
    assert e.value.args[1] == 8


def test_deepmimic_fast_path_takes_only_the_top_level_frames_key():
    # The first `"Frames":` anywhere used to be taken, even inside a nested object.
    arr = _core.deepmimic_frames(b'{"Info": {"Frames": [[9, 9]]}, "Frames": [[1, 2]]}')
    assert arr.tolist() == [[1.0, 2.0]]
    # Not JSON (repeated key, truncated, non-JSON numbers): the JSON route decides.
    for bad in (
        b'{"Frames": [[9]], "Frames": [[1]]}',
        b'{"Frames": [[1, 2]]',
        b'{"Frames": [[.5, +1]]}',
        b'{"Frames": [[007]]}',
    ):
        assert _core.deepmimic_frames(bad) is None, bad
