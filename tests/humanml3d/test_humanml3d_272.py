"""HumanML3D-272 (MotionStreamer's representation): features272 / recover272 against the
formulas of their published code (written out here, frame by frame), round trips, the dim
heading on clips where the pelvis' z axis turns vertical, and their shipped example when a
checkout is named by ``MOTIONSTREAMER_272_REPO``."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from amass_synthetic import write_body_model

from dirinv import humanml3d
from dirinv.io.body_model import load_body_model
from dirinv.rotations import axis_angle_to_quat, quat_to_axis_angle, quat_to_matrix

REPO_ENV = "MOTIONSTREAMER_272_REPO"


# ----------------------------------------------------------------------------- their formulas


def rodrigues(aa):
    """Axis-angle (3,) to a matrix, the textbook formula."""
    th = np.linalg.norm(aa)
    if th < 1e-12:
        return np.eye(3)
    k = aa / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def published_272(joints, poses):
    """face_z_transform.py then representation_272.py, one frame at a time, from their math:
    heading h = -atan2(R[0,2], R[2,2]) of the pelvis, Ry(h) = [[c,0,s],[0,1,0],[-s,0,c]],
    6D = the first two rows of a matrix."""
    T = len(joints)
    R = np.array([[rodrigues(p) for p in frame] for frame in poses.reshape(T, 22, 3)])
    # face_z_transform: turn the clip so that frame 0's heading is 0 (joints about +Y too)
    q = ry(-np.arctan2(R[0, 0, 0, 2], R[0, 0, 2, 2]))
    R[:, 0] = np.einsum("ij,tjk->tik", q, R[:, 0])
    pos = np.einsum("ij,tkj->tki", q, joints[:, :22])
    ori = pos[0, 0].copy()
    ori[1] = pos[:, :, 1].min()
    pos = pos - ori
    vel_root = pos[1:, 0] - pos[:-1, 0]
    pos[:, :, 0] -= pos[:, 0:1, 0]
    pos[:, :, 2] -= pos[:, 0:1, 2]
    h = np.array([-np.arctan2(R[t, 0, 0, 2], R[t, 0, 2, 2]) for t in range(T)])
    out = np.zeros((T, 272))
    out[0, 2] = out[0, 6] = 1
    for t in range(T):
        local = np.array([ry(h[t]) @ p for p in pos[t]])
        out[t, 8:74] = local.reshape(-1)
        rt = R[t].copy()
        rt[0] = ry(h[t]) @ rt[0]
        out[t, 140:272] = rt[:, :2, :].reshape(-1)
        if t:
            out[t, 0:2] = (ry(h[t - 1]) @ vel_root[t - 1])[[0, 2]]
            out[t, 2:8] = ry(h[t] - h[t - 1])[:2, :].reshape(-1)
            out[t, 74:140] = out[t, 8:74] - out[t - 1, 8:74]
    return out


def published_recover(vecs):
    """recover_from_local_position: heading accumulated G[t] = D[t] @ G[t-1]."""
    T = len(vecs)
    G = []
    for t in range(T):
        a1, a2 = vecs[t, 2:5], vecs[t, 5:8]
        b1 = a1 / np.linalg.norm(a1)
        b2 = a2 - b1 @ a2 * b1
        b2 /= np.linalg.norm(b2)
        D = np.stack([b1, b2, np.cross(b1, b2)])
        G.append(D if t == 0 else D @ G[-1])
    root = np.zeros(3)
    out = np.zeros((T, 22, 3))
    for t in range(T):
        if t:
            root = root + G[t - 1].T @ np.array([vecs[t, 0], 0, vecs[t, 1]])
        out[t] = (G[t].T @ vecs[t, 8:74].reshape(22, 3).T).T + [root[0], 0, root[2]]
    return out


# ----------------------------------------------------------------------------- clips


@pytest.fixture(scope="module")
def body(tmp_path_factory):
    path = tmp_path_factory.mktemp("bm272") / "model.npz"
    return load_body_model(write_body_model(path, 52, seed=3))


def fk(bm, poses, trans):
    """Y-up joints (T, 22, 3) of 22 axis-angle rotations (the root's in the Y-up world)."""
    T = len(poses)
    full = np.zeros((T, bm.pose_width))
    full[:, :66] = poses.reshape(T, 66)
    return bm.joints(full, trans)[:, :22]


def walking(T=40, seed=0, turn=1.5):
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 1, T)
    poses = np.zeros((T, 22, 3))
    poses[:, 0, 1] = turn * a + 0.7  # turning about +Y, not facing +Z on frame 0
    poses[:, 0, 0] = 0.1 * np.sin(6 * a)
    poses[:, 1:] = 0.3 * np.sin(a[:, None, None] * rng.uniform(2, 9, (1, 21, 3)))
    trans = np.stack([np.sin(2 * a), 0.9 + 0.02 * np.sin(9 * a), 2 * a], -1)
    return poses, trans


