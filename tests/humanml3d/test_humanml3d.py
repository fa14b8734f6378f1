"""dirinv.humanml3d: HumanML3D's published pair both ways, normalisation, the cartwheel where
legacy's yaw jumps and dim's does not, the command line's HumanML3D layout, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import DATA

from dirinv import cli, humanml3d
from dirinv.humanml3d import _api, _layout, _reference, _skeleton

HML = DATA / "humanml3d"
needs_hml = pytest.mark.skipif(
    not (HML / "012314_joints.npy").is_file(), reason="../shared/data/humanml3d is absent"
)


def _published():
    return np.load(HML / "012314_joints.npy"), np.load(HML / "012314_vecs263.npy")


# ----------------------------------------------------------------------------- synthetic clips


def rest_pose() -> np.ndarray:
    """HumanML3D's target skeleton in its rest axes (facing +Z, left at +X), pelvis at 0."""
    pose = np.zeros((22, 3))
    for j in range(1, 22):
        par = _skeleton.PARENTS[j]
        pose[j] = pose[par] + _skeleton.RAW_OFFSETS[j] * _skeleton.TARGET_LENGTHS[j]
    # arms out sideways and the shoulders wider than the hips, as on a real body
    for side, sign in ((13, 1.0), (14, -1.0)):
        pose[side] = pose[9] + np.array([sign * 0.15, 0.05, 0.0])
    for j, sign in ((16, 1), (17, -1), (18, 1), (19, -1), (20, 1), (21, -1)):
        pose[j] = pose[_skeleton.PARENTS[j]] + np.array([sign * _skeleton.TARGET_LENGTHS[j], 0, 0])
    return pose


