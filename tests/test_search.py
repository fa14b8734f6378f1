"""Motion-direction search: grid (Algorithm 1), exact optimum, auto policy, report."""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time

import numpy as np
import pytest
from helpers import DEEPMIMIC

import dirinv
from dirinv import _core
from dirinv import reference as ref

DATA = DEEPMIMIC
NAMES = ["walk", "run", "jump", "backflip", "crawl", "getup_faceup"]
DEG = math.pi / 180.0


def _load(name: str) -> np.ndarray:
    path = DATA / f"humanoid3d_{name}.txt"
    if not path.is_file():
        pytest.skip(f"shared data not found: {path}")
    frames = np.asarray(json.loads(path.read_text())["Frames"], dtype=np.float64)
    return np.ascontiguousarray(frames[:, 4:8])  # root rotation (w, x, y, z), Y-up


@pytest.fixture(scope="module")
def clips():
    return {n: _load(n) for n in NAMES}


def random_quat(rng, n, spread=1.0):
    """Random root orientations; spread < 1 keeps them near upright (clustered p_t)."""
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(-math.pi, math.pi, n) * spread
    return np.concatenate(
        [axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)[:, None]], axis=1
    )  # (x, y, z, w)


# ----------------------------------------------------------------------------- the paper


def test_paper_findings_on_deepmimic(clips):
    rep = {n: dirinv.clearance_report(q, scalar_first=True) for n, q in clips.items()}
    x = {n: r.rows[0].clearance for n, r in rep.items()}
    z = {n: r.rows[2].clearance for n, r in rep.items()}
    for n in ["backflip", "crawl", "getup_faceup"]:
        assert x[n] < 15 * DEG, (n, x[n] / DEG)
    for n in ["walk", "run"]:
        assert x[n] > 45 * DEG, (n, x[n] / DEG)
    for n in ["backflip", "crawl"]:
        assert z[n] > 30 * DEG, (n, z[n] / DEG)
    assert rep["walk"].auto.rule == "facing"
    np.testing.assert_array_equal(rep["walk"].auto.direction, [1.0, 0.0, 0.0])
    for n in ["backflip", "crawl"]:
        assert rep[n].auto.rule == "lateral"
        np.testing.assert_array_equal(rep[n].auto.direction, [0.0, 0.0, 1.0])
    # A well-chosen direction keeps more than 70 degrees everywhere.
    for n, r in rep.items():
        assert r.exact.clearance > 70 * DEG, n


def test_report_axes_agree_with_foundation_clearance(clips):
    for q in clips.values():
        rep = dirinv.clearance_report(q, scalar_first=True)
        for row, axis in zip(rep.rows[:3], "xyz"):
            per_frame = dirinv.clearance(q, axis, scalar_first=True)
            assert abs(row.clearance - per_frame.min()) < 1e-12
            assert row.worst_frame == int(np.argmin(per_frame))
        res = dirinv.motion_direction(q, scalar_first=True)
        per_frame = dirinv.clearance(q, res.direction, scalar_first=True)
        assert abs(res.clearance - per_frame.min()) < 1e-12


# ----------------------------------------------------------------------------- exact


def _hull_clearance(q, **kw):
    return ref.hull_direction(q, **kw)[3]


def test_exact_matches_convex_hull_on_real_clips(clips):
    for n, q in clips.items():
        e = dirinv.motion_direction(q, scalar_first=True)
        assert e.method == e.rule == "exact" and e.case == "general"
        assert abs(e.clearance - _hull_clearance(q, scalar_first=True)) < 1e-9, n


@pytest.mark.parametrize(
    "n,spread,seed",
    [(4, 1.0, 0), (5, 0.3, 1), (30, 1.0, 2), (200, 0.2, 3), (3000, 1.0, 4), (20_000, 0.4, 5)],
)
def test_exact_matches_convex_hull_on_random_clips(n, spread, seed):
    q = random_quat(np.random.default_rng(seed), n, spread)
    e = dirinv.motion_direction(q)
    assert abs(e.clearance - _hull_clearance(q)) < 1e-9
    assert abs(np.linalg.norm(e.direction) - 1.0) < 1e-15


