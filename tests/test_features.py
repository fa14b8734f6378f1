"""Feature sets (GF, DIF, DIM), rotation encodings and exact reconstruction.

Synthetic clips (random skeletons, smooth random motion) carry most of the tests so they do
not depend on the file readers; the shared DeepMimic clips are read with
``dirinv.read_deepmimic`` when it exists and with a small local reader otherwise.
"""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from helpers import DEEPMIMIC
from hypothesis import given, settings
from hypothesis import strategies as st

import dirinv
from dirinv import Motion

# ----------------------------------------------------------------------------- helpers


def axis_angle_quat(axis_angle: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 4) unit quaternions (x, y, z, w)."""
    angle = np.linalg.norm(axis_angle, axis=-1, keepdims=True)
    safe = np.where(angle == 0, 1.0, angle)
    xyz = np.where(angle == 0, 0.0, axis_angle / safe * np.sin(angle / 2))
    return np.concatenate([xyz, np.cos(angle / 2)], axis=-1)


def yaw_quat_about(phi, up: str) -> np.ndarray:
    phi = np.asarray(phi, dtype=np.float64)
    q = np.zeros(phi.shape + (4,))
    q[..., 1 if up == "y" else 2] = np.sin(phi / 2)
    q[..., 3] = np.cos(phi / 2)
    return q


def smooth(rng: np.random.Generator, T: int, dims: int, amp: float, waves: int = 3):
    """Sum of a few random sinusoids over T frames: a smooth (T, dims) signal."""
    t = np.linspace(0, 1, T)[:, None]
    out = np.zeros((T, dims))
    for _ in range(waves):
        f = rng.uniform(0.3, 3.0, dims)
        ph = rng.uniform(0, 2 * np.pi, dims)
        out += rng.uniform(0.3, 1.0, dims) * np.sin(2 * np.pi * f * t + ph)
    return amp * out / waves


def synthetic_motion(
    seed: int = 0, T: int = 120, J: int = 9, up: str = "y", tilt: float = 0.5, turns: float = 3.0
) -> Motion:
    """A random skeleton with smooth random motion: the root walks a curve, turns about the
    vertical by up to ``turns`` radians, tilts by up to ``tilt`` radians."""
    rng = np.random.default_rng(seed)
    parents = [-1] + [int(rng.integers(0, j)) for j in range(1, J)]
    offsets = rng.normal(scale=0.3, size=(J, 3))
    offsets[0] = 0
    ui = 1 if up == "y" else 2
    local = axis_angle_quat(smooth(rng, T, 3 * J, 0.8).reshape(T, J, 3))
    tilt_aa = smooth(rng, T, 3, tilt)
    tilt_aa[:, ui] = 0
    yaw = np.cumsum(smooth(rng, T, 1, 1.0)[:, 0]) * turns / T * 4
    root = dirinv.multiply(yaw_quat_about(yaw, up), axis_angle_quat(tilt_aa))
    local[:, 0] = root
    pos = np.cumsum(smooth(rng, T, 3, 0.05), axis=0)
    pos[:, ui] = 1.0 + smooth(rng, T, 1, 0.1)[:, 0]
    facing = (1.0, 0.0, 0.0)
    lateral = (0.0, 0.0, 1.0) if up == "y" else (0.0, -1.0, 0.0)
    return Motion(
        [f"j{j}" for j in range(J)], parents, offsets, 1 / 30, up, pos, local,
        facing=facing, lateral=lateral, name=f"synthetic{seed}",
    )  # fmt: skip


def rotated_about_vertical(m: Motion, phi: float, shift=(0.0, 0.0, 0.0)) -> Motion:
    """The whole clip turned by ``phi`` about the vertical through the origin, then shifted
    horizontally."""
    r = yaw_quat_about(phi, m.up)
    lq = m.local_quat.copy()
    lq[:, 0] = dirinv.multiply(r, m.local_quat[:, 0]).astype(lq.dtype)
    pos = dirinv.rotate(r, np.asarray(m.root_pos, dtype=np.float64))
    shift = np.array(shift, dtype=np.float64)
    shift[1 if m.up == "y" else 2] = 0
    pos = (pos + shift).astype(m.root_pos.dtype)
    return Motion(
        m.joint_names, m.parents, m.offsets, m.frame_time, m.up, pos, lq,
        facing=m.facing, lateral=m.lateral, name=m.name,
    )  # fmt: skip


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    """q ~ -q: |dot| = 1 for unit quaternions."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return bool(np.all(1 - np.abs(np.sum(a * b, axis=-1)) <= atol))


def random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


# ------------------------------------------------------------------ DeepMimic clips


