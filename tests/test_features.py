"""Feature sets (GF, DIF, DIM): definitions, invariance, dtypes, the Features container."""

from __future__ import annotations

import types

import numpy as np
import pytest
from helpers import DEEPMIMIC
from hypothesis import given, settings
from hypothesis import strategies as st
from synthetic import rotated_about_vertical, same_rotation, synthetic_motion, yaw_quat_about

import dirinv
from dirinv import Motion

# ----------------------------------------------------------------------------- features


def test_feature_shapes_and_definitions():
    m = synthetic_motion(6, T=50, J=7)
    f = dirinv.features(m, direction="z", kind="dim")
    T, J = 50, 7
    assert f.kind == "dim" and f.direction == (0.0, 0.0, 1.0) and f.up == "y"
    assert f.names == [
        "root_height", "joint_pos", "joint_rot", "yaw_rate", "root_planar_vel", "joint_vel"
    ]  # fmt: skip
    shapes = {k: f[k].shape for k in f.names}
    assert shapes == {
        "root_height": (T,), "joint_pos": (T, J, 3), "joint_rot": (T, J, 4),
        "yaw_rate": (T - 1,), "root_planar_vel": (T - 1, 2), "joint_vel": (T - 1, J, 3),
    }  # fmt: skip
    theta = dirinv.yaw_angle(m.root_quat, "z")
    g = dirinv.yaw_quat(m.root_quat, "z")
    pos = m.global_positions()
    dt = m.frame_time
    assert np.allclose(f["root_height"], m.root_pos[:, 1])
    assert np.allclose(f["joint_pos"], dirinv.rotate(g[:, None], pos - pos[:, :1]), atol=1e-14)
    assert np.allclose(f["joint_pos"][:, 0], 0)
    wrapped = np.angle(np.exp(1j * (theta[:-1] - theta[1:])))
    assert np.allclose(f["yaw_rate"], wrapped / dt)
    planar = dirinv.rotate(g[:-1], np.diff(m.root_pos, axis=0) / dt)
    assert np.allclose(f["root_planar_vel"], planar[:, [0, 2]])
    assert np.allclose(f["joint_vel"], dirinv.rotate(g[:-1, None], np.diff(pos, axis=0) / dt))
    assert same_rotation(f["joint_rot"][:, 0], dirinv.canonicalize(m.root_quat, "z"), 1e-14)
    assert (np.sum(f["joint_rot"][1:] * f["joint_rot"][:-1], axis=-1) >= 0).all()
    assert np.isclose(f.clearance, dirinv.clearance(m.root_quat, "z").min())
    assert f.start_yaw == theta[0] and np.array_equal(f.start_root_pos, m.root_pos[0])
    X, cols = f.matrix()
    assert X.shape == (T - 1, len(cols)) == (T - 1, 1 + J * 3 + J * 4 + 1 + 2 + J * 3)


def test_yaw_rate_sign_is_counter_clockwise_about_up():
    T = 10
    yaw = np.linspace(0, 0.9, T)  # turning about +Y, 0.1 rad per frame
    lq = yaw_quat_about(yaw, "y")[:, None]
    m = Motion(["root"], [-1], [[0, 0, 0]], 0.5, "y", np.zeros((T, 3)), lq)
    f = dirinv.features(m, kind="dif")
    assert np.allclose(f["yaw_rate"], 0.2)  # 0.1 rad / 0.5 s


def test_gf_definitions():
    m = synthetic_motion(7, T=40)
    f = dirinv.features(m, kind="gf", rotation="6d")
    pos = m.global_positions()
    assert f.direction is None and np.isnan(f.clearance)
    assert f.names == ["root_height", "joint_pos", "joint_rot", "root_vel", "joint_vel"]
    assert np.allclose(f["root_vel"], np.diff(m.root_pos, axis=0) / m.frame_time)
    assert np.allclose(f["joint_pos"], pos - pos[:, :1])
    assert np.allclose(f["joint_rot"], dirinv.quat_to_sixd(m.global_quat()))


