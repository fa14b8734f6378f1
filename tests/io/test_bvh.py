"""The BVH reader (Rust parser) into dirinv.Motion: values, structure and threads.

The reader is cross-checked against two independent PyPI libraries on every shared BVH
file: pybvh (NumPy forward kinematics, float64) for root rotations and the global positions
of every joint and End Site, and bvhio (pure-Python parser, float32 glm maths) for root
rotations and positions and, on one clip, global joint positions. Malformed files:
test_bvh_malformed.py; the facing inference: test_rig.py.
"""

from __future__ import annotations

import re
import threading
import time
import warnings

import numpy as np
import pytest
from helpers import BVH_DIR, BVH_FILES, bvh_files, quat_close, read_shared_bvh

import dirinv
from dirinv import Motion, _core, read_bvh


@pytest.fixture(scope="module")
def motions():
    return read_shared_bvh()


# ================================================================= cross-tests


@bvh_files
def test_bvh_matches_pybvh(path, motions):
    pybvh = pytest.importorskip("pybvh")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = pybvh.read_bvh_file(path, world_up="+y")
    m = motions[path.stem]
    # pybvh lists End Sites where the file has them, like dirinv (end_sites=True).
    assert ref.node_positions().shape == (m.num_frames, m.num_joints, 3)
    scale = float(np.abs(m.root_pos).max()) + 1.0
    err = np.abs(ref.node_positions() - m.global_positions()).max()
    assert err < 1e-10 * scale, err
    root_pos, joint_quat = ref.to_quat()  # (w, x, y, z) per non-End-Site joint
    np.testing.assert_allclose(m.root_pos, root_pos, rtol=0, atol=1e-12)
    xyzw = np.concatenate([joint_quat[..., 1:], joint_quat[..., :1]], axis=-1)
    joints = [j for j, n in enumerate(m.joint_names) if not n.endswith("_end")]
    assert quat_close(m.root_quat, xyzw[:, 0]) < 1e-13
    assert quat_close(m.local_quat[:, joints], xyzw) < 1e-13


@bvh_files
def test_bvh_root_matches_bvhio(path, motions):
    bvhio = pytest.importorskip("bvhio")
    c = bvhio.readAsBvh(str(path))
    m = motions[path.stem]
    keys = c.Root.Keyframes
    assert len(keys) == m.num_frames
    assert c.FrameTime == pytest.approx(m.frame_time)
    q = np.array([[k.Rotation.x, k.Rotation.y, k.Rotation.z, k.Rotation.w] for k in keys])
    p = np.array([[k.Position.x, k.Position.y, k.Position.z] for k in keys])
    assert quat_close(m.root_quat, q) < 1e-6  # bvhio computes in float32
    np.testing.assert_allclose(m.root_pos, p, rtol=1e-6, atol=1e-4)


def test_bvh_positions_match_bvhio_hierarchy(motions):
    bvhio = pytest.importorskip("bvhio")
    path = BVH_DIR / "mass_walk.bvh"
    if not path.is_file():
        pytest.skip("mass_walk.bvh is absent")
    h = bvhio.readAsHierarchy(str(path))
    m = motions["mass_walk"]
    pos = m.global_positions()
    index = {n: j for j, n in enumerate(m.joint_names)}
    for frame in (0, 40, m.num_frames - 1):
        h.loadPose(frame)
        for joint, _, _ in h.layout():
            w = joint.PositionWorld
            np.testing.assert_allclose(
                pos[frame, index[joint.Name]], [w.x, w.y, w.z], atol=1e-3, err_msg=joint.Name
            )