def rotational(kind, T=60):
    """Y-up root rotations through what breaks a pelvis heading: a cartwheel (about the
    body's forward z), a forward roll (about its left x), lying on the back (pelvis z up)
    while turning about the vertical."""
    a = np.linspace(0, 2 * np.pi, T)
    z = 0 * a
    if kind == "cartwheel":
        root = axis_angle_to_quat(np.stack([z, z, a], -1))
    elif kind == "roll":
        root = axis_angle_to_quat(np.stack([a, z, z], -1))
    else:
        from dirinv import multiply

        back = axis_angle_to_quat(np.stack([z - np.pi / 2, z, z], -1))
        root = multiply(axis_angle_to_quat(np.stack([z, 0.5 * a, z], -1)), back)
    poses = np.zeros((T, 22, 3))
    poses[:, 0] = quat_to_axis_angle(root)
    poses[:, 1:] = 0.1 * np.sin(a[:, None, None] * np.arange(1, 64).reshape(1, 21, 3) / 7)
    trans = np.stack([np.linspace(0, 2, T), 0.9 + z, z], -1)
    return poses, trans


def aligned(joints, heading0):
    """The joints the 272 decoder gives back: turned by Ry(heading0), on the floor, root of
    frame 0 at the XZ origin."""
    pos = joints @ ry(heading0).T
    return pos - [pos[0, 0, 0], pos[..., 1].min(), pos[0, 0, 2]]


# ----------------------------------------------------------------------------- legacy


@pytest.mark.parametrize("seed", [0, 1])
def test_legacy_equals_the_published_formulas(body, seed):
    poses, trans = walking(seed=seed)
    joints = fk(body, poses, trans)
    got = humanml3d.features272(joints, poses)
    want = published_272(joints, poses)
    assert got.shape == (40, 272) and got.dtype == np.float64
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(humanml3d.recover272(got), published_recover(want), atol=1e-12)


def test_layout_frame_zero_and_dtype(body):
    poses, trans = walking()
    joints = fk(body, poses, trans).astype(np.float32)
    v = humanml3d.features272(joints, poses.astype(np.float32).reshape(40, 66))
    assert v.dtype == np.float64  # as their Representation_272 files
    assert list(humanml3d.LAYOUT272) == [
        "root_xz_velocity", "heading_velocity", "local_positions", "local_velocities",
        "local_rotations",
    ]  # fmt: skip
    np.testing.assert_array_equal(v[0, :2], 0)
    np.testing.assert_array_equal(v[0, 2:8], [1, 0, 0, 0, 1, 0])
    np.testing.assert_array_equal(v[0, 74:140], 0)
    local = v[:, 8:74].reshape(-1, 22, 3)
    np.testing.assert_allclose(local[:, 0, [0, 2]], 0, atol=1e-6)  # root at the XZ origin
    assert abs(local[..., 1].min()) < 1e-6  # on the floor


