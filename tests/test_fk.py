"""Forward kinematics in the core (``dirinv.forward_kinematics``, ``Motion.global_quat`` /
``global_positions``): against ``dirinv.reference`` and the NumPy composition it replaced,
on the shared clips and on synthetic ones; shapes, dtypes, parents and bad rows."""

from __future__ import annotations

import numpy as np
import pytest
from amass_synthetic import amass_poses, write_body_model
from helpers import DATA, deepmimic_clips, random_quats

import dirinv
from dirinv import reference
from dirinv.io.body_model import load_body_model

SHARED_BVH = sorted(DATA.glob("**/*.bvh")) if DATA.is_dir() else []
SHARED_CLIPS = SHARED_BVH + deepmimic_clips()
shared_clips = pytest.mark.parametrize(
    "path",
    SHARED_CLIPS or [pytest.param(None, marks=pytest.mark.shared("bvh"))],
    ids=lambda p: getattr(p, "stem", ""),
)

#: A 31-joint tree (a CMU rig without end sites).
PARENTS = np.array(
    [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 15, 13, 17, 18, 19, 20, 21, 20, 13]
    + [24, 25, 26, 27, 28, 27]
)


def numpy_composition(m: dirinv.Motion):
    """What Motion.global_quat/global_positions did before the core FK: one batched
    multiply and rotate per joint."""
    T, J = m.num_frames, m.num_joints
    gq = np.empty((T, J, 4), dtype=m.local_quat.dtype)
    gq[:, 0] = dirinv.multiply(m.local_quat[:, 0], [0.0, 0.0, 0.0, 1.0])
    for j in range(1, J):
        gq[:, j] = dirinv.multiply(gq[:, m.parents[j]], m.local_quat[:, j])
    pos = np.empty((T, J, 3), dtype=np.result_type(m.root_pos.dtype, gq.dtype))
    pos[:, 0] = m.root_pos
    for j in range(1, J):
        p = m.parents[j]
        off = m.offsets[j] if m.local_pos is None else m.local_pos[:, j]
        pos[:, j] = pos[:, p] + dirinv.rotate(gq[:, p], off)
    return gq, pos


def _clip(T=50, dtype=np.float64, seed=0, local_pos=False):
    rng = np.random.default_rng(seed)
    J = len(PARENTS)
    lq = random_quats(rng, (T, J), dtype) * rng.uniform(0.5, 2.0, (T, J, 1)).astype(dtype)
    off = rng.normal(size=(J, 3))
    rp = rng.normal(size=(T, 3)).astype(dtype)
    lp = rng.normal(size=(T, J, 3)).astype(dtype) if local_pos else None
    return lq, off, rp, lp


def _scale(pos):
    return max(1.0, float(np.abs(pos).max(initial=0.0)))


@shared_clips
def test_shared_clips_match_reference_and_numpy_composition(path):
    m = dirinv.read_motion(path)
    gq, pos = m.forward_kinematics()
    assert gq.dtype == pos.dtype == np.float64
    rq, rpos = reference.forward_kinematics(
        m.local_quat, m.parents, m.offsets, m.root_pos, local_pos=m.local_pos
    )
    nq, npos = numpy_composition(m)
    tol = 1e-12 * _scale(rpos)  # positions in the file's units (centimetres for CMU)
    assert np.abs(gq - rq).max() <= 1e-12
    assert np.abs(pos - rpos).max() <= tol
    assert np.abs(gq - nq).max() <= 1e-12
    assert np.abs(pos - npos).max() <= tol
    np.testing.assert_array_equal(m.global_quat(), gq)
    np.testing.assert_array_equal(m.global_positions(), pos)
    assert np.abs(m.global_positions(gq) - pos).max() <= tol


@pytest.mark.parametrize("local_pos", [False, True])
@pytest.mark.parametrize("T", [0, 1, 7, 40_001])  # 40_001: parallel chunks
def test_synthetic_clips_match_reference(T, local_pos):
    lq, off, rp, lp = _clip(T, local_pos=local_pos)
    gq, pos = dirinv.forward_kinematics(lq, PARENTS, off, rp, local_pos=lp)
    assert gq.shape == (T, 31, 4) and pos.shape == (T, 31, 3)
    rq, rpos = reference.forward_kinematics(lq, PARENTS, off, rp, local_pos=lp)
    np.testing.assert_allclose(gq, rq, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pos, rpos, rtol=0, atol=1e-12 * _scale(rpos))