def test_position_channels_on_joints_match_bvhio(tmp_path):
    bvhio = pytest.importorskip("bvhio")
    text = """HIERARCHY
ROOT Root
{
  OFFSET 1 2 3
  CHANNELS 3 Yrotation Xrotation Zrotation
  JOINT Slider
  {
    OFFSET 0 10 0
    CHANNELS 6 Zrotation Xposition Yposition Zposition Xrotation Yrotation
    JOINT Tip
    {
      OFFSET 0 0 5
      CHANNELS 2 Xposition Zrotation
      End Site
      {
        OFFSET 1 1 1
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.1
10 20 30 40 1 2 3 50 60 7 80
0 0 0 0 0 10 0 0 0 0 0
-30 45 5 90 -1 0.5 2 10 20 -3 -45
"""
    p = tmp_path / "slider.bvh"
    p.write_text(text)
    m = read_bvh(p, facing="z", lateral="-x")
    assert m.local_pos is not None and m.local_pos.shape == (3, 4, 3)
    # The root has no position channels: it sits at its OFFSET.
    np.testing.assert_array_equal(m.root_pos, np.tile([1.0, 2, 3], (3, 1)))
    np.testing.assert_array_equal(m.local_pos[1, 1], [0.0, 10.0, 0.0])
    np.testing.assert_array_equal(m.local_pos[0, 2], [7.0, 0.0, 5.0])
    h = bvhio.readAsHierarchy(str(p))
    pos = m.global_positions()
    index = {n: j for j, n in enumerate(m.joint_names)}
    for frame in range(3):
        h.loadPose(frame)
        for joint, _, _ in h.layout():
            w = joint.PositionWorld
            np.testing.assert_allclose(pos[frame, index[joint.Name]], [w.x, w.y, w.z], atol=1e-4)
    # The npz round trip keeps the per-frame translations.
    back = Motion.load(m.save(tmp_path / "slider.npz"))
    np.testing.assert_array_equal(back.local_pos, m.local_pos)
    np.testing.assert_allclose(back.global_positions(), pos)
    np.testing.assert_array_equal(m[1:].local_pos, m.local_pos[1:])


# ================================================================== the reader


ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


def _random_bvh(rng, n_joints, n_frames, orders):
    """A random hierarchy (text) with the given rotation order per joint, and its angles."""
    parents = [-1] + [int(rng.integers(0, j)) for j in range(1, n_joints)]
    offsets = rng.normal(0, 10, (n_joints, 3)).round(4)
    children = {j: [c for c in range(n_joints) if parents[c] == j] for j in range(n_joints)}
    out = ["HIERARCHY"]

    def emit(j, depth):
        pad = "  " * depth
        kw = "ROOT" if j == 0 else "JOINT"
        chans = " ".join(f"{a}rotation" for a in orders[j])
        if j == 0:
            chans = "CHANNELS 6 Xposition Yposition Zposition " + chans
        else:
            chans = "CHANNELS 3 " + chans
        out.extend(
            [f"{pad}{kw} j{j}", f"{pad}{{", f"{pad}  OFFSET {' '.join(map(str, offsets[j]))}"]
        )
        out.append(f"{pad}  {chans}")
        for c in children[j]:
            emit(c, depth + 1)
        if not children[j]:
            out.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 1 0", f"{pad}  }}"])
        out.append(f"{pad}}}")

    emit(0, 0)
    order = []  # file order of the joints (depth first)

    def walk(j):
        order.append(j)
        for c in children[j]:
            walk(c)

    walk(0)
    angles = rng.uniform(-180, 180, (n_frames, n_joints, 3)).round(5)
    root = rng.normal(0, 50, (n_frames, 3)).round(5)
    out += ["MOTION", f"Frames: {n_frames}", "Frame Time: 0.04"]
    for t in range(n_frames):
        vals = list(root[t]) + [v for j in order for v in angles[t, j]]
        out.append(" ".join(repr(float(v)) for v in vals))
    return "\n".join(out) + "\n", order, angles, root