def _read_deepmimic_local(path: Path) -> Motion:
    """Minimal DeepMimic reader (used only when dirinv.read_deepmimic is absent)."""
    char = json.loads((DEEPMIMIC / "humanoid3d_character.txt").read_text())["Skeleton"]["Joints"]
    frames = np.array(json.loads(path.read_text())["Frames"], dtype=np.float64)
    T = frames.shape[0]
    J = len(char)
    local = np.tile([0.0, 0, 0, 1], (T, J, 1))
    col = 4  # after duration and root position
    for j, joint in enumerate(char):
        kind = joint["Type"]
        if j == 0 or kind == "spherical":
            w, x, y, z = frames[:, col : col + 4].T
            local[:, j] = np.stack([x, y, z, w], axis=-1)
            col += 4
        elif kind == "revolute":
            local[:, j] = axis_angle_quat(np.outer(frames[:, col], [0.0, 0.0, 1.0]))
            col += 1
    assert col == frames.shape[1]
    offsets = [[jn["AttachX"], jn["AttachY"], jn["AttachZ"]] for jn in char]
    return Motion(
        [jn["Name"] for jn in char], [jn["Parent"] for jn in char], offsets,
        float(frames[0, 0]), "y", frames[:, 1:4], local, name=path.stem, source=str(path),
    )  # fmt: skip


def deepmimic_clips():
    if not DEEPMIMIC.is_dir():
        return []
    return sorted(p for p in DEEPMIMIC.glob("humanoid3d_*.txt") if "character" not in p.name)


def load_deepmimic(path: Path) -> Motion:
    if hasattr(dirinv, "read_deepmimic"):
        return dirinv.read_deepmimic(path)
    return _read_deepmimic_local(path)


# ----------------------------------------------------------------------------- encodings


def test_sign_continuous_removes_flips():
    rng = np.random.default_rng(1)
    m = synthetic_motion(1, T=200)
    q = m.global_quat()
    flips = rng.choice([-1.0, 1.0], size=q.shape[:-1])[..., None]
    noisy = q * flips
    out = dirinv.sign_continuous(noisy, axis=0)
    dots = np.sum(out[1:] * out[:-1], axis=-1)
    assert (dots >= 0).all()
    assert np.allclose(np.abs(out), np.abs(noisy))  # only signs change
    assert (out[0, :, 3] >= 0).all()
    # Deterministic: the same rotations in, the same quaternions out, whatever the signs.
    assert np.array_equal(out, dirinv.sign_continuous(q, axis=0))


def test_sign_continuous_axis_layout_dtype():
    rng = np.random.default_rng(2)
    q = random_quats(rng, 60).reshape(3, 20, 4).astype(np.float32)
    out = dirinv.sign_continuous(q, axis=1)
    assert out.dtype == np.float32 and out.shape == q.shape
    assert (np.sum(out[:, 1:] * out[:, :-1], axis=-1) >= 0).all()
    wxyz = q[..., [3, 0, 1, 2]]
    out_sf = dirinv.sign_continuous(wxyz, axis=-1, scalar_first=True)  # the last batch axis
    assert (out_sf[:, 0, 0] >= 0).all()
    assert np.array_equal(dirinv.sign_continuous(np.zeros((0, 4))), np.zeros((0, 4)))
    with pytest.raises(ValueError, match="`axis` = 2 is out of range"):
        dirinv.sign_continuous(q, axis=2)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\)"):
        dirinv.sign_continuous(np.zeros((5, 3)))
    bad = q.copy()
    bad[1, 4, 2] = np.nan
    with pytest.raises(ValueError, match=r"quat\[1, 4\] is not finite"):
        dirinv.sign_continuous(bad, axis=1)


def test_quat_matrix_agree_with_scipy():
    Rot = pytest.importorskip("scipy.spatial.transform").Rotation
    rng = np.random.default_rng(3)
    q = random_quats(rng, 500)
    # Include the hard cases: 180-degree turns about each axis and the identity.
    q[:4] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    assert np.allclose(dirinv.quat_to_matrix(q), Rot.from_quat(q).as_matrix(), atol=1e-14)
    back = dirinv.matrix_to_quat(Rot.from_quat(q).as_matrix())
    assert same_rotation(back, q, 1e-14) and (back[:, 3] >= 0).all()
    v = rng.normal(size=(500, 3))
    assert np.allclose(
        np.einsum("nij,nj->ni", dirinv.quat_to_matrix(q), v), dirinv.rotate(q, v), atol=1e-13
    )
    wxyz = q[:, [3, 0, 1, 2]]
    assert np.allclose(dirinv.quat_to_matrix(wxyz, scalar_first=True), dirinv.quat_to_matrix(q))
    assert same_rotation(
        dirinv.matrix_to_quat(dirinv.quat_to_matrix(q), scalar_first=True)[:, [1, 2, 3, 0]],
        q,
        1e-14,
    )


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-13), (np.float32, 1e-6)])
def test_6d_round_trip(dtype, tol):
    rng = np.random.default_rng(4)
    q = random_quats(rng, 1000).reshape(10, 100, 4).astype(dtype)
    six = dirinv.quat_to_6d(q)
    assert six.shape == (10, 100, 6) and six.dtype == dtype
    back = dirinv.sixd_to_quat(six)
    assert back.dtype == dtype
    assert same_rotation(back.astype(np.float64), q.astype(np.float64), tol)
    # The 6D vector is the first two matrix columns.
    r = dirinv.quat_to_matrix(q)
    assert np.array_equal(six[..., :3], r[..., :, 0])
    assert np.array_equal(six[..., 3:], r[..., :, 1])


