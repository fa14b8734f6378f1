"""The invalid-data policy: ``on_invalid="raise"|"nan"`` on every batch function (NumPy and
torch), ``invalid="raise"|"skip"`` on motion_direction and features."""

import numpy as np
import pytest

import dirinv
from dirinv._quat import up_in_root

N = 40_000  # large enough to run in parallel chunks
BAD_Q = np.arange(7, N, 977)
BAD_V = np.arange(3, N, 1511)


def _clip(dtype):
    rng = np.random.default_rng(7)
    q = rng.normal(size=(N, 4)).astype(dtype)
    v = rng.normal(size=(N, 2, 3)).astype(dtype)
    bad_q = q.copy()
    bad_q[BAD_Q[0::3]] = 0.0
    bad_q[BAD_Q[1::3], 1] = np.nan
    bad_q[BAD_Q[2::3], 3] = -np.inf
    bad_v = v.copy()
    bad_v[BAD_V, 1, BAD_V % 3] = np.inf
    return q, v, bad_q, bad_v


def _repaired(q, bad_q):
    good = bad_q.copy()
    good[BAD_Q] = q[BAD_Q]
    return good


def _check(got, want, bad_mask):
    """Rows under ``bad_mask`` (batch shape of ``got``) are all NaN; the others equal."""
    bad = np.broadcast_to(
        bad_mask.reshape(bad_mask.shape + (1,) * (got.ndim - bad_mask.ndim)), got.shape
    )
    assert np.isnan(got[bad]).all()
    np.testing.assert_array_equal(got[~bad], want[~bad])
    assert not np.isnan(got[~bad]).any()


QMASK = np.zeros(N, bool)
QMASK[BAD_Q] = True

ROWS = [dirinv.yaw_angle, dirinv.yaw_quat, dirinv.canonicalize, dirinv.clearance]


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("fn", ROWS, ids=lambda f: f.__name__)
@pytest.mark.parametrize("up,sf", [("y", False), ("z", True)])
def test_rows_nan_policy(fn, dtype, up, sf):
    q, _, bad_q, _ = _clip(dtype)
    d = (0.3, 0.4, 0.8)
    with pytest.raises(ValueError, match=r"quat\[7\] has zero norm"):
        fn(bad_q, d, up=up, scalar_first=sf)
    got = fn(bad_q, d, up=up, scalar_first=sf, on_invalid="nan")
    want = fn(_repaired(q, bad_q), d, up=up, scalar_first=sf)
    assert got.dtype == dtype
    _check(got, want, QMASK)


def test_multiply_and_up_in_root_nan_policy():
    q, _, bad_q, _ = _clip(np.float64)
    good = _repaired(q, bad_q)
    got = dirinv.multiply(good, bad_q, on_invalid="nan")
    _check(got, dirinv.multiply(good, good), QMASK)
    got = dirinv.multiply(bad_q, good, on_invalid="nan")
    _check(got, dirinv.multiply(good, good), QMASK)
    _check(up_in_root(bad_q, on_invalid="nan"), up_in_root(good), QMASK)
    with pytest.raises(ValueError, match=r"b\[7\]"):
        dirinv.multiply(good, bad_q)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_vector_functions_nan_policy(dtype):
    q, v, bad_q, bad_v = _clip(dtype)
    good_q = _repaired(q, bad_q)
    vmask = np.zeros((N, 2), bool)
    vmask[BAD_Q] = True  # a bad quaternion: all of its vectors
    vmask[BAD_V, 1] = True  # a bad vector: only that one
    d = (0.9, 0.1, -0.2)
    got = dirinv.to_invariant(bad_q[:, None], bad_v, d, on_invalid="nan")
    _check(got, dirinv.to_invariant(good_q[:, None], v, d), vmask)
    got = dirinv.rotate(bad_q[:, None], bad_v, on_invalid="nan")
    _check(got, dirinv.rotate(good_q[:, None], v), vmask)
    gq, gv = dirinv.canonicalize_with_vectors(bad_q, bad_v, d, on_invalid="nan")
    wq, wv = dirinv.canonicalize_with_vectors(good_q, v, d)
    _check(gv, wv, vmask)
    _check(gq, wq, QMASK)  # a bad vector leaves its frame's quaternion alone
    with pytest.raises(ValueError, match=r"vectors\[3, 1\] is not finite"):
        dirinv.to_invariant(good_q[:, None], bad_v, d)


def test_nan_policy_errors_name_the_first_bad_row_across_chunks():
    # The binding runs big batches in chunks: a row error must still name the global row.
    q = np.tile([0.0, 0.0, 0.0, 1.0], (5_000_000, 1))
    q[4_300_001] = np.nan
    with pytest.raises(ValueError, match=r"quat\[4300001\] is not finite"):
        dirinv.canonicalize(q)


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


def _search_clip():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(500, 4))
    q[:, 1] *= 0.1
    bad = q.copy()
    bad[[4, 100, 499]] = [[0, 0, 0, 0], [np.nan, 0, 0, 1], [0, np.inf, 0, 1]]
    keep = np.ones(500, bool)
    keep[[4, 100, 499]] = False
    return q, bad, keep