@pytest.mark.parametrize("n,seed", [(9_000, 0), (30_000, 1), (100_000, 2), (100_000, 3)])
def test_exact_matches_convex_hull_on_clips_spread_over_the_sphere(n, seed):
    # Uniformly random rotations: p_t cover the sphere and the optimum is a tiny empty cap.
    # The covering filter certifies most of the sphere without a hull, so the hull it
    # certifies the answer on holds a handful of frames, not a net of the sphere.
    q = np.random.default_rng(seed).normal(size=(n, 4))
    e = dirinv.motion_direction(q)
    assert e.case == "general"
    assert abs(e.clearance - _hull_clearance(q)) < 1e-9
    flat = q.ravel()
    ((res,),) = _core.search_clips([flat], "y", False, "exact", 0, [1.0, 0, 0], [0, 0, 1.0], 0.1)
    assert res.clearance == e.clearance and res.hull_vertices < 1000


def test_exact_on_a_long_smooth_clip():
    # A slow smooth motion at a high frame rate: hull facets between consecutive frames are
    # slivers, whose normals must stay accurate.
    t = np.linspace(0, 6 * np.pi, 20_000)
    ang = np.stack([0.9 * np.sin(t), 0.7 * np.sin(0.37 * t + 1), 1.2 * np.sin(0.23 * t + 2)], 1)
    n = np.linalg.norm(ang, axis=1, keepdims=True)
    q = np.concatenate([ang / n * np.sin(n / 2), np.cos(n / 2)], 1)
    e = dirinv.motion_direction(q)
    assert abs(e.clearance - _hull_clearance(q)) < 1e-9
    g = dirinv.motion_direction(q, method="grid", samples=16_384)
    assert g.clearance <= e.clearance + 1e-12


def test_exact_never_below_grid_and_grid_converges(clips):
    rng = np.random.default_rng(7)
    sets = list(clips.values())[:4] + [random_quat(rng, 2000, 0.5)]
    sf = [True] * 4 + [False]
    for q, s in zip(sets, sf):
        best = dirinv.motion_direction(q, scalar_first=s).clearance
        gaps = []
        for n in [256, 1024, 4096, 16384, 65536]:
            g = dirinv.motion_direction(q, method="grid", samples=n, scalar_first=s)
            assert g.clearance <= best + 1e-12
            gap = best - g.clearance
            # c is 1-Lipschitz, so the gap is at most the lattice's covering radius.
            assert gap <= 2.0 * math.sqrt(4 * math.pi / n)
            gaps.append(gap)
        assert gaps[-1] < 0.01 and gaps[-1] <= gaps[0]


def test_exact_degenerate_clips():
    # A single frame, and frames whose p_t are all equal or antipodal.
    one = dirinv.motion_direction([0.0, 0.0, 0.0, 1.0])  # upright: p = +Y
    assert one.case == "collinear" and one.frames == 1
    np.testing.assert_array_equal(one.direction, [1.0, 0.0, 0.0])
    assert one.clearance == pytest.approx(math.pi / 2, abs=1e-15)
    flip = np.array([[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0]] * 5)  # upright, upside down
    r = dirinv.motion_direction(flip)
    assert r.case == "collinear" and r.clearance == pytest.approx(math.pi / 2, abs=1e-15)
    np.testing.assert_array_equal(r.direction, [1.0, 0.0, 0.0])
    # Root X vertical: the preferred orthogonal direction falls back to Z.
    s = math.sin(math.pi / 4)
    r = dirinv.motion_direction([[0.0, 0.0, s, s]] * 3)
    assert r.case == "collinear"
    np.testing.assert_allclose(r.direction, [0.0, 0.0, 1.0], atol=1e-15)
    # A clip rolling about root X only: every p_t on the great circle x = 0; pole +-X.
    a = np.linspace(-3.0, 3.0, 40)
    roll = np.stack([np.sin(a / 2), 0 * a, 0 * a, np.cos(a / 2)], axis=1)
    r = dirinv.motion_direction(roll)
    assert r.case == "great_circle"
    np.testing.assert_allclose(r.direction, [1.0, 0.0, 0.0], atol=1e-12)
    assert r.clearance == pytest.approx(math.pi / 2, abs=1e-12)


# ----------------------------------------------------------------------------- grid


