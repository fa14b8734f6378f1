"""read_amass: root-only and full-skeleton reads of synthetic AMASS clips (SMPL-H and SMPL-X
widths, both frame-rate key names), resampling, facing, read_motion and CLI recognition,
error messages, and HumanML3D's joints."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from amass_synthetic import write_amass, write_body_model

import dirinv
from dirinv import MotionFileError, read_amass, read_motion
from dirinv.cli import collect_paths
from dirinv.io.amass import HUMANML3D_JOINT_NAMES, humanml3d_joints, humanml3d_step
from dirinv.io.body_model import load_body_model


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    return {J: write_body_model(d / f"model{J}.npz", J) for J in (52, 55)}


@pytest.mark.parametrize("width", [156, 165])
@pytest.mark.parametrize("key", ["mocap_framerate", "mocap_frame_rate"])
def test_root_only_read(tmp_path, width, key):
    path = write_amass(tmp_path / "clip_poses.npz", T=50, width=width, fps=60.0, rate_key=key)
    z = np.load(path)
    m = read_amass(path)
    assert (m.num_frames, m.num_joints, m.joint_names, m.up) == (50, 1, ["pelvis"], "z")
    assert m.frame_time == pytest.approx(1 / 60)
    assert (m.facing, m.lateral) == ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))
    assert (m.name, m.source) == ("clip_poses", str(path))
    np.testing.assert_array_equal(m.root_pos, z["trans"])
    np.testing.assert_allclose(m.root_quat, dirinv.axis_angle_to_quat(z["poses"][:, :3]), atol=0)
    # Enough for the direction search.
    assert dirinv.motion_direction(m).clearance_deg > 0


@pytest.mark.parametrize("J", [52, 55])
def test_full_skeleton_read(tmp_path, models, J):
    path = write_amass(tmp_path / "clip.npz", T=40, width=3 * J)
    z = np.load(path)
    m = read_amass(path, model=models[J])
    bm = load_body_model(models[J])
    assert m.joint_names == list(bm.joint_names) and m.num_frames == 40
    assert (m.up, m.facing, m.lateral) == ("z", (0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))
    rest = bm.rest_joints(z["betas"])
    np.testing.assert_allclose(m.offsets[1:], rest[1:] - rest[bm.parents[1:]], atol=1e-12)
    np.testing.assert_allclose(m.root_pos, z["trans"] + rest[0], atol=1e-12)
    expected = bm.joints(z["poses"], z["trans"], z["betas"])
    np.testing.assert_allclose(m.global_positions(), expected, atol=0)
    # A BodyModel or a gender mapping does the same.
    np.testing.assert_array_equal(read_amass(path, model=bm).root_pos, m.root_pos)
    by_gender = read_amass(path, model={"female": "unused.npz", "MALE": models[J]})
    np.testing.assert_array_equal(by_gender.local_quat, m.local_quat)


@pytest.mark.parametrize("J", [52, 55])
def test_full_skeleton_equals_smplx(tmp_path, models, J):
    pytest.importorskip("torch", reason="pip install 'dirinv[smplx]' (smplx, torch)")
    smplx = pytest.importorskip("smplx", reason="pip install 'dirinv[smplx]' (smplx, torch)")
    import torch

    path = write_amass(tmp_path / "clip.npz", T=30, width=3 * J, seed=J)
    z = np.load(path)
    kw = dict(model_path=str(models[J]), ext="npz", use_pca=False, flat_hand_mean=True)
    model = (smplx.SMPLH if J == 52 else smplx.SMPLX)(**kw, num_betas=16, dtype=torch.float64)
    P = torch.tensor(z["poses"])
    nb = model.num_betas
    args = dict(global_orient=P[:, :3], body_pose=P[:, 3:66], transl=torch.tensor(z["trans"]),
                betas=torch.tensor(z["betas"][:nb])[None].repeat(30, 1))  # fmt: skip
    if J == 52:
        args.update(left_hand_pose=P[:, 66:111], right_hand_pose=P[:, 111:])
    else:
        args.update(jaw_pose=P[:, 66:69], leye_pose=P[:, 69:72], reye_pose=P[:, 72:75],
                    left_hand_pose=P[:, 75:120], right_hand_pose=P[:, 120:],
                    expression=torch.zeros(30, 10, dtype=torch.float64))  # fmt: skip
    with torch.no_grad():
        ref = model(**args).joints.numpy()[:, :J]
    m = read_amass(path, model=models[J], num_betas=nb)
    np.testing.assert_allclose(m.global_positions(), ref, atol=1e-7)  # smplx's 1e-8 epsilon


def test_standing_pose_facing_world_plus_y(tmp_path, models):
    """Root orientation: the standing turn (+90 deg about X, body +Y up) then 180 about Z."""
    q = dirinv.multiply(
        dirinv.axis_angle_to_quat([0.0, 0.0, np.pi]), dirinv.axis_angle_to_quat([np.pi / 2, 0, 0])
    )
    root = dirinv.quat_to_axis_angle(q)
    poses = np.zeros((5, 156))
    poses[:, :3] = root
    path = write_amass(tmp_path / "stand.npz", T=5, poses=poses)
    for m in (read_amass(path), read_amass(path, model=models[52])):
        fwd = dirinv.rotate(m.root_quat, m.facing)
        np.testing.assert_allclose(fwd, np.tile([0, 1, 0], (5, 1)), atol=1e-12)
        right = dirinv.rotate(m.root_quat, m.lateral)
        np.testing.assert_allclose(right, np.tile([1, 0, 0], (5, 1)), atol=1e-12)
        # The facing heading about +Z from world +X is +90 degrees: the yaw that removes it
        # is -90.
        np.testing.assert_allclose(dirinv.yaw_angle(m, "facing"), -np.pi / 2, atol=1e-12)
    full = read_amass(path, model=models[52])
    pos = full.global_positions()[0]
    names = full.joint_names
    assert pos[names.index("head"), 2] > pos[0, 2] + 0.4  # head up world +Z
    assert pos[names.index("left_hip"), 0] < pos[names.index("right_hip"), 0]  # left is -X
    # The rig inference on the rest pose agrees with the axes set.
    f, lat = dirinv.io.infer_facing(full)
    assert np.dot(f, full.facing) > 0.99 and np.dot(lat, full.lateral) > 0.99


@pytest.mark.parametrize(
    "source, target, k", [(120, 20, 6), (60, 20, 3), (100, 20, 5), (30, 30, 1)]
)
def test_fps_keeps_every_kth_frame(tmp_path, source, target, k):
    path = write_amass(tmp_path / "c.npz", T=61, fps=float(source))
    z = np.load(path)
    m = read_amass(path, fps=target)
    assert m.num_frames == len(range(0, 61, k))
    assert 1 / m.frame_time == pytest.approx(target)
    np.testing.assert_array_equal(m.root_pos, z["trans"][::k])


def test_fps_rejects_non_integer_ratios_and_bad_values(tmp_path):
    path = write_amass(tmp_path / "c.npz", fps=120.0)
    with pytest.raises(ValueError, match=r"cannot resample 120 fps to 50 fps: only integer"):
        read_amass(path, fps=50)
    with pytest.raises(ValueError, match="cannot resample 120 fps to 240 fps"):
        read_amass(path, fps=240)
    with pytest.raises(ValueError, match="`fps` must be a positive"):
        read_amass(path, fps=-1)


def test_missing_frame_rate(tmp_path):
    path = write_amass(tmp_path / "c.npz", mocap_framerate=None)
    with pytest.raises(MotionFileError, match="neither 'mocap_framerate' nor 'mocap_frame_rate'"):
        read_amass(path)
    assert read_amass(path, fps=50).frame_time == pytest.approx(1 / 50)  # taken as the rate


@pytest.mark.parametrize(
    "override, message",
    [
        ({"poses": None}, "missing key 'poses'"),
        ({"trans": None}, "missing key 'trans'"),
        ({"poses": np.zeros((60, 72))}, r"'poses' must have shape \(T, 156\) .* got \(60, 72\)"),
        ({"poses": np.zeros(156)}, r"got \(156,\)"),
        ({"trans": np.zeros((59, 3))}, r"'trans' must have shape \(60, 3\)"),
        ({"poses": np.array([["a"] * 156] * 60)}, "'poses' must hold numbers"),
        ({"mocap_framerate": np.array(-5.0)}, "'mocap_framerate' must be one positive number"),
    ],
)
def test_bad_files_are_named(tmp_path, override, message):
    path = write_amass(tmp_path / "bad.npz", **override)
    with pytest.raises(MotionFileError, match=message) as e:
        read_amass(path)
    assert str(e.value).startswith(str(path))


def test_non_finite_frames_are_named_by_index(tmp_path):
    poses = np.zeros((60, 156))
    poses[37, 10] = np.nan
    path = write_amass(tmp_path / "nan.npz", poses=poses)
    with pytest.raises(MotionFileError, match=r"poses\[37\] \(frame 37\) is not finite"):
        read_amass(path)
    trans = np.zeros((60, 3))
    trans[42] = np.inf
    with pytest.raises(MotionFileError, match=r"trans\[42\]"):
        read_amass(write_amass(tmp_path / "inf.npz", trans=trans), fps=20)  # frame 42 kept
    trans = np.zeros((60, 3))
    trans[43] = np.inf  # not one of every 6th frame: dropped by fps=20, never seen
    assert read_amass(write_amass(tmp_path / "dropped.npz", trans=trans), fps=20).num_frames == 10


def test_model_mismatches_are_named(tmp_path, models):
    path = write_amass(tmp_path / "h.npz", width=156)
    with pytest.raises(ValueError, match=r"156 numbers per frame \(SMPL-H\).* SMPL-X with 55"):
        read_amass(path, model=models[55])
    with pytest.raises(ValueError, match=r"gender 'male' has no model in `model`"):
        read_amass(path, model={"female": models[52]})
    with pytest.raises(MotionFileError, match="missing key 'betas'"):
        read_amass(write_amass(tmp_path / "nob.npz", betas=None), model=models[52])
    with pytest.raises(MotionFileError, match=r"'betas' must have shape \(B,\)"):
        read_amass(write_amass(tmp_path / "b2.npz", betas=np.zeros((2, 16))), model=models[52])
    with pytest.raises(FileNotFoundError):
        read_amass(path, model=tmp_path / "no_model.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(MotionFileError, match="not an AMASS .npz"):
        read_amass(tmp_path / "text.npz")


@pytest.mark.parametrize("gender", [np.array("female"), np.array(b"female"), np.array([b"female"])])
def test_gender_as_str_or_bytes(tmp_path, models, gender):
    path = write_amass(tmp_path / "g.npz", gender=gender)
    m = read_amass(path, model={"female": models[52], "male": "missing.npz"})
    assert m.num_joints == 52


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_precision_is_kept(tmp_path, models, dtype):
    path = write_amass(tmp_path / "p.npz", dtype=dtype)
    for m in (read_amass(path), read_amass(path, model=models[52])):
        assert m.local_quat.dtype == dtype and m.root_pos.dtype == dtype


def test_read_motion_and_cli_recognise_amass(tmp_path):
    path = write_amass(tmp_path / "walk_poses.npz", T=120, width=165, rate_key="mocap_frame_rate")
    m = read_motion(path, up="y")  # AMASS is Z-up whatever `up` says
    assert (m.num_joints, m.up, m.num_frames) == (1, "z", 120)
    assert read_motion(path, facing="x").facing == (1.0, 0.0, 0.0)
    # A saved Motion is still a dirinv .npz, and a folder scan takes both, not shape.npz
    # nor a features file.
    m.save(tmp_path / "saved.npz")
    np.savez(tmp_path / "shape.npz", betas=np.zeros(16), gender="male")
    dirinv.features(m).save(tmp_path / "feats.npz")
    assert read_motion(tmp_path / "saved.npz").num_frames == 120
    found = [p.name for p in collect_paths([tmp_path])]
    assert found == ["saved.npz", "walk_poses.npz"]
    res = subprocess.run(
        [sys.executable, "-m", "dirinv", "analyze", str(path), "--json"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "walk_poses" in res.stdout


def test_features_of_a_z_up_amass_clip(tmp_path, models):
    """DIM features resolve the direction in the Motion's own Z-up frame (no up='y' clash)."""
    path = write_amass(tmp_path / "f.npz", T=30)
    for m in (read_amass(path), read_amass(path, model=models[52])):
        f = dirinv.features(m)
        assert f.num_frames == 30 and np.isfinite(f.matrix()[0]).all()
        assert np.isfinite(dirinv.canonicalize(m, "auto")).all()