def test_sixd_gram_schmidt_of_noisy_input():
    rng = np.random.default_rng(5)
    q = random_quats(rng, 300)
    six = dirinv.quat_to_6d(q)
    noisy = six * rng.uniform(0.5, 2.0, (300, 1)) + rng.normal(scale=0.05, size=six.shape)
    r = dirinv.sixd_to_matrix(noisy)
    assert np.allclose(np.einsum("nki,nkj->nij", r, r), np.eye(3), atol=1e-13)
    assert np.allclose(np.linalg.det(r), 1.0, atol=1e-13)
    assert np.allclose(r[:, :, 0], noisy[:, :3] / np.linalg.norm(noisy[:, :3], axis=1)[:, None])
    with pytest.raises(ValueError, match=r"sixd\[1\]: the second column is zero or parallel"):
        dirinv.sixd_to_matrix([[1.0, 0, 0, 0, 1, 0], [1.0, 0, 0, 2, 0, 0]])
    with pytest.raises(ValueError, match=r"^sixd has a zero first column"):
        dirinv.sixd_to_matrix([0.0, 0, 0, 0, 1, 0])
    with pytest.raises(ValueError, match=r"quat\[2\] has zero norm"):
        dirinv.quat_to_matrix([[0, 0, 0, 1.0], [0, 0, 0, 1.0], [0, 0, 0, 0.0]])
    with pytest.raises(ValueError, match=r"Expected `matrix` to have shape \(\.\.\., 3, 3\)"):
        dirinv.matrix_to_quat(np.eye(4))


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
    assert np.allclose(f["joint_rot"], dirinv.quat_to_6d(m.global_quat()))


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


@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("kind", ["gf", "dif", "dim"])
@pytest.mark.parametrize("rotation", ["quat", "6d"])
def test_round_trip_exact(up, kind, rotation):
    m = synthetic_motion(10, T=300, up=up, tilt=1.2, turns=20)
    direction = [0.3, -0.2, 1.0] if kind == "dim" else "auto"
    f = dirinv.features(m, direction, kind, rotation=rotation)
    want = m.global_positions()
    for initial in (None, m, {"root_pos": m.root_pos[0], "root_quat": m.root_quat[0]}):
        r = dirinv.reconstruct(f, initial=initial)
        assert np.abs(r.global_positions - want).max() < 1e-9
        assert np.abs(r.root_pos - m.root_pos).max() < 1e-9
        assert same_rotation(r.global_quat, m.global_quat(), 1e-12)
    if kind != "gf":
        assert np.allclose(r.yaw, dirinv.yaw_angle(m.root_quat, f.direction, up=up), atol=1e-9)
    back = r.to_motion()
    assert np.abs(back.global_positions() - want).max() < 1e-9


def test_reconstruct_from_origin_is_the_clip_moved_rigidly():
    m = synthetic_motion(11, T=80)
    f = dirinv.features(m, "z")
    r = dirinv.reconstruct(f, initial="origin")
    # Undo theta_0 and the start position: the clip turned by theta_0 about the vertical
    # through its first root position, then moved to the origin.
    p0 = m.root_pos[0] * [1, 0, 1]
    want = dirinv.rotate(yaw_quat_about(f.start_yaw, "y"), m.global_positions() - p0)
    assert np.abs(r.global_positions - want).max() < 1e-9
    assert abs(r.yaw[0]) < 1e-15 and np.allclose(r.root_pos[0, [0, 2]], 0)
    r2 = dirinv.reconstruct(f, initial={"yaw": 0.0, "root_pos": [0.0, 0.0]})
    assert np.array_equal(r2.global_positions, r.global_positions)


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


