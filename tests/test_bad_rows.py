"""Bad rows of good arguments (a zero-norm or non-finite quaternion, a non-finite vector):
``on_invalid="raise"`` names the first one, by its index in the caller's own array, across
parallel and binding chunks; ``on_invalid="nan"`` makes exactly its output rows NaN on
every batch function (NumPy and torch); ``invalid="skip"`` leaves its frames out of
``motion_direction`` and ``features``."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import IDENT, QUAT_CALLS, arg_name

import dirinv
from dirinv import _core
from dirinv._quat import up_in_root

_arg = arg_name


# ---------------------------------------------- raise: the first bad row, named


def _with_bad_row(shape, index, value):
    q = np.tile(np.array(IDENT), shape + (1,))
    q[index] = value
    return q


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=lambda d: d.__name__)
@pytest.mark.parametrize("call", list(QUAT_CALLS))
def test_zero_norm_row_is_named(call, dtype):
    arg = _arg(call)
    q = _with_bad_row((50,), 37, 0.0).astype(dtype)
    q[45] = 0.0  # a later bad row must not be the one reported
    with pytest.raises(ValueError, match=re.escape(f"{arg}[37] has zero norm")):
        QUAT_CALLS[call](q)


@pytest.mark.parametrize("call", list(QUAT_CALLS))
def test_multi_dim_index_is_named(call):
    arg = _arg(call)
    q = _with_bad_row((5, 9), (3, 7), 0.0)
    with pytest.raises(ValueError, match=re.escape(f"{arg}[3, 7] has zero norm")):
        QUAT_CALLS[call](q)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("call", list(QUAT_CALLS))
def test_non_finite_row_is_named(call, bad):
    arg = _arg(call)
    q = _with_bad_row((5, 9), (2, 4, 1), bad)
    msg = re.escape(f"{arg}[2, 4] is not finite (NaN or infinity)")
    with pytest.raises(ValueError, match=msg):
        QUAT_CALLS[call](q)


def test_nan_beats_a_later_zero_and_vice_versa():
    q = np.tile(np.array(IDENT), (10, 1))
    q[3, 0], q[6] = np.nan, 0.0
    with pytest.raises(ValueError, match=re.escape("quat[3] is not finite")):
        dirinv.canonicalize(q)
    q[3], q[2] = IDENT, 0.0
    with pytest.raises(ValueError, match=re.escape("quat[2] has zero norm")):
        dirinv.canonicalize(q)


def test_first_bad_row_of_a_large_batch():
    """Large enough to run in parallel chunks: the first bad row is still the one named."""
    q = np.tile(np.array(IDENT, np.float32), (300_000, 1))
    q[299_999, 0] = np.nan
    q[170_001] = 0.0
    q[170_000, 2] = np.inf
    with pytest.raises(ValueError, match=re.escape("quat[170000] is not finite")):
        dirinv.yaw_quat(q)


def test_bad_rows_are_named_in_the_callers_own_shape():
    """Under broadcasting the index is into the caller's array, not the broadcast one."""
    v = np.ones((6, 5, 3))
    q = _with_bad_row((6, 1), (4, 0), 0.0)  # (T, 1, 4) with (T, J, 3)
    for fn in (dirinv.rotate, dirinv.to_invariant):
        with pytest.raises(ValueError, match=re.escape("quat[4, 0] has zero norm")):
            fn(q, v)
    q = _with_bad_row((1, 5), (0, 2), 0.0)  # (1, J, 4) with (T, J, 3)
    for fn in (dirinv.rotate, dirinv.to_invariant):
        with pytest.raises(ValueError, match=re.escape("quat[0, 2] has zero norm")):
            fn(q, v)
    q = _with_bad_row((), (), 0.0)  # (4,) with (N, 3)
    with pytest.raises(ValueError, match=re.escape("quat has zero norm")):
        dirinv.rotate(q, v)
    vv = np.ones((5, 3))  # vectors (J, 3) shared by all frames
    vv[4, 2] = np.nan
    with pytest.raises(ValueError, match=re.escape("vectors[4] is not finite")):
        dirinv.to_invariant(np.tile(np.array(IDENT), (6, 1, 1)), vv)
    a = _with_bad_row((5, 1), (3, 0), 0.0)
    with pytest.raises(ValueError, match=re.escape("a[3, 0] has zero norm")):
        dirinv.multiply(a, np.ones((1, 4, 4)))
    with pytest.raises(ValueError, match=re.escape("b[3, 0] has zero norm")):
        dirinv.multiply(np.ones((1, 4, 4)), a)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_vector_is_named(bad):
    q = np.tile(np.array(IDENT), (4, 1, 1))
    v = np.ones((4, 6, 3))
    v[2, 3, 1] = bad
    v[3, 0, 0] = bad
    msg = re.escape("vectors[2, 3] is not finite (NaN or infinity); every row of `vectors` must be")
    for call in (
        lambda: dirinv.to_invariant(q, v),
        lambda: dirinv.rotate(q, v),
        lambda: dirinv.canonicalize_with_vectors(q[:, 0], v),
    ):
        with pytest.raises(ValueError, match=msg):
            call()


def test_row_error_carries_its_fields():
    q = np.tile(np.array(IDENT), (5, 1))
    q[3] = 0.0
    out = np.empty(5)
    with pytest.raises(_core.RowError) as info:
        _core.yaw_angle(q.reshape(-1), [1.0, 0.0, 0.0], "y", False, out)
    msg, arg, row, kind = info.value.args
    assert (msg, arg, row, kind) == ("quat[3] has zero norm", "quat", 3, "zero norm")
    assert isinstance(info.value, ValueError)


def test_nan_policy_errors_name_the_first_bad_row_across_chunks():
    # The binding runs big batches in chunks: a row error must still name the global row.
    q = np.tile([0.0, 0.0, 0.0, 1.0], (5_000_000, 1))
    q[4_300_001] = np.nan
    with pytest.raises(ValueError, match=r"quat\[4300001\] is not finite"):
        dirinv.canonicalize(q)


# -------------------------------------------- nan: exactly the bad rows are NaN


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


# ----------------------------- skip: searches and features leave bad frames out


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
