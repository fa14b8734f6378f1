"""Readers: BVH (Rust parser) and DeepMimic JSON into dirinv.Motion.

The BVH reader is cross-checked against two independent PyPI libraries on every shared
BVH file: pybvh (NumPy forward kinematics, float64) for root rotations and the global
positions of every joint and End Site, and bvhio (pure-Python parser, float32 glm maths)
for root rotations and positions and, on one clip, global joint positions.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from helpers import DATA

import dirinv
from dirinv import Motion, MotionFileError, read_bvh, read_deepmimic, read_motion
from dirinv.io import infer_facing

BVH_DIR = DATA / "bvh"
BVH_FILES = sorted(BVH_DIR.glob("*.bvh")) if BVH_DIR.is_dir() else []
DM_DIR = DATA / "deepmimic"

needs_bvh = pytest.mark.skipif(not BVH_FILES, reason="../shared/data/bvh is absent")
bvh_files = pytest.mark.parametrize(
    "path", BVH_FILES or [pytest.param(None, marks=needs_bvh)], ids=lambda p: getattr(p, "stem", "")
)


def quat_close(a, b):
    """Largest 1 - |a . b| over rows: 0 when a and b are the same rotations (q ~ -q)."""
    a = np.asarray(a) / np.linalg.norm(a, axis=-1, keepdims=True)
    b = np.asarray(b) / np.linalg.norm(b, axis=-1, keepdims=True)
    return float(np.max(1.0 - np.abs(np.sum(a * b, axis=-1))))


def rotate(q, v):
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(np.asarray(q).reshape(-1, 4)).apply(v)


@pytest.fixture(scope="module")
def motions():
    return {p.stem: read_bvh(p) for p in BVH_FILES}


# ============================================================================ cross-tests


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


# ============================================================================ the reader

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


def test_results_do_not_depend_on_the_thread_count():
    from dirinv import _core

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


# ============================================================================ facing


@bvh_files
def test_facing_is_horizontal_at_rest_and_toes_point_along_it(path, motions):
    m = motions[path.stem]
    f, lat = np.array(m.facing), np.array(m.lateral)
    assert np.linalg.norm(f) == pytest.approx(1.0) and np.linalg.norm(lat) == pytest.approx(1.0)
    assert abs(f @ lat) < 1e-9
    assert abs(f[1]) < 1e-9  # exactly horizontal in the rest pose (Y-up files)
    assert abs(lat[1]) < 0.05
    # Every foot's toe (or End Site) points forward at rest.
    rest = m.rest_positions()
    feet = [j for j, n in enumerate(m.joint_names) if "foot" in n.lower() and m.children(j)]
    assert len(feet) == 2, [m.joint_names[j] for j in feet]
    for j in feet:
        toe = rest[m.children(j)[0]] - rest[j]
        toe[1] = 0.0
        assert toe @ f / np.linalg.norm(toe) > 0.9, m.joint_names[j]
    # Lateral points to the character's right: from the left hip to the right one.
    left = [
        j
        for j, n in enumerate(m.joint_names)
        if re.search(r"(?i)^l(eft)?(up)?(leg|thigh)$|leftupleg$", n)
    ]
    right = [
        j
        for j, n in enumerate(m.joint_names)
        if re.search(r"(?i)^r(ight)?(up)?(leg|thigh)$|rightupleg$", n)
    ]
    assert left and right
    assert (rest[right[0]] - rest[left[0]]) @ lat > 0


def test_facing_points_where_mass_walk_walks(motions):
    if "mass_walk" not in motions:
        pytest.skip("mass_walk.bvh is absent")
    m = motions["mass_walk"]
    from scipy.spatial.transform import Rotation

    g = Rotation.from_quat(m.root_quat)
    vel = np.diff(m.root_pos, axis=0) / m.frame_time
    v_root = g[:-1].inv().apply(vel).mean(axis=0)  # mean velocity in the root frame
    v_root /= np.linalg.norm(v_root)
    assert v_root @ np.array(m.facing) > np.cos(np.radians(15))
    # Over the clip the facing direction stays near horizontal in the world.
    fw = g.apply(m.facing)
    assert np.median(np.abs(fw[:, 1])) < 0.1
    # And the mean world velocity agrees with the mean world facing.
    vw = vel.mean(axis=0)
    fm = fw.mean(axis=0)
    assert vw @ fm / np.linalg.norm(vw) / np.linalg.norm(fm) > np.cos(np.radians(15))


def test_facing_overrides(tmp_path):
    if not BVH_FILES:
        pytest.skip("../shared/data/bvh is absent")
    path = BVH_FILES[0]
    m = read_bvh(path, facing="x")
    assert m.facing == (1.0, 0.0, 0.0)
    assert abs(np.dot(m.facing, m.lateral)) < 1e-12
    m = read_bvh(path, facing=[0, 0, 2], lateral="-x")
    assert m.facing == (0.0, 0.0, 1.0) and m.lateral == (-1.0, 0.0, 0.0)
    m = read_bvh(path, lateral="x")
    assert m.facing == pytest.approx((0.0, 0.0, -1.0))
    with pytest.raises(ValueError, match="perpendicular"):
        read_bvh(path, facing="x", lateral=[1, 1, 0])
    with pytest.raises(ValueError, match="`facing`"):
        read_bvh(path, facing="w")


def test_facing_inference_on_synthetic_rigs():
    def rig(names, offsets, parents=None):
        J = len(names)
        parents = parents if parents is not None else [-1] + [0] * (J - 1)
        return Motion(
            names, parents, offsets, 0.01, "y", np.zeros((1, 3)), np.tile([0.0, 0, 0, 1], (1, J, 1))
        )

    # A rig facing +X (DeepMimic-like): right hip at +Z.
    m = rig(["pelvis", "hip.L", "hip.R", "Head"], [[0, 0, 0], [0, 0, -9], [0, 0, 9], [0, 60, 0]])
    assert infer_facing(m) == ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    # 3ds Max biped names, facing -Z.
    m = rig(
        ["Bip01", "Bip01 L Thigh", "Bip01 R Thigh", "Bip01 Neck"],
        [[0, 0, 0], [-9, 0, 0], [9, 0, 0], [0, 50, 0]],
    )
    assert infer_facing(m) == ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0))
    # A Z-up rig (up="z"): left hip at +Y, head up +Z: it faces +X.
    J = 4
    m = Motion(
        ["Pelvis", "LeftHip", "RightHip", "Head"],
        [-1, 0, 0, 0],
        [[0, 0, 0], [0, 9, 0], [0, -9, 0], [0, 0, 60]],
        0.01,
        "z",
        np.zeros((1, 3)),
        np.tile([0.0, 0, 0, 1], (1, J, 1)),
    )
    assert infer_facing(m) == ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0))
    # No left/right names: nothing is inferred, read_bvh would warn and assume CMU axes.
    m = rig(["a", "b", "c"], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert infer_facing(m) == (None, None)


def test_facing_fallback_warns(tmp_path):
    p = tmp_path / "nameless.bvh"
    p.write_text(
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n"
        " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n"
    )
    with pytest.warns(UserWarning, match="cannot infer the facing"):
        m = read_bvh(p)
    assert m.facing == (0.0, 0.0, 1.0)


# ============================================================================ malformed files


@pytest.fixture(scope="module")
def walk_text():
    path = BVH_DIR / "mass_walk.bvh"
    if not path.is_file():
        pytest.skip("mass_walk.bvh is absent")
    return path.read_bytes().decode()


def _lines(text):
    return text.replace("\r\n", "\n").split("\n")


def _write(tmp_path, name, lines, newline="\n"):
    p = tmp_path / name
    p.write_bytes(newline.join(lines).encode())
    return p


def test_crlf_lf_tabs_parse_the_same(walk_text, tmp_path, motions):
    ref = motions["mass_walk"]
    lines = _lines(walk_text)
    for name, ls, nl in [
        ("lf.bvh", lines, "\n"),
        ("crlf.bvh", lines, "\r\n"),
        ("tabs.bvh", [re.sub(" +", "\t", ln) for ln in lines], "\n"),
        (
            "mixed.bvh",
            [ln.strip() + (" \t " if k % 2 else "") for k, ln in enumerate(lines)],
            "\r\n",
        ),
    ]:
        m = read_bvh(_write(tmp_path, name, ls, nl))
        assert m.joint_names == ref.joint_names
        np.testing.assert_array_equal(m.local_quat, ref.local_quat)
        np.testing.assert_array_equal(m.root_pos, ref.root_pos)
        np.testing.assert_array_equal(m.offsets, ref.offsets)


def test_truncated_file_names_file_and_line(walk_text, tmp_path):
    lines = _lines(walk_text)
    while lines[-1].strip() == "":
        lines.pop()
    n = len(lines)
    # The last frame cut in the middle of a number list.
    cut = lines[:-1] + [" ".join(lines[-1].split()[:-1])]
    p = _write(tmp_path, "cut.bvh", cut)
    count = len(lines[-1].split())
    with pytest.raises(
        MotionFileError,
        match=rf"^{re.escape(str(p))}:{n}: expected {count} numbers, got {count - 1}$",
    ) as e:
        read_bvh(p)
    assert e.value.line == n and e.value.path == str(p)
    # Whole frames missing.
    p = _write(tmp_path, "short.bvh", lines[:-5])
    with pytest.raises(
        MotionFileError, match=rf"^{re.escape(str(p))}:{n - 5}: .*127 of the 132 frames.*truncated"
    ):
        read_bvh(p)
    # The file ends inside the hierarchy.
    p = _write(tmp_path, "head.bvh", lines[:40])
    with pytest.raises(MotionFileError, match=rf"^{re.escape(str(p))}:\d+: unexpected end of file"):
        read_bvh(p)


def test_bad_number_names_file_and_line(walk_text, tmp_path):
    lines = _lines(walk_text)
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time")) + 10
    vals = lines[k].split()
    vals[7] = "1.2.3"
    lines[k] = " ".join(vals)
    p = _write(tmp_path, "bad.bvh", lines)
    with pytest.raises(
        ValueError, match=rf"^{re.escape(str(p))}:{k + 1}: bad number \"1.2.3\" \(value 8 of"
    ):
        read_bvh(p)
    vals[7] = "nan"
    lines[k] = " ".join(vals)
    with pytest.raises(ValueError, match=rf":{k + 1}: bad number \"nan\""):
        read_bvh(_write(tmp_path, "nan.bvh", lines))
    k = next(i for i, ln in enumerate(lines) if "OFFSET" in ln)
    lines[k] = lines[k].replace("OFFSET", "OFSET")
    with pytest.raises(ValueError, match=rf":{k + 1}: unexpected \"OFSET\""):
        read_bvh(_write(tmp_path, "kw.bvh", lines))


def test_wrong_channel_count_names_file_and_line(walk_text, tmp_path):
    lines = _lines(walk_text)
    k = next(i for i, ln in enumerate(lines) if "CHANNELS 3" in ln)
    # The declared count is smaller than the names that follow.
    ls = list(lines)
    ls[k] = ls[k].replace("CHANNELS 3", "CHANNELS 2")
    with pytest.raises(MotionFileError, match=rf":{k + 1}: CHANNELS 2 is followed by more than 2"):
        read_bvh(_write(tmp_path, "c2.bvh", ls))
    # A joint with one channel fewer: every frame line then has one number too many.
    ls = list(lines)
    ls[k] = ls[k].replace(
        "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 2 Zrotation Xrotation"
    )
    first = next(i for i, ln in enumerate(ls) if ln.startswith("Frame Time")) + 1
    count = len(ls[first].split())
    with pytest.raises(
        MotionFileError, match=rf":{first + 1}: expected {count - 1} numbers, got {count}$"
    ):
        read_bvh(_write(tmp_path, "fewer.bvh", ls))
    # More frame lines than declared.
    ls = list(lines)
    ls.insert(len(ls) - 1, ls[first])
    with pytest.raises(MotionFileError, match="more frame lines than the 132 declared"):
        read_bvh(_write(tmp_path, "extra.bvh", ls))


def test_not_a_bvh(tmp_path):
    p = tmp_path / "x.bvh"
    p.write_text("hello world\n")
    with pytest.raises(MotionFileError, match=rf"^{re.escape(str(p))}:1: not a BVH file"):
        read_bvh(p)
    p.write_text("")
    with pytest.raises(MotionFileError, match=rf"^{re.escape(str(p))}: empty file"):
        read_bvh(p)
    with pytest.raises(FileNotFoundError):
        read_bvh(tmp_path / "missing.bvh")


# ============================================================================ DeepMimic


@pytest.fixture(scope="module")
def walk():
    path = DM_DIR / "humanoid3d_walk.txt"
    if not path.is_file():
        pytest.skip("../shared/data/deepmimic is absent")
    return read_deepmimic(path)


def test_deepmimic_walk_standing_heights(walk):
    m = walk
    assert m.num_frames == 39 and m.num_joints == 15
    assert m.facing == (1.0, 0.0, 0.0) and m.lateral == (0.0, 0.0, 1.0) and m.up == "y"
    assert m.frame_time == pytest.approx(0.033332)
    pos = m.global_positions()
    idx = {n: j for j, n in enumerate(m.joint_names)}
    y = pos[..., 1]
    root = y[:, idx["root"]]
    assert np.all((root > 0.7) & (root < 1.0))
    assert np.all(y[:, idx["neck"]] > root + 0.3)
    assert np.all(y[:, idx["chest"]] > root)
    for foot in ("left_ankle", "right_ankle"):
        assert np.all(y[:, idx[foot]] < root - 0.5)
        assert -0.02 < y[:, idx[foot]].min() < 0.12  # the feet touch the ground (~0 m)
    # Limb lengths are rigid.
    d = np.linalg.norm(pos[:, idx["right_knee"]] - pos[:, idx["right_hip"]], axis=-1)
    np.testing.assert_allclose(d, 0.421546, atol=1e-9)
    # The right hip is on the character's right (+Z of the root frame).
    from scipy.spatial.transform import Rotation

    local = Rotation.from_quat(m.root_quat).inv().apply(pos[:, idx["right_hip"]] - pos[:, 0])
    assert np.all(local[:, 2] > 0.05)


def test_rest_pose_inference_agrees_with_deepmimic_axes(walk):
    # The BVH rule applied to DeepMimic's humanoid finds DeepMimic's own convention.
    assert infer_facing(walk) == ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0))


def test_deepmimic_values_follow_the_file(walk):
    import json

    rows = np.array(json.loads((DM_DIR / "humanoid3d_walk.txt").read_text())["Frames"])
    np.testing.assert_array_equal(walk.root_pos, rows[:, 1:4])
    wxyz = rows[:, 4:8]
    assert quat_close(walk.root_quat, np.concatenate([wxyz[:, 1:], wxyz[:, :1]], axis=1)) < 1e-15
    knee = walk.joint_names.index("right_knee")
    np.testing.assert_allclose(walk.local_quat[:, knee, 2], np.sin(rows[:, 20] / 2), atol=1e-15)
    np.testing.assert_array_equal(
        walk.local_quat[:, walk.joint_names.index("right_wrist")], np.tile([0.0, 0, 0, 1], (39, 1))
    )


def test_every_deepmimic_clip_reads():
    clips = (
        [p for p in sorted(DM_DIR.glob("humanoid3d_*.txt")) if "character" not in p.name]
        if DM_DIR.is_dir()
        else []
    )
    if not clips:
        pytest.skip("../shared/data/deepmimic is absent")
    import json

    from dirinv import _core

    for p in clips:
        raw = p.read_bytes()
        # The Rust fast path reads exactly the numbers Python's json module reads.
        fast = _core.deepmimic_frames(raw)
        assert np.array_equal(fast, np.array(json.loads(raw)["Frames"], dtype=np.float64))
        m = read_motion(p)
        assert m.num_joints == 15 and m.num_frames > 10
        np.testing.assert_allclose(np.linalg.norm(m.local_quat, axis=-1), 1.0, atol=1e-12)


def test_deepmimic_attach_theta(tmp_path):
    import json

    char = json.loads(dirinv.sample_path("character").read_text())
    for j in char["Skeleton"]["Joints"]:
        if j["Name"] == "right_knee":
            j["AttachThetaZ"] = np.pi / 2
    cpath = tmp_path / "char.txt"
    cpath.write_text(json.dumps(char))
    frame = [0.03, 0, 1, 0, 1, 0, 0, 0] + [1, 0, 0, 0] * 3 + [0] + [1, 0, 0, 0] * 2 + [0]
    frame += [1, 0, 0, 0] + [0] + [1, 0, 0, 0] * 2 + [0]
    mpath = tmp_path / "pose.txt"
    mpath.write_text(json.dumps({"Loop": "none", "Frames": [frame]}))
    m = read_deepmimic(mpath, character=cpath)
    pos = m.global_positions()[0]
    knee, ankle = m.joint_names.index("right_knee"), m.joint_names.index("right_ankle")
    # Rz(pi/2) turns the shin (0, -0.40987, 0) to +X.
    np.testing.assert_allclose(pos[ankle] - pos[knee], [0.40987, 0, 0], atol=1e-12)


def test_deepmimic_errors_name_file_and_line(tmp_path):
    text = dirinv.sample_path("walk").read_text()
    lines = text.split("\n")
    k = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("[") and "," in ln) + 3
    row = lines[k].rstrip()
    trail = "," if row.endswith(",") else ""
    nums = row.strip().rstrip(",").strip("[]").split(",")
    lines[k] = "[" + ",".join(nums[1:]) + "]" + trail  # frame 3 loses a number
    p = tmp_path / "walk.txt"
    p.write_text("\n".join(lines))
    with pytest.raises(
        MotionFileError,
        match=rf"^{re.escape(str(p))}:{k + 1}: frame 3: expected 44 numbers .* got 43$",
    ):
        read_deepmimic(p)
    p.write_text(text.replace("]", "", 1))
    with pytest.raises(MotionFileError, match=rf"^{re.escape(str(p))}:\d+: not valid JSON"):
        read_deepmimic(p)
    p.write_text(text.replace("1.0000000000", "0.0000000000"))  # zero-norm neck quaternion
    with pytest.raises(MotionFileError, match=r"zero norm"):
        read_deepmimic(p)
    with pytest.raises(MotionFileError, match="character file, not a motion"):
        read_deepmimic(dirinv.sample_path("character"))


# ============================================================================ dispatch, npz


def test_read_motion_dispatch(tmp_path, walk):
    if BVH_FILES:
        assert read_motion(BVH_FILES[0]).num_joints == read_bvh(BVH_FILES[0]).num_joints
        odd = tmp_path / "clip.mocap"
        odd.write_bytes(BVH_FILES[0].read_bytes())
        assert read_motion(odd).name == "clip"
    assert read_motion(dirinv.sample_path("walk")).num_frames == walk.num_frames
    npz = walk.save(tmp_path / "walk.npz")
    assert read_motion(npz).num_frames == walk.num_frames
    turned = read_motion(npz, facing="-z")
    assert turned.facing == (0.0, 0.0, -1.0) and turned.lateral == pytest.approx((1.0, 0.0, 0.0))
    assert read_motion(dirinv.sample_path("walk"), lateral="-x").facing == pytest.approx((0, 0, 1))
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK not really")
    with pytest.raises(MotionFileError, match="broken.npz"):
        read_motion(broken)
    bad = tmp_path / "x.dat"
    bad.write_text("garbage")
    with pytest.raises(MotionFileError, match="unknown motion format"):
        read_motion(bad)


@pytest.mark.parametrize("which", ["bvh", "deepmimic"])
def test_npz_round_trip(which, tmp_path, motions, walk):
    if which == "bvh":
        if "mass_walk" not in motions:
            pytest.skip("mass_walk.bvh is absent")
        m = motions["mass_walk"]
    else:
        m = walk
    back = Motion.load(m.save(tmp_path / f"{which}.npz"))
    assert back.joint_names == m.joint_names
    for field in ("parents", "offsets", "root_pos", "local_quat"):
        np.testing.assert_array_equal(getattr(back, field), getattr(m, field))
    assert back.local_pos is None
    assert (back.frame_time, back.up, back.facing, back.lateral, back.name, back.source) == (
        m.frame_time,
        m.up,
        m.facing,
        m.lateral,
        m.name,
        m.source,
    )
    np.testing.assert_array_equal(back.global_positions(), m.global_positions())


def _big_bvh() -> bytes:
    """The largest shared BVH with its frames repeated 4 times (a ~7 MB file)."""
    src = max(BVH_FILES, key=lambda p: p.stat().st_size).read_bytes().decode()
    m = re.search(r"(?m)^Frame Time:.*$", src)
    head, frames = src[: m.end()], src[m.end() :].strip("\r\n")
    n = len(frames.splitlines())
    head = re.sub(r"Frames:\s*\d+", f"Frames: {4 * n}", head)
    return (head + "\n" + "\n".join([frames] * 4) + "\n").encode()


def test_parse_releases_the_gil():
    """Python code runs in another thread while Rust parses (the GIL is released)."""
    import threading
    import time

    from dirinv import _core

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


def test_mutated_files_never_panic(walk_text):
    """Random byte edits of a real file give a parse or a BvhParseError, never a panic."""
    from dirinv import _core

    lines = _lines(walk_text)
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time"))
    lines[k - 1] = "Frames: 3"
    base = "\n".join(lines[: k + 4]).encode()
    rng = np.random.default_rng(7)
    alphabet = np.frombuffer(b" \t\r\n{}-+.eE0123456789:xOFFSETCHANNELS", dtype=np.uint8)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(300):
        b = bytearray(base)
        for _ in range(int(rng.integers(1, 6))):
            op = rng.integers(0, 3)
            at = int(rng.integers(0, len(b)))
            if op == 0:
                b[at] = int(rng.choice(alphabet))
            elif op == 1:
                del b[at : at + int(rng.integers(1, 20))]
            else:
                b[at:at] = bytes(rng.choice(alphabet, int(rng.integers(1, 5))))
        try:
            _core.parse_bvh(bytes(b))
            outcomes["ok"] += 1
        except _core.BvhParseError as e:
            msg, line = e.args
            assert isinstance(msg, str) and msg and 0 <= line <= bytes(b).count(b"\n") + 1
            outcomes["error"] += 1
        assert _core.deepmimic_frames(bytes(b)) is None
    assert outcomes["error"] > 100
