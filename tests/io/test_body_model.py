"""SMPL-H / SMPL-X body models, joints only: loading, checks, rest joints, and the joints
against the ``smplx`` package on synthetic model files with the real keys and shapes."""

from __future__ import annotations

import numpy as np
import pytest
from amass_synthetic import SMPLH, SMPLX, amass_poses, parents, rest_joints, write_body_model

import dirinv
from dirinv.io.body_model import (
    SMPLH_JOINT_NAMES,
    SMPLX_JOINT_NAMES,
    BodyModel,
    load_body_model,
)


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    return {J: write_body_model(d / f"model{J}.npz", J) for J in (52, 55)}


@pytest.mark.parametrize("J", [52, 55])
def test_load_reads_the_tree_and_the_rest_joints(models, J):
    bm = load_body_model(models[J])
    assert bm.kind == ("SMPL-H" if J == 52 else "SMPL-X")
    assert bm.num_joints == J and bm.pose_width == 3 * J
    assert bm.joint_names == (SMPLH_JOINT_NAMES if J == 52 else SMPLX_JOINT_NAMES)
    np.testing.assert_array_equal(bm.parents[1:], parents(J)[1:])
    assert bm.parents[0] == -1
    # The template's regressed joints are the skeleton the file was built on.
    np.testing.assert_allclose(bm.rest_joints(), rest_joints(J), atol=1e-6)  # float32 file
    # SMPL-X: shape part only (300 of 400); SMPL-H: all 16.
    assert bm.num_betas == (16 if J == 52 else 300)
    assert load_body_model(models[J]) is bm  # cached per file


@pytest.mark.parametrize("J", [52, 55])
def test_rest_joints_follow_the_shaped_template(models, J):
    z = np.load(models[J])
    bm = load_body_model(models[J])
    betas = np.random.default_rng(3).normal(size=20)
    n = 16  # SMPL-H has 16 directions; SMPL-X gets 16 of its 300 from 16 betas
    b = betas[:16]
    v_shaped = z["v_template"] + z["shapedirs"][:, :, :n] @ b
    np.testing.assert_allclose(bm.rest_joints(b), z["J_regressor"] @ v_shaped, atol=1e-12)
    if J == 52:  # betas beyond the model's 16 directions are ignored
        np.testing.assert_allclose(bm.rest_joints(betas), bm.rest_joints(b), atol=0)
    ten = z["v_template"] + z["shapedirs"][:, :, :10] @ b[:10]
    np.testing.assert_allclose(bm.rest_joints(b, num_betas=10), z["J_regressor"] @ ten, atol=1e-12)
    short = bm.rest_joints(b[:3])  # fewer betas: the rest are zero
    np.testing.assert_allclose(short, bm.rest_joints(np.r_[b[:3], np.zeros(13)]), atol=1e-14)


def test_motion_is_the_shaped_skeleton_at_trans(models):
    bm = load_body_model(models[52])
    betas = np.linspace(-1, 1, 16)
    poses = np.zeros((2, 156))
    trans = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    m = bm.motion(poses, trans, betas, frame_time=0.01, name="x")
    assert (m.up, m.facing, m.lateral, m.frame_time, m.name) == (
        "z",
        (0.0, 0.0, 1.0),
        (-1.0, 0.0, 0.0),
        0.01,
        "x",
    )
    np.testing.assert_allclose(
        m.global_positions()[0], bm.rest_joints(betas) + trans[0], atol=1e-12
    )
    np.testing.assert_allclose(bm.joints(poses, trans, betas), m.global_positions(), atol=0)


def test_rest_pose_axes_are_what_the_rig_inference_finds(models):
    """+Z forward and -X (the body's right) are SMPL's root-frame axes: infer_facing agrees."""
    for J in (52, 55):
        bm = load_body_model(models[J])
        f, lat = dirinv.io.infer_facing(bm.motion(np.zeros((1, 3 * J))))
        assert np.dot(f, (0, 0, 1)) > 0.99 and np.dot(lat, (-1, 0, 0)) > 0.99