def test_threads_do_not_change_results():
    lq, off, rp, _ = _clip(30_000, seed=3)
    try:
        dirinv.set_num_threads(1)
        a = dirinv.forward_kinematics(lq, PARENTS, off, rp)
        dirinv.set_num_threads(3)
        b = dirinv.forward_kinematics(lq, PARENTS, off, rp)
    finally:
        dirinv.set_num_threads(0)
    np.testing.assert_array_equal(a.global_quat, b.global_quat)
    np.testing.assert_array_equal(a.global_positions, b.global_positions)


def test_dtypes_f32_and_mixed():
    lq, off, rp, _ = _clip(200, dtype=np.float32)
    gq, pos = dirinv.forward_kinematics(lq, PARENTS, off, rp)
    assert gq.dtype == pos.dtype == np.float32
    rq, rpos = reference.forward_kinematics(lq, PARENTS, off, rp)
    np.testing.assert_allclose(gq, rq, atol=2e-5)
    np.testing.assert_allclose(pos, rpos, atol=1e-4 * _scale(rpos))
    # float32 only when every input is: a float64 root position makes everything float64.
    gq64, pos64 = dirinv.forward_kinematics(lq, PARENTS, off, rp.astype(np.float64))
    assert gq64.dtype == pos64.dtype == np.float64
    m = dirinv.Motion([f"j{i}" for i in range(31)], PARENTS, off, 0.1, "y", rp, lq)
    assert m.global_quat().dtype == np.float32
    assert m.global_positions().dtype == np.float32
    # Lists and non-contiguous views are fine.
    gqv, _ = dirinv.forward_kinematics(
        np.asarray(lq, np.float64)[::2], PARENTS.tolist(), off.tolist(), rp[::2]
    )
    np.testing.assert_allclose(gqv, rq[::2], atol=2e-5)


def test_shapes_are_checked():
    lq, off, rp, lp = _clip(5, local_pos=True)
    fk = dirinv.forward_kinematics
    with pytest.raises(ValueError, match=r"`local_quat` to have shape \(T, 31, 4\)"):
        fk(lq[:, :30], PARENTS, off, rp)
    with pytest.raises(ValueError, match=r"`local_quat` to have shape"):
        fk(lq[0], PARENTS, off, rp)
    with pytest.raises(ValueError, match=r"`root_pos` to have shape \(5, 3\)"):
        fk(lq, PARENTS, off, rp[:4])
    with pytest.raises(ValueError, match=r"`offsets` to have shape \(31, 3\)"):
        fk(lq, PARENTS, off[:30], rp)
    with pytest.raises(ValueError, match=r"`local_pos` to have shape \(5, 31, 3\)"):
        fk(lq, PARENTS, off, rp, local_pos=lp[:, :3])
    with pytest.raises(ValueError, match="`parents` must be a 1-D array of integer"):
        fk(lq, PARENTS.astype(float), off, rp)
    with pytest.raises(ValueError, match="`on_invalid` must be"):
        fk(lq, PARENTS, off, rp, on_invalid="skip")


@pytest.mark.parametrize(
    "parents,match",
    [
        ([0, 0, 1], r"`parents\[0\]` = 0: joint 0 is the root"),
        ([-1, 2, 0], r"`parents\[1\]` = 2: every joint's parent must come before it"),
        ([-1, 0, 3], r"`parents\[2\]` = 3"),
        ([-1, 0, -1], r"`parents\[2\]` = -1"),
        ([-1, 0, 2], r"`parents\[2\]` = 2"),
    ],
)
def test_parents_must_be_topologically_ordered(parents, match):
    with pytest.raises(ValueError, match=match):
        dirinv.forward_kinematics(np.tile([0.0, 0, 0, 1], (2, 3, 1)), parents, np.zeros((3, 3)),
                                  np.zeros((2, 3)))  # fmt: skip