def test_fibonacci_lattice():
    for n in [1, 2, 3, 10, 4096, 4097]:
        v = dirinv.fibonacci_sphere(n)
        assert v.shape == (n, 3) and v.dtype == np.float64
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-15)
        np.testing.assert_allclose(v, ref.fibonacci_sphere(n), atol=1e-15)
        np.testing.assert_array_equal(v, dirinv.fibonacci_sphere(n))  # deterministic
        np.testing.assert_array_equal(v[: n // 2], -v[::-1][: n // 2])  # v_i = -v_{n-1-i}
        np.testing.assert_allclose(v[:, 2], 1 - (2 * np.arange(n) + 1) / n, atol=1e-15)
    assert dirinv.fibonacci_sphere(0).shape == (0, 3)
    with pytest.raises(ValueError, match="`n` must be at least 0"):
        dirinv.fibonacci_sphere(-1)


def _grid_cases(clips):
    rng = np.random.default_rng(11)
    yield from ((q, True, n) for n, q in clips.items())
    yield random_quat(rng, 1, 1.0), False, "one"
    yield random_quat(rng, 10_001, 1.0), False, "uniform"
    yield random_quat(rng, 5000, 0.3), False, "clustered"


def _scan_grid(q, samples, scalar_first=False):
    """The grid search through the plain scan instead of the tree (the private switch)."""
    return dirinv.search._motion_direction(
        q, "grid", samples, math.radians(30.0), "y", scalar_first, None, None, "scan"
    )


@pytest.mark.parametrize("samples", [1, 2, 7, 256, 4096])
def test_rust_grid_equals_numpy_algorithm_1(clips, samples):
    for q, sf, name in _grid_cases(clips):
        g = dirinv.motion_direction(q, method="grid", samples=samples, scalar_first=sf)
        i, d, m, t, c = ref.grid_direction(q, samples, scalar_first=sf)
        assert g.lattice_index == i, name
        assert abs(g.clearance - c) < 1e-12 and abs(g.max_dot - m) < 1e-12, name
        assert g.worst_frame == t and g.samples == samples and g.rule == "grid"
        np.testing.assert_allclose(g.direction, d, atol=1e-15)
        # The same lattice in the reference: the same index again.
        assert (
            ref.grid_direction(
                q, samples, scalar_first=sf, lattice=dirinv.fibonacci_sphere(samples)
            )[0]
            == i
        )
        # The tree-accelerated visit and the plain scan agree bit for bit.
        s = _scan_grid(q, samples, scalar_first=sf)
        assert (s.lattice_index, s.clearance, s.worst_frame) == (
            g.lattice_index,
            g.clearance,
            g.worst_frame,
        )


# ----------------------------------------------------------------------------- policy, API


def test_auto_policy_rules(clips):
    q = clips["walk"]
    assert dirinv.motion_direction(q, method="auto", scalar_first=True).rule == "facing"
    r = dirinv.motion_direction(q, method="auto", scalar_first=True, min_clearance=1.5)
    assert r.rule == "exact" and r.method == "auto"
    e = dirinv.motion_direction(q, scalar_first=True)
    np.testing.assert_array_equal(r.direction, e.direction)
    # A rig that faces +Z: the facing axis is tried first.
    r = dirinv.motion_direction(clips["crawl"], method="auto", scalar_first=True, facing="z")
    assert r.rule == "facing"
    np.testing.assert_array_equal(r.direction, [0.0, 0.0, 1.0])


def _motion(q_wxyz, name="clip", **kw):
    q = q_wxyz[:, [1, 2, 3, 0]]
    T = len(q)
    return dirinv.Motion(
        ["root"],
        [-1],
        [[0.0, 0.0, 0.0]],
        1 / 30,
        "y",
        np.zeros((T, 3)),
        q[:, None, :],
        name=name,
        **kw,
    )


def test_direction_auto_in_foundation_functions(clips):
    q = clips["crawl"]
    res = dirinv.motion_direction(q, method="auto", scalar_first=True)
    assert res.rule == "lateral"
    for fn in (dirinv.canonicalize, dirinv.yaw_angle, dirinv.clearance):
        np.testing.assert_array_equal(
            fn(q, "auto", scalar_first=True), fn(q, res.direction, scalar_first=True)
        )
    v = np.random.default_rng(0).normal(size=(len(q), 5, 3))
    np.testing.assert_array_equal(
        dirinv.to_invariant(q[:, None], v, "auto", scalar_first=True),
        dirinv.to_invariant(q[:, None], v, res.direction, scalar_first=True),
    )
    m = _motion(q)
    np.testing.assert_array_equal(
        dirinv.canonicalize(m, "auto"), dirinv.canonicalize(m, res.direction)
    )


def test_motion_input_uses_its_conventions(clips):
    m = _motion(clips["backflip"], name="backflip")
    a = dirinv.motion_direction(m, method="auto")
    b = dirinv.motion_direction(clips["backflip"], method="auto", scalar_first=True)
    assert a.rule == b.rule == "lateral"
    np.testing.assert_array_equal(a.direction, b.direction)
    facing_z = _motion(clips["backflip"], facing=(0, 0, 1), lateral=(1, 0, 0))
    r = dirinv.motion_direction(facing_z, method="auto")
    assert r.rule == "facing"
    np.testing.assert_array_equal(r.direction, [0.0, 0.0, 1.0])
    rep = dirinv.clearance_report(m)
    assert rep.name == "backflip" and "backflip" in str(rep)


def test_list_input_equals_per_clip_calls(clips):
    rng = np.random.default_rng(3)
    batch = list(clips.values()) + [random_quat(rng, 777, 0.5)[:, [3, 0, 1, 2]]]
    batch[1] = batch[1].astype(np.float32)
    for method in ["exact", "grid", "auto"]:
        many = dirinv.motion_direction(batch, method=method, scalar_first=True)
        assert isinstance(many, list) and len(many) == len(batch)
        for q, r in zip(batch, many):
            one = dirinv.motion_direction(q, method=method, scalar_first=True)
            np.testing.assert_array_equal(r.direction, one.direction)
            assert (r.clearance, r.worst_frame, r.rule, r.frames) == (
                one.clearance,
                one.worst_frame,
                one.rule,
                one.frames,
            )
    reps = dirinv.clearance_report(batch, scalar_first=True)
    assert [str(r) for r in reps] == [
        str(dirinv.clearance_report(q, scalar_first=True)) for q in batch
    ]
    assert dirinv.motion_direction([]) == []


def test_results_identical_with_one_and_many_threads(clips):
    rng = np.random.default_rng(5)
    big = random_quat(rng, 200_000, 0.3)
    spread = rng.normal(size=(200_000, 4))  # the covering filter's clips
    batch = [big, spread] + [q[:, [1, 2, 3, 0]] for q in clips.values()]
    runs = []
    try:
        for threads in (1, 2, 4):
            dirinv.set_num_threads(threads)
            runs.append(
                [
                    dirinv.motion_direction(big, method="grid"),
                    dirinv.motion_direction(big, method="exact"),
                    dirinv.motion_direction(spread, method="exact"),
                    *dirinv.motion_direction(batch, method="auto"),
                ]
            )
    finally:
        dirinv.set_num_threads(0)
    for other in runs[1:]:
        for a, b in zip(runs[0], other):
            assert a.direction.tobytes() == b.direction.tobytes()
            assert (a.clearance, a.worst_frame, a.lattice_index) == (
                b.clearance,
                b.worst_frame,
                b.lattice_index,
            )


def test_conventions_dtype_up_and_world_yaw(clips):
    q = clips["getup_faceup"]
    base = dirinv.motion_direction(q, scalar_first=True)
    # (x, y, z, w) layout, float32 rows (computed in float64 from the same values).
    xyzw = dirinv.motion_direction(q[:, [1, 2, 3, 0]])
    np.testing.assert_array_equal(xyzw.direction, base.direction)
    q32 = q.astype(np.float32)
    a = dirinv.motion_direction(q32, scalar_first=True)
    b = dirinv.motion_direction(q32.astype(np.float64), scalar_first=True)
    np.testing.assert_array_equal(a.direction, b.direction)
    # A world yaw does not change p_t; the same clip in a Z-up world gives the same answer.
    yaw = np.array([0.0, math.sin(0.4), 0.0, math.cos(0.4)])  # (w, x, y, z): 0.8 rad about +Y
    yaw = yaw[[3, 0, 1, 2]]
    rotated = dirinv.multiply(yaw, q, scalar_first=True)
    r = dirinv.motion_direction(rotated, scalar_first=True)
    assert abs(r.clearance - base.clearance) < 1e-12
    s = math.sin(math.pi / 4)
    y_to_z = np.array([s, s, 0.0, 0.0])  # (w, x, y, z): +90 deg about X takes +Y to +Z
    zup = dirinv.multiply(y_to_z, q, scalar_first=True)
    r = dirinv.motion_direction(zup, scalar_first=True, up="z")
    assert abs(r.clearance - base.clearance) < 1e-12
    np.testing.assert_allclose(r.direction, base.direction, atol=1e-9)


def test_result_objects(clips):
    r = dirinv.motion_direction(clips["run"], scalar_first=True, method="grid", samples=512)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.clearance = 0.0
    with pytest.raises(ValueError):
        r.direction[0] = 2.0
    d = r.to_dict()
    assert json.loads(json.dumps(d))["lattice_index"] == r.lattice_index
    assert "MotionDirection(direction=[" in repr(r)
    assert r.clearance_deg == pytest.approx(math.degrees(r.clearance))
    assert r.max_dot == pytest.approx(math.cos(r.clearance), abs=1e-12)
    rep = dirinv.clearance_report(clips["crawl"], scalar_first=True)
    text = str(rep)
    for name in ["root +X", "root +Y", "root +Z", "auto (lateral)", "exact optimum"]:
        assert name in text
    js = json.loads(json.dumps(rep.to_dict()))
    assert [row["name"] for row in js["rows"]][-1] == "exact optimum"
    assert js["auto_rule"] == "lateral"


# ----------------------------------------------------------------------------- errors


def test_errors_name_the_argument_and_row():
    good = np.tile([0.0, 0.0, 0.0, 1.0], (10, 1))
    with pytest.raises(ValueError, match=r"`quat` is empty"):
        dirinv.motion_direction(np.zeros((0, 4)))
    bad = good.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"quat\[3\] is not finite"):
        dirinv.motion_direction(bad)
    bad = good.copy()
    bad[5] = 0.0
    for method in ["exact", "grid", "auto"]:
        with pytest.raises(ValueError, match=r"quat\[5\] has zero norm"):
            dirinv.motion_direction(bad, method=method)
    with pytest.raises(ValueError, match=r"quat\[1\]\[5\] has zero norm"):
        dirinv.motion_direction([good, bad])
    with pytest.raises(ValueError, match=r"`quat\[1\]` is empty"):
        dirinv.motion_direction([good, np.zeros((0, 4))])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\)"):
        dirinv.motion_direction(np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"shape \(T, 4\)"):
        dirinv.motion_direction(np.ones((2, 5, 4)))
    with pytest.raises(ValueError, match="`method`"):
        dirinv.motion_direction(good, method="fast")
    with pytest.raises(ValueError, match="`samples` must be at least 1"):
        dirinv.motion_direction(good, method="grid", samples=0)
    with pytest.raises(TypeError, match="`samples` must be an integer"):
        dirinv.motion_direction(good, method="grid", samples=10.5)
    with pytest.raises(ValueError, match="`facing`"):
        dirinv.motion_direction(good, method="auto", facing=[0, 0, 0])
    with pytest.raises(ValueError, match="`min_clearance` must be finite"):
        dirinv.motion_direction(good, method="auto", min_clearance=float("nan"))
    with pytest.raises(ValueError, match="`up`"):
        dirinv.motion_direction(good, up="x")