@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("kind, direction", [("dif", "auto"), ("dim", "z"), ("dim", [1, 2, 1])])
@pytest.mark.parametrize("rotation", ["quat", "6d"])
def test_invariance_under_rotation_about_vertical(up, kind, direction, rotation):
    m = synthetic_motion(8, T=90, up=up)
    if up == "z" and direction == "z":
        direction = "y"
    f = dirinv.features(m, direction, kind, rotation=rotation)
    for phi in (0.3, -2.0, np.pi, 3.0):
        mr = rotated_about_vertical(m, phi, shift=(5.0, -3.0, 2.0))
        fr = dirinv.features(mr, direction, kind, rotation=rotation)
        for name in f.names:
            assert np.allclose(fr[name], f[name], atol=1e-9, rtol=0), (name, phi)
        assert np.isclose(fr.clearance, f.clearance, atol=1e-12)
        # ...but the global quantities the features drop did change.
        assert not np.allclose(mr.global_positions(), m.global_positions(), atol=1e-3)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    phi=st.floats(-np.pi, np.pi),
    direction=st.sampled_from(["x", "z", "-z", (1.0, 0.5, -0.3)]),
    up=st.sampled_from(["y", "z"]),
)
def test_invariance_property(seed, phi, direction, up):
    m = synthetic_motion(seed, T=25, J=4, up=up, tilt=0.4)
    if up == "z" and direction in ("z", "-z"):
        direction = "y"
    f = dirinv.features(m, direction, "dim")
    fr = dirinv.features(rotated_about_vertical(m, phi, (1.0, 2.0, 3.0)), direction, "dim")
    for name in f.names:
        assert np.allclose(fr[name], f[name], atol=1e-9, rtol=0), name
    r = dirinv.reconstruct(fr, initial="origin")
    assert np.allclose(r.global_positions, dirinv.reconstruct(f, "origin").global_positions)


def test_gf_is_not_invariant():
    m = synthetic_motion(9)
    f = dirinv.features(m, kind="gf")
    fr = dirinv.features(rotated_about_vertical(m, 1.0), kind="gf")
    assert np.allclose(fr["root_height"], f["root_height"])
    assert not np.allclose(fr["joint_pos"], f["joint_pos"], atol=1e-3)


def test_float32_preserved():
    m = synthetic_motion(12, T=60)
    m32 = Motion(
        m.joint_names, m.parents, m.offsets, m.frame_time, m.up,
        m.root_pos.astype(np.float32), m.local_quat.astype(np.float32),
    )  # fmt: skip
    for kind, d in (("gf", "auto"), ("dif", "auto"), ("dim", "z")):
        for rotation in ("quat", "6d"):
            f = dirinv.features(m32, d, kind, rotation=rotation)
            assert all(f[k].dtype == np.float32 for k in f.names), (kind, rotation)
            r = dirinv.reconstruct(f)
            assert r.global_positions.dtype == np.float32
            assert np.abs(r.global_positions - m32.global_positions()).max() < 1e-4
    f64 = dirinv.features(m32, "z", dtype=np.float64)
    assert f64.dtype == np.float64
    assert dirinv.features(m, "z", dtype="float32").dtype == np.float32


def test_auto_direction_uses_the_search(monkeypatch):
    calls = []

    def motion_direction(clip, method="auto", **kw):
        calls.append((clip, method, kw))
        return types.SimpleNamespace(direction=np.array([0.0, 0.0, 2.0]))

    monkeypatch.setattr("dirinv._direction.motion_direction", motion_direction)
    m = synthetic_motion(14, T=20)
    f = dirinv.features(m)  # direction="auto", kind="dim"
    assert f.direction == (0.0, 0.0, 1.0)
    # up=None: the Motion's own (an explicit "y" would clash with a Z-up Motion).
    assert calls[0][0] is m and calls[0][1] == "auto" and calls[0][2]["up"] is None
    assert np.array_equal(f["joint_pos"], dirinv.features(m, "z")["joint_pos"])