def test_any_turn_about_the_vertical_gives_the_same_vectors(body):
    poses, trans = walking()
    joints = fk(body, poses, trans)
    for mode in ("legacy", "dim"):
        base = humanml3d.features272(joints, poses, mode=mode)
        q = axis_angle_to_quat([0.0, 1.1, 0.0])
        from dirinv import multiply

        turned = poses.copy()
        turned[:, 0] = quat_to_axis_angle(multiply(q, axis_angle_to_quat(poses[:, 0])))
        moved = joints @ quat_to_matrix(q).T + [3.0, 0.5, -1.0]
        np.testing.assert_allclose(humanml3d.features272(moved, turned, mode=mode), base,
                                   atol=1e-9)  # fmt: skip


def test_face_z_in_parameter_space_or_on_the_joints_gives_the_same_vectors(body):
    """Theirs turns root orientation and trans (face_z_transform) before the body model; ours
    turns the joints: they differ by a horizontal offset (I - Q) J0, which the origin removes."""
    poses, trans = walking(seed=5)
    R0 = quat_to_matrix(axis_angle_to_quat(poses[0, 0]))
    q = ry(-np.arctan2(R0[0, 2], R0[2, 2]))
    turned = poses.copy()
    roots = np.einsum("ij,tjk->tik", q, quat_to_matrix(axis_angle_to_quat(poses[:, 0])))
    from dirinv.rotations import matrix_to_quat

    turned[:, 0] = quat_to_axis_angle(matrix_to_quat(roots))
    theirs = humanml3d.features272(fk(body, turned, trans @ q.T), turned)
    ours = humanml3d.features272(fk(body, poses, trans), poses)
    np.testing.assert_allclose(ours, theirs, atol=1e-12)
    assert np.abs(np.arctan2(theirs[1:, 4], theirs[1:, 2])).max() < 0.2


# ----------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("mode", ["legacy", "dim"])
def test_round_trip_to_joints_and_to_smpl(body, mode):
    poses, trans = walking(seed=2)
    joints = fk(body, poses, trans)
    v = humanml3d.features272(joints, poses, mode=mode)
    if mode == "legacy":
        R0 = quat_to_matrix(axis_angle_to_quat(poses[0, 0]))
        h0 = -np.arctan2(R0[0, 2], R0[2, 2])
    else:
        from dirinv.humanml3d import _rep272

        h0 = _rep272.dim_heading(quat_to_matrix(axis_angle_to_quat(poses[:, 0])))[0][0]
    want = aligned(joints, h0)
    np.testing.assert_allclose(humanml3d.recover272(v), want, atol=1e-12)
    smpl = humanml3d.recover272_smpl(v)
    np.testing.assert_allclose(smpl.poses[:, 1:], poses[:, 1:], atol=1e-10)
    np.testing.assert_allclose(smpl.root, want[:, 0], atol=1e-12)
    # the decoded SMPL parameters drive the body model to the decoded joints
    again = fk(body, smpl.poses, smpl.root - body.rest_joints()[0])
    np.testing.assert_allclose(again, want, atol=1e-10)


def test_recover_batches_and_float32():
    rng = np.random.default_rng(4)
    j = np.cumsum(rng.normal(scale=0.05, size=(3, 12, 22, 3)), axis=1)
    p = rng.normal(scale=0.3, size=(3, 12, 22, 3))
    v = np.stack([humanml3d.features272(j[i], p[i]) for i in range(3)])
    batch = humanml3d.recover272(v)
    assert batch.shape == (3, 12, 22, 3)
    for i in range(3):
        np.testing.assert_allclose(batch[i], humanml3d.recover272(v[i]), atol=1e-14)
    assert humanml3d.recover272(v.astype(np.float32)).dtype == np.float32
    assert humanml3d.recover272_smpl(v).poses.shape == (3, 12, 22, 3)


# ----------------------------------------------------------------------------- dim


@pytest.mark.parametrize("kind", ["cartwheel", "roll", "lying"])
def test_dim_on_rotational_clips_is_finite_smooth_and_decodes(body, kind):
    poses, trans = rotational(kind)
    joints = fk(body, poses, trans)
    v = humanml3d.features272(joints, poses, mode="dim")
    assert np.isfinite(v).all()
    from dirinv.humanml3d import _rep272

    h, res = _rep272.dim_heading(quat_to_matrix(axis_angle_to_quat(poses[:, 0])))
    np.testing.assert_allclose(humanml3d.recover272(v), aligned(joints, h[0]), atol=1e-10)
    smpl = humanml3d.recover272_smpl(v)
    np.testing.assert_allclose(smpl.poses[:, 1:], poses[:, 1:], atol=1e-10)
    # the heading steps stay small: the local frame follows the body, never spins
    step = np.arctan2(v[1:, 4], v[1:, 2])
    assert np.abs(step).max() < 0.3, (kind, np.abs(step).max())