def test_humanml3d_joints(tmp_path, models):
    path = write_amass(tmp_path / "h.npz", T=120, fps=120.0)
    full = read_amass(path, model=models[52], num_betas=10)
    j = humanml3d_joints(full)
    pos = full.global_positions()[::6, :22]
    assert j.shape == (20, 22, 3) and j.dtype == pos.dtype
    # HumanML3D: joints @ [[1,0,0],[0,0,1],[0,1,0]], then x *= -1: (x, y, z) -> (-x, z, y).
    np.testing.assert_allclose(j, np.stack([-pos[..., 0], pos[..., 2], pos[..., 1]], -1), atol=0)
    # Already at 20 fps: kept whole; downsample=False keeps every frame.
    at20 = read_amass(path, model=models[52], fps=20, num_betas=10)
    np.testing.assert_allclose(humanml3d_joints(at20), j, atol=1e-12)
    assert humanml3d_joints(full, downsample=False).shape == (120, 22, 3)
    # Y is up: the head above the pelvis.
    assert (j[:, 15, 1] > j[:, 0, 1]).all()
    assert tuple(full.joint_names[:22]) == HUMANML3D_JOINT_NAMES
    with pytest.raises(ValueError, match="SMPL's 22 body joints"):
        humanml3d_joints(read_amass(path))
    with pytest.raises(TypeError, match="dirinv Motion"):
        humanml3d_joints(pos)


def test_humanml3d_step():
    assert [humanml3d_step(f) for f in (120, 60, 100, 150, 250, 30, 20)] == [6, 3, 5, 7, 12, 1, 1]
    assert humanml3d_step(1 / (1 / 120)) == 6
    with pytest.raises(ValueError, match="at least 20 fps"):
        humanml3d_step(15)