def test_gil_is_released_during_the_search():
    q = random_quat(np.random.default_rng(9), 100_000, 1.0)
    state = {}

    def work():
        state["start"] = time.perf_counter()
        _scan_grid(q, 16_384)
        state["end"] = time.perf_counter()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    during = [t for t in ticks if state["start"] <= t <= state["end"]]
    duration = state["end"] - state["start"]
    gaps = np.diff([state["start"], *during, state["end"]])
    # Holding the GIL would freeze this loop for the whole call.
    assert gaps.max() < 0.5 * duration, (gaps.max(), duration)


def test_min_clearance_in_degrees_is_caught():
    q = np.array([[0.0, 0, 0, 1]])
    with pytest.raises(ValueError, match=r"pass np\.radians\(30\)"):
        dirinv.motion_direction(q, method="auto", min_clearance=30)
    with pytest.raises(ValueError, match=r"`min_clearance` must be an angle in \[0, pi/2\]"):
        dirinv.clearance_report(q, min_clearance=-0.1)


def test_fibonacci_sphere_huge_n_is_memory_error_not_panic():
    with pytest.raises(MemoryError, match="too large"):
        _core.fibonacci_sphere(2**62)


def test_grid_huge_samples_is_value_error_not_panic():
    q = np.array([0.0, 0.0, 0.0, 1.0])
    (res,) = _core.search_clips([q], "y", False, "grid", 2**62, [1.0, 0, 0], [0, 0, 1.0], 0.1)
    assert isinstance(res, ValueError) and "at most" in str(res)
    with pytest.raises(ValueError, match="at most"):
        dirinv.motion_direction(q[None], method="grid", samples=2**62)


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
