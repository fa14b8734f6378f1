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