@pytest.mark.parametrize("kind", ["roll", "lying"])
def test_legacy_heading_snaps_where_the_pelvis_z_is_vertical_dim_does_not(body, kind):
    poses, trans = rotational(kind)
    joints = fk(body, poses, trans)
    legacy = humanml3d.features272(joints, poses)
    dim = humanml3d.features272(joints, poses, mode="dim")
    assert np.isfinite(legacy).all()  # atan2 of (near) zeros: finite, but the heading snaps
    step = lambda v: np.abs(np.arctan2(v[1:, 4], v[1:, 2])).max()  # noqa: E731
    jump = lambda v: np.abs(np.diff(v[:, 8:74], axis=0)).max()  # noqa: E731
    assert step(legacy) > 3.0 and step(dim) < 0.1
    assert jump(dim) < 0.5 < 1.5 < jump(legacy)


def test_normalize_takes_272_statistics():
    rng = np.random.default_rng(7)
    v = rng.normal(size=(5, 272))
    mean, std = rng.normal(size=272), rng.uniform(0.5, 2, size=272)
    n = humanml3d.normalize(v, mean, std)
    np.testing.assert_allclose(n, (v - mean) / std)
    np.testing.assert_allclose(humanml3d.denormalize(n, mean, std), v)
    with pytest.raises(ValueError, match=r"\(\.\.\., 272\), got \(5, 263\)"):
        humanml3d.normalize(v[:, :263], mean, std)
    with pytest.raises(ValueError, match=r"\(263,\) or \(272,\)"):
        humanml3d.normalize(v, mean[:270], std[:270])


# ----------------------------------------------------------------------------- errors


def test_bad_inputs_are_named():
    j = np.zeros((5, 22, 3))
    p = np.zeros((5, 22, 3))
    with pytest.raises(ValueError, match=r"`joints` of shape \(T, >= 22, 3\)"):
        humanml3d.features272(np.zeros((5, 21, 3)), p)
    with pytest.raises(ValueError, match=r"`poses` of shape"):
        humanml3d.features272(j, np.zeros((5, 60)))
    with pytest.raises(ValueError, match="5 frames but `poses` has 4"):
        humanml3d.features272(j, p[:4])
    with pytest.raises(ValueError, match="at least 2"):
        humanml3d.features272(j[:1], p[:1])
    bad = p.copy()
    bad[3, 7] = np.nan
    with pytest.raises(ValueError, match=r"poses\[3, 7\] \(l_ankle\) is not finite"):
        humanml3d.features272(j, bad)
    with pytest.raises(ValueError, match="`mode` must be"):
        humanml3d.features272(j, p, mode="x")
    with pytest.raises(ValueError, match=r"\(\.\.\., T, 272\)"):
        humanml3d.recover272(np.zeros(272))
    with pytest.raises(ValueError, match="zero"):
        humanml3d.recover272(np.zeros((3, 272)))


# ----------------------------------------------------------------------------- their example


def _checkout() -> Path:
    root = os.environ.get(REPO_ENV)
    if not root:
        pytest.skip(f"set {REPO_ENV} to a checkout of Li-xingXiao/272-dim-Motion-Representation")
    path = Path(root)
    if not (path / "output" / "Representation_272").is_dir():
        pytest.skip(f"{REPO_ENV}={root} has no output/Representation_272/")
    return path