def _rot(axis: str, a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    rows = {
        "x": [[o, z, z], [z, c, -s], [z, s, c]],
        "y": [[c, z, s], [z, o, z], [-s, z, c]],
        "z": [[c, -s, z], [s, c, z], [z, z, o]],
    }[axis]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def walk(frames: int = 160) -> np.ndarray:
    """Upright walk along a slow left turn, legs swinging."""
    t = np.arange(frames) / 20.0
    pose = np.broadcast_to(rest_pose(), (frames, 22, 3)).copy()
    swing = 0.4 * np.sin(2 * np.pi * t)
    for hip, legs, sign in ((1, (4, 7, 10), 1.0), (2, (5, 8, 11), -1.0)):
        r = _rot("x", sign * swing)
        for j in legs:
            pose[:, j] = pose[:, hip] + np.einsum("tij,tj->ti", r, pose[:, j] - pose[:, hip])
    heading = 0.3 * t  # radians
    world = np.einsum("tij,tkj->tki", _rot("y", heading), pose)
    speed = 1.2
    path = np.cumsum(np.stack([np.sin(heading), 0 * t, np.cos(heading)], -1) * speed / 20, 0)
    return world + path[:, None] + np.array([0.0, 0.95, 0.0])


def cartwheel(frames: int = 120) -> np.ndarray:
    """The body turns a full circle about its forward axis (+Z) while moving sideways: the
    across-body vector passes through the vertical twice."""
    a = np.linspace(0.0, 2 * np.pi, frames)
    world = np.einsum("tij,kj->tki", _rot("z", a), rest_pose())
    return world + np.stack([-a * 0.3, 1.0 + 0 * a, 0 * a], -1)[:, None]


def _largest_jump(vecs: np.ndarray, sl: slice) -> float:
    return float(np.abs(np.diff(vecs[:, sl], axis=0)).max())


# ----------------------------------------------------------------------------- published pair


@needs_hml
def test_target_lengths_are_the_published_clips_bones():
    joints, _ = _published()
    lengths = _skeleton.bone_lengths(joints.astype(np.float64))
    np.testing.assert_allclose(
        lengths, np.broadcast_to(humanml3d.TARGET_LENGTHS, lengths.shape), atol=3e-6
    )


@needs_hml
def test_legacy_reproduces_the_published_vectors():
    joints, vecs = _published()
    mine = humanml3d.features(joints, mode="legacy")
    assert mine.shape == (169, 263) and mine.dtype == np.float32
    diff = np.abs(mine.astype(np.float64) - vecs[:-1])
    assert diff.max() < 2e-2, diff.max()
    assert diff.mean() < 2e-4, diff.mean()
    # the contact labels and the root height are reproduced exactly / to float32
    assert np.array_equal(mine[:, 259:], vecs[:-1, 259:])
    assert diff[:, 3].max() < 1e-6
    # away from the end (where the 171st raw frame enters the smoothing) far closer
    assert diff[:100].max() < 2e-3


@needs_hml
def test_recover_joints_gives_the_published_joints():
    joints, vecs = _published()
    back = humanml3d.recover_joints(vecs)
    assert back.shape == (170, 22, 3) and back.dtype == np.float32
    assert np.abs(back - joints).max() < 1e-5


@needs_hml
def test_float64_input_and_recover_batch():
    joints, vecs = _published()
    f64 = humanml3d.features(joints.astype(np.float64))
    assert f64.dtype == np.float64
    np.testing.assert_allclose(f64, humanml3d.features(joints), atol=1e-4)
    batch = humanml3d.recover_joints(np.stack([vecs, vecs]).astype(np.float64))
    assert batch.shape == (2, 170, 22, 3)
    np.testing.assert_allclose(batch[1], joints, atol=1e-5)


@needs_hml
def test_normalize_round_trip_with_the_shared_stats():
    _, vecs = _published()
    mean, std = np.load(HML / "Mean.npy"), np.load(HML / "Std.npy")
    z = humanml3d.normalize(vecs, mean, std)
    assert z.dtype == np.float32
    np.testing.assert_allclose(z, (vecs - mean) / std, rtol=1e-6)
    np.testing.assert_allclose(humanml3d.denormalize(z, mean, std), vecs, atol=1e-5)
    assert abs(float(z.mean())) < 1.0  # the corpus statistics fit this clip


def test_normalize_rejects_bad_stats():
    v = np.zeros((3, 263))
    with pytest.raises(ValueError, match=r"std\[5\] is 0"):
        humanml3d.normalize(v, np.zeros(263), np.where(np.arange(263) == 5, 0.0, 1.0))
    with pytest.raises(ValueError, match="mean"):
        humanml3d.normalize(v, np.zeros(262), np.ones(263))
    with pytest.raises(ValueError, match=r"mean\[2\] is not finite"):
        humanml3d.denormalize(v, np.where(np.arange(263) == 2, np.nan, 0.0), np.ones(263))


# ----------------------------------------------------------------------------- properties


@pytest.mark.parametrize("mode", humanml3d.MODES)
def test_recover_inverts_features_on_the_processed_clip(mode):
    joints = walk()
    vecs = humanml3d.features(joints, mode=mode)
    back = humanml3d.recover_joints(vecs)
    # the recovered clip is the input on the target skeleton, floored, at the origin, facing
    # +Z: its ric and velocities are the input's, so its features are the same again
    again = humanml3d.features(np.concatenate([back, back[-1:] * 2 - back[-2:-1]]), mode=mode)
    np.testing.assert_allclose(again[:-1, 4:67], vecs[:-1, 4:67], atol=1e-3)
    np.testing.assert_allclose(back[0, 0, [0, 2]], 0.0, atol=1e-12)


def test_features_are_invariant_to_placement_and_scale():
    joints = walk()
    moved = np.einsum("ij,tkj->tki", _rot("y", np.array(1.1)), joints) * 1.3 + [4.0, 0.5, -2.0]
    for mode in humanml3d.MODES:
        a, b = humanml3d.features(joints, mode=mode), humanml3d.features(moved, mode=mode)
        np.testing.assert_allclose(a[:, 4:259], b[:, 4:259], atol=1e-9)


def test_legacy_matches_a_direct_loop_over_frames():
    """The vectorised 6D rotations against HumanML3D's chain walk, written out per joint."""
    joints = walk(30)
    pos = _reference.prepare(joints)
    glob = _layout.rotate_y(np.float64(_reference.initial_angle(pos)), pos)
    phi = _reference.legacy_yaw(glob)
    vecs = humanml3d.features(joints)
    w = _reference.bone_rotations(glob)
    for t in (0, 7, 28):
        for chain in _skeleton.CHAINS:
            parent = _layout.yaw_matrices(phi[t])
            for j in chain[1:]:
                local = parent.T @ w[t, j - 1]
                got = vecs[t, 67 + 6 * (j - 1) : 73 + 6 * (j - 1)]
                np.testing.assert_allclose(
                    got, np.concatenate([local[:, 0], local[:, 1]]), atol=1e-12
                )
                parent = w[t, j - 1]
                # the bone rotation takes the rest axis onto the bone
                bone = glob[t, j] - glob[t, _skeleton.PARENTS[j]]
                np.testing.assert_allclose(
                    w[t, j - 1] @ _skeleton.RAW_OFFSETS[j], bone / np.linalg.norm(bone), atol=1e-12
                )


def test_dim_is_close_to_legacy_for_upright_walking():
    joints = walk()
    leg, dim = humanml3d.features(joints), humanml3d.features(joints, mode="dim")
    d = np.abs(leg - dim)[1:]  # frame 0: legacy's root is the identity whatever its yaw
    assert d[:, 4:67].mean() < 5e-3 and d[:, 4:67].max() < 2e-2, d[:, 4:67].max()
    assert d[:, 0].max() < 5e-3  # yaw rates


def test_cartwheel_legacy_jumps_dim_does_not():
    joints = cartwheel()
    leg = humanml3d.features(joints, mode="legacy")
    dim = humanml3d.features(joints, mode="dim")
    assert np.isfinite(dim).all() and np.isfinite(leg).all()
    yaw, ric = humanml3d.LAYOUT["root_yaw_rate"], humanml3d.LAYOUT["ric"]
    assert _largest_jump(leg, yaw) > 0.5  # the yaw flips: about pi/2 in half-angle units
    assert _largest_jump(dim, yaw) < 0.01
    assert _largest_jump(leg, ric) > 0.5
    # dim's ric change only as fast as the body turns (2 pi / 120 per frame, 1 m arms)
    assert _largest_jump(dim, ric) < 0.15


def test_dim_never_nan_on_a_tumbling_clip():
    rng = np.random.default_rng(3)
    axis = rng.normal(size=(200, 3)).cumsum(0)
    angle = np.linalg.norm(axis, axis=-1) * 0.2
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    k = np.zeros((200, 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k -= k.transpose(0, 2, 1)
    r = np.eye(3) + np.sin(angle)[:, None, None] * k + (1 - np.cos(angle))[:, None, None] * k @ k
    joints = np.einsum("tij,kj->tki", r, rest_pose())
    for mode in humanml3d.MODES:
        assert np.isfinite(humanml3d.features(joints, mode=mode)).all()


def test_degenerate_bones_do_not_give_nan():
    joints = walk(10)
    joints[:, 4] = joints[:, 1]  # a zero-length thigh
    joints[3, 7] = joints[3, 4] + (joints[3, 4] - joints[3, 1] + [0, 0.4, 0])  # reversed shin
    for mode in humanml3d.MODES:
        assert np.isfinite(humanml3d.features(joints, mode=mode)).all()


@pytest.mark.parametrize("mode", humanml3d.MODES)
@pytest.mark.parametrize("make", [walk, cartwheel])
def test_rust_core_matches_the_numpy_reference(mode, make):
    joints = make()
    rust = _api._features64(joints, mode, 0.002)
    numpy = _reference.features64(joints, mode, 0.002)
    np.testing.assert_allclose(rust, numpy, atol=1e-10)


def test_rust_core_errors_are_value_errors():
    from dirinv import _core

    with pytest.raises(ValueError, match="at least 2"):
        _core.hml3d_legacy(np.zeros(66), 1, humanml3d.TARGET_LENGTHS, 0.002)
    with pytest.raises(ValueError, match="zero length"):
        humanml3d.features(np.zeros((3, 22, 3)))


def test_feet_threshold_sets_the_contacts():
    joints = walk()
    assert humanml3d.features(joints, feet_threshold=0.0)[:, 259:].sum() == 0
    assert humanml3d.features(joints, feet_threshold=10.0)[:, 259:].min() == 1


def test_gaussian_smooth_matches_scipy():
    ndimage = pytest.importorskip("scipy.ndimage")
    x = np.random.default_rng(0).normal(size=(70, 2))
    np.testing.assert_allclose(
        _skeleton.gaussian_smooth(x),
        ndimage.gaussian_filter1d(x, 20, axis=0, mode="nearest"),
        atol=1e-12,
    )


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "shape, words",
    [
        ((10, 21, 3), r"\(T, 22, 3\).*\(10, 21, 3\)"),
        ((1, 22, 3), "1 frame"),
        ((10, 22, 2), r"\(\.\.\., 3\)"),
        ((22, 3), r"\(T, 22, 3\)"),
    ],
)
def test_bad_shapes_are_named(shape, words):
    with pytest.raises(ValueError, match=words):
        humanml3d.features(np.zeros(shape))


def test_nan_row_is_named():
    joints = walk(10)
    joints[4, 17, 1] = np.nan
    with pytest.raises(ValueError, match=r"joints\[4, 17\] \(r_shoulder\) is not finite"):
        humanml3d.features(joints)


def test_bad_mode_and_threshold():
    with pytest.raises(ValueError, match="mode"):
        humanml3d.features(walk(5), mode="facing")
    with pytest.raises(ValueError, match="feet_threshold"):
        humanml3d.features(walk(5), feet_threshold=-1)
    with pytest.raises(ValueError, match="263"):
        humanml3d.recover_joints(np.zeros((5, 262)))


# ----------------------------------------------------------------------------- command line


def test_cli_writes_humanml3d_layout(tmp_path, capsys):
    src = tmp_path / "joints"
    src.mkdir()
    joints = walk(40).astype(np.float32)
    np.save(src / "000001.npy", joints)
    np.save(src / "000002.npy", cartwheel(30).astype(np.float32))
    (src / "bad.npy").write_bytes(b"not an array")
    np.save(src / "short.npy", joints[:1])
    out = tmp_path / "HumanML3D"
    rc = cli.main(["features", str(src), "--kind", "hml3d", "--mode", "dim", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 1
    assert "bad.npy: not a NumPy .npy array file" in cap.err
    assert "short.npy" in cap.err and "1 frame" in cap.err
    assert "2 of 4 files failed" in cap.err
    vecs = np.load(out / "new_joint_vecs" / "000001.npy")
    back = np.load(out / "new_joints" / "000001.npy")
    assert vecs.shape == (39, 263) and vecs.dtype == np.float32
    np.testing.assert_array_equal(vecs, humanml3d.features(joints, mode="dim"))
    np.testing.assert_array_equal(back, humanml3d.recover_joints(vecs))
    assert (out / "new_joints" / "000002.npy").is_file()
    assert not list(out.rglob("*.tmp")) and not (out / "new_joints" / "bad.npy").exists()


def test_cli_legacy_default_on_a_file_and_usage_errors(tmp_path, capsys):
    src = tmp_path / "a.npy"
    np.save(src, walk(20))
    assert cli.main(["features", str(src), "--kind", "hml3d", "--out", str(tmp_path / "o")]) == 0
    np.testing.assert_array_equal(
        np.load(tmp_path / "o" / "new_joint_vecs" / "a.npy"), humanml3d.features(walk(20))
    )
    capsys.readouterr()
    for extra, words in (
        (["--kind", "hml3d", "--direction", "x"], "--direction does not apply"),
        (["--kind", "dim", "--mode", "dim"], "--mode applies to --kind hml3d only"),
        (["--kind", "hml3d", "--model", str(tmp_path / "none.npz")], "no such file"),
    ):
        rc = cli.main(["features", str(src), "--out", str(tmp_path / "p"), *extra])
        assert rc == 2 and words in capsys.readouterr().err
    assert not (tmp_path / "p").exists()


def test_cli_amass_npz_with_a_body_model(tmp_path, capsys):
    """AMASS in, HumanML3D's two folders out, as its own pipeline makes the joints."""
    from amass_synthetic import write_amass, write_body_model

    import dirinv
    import dirinv.humanml3d
    from dirinv.io.amass import humanml3d_joints

    src = write_amass(tmp_path / "clip.npz", T=120, fps=120.0)
    model = write_body_model(tmp_path / "model.npz", 52)
    out = tmp_path / "o"
    args = ["features", str(src), "--kind", "hml3d", "--model", str(model), "--out", str(out)]
    rc = cli.main(args)
    assert rc == 0, capsys.readouterr().err
    vecs = np.load(out / "new_joint_vecs" / "clip.npy")
    joints = humanml3d_joints(dirinv.read_amass(src, model=model, num_betas=10))
    np.testing.assert_array_equal(vecs, dirinv.humanml3d.features(joints))
    assert np.load(out / "new_joints" / "clip.npy").shape == (vecs.shape[0], 22, 3)
    # Without --model the clip fails alone, with a reason.
    rc = cli.main(["features", str(src), "--kind", "hml3d", "--out", str(tmp_path / "p")])
    assert rc == 1 and "needs --model" in capsys.readouterr().err