def test_auto_direction_uses_the_search(monkeypatch):
    calls = []

    def motion_direction(clip, method="auto", **kw):
        calls.append((clip, method, kw))
        return types.SimpleNamespace(direction=np.array([0.0, 0.0, 2.0]))

    fake = types.ModuleType("dirinv.search")
    fake.motion_direction = motion_direction
    monkeypatch.setitem(sys.modules, "dirinv.search", fake)
    m = synthetic_motion(14, T=20)
    f = dirinv.features(m)  # direction="auto", kind="dim"
    assert f.direction == (0.0, 0.0, 1.0)
    assert calls[0][0] is m and calls[0][1] == "auto" and calls[0][2]["up"] == "y"
    assert np.array_equal(f["joint_pos"], dirinv.features(m, "z")["joint_pos"])


def test_auto_direction_without_search(monkeypatch):
    monkeypatch.setitem(sys.modules, "dirinv.search", None)
    with pytest.raises(ImportError, match=r'direction="auto" needs the motion-direction search'):
        dirinv.features(synthetic_motion(15, T=5))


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
    with pytest.raises(TypeError, match="`features` must be a dirinv.Features, got dict"):
        dirinv.reconstruct(f.to_dict())
    with pytest.raises(ValueError, match="Unknown keys in `initial`: \\['heading'\\]"):
        dirinv.reconstruct(f, initial={"heading": 0.0})
    with pytest.raises(ValueError, match="Expected `initial` to be None, 'origin'"):
        dirinv.reconstruct(f, initial="start")
    with pytest.raises(KeyError, match="No feature 'root_vel' in 'dim' features"):
        f["root_vel"]
    broken = dirinv.Features(**{**f.__dict__, "arrays": {**f.arrays, "yaw_rate": np.zeros(3)}})
    with pytest.raises(ValueError, match=r"features\['yaw_rate'\] to have shape \(9,\) or \(10,\)"):
        dirinv.reconstruct(broken)
    del broken.arrays["yaw_rate"]
    with pytest.raises(ValueError, match="lacks the array 'yaw_rate'"):
        dirinv.reconstruct(broken)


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


def test_reconstruct_needs_a_direction_for_a_root_quat():
    m = synthetic_motion(19, T=10)
    f = dirinv.features(m, "z")
    f.direction = None
    with pytest.raises(ValueError, match="These features carry no `direction`"):
        dirinv.reconstruct(f, initial=m)
    dirinv.reconstruct(f, initial={"yaw": 0.1})  # fine without


def test_single_frame_clip():
    m = synthetic_motion(17, T=1)
    f = dirinv.features(m, "z")
    assert f["yaw_rate"].shape == (0,) and f["joint_vel"].shape == (0, m.num_joints, 3)
    r = dirinv.reconstruct(f)
    assert np.abs(r.global_positions - m.global_positions()).max() < 1e-12


# ----------------------------------------------------------------------------- real clips


@pytest.mark.parametrize("path", deepmimic_clips(), ids=lambda p: p.stem)
def test_deepmimic_round_trip_and_invariance(path):
    m = load_deepmimic(path)
    want = m.global_positions()
    clear = {a: dirinv.clearance(m.root_quat, a).min() for a in ("x", "y", "z")}
    best = max(clear, key=clear.get)
    for kind, d in (("gf", "auto"), ("dif", "auto"), ("dim", best), ("dim", [0.2, 0.5, 1.0])):
        for rotation in ("quat", "6d"):
            f = dirinv.features(m, d, kind, rotation=rotation)
            r = dirinv.reconstruct(f, initial=m)
            err = np.abs(r.global_positions - want).max()
            assert err < 1e-9, (kind, d, rotation, err)
    # Invariance about the best root axis, when the clip keeps clear of its singularities.
    if clear[best] > 0.05:
        f = dirinv.features(m, best, "dim", rotation="6d")
        fr = dirinv.features(
            rotated_about_vertical(m, 2.5, (1.0, 0, -4.0)), best, "dim", rotation="6d"
        )
        for name in f.names:
            assert np.allclose(fr[name], f[name], atol=1e-8, rtol=0), name


def test_deepmimic_dif_jumps_where_facing_is_singular():
    path = DEEPMIMIC / "humanoid3d_backflip.txt"
    if not path.is_file():
        pytest.skip("shared DeepMimic data not available")
    m = load_deepmimic(path)
    dif = dirinv.features(m, kind="dif")
    dim = dirinv.features(m, "z", kind="dim")
    # The backflip swings the facing axis through the vertical: DIF's yaw rate spikes, DIM's
    # (about the lateral axis, which stays horizontal) does not.
    assert dif.clearance < dim.clearance
    assert np.abs(dif["yaw_rate"]).max() > 3 * np.abs(dim["yaw_rate"]).max()