def test_bad_inputs():
    m = synthetic_motion(16, T=10)
    with pytest.raises(
        ValueError, match="Expected `kind` to be one of 'gf', 'dif', 'dim', got 'dfi'"
    ):
        dirinv.features(m, "z", kind="dfi")
    with pytest.raises(ValueError, match="Expected `rotation` to be 'quat' or '6d', got 'euler'"):
        dirinv.features(m, "z", rotation="euler")
    with pytest.raises(ValueError, match="`dtype` must be float32, float64 or None"):
        dirinv.features(m, "z", dtype=np.int32)
    with pytest.raises(TypeError, match="`motion` must be a dirinv.Motion, got ndarray"):
        dirinv.features(m.local_quat, "z")
    with pytest.raises(ValueError, match="kind='dif' uses motion.facing"):
        dirinv.features(m, "z", kind="dif")
    assert dirinv.features(m, "x", kind="dif").direction == (1.0, 0.0, 0.0)  # the facing
    with pytest.raises(ValueError, match="kind='gf' uses no direction"):
        dirinv.features(m, "x", kind="gf")
    with pytest.raises(ValueError, match="Expected `direction` to be one of"):
        dirinv.features(m, "w")
    with pytest.raises(ValueError, match="`direction` must be a non-zero 3-vector"):
        dirinv.features(m, [0, 0, 0])
    with pytest.raises(ValueError, match="`motion` has no frames"):
        dirinv.features(m[0:0], "z")
    f = dirinv.features(m, "z")
    with pytest.raises(KeyError, match="No feature 'root_vel' in 'dim' features"):
        f["root_vel"]


# ----------------------------------------------------------------------------- container


def test_save_load_round_trip(tmp_path):
    m = synthetic_motion(13, T=30)
    for kind, d, rotation in (("dim", "-z", "6d"), ("gf", "auto", "quat"), ("dif", None, "quat")):
        f = dirinv.features(m, d, kind, rotation=rotation)
        path = f.save(tmp_path / f"{kind}.npz")
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
        g = dirinv.Features.load(path)
        assert (g.kind, g.rotation, g.direction, g.up) == (f.kind, f.rotation, f.direction, f.up)
        assert g.names == f.names and g.joint_names == f.joint_names
        assert np.isclose(g.clearance, f.clearance, equal_nan=True)
        for k in f.names:
            assert np.array_equal(g[k], f[k])
        assert np.array_equal(
            dirinv.reconstruct(g).global_positions, dirinv.reconstruct(f).global_positions
        )
        with np.load(path) as z:
            assert f"kind={kind!r}; up='y'; rotation={rotation!r}" in str(z["conventions"])
            assert str(z["version"]) == dirinv.__version__
    m.save(tmp_path / "motion.npz")
    with pytest.raises(ValueError, match="not a dirinv Features file"):
        dirinv.Features.load(tmp_path / "motion.npz")


def test_matrix_round_trip_for_synthesis():
    m = synthetic_motion(18, T=40)
    for kind, d, rotation in (("dim", "z", "6d"), ("gf", "auto", "quat")):
        f = dirinv.features(m, d, kind, rotation=rotation)
        X, cols = f.matrix()
        assert X.shape == (39, len(cols)) and len(set(cols)) == len(cols)
        g = dirinv.Features.from_matrix(X, like=f)
        assert g.num_frames == 39 and g["joint_vel"].shape[0] == 39
        r = dirinv.reconstruct(g)
        assert np.abs(r.global_positions - m.global_positions()[:39]).max() < 1e-9
        with pytest.raises(ValueError, match=r"`matrix` to have shape \(N, \d+\)"):
            dirinv.Features.from_matrix(X[:, :-1], like=f)


# ----------------------------------------------------------------------------- real clips


def test_deepmimic_dif_jumps_where_facing_is_singular():
    path = DEEPMIMIC / "humanoid3d_backflip.txt"
    if not path.is_file():
        pytest.skip("shared DeepMimic data not available")
    m = dirinv.read_deepmimic(path)
    dif = dirinv.features(m, kind="dif")
    dim = dirinv.features(m, "z", kind="dim")
    # The backflip swings the facing axis through the vertical: DIF's yaw rate spikes, DIM's
    # (about the lateral axis, which stays horizontal) does not.
    assert dif.clearance < dim.clearance
    assert np.abs(dif["yaw_rate"]).max() > 3 * np.abs(dim["yaw_rate"]).max()


def test_features_of_a_path_says_read_it_first():
    with pytest.raises(TypeError, match="read it first with dirinv.read_motion"):
        dirinv.features(str(dirinv.samples()[0]))