def _write_broken(path, J=52, **override):
    write_body_model(path, J)
    arrays = dict(np.load(path))
    for k, v in override.items():
        if v is None:
            del arrays[k]
        else:
            arrays[k] = v
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    "override, message",
    [
        ({"J_regressor": None}, "missing key 'J_regressor'"),
        ({"v_template": None}, "missing key 'v_template'"),
        ({"kintree_table": np.zeros((2, 24), np.int64)}, r"\(2, 52\) for SMPL-H .* got \(2, 24\)"),
        ({"J_regressor": np.zeros((52, 100))}, r"'J_regressor' must have shape \(52, 6890\)"),
        ({"v_template": np.zeros((6890, 2))}, r"'v_template' must have shape \(V, 3\)"),
        ({"shapedirs": np.zeros((6890, 16))}, r"'shapedirs' must have shape \(6890, 3, S\)"),
        ({"shapedirs": np.full((6890, 3, 16), np.nan)}, "'shapedirs' is not finite"),
        ({"J_regressor": np.array([["a"] * 6890] * 52)}, "'J_regressor' must hold numbers"),
    ],
)
def test_bad_model_files_are_named(tmp_path, override, message):
    path = _write_broken(tmp_path / "bad.npz", **override)
    with pytest.raises(ValueError, match=message) as e:
        load_body_model(path)
    assert "bad.npz" in str(e.value)


def test_a_tree_out_of_order_and_a_pickled_regressor_are_rejected(tmp_path):
    kt = np.stack([parents(52), np.arange(52)])
    kt[0, 5] = 9
    with pytest.raises(ValueError, match=r"kintree_table\[0, 5\] = 9"):
        load_body_model(_write_broken(tmp_path / "order.npz", kintree_table=kt))
    obj = np.empty((), dtype=object)
    obj[()] = {"sparse": True}
    with pytest.raises(ValueError, match="cannot read 'J_regressor' without unpickling"):
        load_body_model(_write_broken(tmp_path / "pickled.npz", J_regressor=obj))
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="not an .npz"):
        load_body_model(tmp_path / "text.npz")


def test_only_the_joint_arrays_are_read(tmp_path, monkeypatch):
    """posedirs, weights and f (the mesh) are never loaded."""
    path = write_body_model(tmp_path / "m.npz", 52)
    read = []
    original = np.lib.npyio.NpzFile.__getitem__

    def spy(self, key):
        read.append(key)
        return original(self, key)

    monkeypatch.setattr(np.lib.npyio.NpzFile, "__getitem__", spy)
    load_body_model(path)
    assert set(read) == {"v_template", "shapedirs", "J_regressor", "kintree_table"}


def test_wrong_pose_width_is_named(models):
    bm = load_body_model(models[55])
    with pytest.raises(ValueError, match=r"\(T, 165\) for SMPL-X \(55 joints\), got \(3, 156\)"):
        bm.motion(np.zeros((3, 156)))


def test_body_model_can_be_built_in_memory():
    bm = BodyModel("toy", ("pelvis", "a"), np.array([-1, 0]), np.array([[0, 0, 0], [1.0, 0, 0]]),
                   np.zeros((2, 3, 1)), "")  # fmt: skip
    quarter = [0, 0, np.pi / 2, 0, 0, 0]  # pelvis 90 deg about Z: +X -> +Y
    np.testing.assert_allclose(bm.joints([quarter])[0, 1], [0, 1, 0], atol=1e-15)


# ----------------------------------------------------------------------------- smplx


def _smplx_model(path, J, dtype):
    pytest.importorskip("torch", reason="pip install 'dirinv[smplx]' (smplx, torch)")
    smplx = pytest.importorskip("smplx", reason="pip install 'dirinv[smplx]' (smplx, torch)")

    kw = dict(model_path=str(path), ext="npz", use_pca=False, flat_hand_mean=True, num_betas=16)
    return smplx.SMPLH(**kw, dtype=dtype) if J == 52 else smplx.SMPLX(**kw, dtype=dtype)