@pytest.mark.parametrize("name", ["000000.npy", "M000000.npy"])
def test_their_shipped_example(name):
    out = _checkout() / "output"
    joints = np.load(out / "smpl_85_face_z_transform_joints" / name)
    smpl = np.load(out / "smpl_85_face_z_transform" / name)
    theirs = np.load(out / "Representation_272" / name)
    for mode in ("legacy", "dim"):  # upright clip: the motion direction is the pelvis' z
        ours = humanml3d.features272(joints[:, :22], smpl[:, :66], mode=mode)
        np.testing.assert_allclose(ours, theirs, atol=2e-6)  # their float32 arithmetic
    back = humanml3d.recover272(theirs)
    j = joints[:, :22].astype(np.float64)
    np.testing.assert_allclose(back, j - [j[0, 0, 0], j[..., 1].min(), j[0, 0, 2]], atol=1e-6)
    rec = humanml3d.recover272_smpl(theirs)
    np.testing.assert_allclose(rec.poses[:, 1:].reshape(len(smpl), -1), smpl[:, 3:66],
                               atol=1e-5)  # fmt: skip


# ----------------------------------------------------------------------------- the build

HEADER = "source_path,start_frame,end_frame,new_name\n"
A = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # their compute_canonical_transform


@pytest.fixture(scope="module")
def models272(tmp_path_factory):
    """male/female SMPL-H, neutral SMPL-X (their infer_get_joints' model)."""
    root = tmp_path_factory.mktemp("models272")
    for gender, J, seed in (("male", 52, 0), ("female", 52, 5), ("neutral", 55, 9)):
        (root / gender).mkdir()
        write_body_model(root / gender / "model.npz", J, seed=seed)
    return root


def build272(tmp_path, models, rows, out="H", **kw):
    index = tmp_path / "index.csv"
    index.write_text(HEADER + "".join(",".join(map(str, r)) + "\n" for r in rows))
    kw.setdefault("workers", 1)
    return humanml3d.build(tmp_path / "AMASS", index, models, tmp_path / out, rep=272,
                           progress=False, **kw)  # fmt: skip


def clip(tmp_path, rel, **kw):
    from amass_synthetic import write_amass

    path = tmp_path / "AMASS" / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_amass(path, **kw)


def published_row(src, neutral, step, crop):
    """amass_process + face_z_transform + infer_get_joints + representation_272 of one clip,
    from their math: every step-th frame, [start:end], Z-up to Y-up by A (root rotation and
    trans), float32, the mirror in parameter space, joints from the neutral model."""
    z = np.load(src)
    p = z["poses"][::step, :66][crop].reshape(-1, 22, 3).astype(np.float64)
    t = z["trans"][::step][crop].astype(np.float64)
    betas = z["betas"][:10].astype(np.float32).astype(np.float64)
    root = np.array([A @ rodrigues(a) for a in p[:, 0]])
    p[:, 0] = quat_to_axis_angle(np.array([_quat(m) for m in root]))
    t = t @ A.T
    p, t = p.astype(np.float32).astype(np.float64), t.astype(np.float32).astype(np.float64)
    mp = p.copy()
    for a, b in ((1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21)):
        mp[:, [a, b]] = p[:, [b, a]]
    mp[..., 1:] *= -1
    mt = t * [-1, 1, 1]
    out = []
    for pp, tt in ((p, t), (mp, mt)):
        full = np.zeros((len(pp), neutral.pose_width))
        full[:, :66] = pp.reshape(len(pp), -1)
        joints = neutral.joints(full, tt, betas, num_betas=10)[:, :22]
        out.append(published_272(joints, pp))
    return out


def _quat(m):
    from dirinv.rotations import matrix_to_quat

    return matrix_to_quat(m)