@pytest.mark.parametrize("seed", range(6))
def test_random_hierarchies_and_orders_match_scipy_and_pybvh(seed, tmp_path):
    """Any hierarchy, any rotation order per joint: intrinsic, in the order listed."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    J = int(rng.integers(1, 12))
    orders = [ORDERS[int(k)] for k in rng.integers(0, 6, J)]
    text, order, angles, root = _random_bvh(rng, J, 5, orders)
    p = tmp_path / f"random{seed}.bvh"
    p.write_text(text)
    m = read_bvh(p, facing="x", lateral="z")
    np.testing.assert_array_equal(m.root_pos, root)
    idx = {n: k for k, n in enumerate(m.joint_names)}
    for j in order:
        want = Rotation.from_euler(orders[j], angles[:, j], degrees=True).as_quat()
        assert quat_close(m.local_quat[:, idx[f"j{j}"]], want) < 1e-13, orders[j]
    pybvh = pytest.importorskip("pybvh")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = pybvh.read_bvh_file(p, world_up="+y")
    np.testing.assert_allclose(m.global_positions(), ref.node_positions(), atol=1e-9)


def test_zero_frames(tmp_path):
    p = tmp_path / "empty.bvh"
    p.write_text(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n"
    )
    with pytest.warns(UserWarning):
        m = read_bvh(p)
    assert m.num_frames == 0 and m.local_quat.shape == (0, 1, 4) and m.root_pos.shape == (0, 3)
    assert m.global_positions().shape == (0, 1, 3)


@bvh_files
def test_bvh_structure(path, motions):
    m = motions[path.stem]
    assert m.parents[0] == -1 and all(0 <= m.parents[j] < j for j in range(1, m.num_joints))
    assert m.local_quat.dtype == np.float64 and m.local_quat.flags.c_contiguous
    np.testing.assert_allclose(np.linalg.norm(m.local_quat, axis=-1), 1.0, atol=1e-12)
    ends = [j for j, n in enumerate(m.joint_names) if n.endswith("_end")]
    assert ends and not any(m.children(j) for j in ends)
    assert np.all(m.local_quat[:, ends] == [0.0, 0.0, 0.0, 1.0])
    declared = re.search(rb"Frame Time:\s*([0-9.eE+-]+)", path.read_bytes()).group(1)
    assert m.frame_time == float(declared)
    assert m.name == path.stem and m.source == str(path)
    assert m.local_pos is None


@bvh_files
def test_end_sites_can_be_dropped(path, motions):
    m = motions[path.stem]
    d = read_bvh(path, end_sites=False)
    keep = [j for j, n in enumerate(m.joint_names) if not n.endswith("_end")]
    assert d.joint_names == [m.joint_names[j] for j in keep]
    np.testing.assert_allclose(d.global_positions(), m.global_positions()[:, keep], atol=1e-9)
    # The End Sites' pairs no longer contribute to the lateral axis: nearly the same.
    assert d.facing == pytest.approx(m.facing, abs=1e-5)


def test_motion_works_where_core_functions_take_quat(motions):
    if "mass_walk" not in motions:
        pytest.skip("mass_walk.bvh is absent")
    m = motions["mass_walk"]
    np.testing.assert_array_equal(
        dirinv.yaw_angle(m, m.facing), dirinv.yaw_angle(m.root_quat, m.facing)
    )
    assert dirinv.clearance(m, m.facing).shape == (m.num_frames,)


# ===================================================================== threads


def _big_bvh() -> bytes:
    """The largest shared BVH with its frames repeated 4 times (a ~7 MB file)."""
    src = max(BVH_FILES, key=lambda p: p.stat().st_size).read_bytes().decode()
    m = re.search(r"(?m)^Frame Time:.*$", src)
    head, frames = src[: m.end()], src[m.end() :].strip("\r\n")
    n = len(frames.splitlines())
    head = re.sub(r"Frames:\s*\d+", f"Frames: {4 * n}", head)
    return (head + "\n" + "\n".join([frames] * 4) + "\n").encode()


def test_results_do_not_depend_on_the_thread_count():

    if not BVH_FILES:
        pytest.skip("../shared/data/bvh is absent")
    data = _big_bvh()
    many = _core.parse_bvh(data)
    dirinv.set_num_threads(1)
    try:
        one = _core.parse_bvh(data)
    finally:
        dirinv.set_num_threads(0)
    for key in ("local_quat", "root_pos", "offsets"):
        assert np.array_equal(one[key], many[key])
    # And the first bad line is reported whatever the threads.
    lines = data.split(b"\n")
    k1, k2 = len(lines) - 100, len(lines) // 2
    for k in (k1, k2):
        lines[k] = lines[k] + b" 1"
    bad = b"\n".join(lines)
    for n in (1, 0):
        dirinv.set_num_threads(n)
        with pytest.raises(_core.BvhParseError) as e:
            _core.parse_bvh(bad)
        assert e.value.args[1] == k2 + 1
    dirinv.set_num_threads(0)


def test_parse_releases_the_gil():
    """Python code runs in another thread while Rust parses (the GIL is released)."""

    if not BVH_FILES:
        pytest.skip("../shared/data/bvh is absent")
    data = _big_bvh()
    windows = []

    def work():
        for _ in range(2):
            t0 = time.perf_counter()
            _core.parse_bvh(data)
            windows.append((t0, time.perf_counter()))

    ticks = []
    th = threading.Thread(target=work)
    th.start()
    while th.is_alive():
        ticks.append(time.perf_counter())
    th.join()
    ticks = np.array(ticks)
    inside = sum(int(np.sum((ticks > a + 1e-3) & (ticks < b - 1e-3))) for a, b in windows)
    assert inside > 0, windows