def _smplx_joints(model, poses, trans, betas, J):
    torch = pytest.importorskip("torch", reason="pip install 'dirinv[smplx]' (smplx, torch)")

    dt = model.shapedirs.dtype
    P = torch.tensor(poses, dtype=dt)
    T = P.shape[0]
    nb = model.num_betas
    kw = dict(
        global_orient=P[:, :3], body_pose=P[:, 3:66], transl=torch.tensor(trans, dtype=dt),
        betas=torch.tensor(betas[:nb], dtype=dt)[None].repeat(T, 1),
    )  # fmt: skip
    if J == 52:
        kw.update(left_hand_pose=P[:, 66:111], right_hand_pose=P[:, 111:])
    else:
        kw.update(
            jaw_pose=P[:, 66:69], leye_pose=P[:, 69:72], reye_pose=P[:, 72:75],
            left_hand_pose=P[:, 75:120], right_hand_pose=P[:, 120:],
            expression=torch.zeros(T, 10, dtype=dt),
        )  # fmt: skip
    with torch.no_grad():
        return model(**kw).joints.numpy()


@pytest.mark.parametrize("J", [52, 55])
@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_joints_equal_smplx(models, J, dtype):
    """smplx's forward (its first J joints; it appends landmark joints after them).

    smplx's Rodrigues adds 1e-8 to every rotation vector before taking its norm, a bias of
    about 1e-8 rad per joint: float64 agrees to 1e-7 here, exactly in the next test."""
    torch = pytest.importorskip("torch", reason="pip install 'dirinv[smplx]' (smplx, torch)")

    model = _smplx_model(models[J], J, getattr(torch, dtype))
    rng = np.random.default_rng(J)
    poses = amass_poses(30, 3 * J, seed=J, dtype=np.dtype(dtype))
    trans = rng.normal(size=(30, 3)).astype(dtype)
    betas = rng.normal(size=16)
    ref = _smplx_joints(model, poses, trans, betas, J)
    assert ref.shape[1] > J  # the extra landmark joints come after the kinematic ones
    bm = load_body_model(models[J])
    mine = bm.motion(poses, trans, betas, num_betas=model.num_betas).global_positions()
    assert mine.dtype == np.dtype(dtype)
    np.testing.assert_allclose(mine, ref[:, :J], atol=1e-5 if dtype == "float32" else 1e-7)


@pytest.mark.parametrize("J", [52, 55])
def test_joints_equal_smplx_lbs_exactly_in_float64(models, J):
    """smplx's lbs on the same rotation matrices (no Rodrigues epsilon): 1e-9."""
    torch = pytest.importorskip("torch", reason="pip install 'dirinv[smplx]' (smplx, torch)")

    smplx = pytest.importorskip("smplx")
    model = _smplx_model(models[J], J, torch.float64)
    rng = np.random.default_rng(7)
    poses = amass_poses(25, 3 * J, seed=11)
    trans = rng.normal(size=(25, 3))
    betas = rng.normal(size=16)
    mats = dirinv.quat_to_matrix(dirinv.axis_angle_to_quat(poses.reshape(25, J, 3)))
    nb = model.num_betas
    b = torch.tensor(betas[:nb])[None].repeat(25, 1)
    with torch.no_grad():
        _, joints = smplx.lbs.lbs(
            b, torch.tensor(mats), model.v_template, model.shapedirs, model.posedirs,
            model.J_regressor, model.parents, model.lbs_weights, pose2rot=False,
        )  # fmt: skip
    ref = joints.numpy() + trans[:, None]
    mine = load_body_model(models[J]).joints(poses, trans, betas, num_betas=nb)
    np.testing.assert_allclose(mine, ref, atol=1e-9)


def test_real_file_shapes_are_what_the_fixture_writes(models):
    """The synthetic files carry the real keys and shapes of SMPL-H and SMPL-X files."""
    for J, spec in ((52, SMPLH), (55, SMPLX)):
        z = np.load(models[J])
        assert z["v_template"].shape == (spec["V"], 3)
        assert z["shapedirs"].shape == (spec["V"], 3, spec["S"])
        assert z["J_regressor"].shape == (J, spec["V"])
        assert z["kintree_table"].shape == (2, J)
        assert z["posedirs"].shape == (spec["V"], 3, 9 * (J - 1))
        assert z["weights"].shape == (spec["V"], J)
        assert z["f"].shape == (spec["F"], 3)