def test_build_272_legacy_equals_the_published_pipeline(tmp_path, models272):
    src = clip(tmp_path, "KIT/3/walk_poses.npz", T=240, fps=120.0, seed=4, gender="female")
    src2 = clip(tmp_path, "CMU/1/run_poses.npz", T=150, fps=100.0, seed=5)
    rows = [("./pose_data/KIT/3/walk_poses.npy", "0.0", "40.0", "000000.npy"),
            ("./pose_data/CMU/1/run_poses.npy", 5, 1000, "000001.npy")]  # fmt: skip
    res = build272(tmp_path, models272, rows)
    assert res.errors == []
    neutral = load_body_model(models272 / "neutral" / "model.npz")
    every = []
    for path, step, crop, name in ((src, 4, slice(0, 40), "000000.npy"),
                                   (src2, 3, slice(5, 1000), "000001.npy")):  # fmt: skip
        want = published_row(path, neutral, step, crop)
        for w, n in zip(want, (name, "M" + name)):
            got = np.load(tmp_path / "H" / "Representation_272" / n)
            assert got.dtype == np.float64 and got.shape == w.shape
            np.testing.assert_allclose(got, w, atol=1e-9, err_msg=n)
            every.append(got)
    assert len(every[2]) == 50 - 5  # ceil(150 / 3) frames at "33.3 fps", cropped [5:]
    # cal_mean_std: concatenated, population std, each group's std its mean, float64
    data = np.concatenate(every)
    mean, std = data.mean(0), data.std(0)
    for sl in (slice(0, 2), slice(2, 8), slice(8, 74), slice(74, 140), slice(140, 272)):
        std[sl] = std[sl].mean()
    for name, want in (("Mean.npy", mean), ("Std.npy", std)):
        got = np.load(tmp_path / "H" / name)
        assert got.dtype == np.float64
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    assert not (tmp_path / "H" / "new_joint_vecs").exists()


def test_build_272_rows_that_fail_are_named(tmp_path, models272):
    clip(tmp_path, "KIT/1/slow_poses.npz", T=60, fps=25.0)
    clip(tmp_path, "KIT/1/ok_poses.npz", T=60, fps=60.0)
    rows = [("./pose_data/KIT/1/slow_poses.npy", 0, 10, "000000.npy"),
            ("./pose_data/humanact12/humanact12/P1.npy", 0, -1, "000001.npy"),
            ("./pose_data/KIT/1/ok_poses.npy", 9, 3, "000002.npy"),
            ("./pose_data/KIT/1/ok_poses.npy", 0, 1.5, "000003.npy"),
            ("./pose_data/KIT/1/ok_poses.npy", 0, 20, "000004.npy")]  # fmt: skip
    res = build272(tmp_path, models272, rows)
    errs = res.errors
    assert len(errs) == 4
    assert "line 2 (000000.npy)" in errs[0] and "25 fps is under MotionStreamer's 30" in errs[0]
    assert "line 3 (000001.npy)" in errs[1] and "no SMPL parameters" in errs[1]
    assert "line 4 (000002.npy)" in errs[2] and "start_frame 9 > end_frame 3" in errs[2]
    assert "line 5 (000003.npy)" in errs[3] and "not a whole number" in errs[3]
    assert np.load(tmp_path / "H/Representation_272/000004.npy").shape == (20, 272)
    # no neutral model: the row says which file is missing
    bare = tmp_path / "bare"
    (bare / "male").mkdir(parents=True)
    res = build272(tmp_path, bare, rows[4:], out="B")
    assert "neutral body model" in res.errors[0] and "line 2 (000004.npy)" in res.errors[0]


def test_build_272_dim_resamples_to_30_fps_and_survives_lying_down(tmp_path, models272):
    poses = np.zeros((100, 156))
    a = np.linspace(0, np.pi, 100)
    # Z-up AMASS: lying on the back (pelvis z up the world's +Z) turning about the vertical
    stand = axis_angle_to_quat([0.0, 0.0, 0.0])
    from dirinv import multiply

    root = multiply(axis_angle_to_quat(np.stack([0 * a, 0 * a, a], -1)),
                    np.broadcast_to(stand, (100, 4)))  # fmt: skip
    poses[:, :3] = quat_to_axis_angle(root)
    poses[:, 3:66] = 0.1 * np.sin(a[:, None] * np.arange(1, 64) / 3)
    clip(tmp_path, "KIT/2/lie_poses.npz", T=100, fps=50.0, poses=poses)
    rows = [("./pose_data/KIT/2/lie_poses.npy", 0, 1000, "000000.npy")]
    legacy = build272(tmp_path, models272, rows, out="L")
    dim = build272(tmp_path, models272, rows, out="D", mode="dim")
    assert legacy.errors == dim.errors == []
    lv = np.load(tmp_path / "L/Representation_272/000000.npy")
    dv = np.load(tmp_path / "D/Representation_272/000000.npy")
    assert len(lv) == 100  # int(50 / 30) = 1: their 50 fps stays 50 fps
    assert len(dv) == 60  # 99 frames at 50 fps = 1.98 s -> 60 samples at 30 fps
    assert np.isfinite(dv).all() and np.isfinite(dim.std).all()
    step = lambda v: np.abs(np.arctan2(v[1:, 4], v[1:, 2])).max()  # noqa: E731
    assert step(dv) < 0.2 < 3.0 < step(lv)