def test_bad_rows_name_frame_and_joint_across_chunks():
    T = 40_000
    lq, off, rp, lp = _clip(T, local_pos=True)
    bad = lq.copy()
    bad[31_234, 13] = 0.0
    bad[35_000, 2, 1] = np.nan
    fk = dirinv.forward_kinematics
    with pytest.raises(ValueError, match=r"local_quat\[31234, 13\] has zero norm"):
        fk(bad, PARENTS, off, rp)
    m = dirinv.Motion([f"j{i}" for i in range(31)], PARENTS, off, 0.1, "y", rp, lq.copy())
    m.local_quat[31_234, 13] = 0.0  # changed in place, after the constructor's checks
    with pytest.raises(ValueError, match=r"local_quat\[31234, 13\] has zero norm"):
        m.global_quat()
    with pytest.raises(ValueError, match=r"local_quat\[31234, 13\] has zero norm"):
        m.global_positions()
    r = rp.copy()
    r[20_001, 2] = np.inf
    with pytest.raises(ValueError, match=r"root_pos\[20001\] is not finite.*finite vector"):
        fk(lq, PARENTS, off, r)
    lpb = lp.copy()
    lpb[39_999, 30, 0] = np.nan
    with pytest.raises(ValueError, match=r"local_pos\[39999, 30\] is not finite"):
        fk(lq, PARENTS, off, rp, local_pos=lpb)
    offb = off.copy()
    offb[4, 1] = np.inf
    with pytest.raises(ValueError, match=r"offsets\[4\] is not finite"):
        fk(lq, PARENTS, offb, rp)


def test_nan_policy_poisons_what_depends_on_a_bad_row():
    lq, off, rp, _ = _clip(100)
    bad = lq.copy()
    bad[60, 13] = 0.0
    gq, pos = dirinv.forward_kinematics(bad, PARENTS, off, rp, on_invalid="nan")
    rq, rpos = reference.forward_kinematics(lq, PARENTS, off, rp)
    below = [j for j in range(31) if j == 13 or 13 in _ancestors(j)]
    children = [j for j in below if j != 13]
    assert np.isnan(gq[60, below]).all() and np.isnan(pos[60, children]).all()
    keep_q = np.ones(gq.shape[:2], bool)
    keep_q[60, below] = False
    keep_p = np.ones(gq.shape[:2], bool)
    keep_p[60, children] = False
    np.testing.assert_allclose(gq[keep_q], rq[keep_q], atol=1e-12)
    np.testing.assert_allclose(pos[keep_p], rpos[keep_p], atol=1e-12 * _scale(rpos))


def _ancestors(j):
    out = []
    while PARENTS[j] >= 0:
        j = int(PARENTS[j])
        out.append(j)
    return out


def test_body_model_joints_unchanged(tmp_path):
    """The AMASS body-model path (BodyModel.motion -> global_positions) runs the core FK; its
    SMPL-H/SMPL-X joints equal the per-joint NumPy composition and the reference."""
    for J in (52, 55):
        bm = load_body_model(write_body_model(tmp_path / f"model{J}.npz", J))
        poses = amass_poses(300, 3 * J)
        betas = np.linspace(-1, 1, 10)
        m = bm.motion(poses, np.ones((300, 3)), betas)
        joints = bm.joints(poses, np.ones((300, 3)), betas)
        _, npos = numpy_composition(m)
        _, rpos = reference.forward_kinematics(m.local_quat, m.parents, m.offsets, m.root_pos)
        np.testing.assert_allclose(joints, npos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(joints, rpos, rtol=0, atol=1e-12)


def test_features_unchanged_against_the_numpy_composition():
    """features() computes its FK in the core; the joint arrays equal those of the NumPy
    composition it replaced."""
    lq, off, rp, _ = _clip(300, seed=9)
    m = dirinv.Motion([f"j{i}" for i in range(31)], PARENTS, off, 1 / 30, "y", rp, lq)
    gq, pos = numpy_composition(m)
    f = dirinv.features(m, kind="gf")
    np.testing.assert_allclose(f["joint_pos"], pos - rp[:, None], atol=1e-12)
    np.testing.assert_allclose(f["joint_vel"], np.diff(pos, axis=0) * 30, atol=1e-10)
    np.testing.assert_allclose(np.abs(f["joint_rot"]), np.abs(gq), atol=1e-12)