@pytest.mark.parametrize("method", ["exact", "grid", "auto"])
def test_motion_direction_skips_invalid_frames(method):
    _, bad, keep = _search_clip()
    with pytest.raises(ValueError, match=r"quat\[4\] has zero norm"):
        dirinv.motion_direction(bad, method=method)
    got = dirinv.motion_direction(bad, method=method, invalid="skip")
    want = dirinv.motion_direction(bad[keep], method=method)
    np.testing.assert_array_equal(got.direction, want.direction)
    assert got.clearance == want.clearance
    assert got.skipped_frames == 3 and want.skipped_frames == 0
    assert got.frames == 500
    # worst_frame indexes the whole clip
    assert got.worst_frame == np.flatnonzero(keep)[want.worst_frame]
    assert got.to_dict()["skipped_frames"] == 3


def test_motion_direction_invalid_is_validated_and_all_bad_raises():
    _, bad, _ = _search_clip()
    with pytest.raises(ValueError, match=r'`invalid` must be "raise" or "skip"'):
        dirinv.motion_direction(bad, invalid="nan")
    with pytest.raises(ValueError, match="every row of `quat` is unusable"):
        dirinv.motion_direction(np.zeros((3, 4)), invalid="skip")
    lst = dirinv.motion_direction([bad, bad[:10]], invalid="skip")
    assert [r.skipped_frames for r in lst] == [3, 1]


def test_searched_direction_with_nan_policy_skips_bad_frames():
    _, bad, keep = _search_clip()
    got = dirinv.canonicalize(bad, "exact", on_invalid="nan")
    r = dirinv.motion_direction(bad[keep]).direction
    want = dirinv.canonicalize(bad[keep], r)
    np.testing.assert_array_equal(got[keep], want)
    assert np.isnan(got[~keep]).all()


def _motion(T=12):
    t = np.arange(T) * 0.1
    half = 0.3 * t / 2
    root_q = np.stack([0 * t, np.sin(half), 0 * t, np.cos(half)], axis=1)
    lq = np.stack([root_q, np.tile([0.0, 0, 0, 1], (T, 1))], axis=1)
    root_pos = np.c_[t, np.ones(T), 0.5 * t]
    return dirinv.Motion(
        ["root", "head"], [-1, 0], [[0, 0, 0], [0, 0.5, 0]], 0.1, "y", root_pos, lq
    )


@pytest.mark.parametrize("kind", ["dim", "dif", "gf"])
def test_features_skip_invalid_frames(kind, tmp_path):
    m = _motion()
    lq = np.array(m.local_quat)
    rp = np.array(m.root_pos)
    # A Motion checks its rows when built: bad frames come from arrays changed afterwards.
    bad = _motion()
    bad.local_quat[3, 1] = 0.0
    bad.root_pos[7, 2] = np.nan
    direction = "z" if kind == "dim" else "auto"
    with pytest.raises(ValueError):
        dirinv.features(bad, direction, kind)
    f = dirinv.features(bad, direction, kind, invalid="skip")
    keep = np.ones(m.num_frames, bool)
    keep[[3, 7]] = False
    kept = dirinv.Motion(m.joint_names, m.parents, m.offsets, m.frame_time, "y", rp[keep], lq[keep])
    want = dirinv.features(kept, direction, kind)
    assert f.skipped_frames == 2 and want.skipped_frames == 0
    assert f.num_frames == m.num_frames - 2
    for name in want.names:
        np.testing.assert_array_equal(f[name], want[name])
    g = dirinv.Features.load(f.save(tmp_path / "f.npz"))
    assert g.skipped_frames == 2
    with pytest.raises(ValueError, match=r'`invalid` must be "raise" or "skip"'):
        dirinv.features(bad, direction, kind, invalid="nan")


def test_torch_nan_policy_on_both_paths():
    torch = pytest.importorskip("torch", reason="dirinv.torch needs torch")
    import dirinv.torch as dt

    q, v, bad_q, bad_v = _clip(np.float64)
    bad_q, bad_v = bad_q[:2000], bad_v[:2000]
    qmask = QMASK[:2000]
    vmask = np.zeros((2000, 2), bool)
    vmask[qmask] = True
    vmask[BAD_V[BAD_V < 2000], 1] = True
    for grad in (False, True):  # requires_grad: the pure-torch path
        tq = torch.tensor(bad_q, requires_grad=grad)
        tv = torch.tensor(bad_v)
        for name in ["yaw_angle", "yaw_quat", "canonicalize", "clearance"]:
            got = getattr(dt, name)(tq, "z", on_invalid="nan").detach().numpy()
            want = getattr(dirinv, name)(bad_q, "z", on_invalid="nan")
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)  # NaN where want is
            assert (np.isnan(got).reshape(2000, -1).all(-1) == qmask).all()
            with pytest.raises(ValueError, match=r"quat\[7\] has zero norm"):
                getattr(dt, name)(tq, "z")
        got = dt.to_invariant(tq[:, None], tv, "z", on_invalid="nan").detach().numpy()
        want = dirinv.to_invariant(bad_q[:, None], bad_v, "z", on_invalid="nan")
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        assert (np.isnan(got).all(-1) == vmask).all()
        got = dt.rotate(tq[:, None], tv, on_invalid="nan").detach().numpy()
        assert (np.isnan(got).any(-1) == vmask).all()
        gq, gv = dt.canonicalize_with_vectors(tq, tv, "z", on_invalid="nan")
        assert (np.isnan(gv.detach().numpy()).any(-1) == vmask).all()
        assert (np.isnan(gq.detach().numpy()).any(-1) == qmask).all()
        got = dt.multiply(tq, tq.detach(), on_invalid="nan").detach().numpy()
        assert (np.isnan(got).any(-1) == qmask).all()
        with pytest.raises(ValueError, match=r'`on_invalid` must be "raise" or "nan"'):
            dt.canonicalize(tq, on_invalid="skip")