def test_build_272_cli_equals_the_python_api(tmp_path, models272, capsys):
    from dirinv import cli

    for i in range(3):
        clip(tmp_path, f"KIT/s/a{i}_poses.npz", T=90, fps=60.0, seed=30 + i)
    rows = [(f"./pose_data/KIT/s/a{i}_poses.npy", i, 30 + i, f"00000{i}.npy") for i in range(3)]
    api = build272(tmp_path, models272, rows)
    assert api.errors == []
    args = ["humanml3d", "build", "--amass", str(tmp_path / "AMASS"), "--index",
            str(tmp_path / "index.csv"), "--model", str(models272), "--out", str(tmp_path / "C"),
            "--rep", "272", "--workers", "2"]  # fmt: skip
    assert cli.main(args) == 0
    assert "3 rows written" in capsys.readouterr().out
    files = sorted(p.relative_to(tmp_path / "H") for p in (tmp_path / "H").rglob("*.npy"))
    assert len(files) == 2 + 3 * 2
    for rel in files:
        assert (tmp_path / "H" / rel).read_bytes() == (tmp_path / "C" / rel).read_bytes(), rel
    before = (tmp_path / "C/Std.npy").read_bytes()
    assert cli.main([*args, "--skip-existing", "--workers", "1", "--no-sync"]) == 0
    assert "0 rows written, 3 skipped" in capsys.readouterr().out
    assert (tmp_path / "C/Std.npy").read_bytes() == before  # moments read back from the files
    with pytest.raises(ValueError, match="`rep` must be 263 or 272"):
        humanml3d.build(tmp_path, tmp_path / "index.csv", models272, tmp_path / "X", rep=264)


def test_their_shipped_amass_input_through_the_row_reader():
    """Their datasets/amass_data/test.npz and test_t2m.csv give their output/smpl_85 (the
    parameters after the frame step, crop, Z-up to Y-up and mirror). Quirk: the shipped
    example was made at 60 fps (1287 frames of a 2575-frame 120-fps clip), not the 30 fps
    their amass_process.py sets, so it is read here with target=60."""
    from dirinv.humanml3d import _build, _build272

    root = _checkout()
    src = root / "datasets" / "amass_data" / "test.npz"
    if not src.is_file():
        pytest.skip(f"{src} is not in the checkout")
    rows = _build.read_index(root / "test_t2m.csv", root)
    assert [(r.start_frame, r.end_frame, r.new_name) for r in rows] == [
        ("0.0", "1287.0", "000000.npy")
    ]
    row = _build.IndexRow(str(root / "test_t2m.csv"), 2, rows[0].source_path, "0.0", "1287.0",
                          "000000.npy", str(src))  # fmt: skip
    poses, trans, betas = _build272.row_smpl(row, "legacy", target=60)
    for (p, t), name in (((poses, trans), "000000.npy"),
                         (_build272.mirror_smpl(poses, trans), "M000000.npy")):  # fmt: skip
        theirs = np.load(root / "output" / "smpl_85" / name)
        assert len(theirs) == len(p) == 1287
        np.testing.assert_allclose(p.reshape(len(p), -1), theirs[:, :66], atol=1e-6)
        np.testing.assert_allclose(t, theirs[:, 72:75], atol=1e-6)
        np.testing.assert_allclose(betas, theirs[0, 75:], atol=1e-6)
