"""DeepMimic: the reader (dirinv.io.deepmimic) and DeepMimic's own conventions on its clips.

The reader follows the file (root position and (w, x, y, z) rotation, revolute joints,
AttachTheta) and names the file and line of a bad row. DeepMimic's own heading formula on
its own clips (../shared/data/deepmimic, skipped when absent) agrees with
``yaw_angle(root, "x", scalar_first=True)``, and the clips have the clearances the paper
reports: the facing axis X nearly vertical on backflip, crawl and get-up, far from it on
walk and run.

DeepMimic (cMathUtil::CalcHeading / CalcHeadingRot, Y-up, quaternions (w, x, y, z)):
``r' = q (+X)``, ``heading = atan2(-r'_z, r'_x)``, ``CalcHeadingRot = rotation about +Y by
-heading``. The JSON is parsed here directly: frame rows are
``[duration, root_pos(3), root_rot(w, x, y, z), joints...]``.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from helpers import (
    DEEPMIMIC,
    angle_distance,
    deepmimic_clips,
    quat_close,
    read_shared_walk,
    rotation_distance,
)

import dirinv
from dirinv import MotionFileError, _core, read_deepmimic, read_motion

CLIPS = deepmimic_clips()
needs_clips = pytest.mark.shared("deepmimic")


def _root_quats(path) -> np.ndarray:
    with open(path, encoding="utf-8") as f:
        frames = np.asarray(json.load(f)["Frames"], dtype=np.float64)
    assert frames.ndim == 2 and frames.shape[1] == 44, frames.shape
    return frames[:, 4:8]  # (w, x, y, z)


def _quat_rot_vec(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """DeepMimic's QuatRotVec: v rotated by unit q, via the rotation matrix of q."""
    q = q_wxyz / np.linalg.norm(q_wxyz, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    m = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    return m @ v


def calc_heading(q_wxyz: np.ndarray) -> np.ndarray:
    r = _quat_rot_vec(q_wxyz, np.array([1.0, 0.0, 0.0]))
    return np.arctan2(-r[..., 2], r[..., 0])


def calc_heading_rot(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation about +Y by -heading, (w, x, y, z)."""
    half = -0.5 * calc_heading(q_wxyz)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, np.sin(half), zero], axis=-1)


@needs_clips
@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_deepmimic_heading_formula_agrees(path):
    q = _root_quats(path)
    theta = dirinv.yaw_angle(q, "x", up="y", scalar_first=True)
    assert theta.shape == (len(q),)
    assert np.max(angle_distance(theta, -calc_heading(q))) < 1e-12
    gy = dirinv.yaw_quat(q, "x", up="y", scalar_first=True)
    assert np.max(rotation_distance(gy, calc_heading_rot(q))) < 1e-12
    assert np.all(gy[:, 0] >= 0)  # w first, non-negative
    # DeepMimic's heading-free root: CalcHeadingRot(q) * q.
    g0 = dirinv.canonicalize(q, "x", up="y", scalar_first=True)
    want = dirinv.multiply(calc_heading_rot(q), q, scalar_first=True)
    assert np.max(rotation_distance(g0, want)) < 1e-12
    # float32 gives the same answer to float32 accuracy on these well-conditioned clips
    # (frames within 1e-3 rad of the singularity excepted).
    c = dirinv.clearance(q, "x", up="y", scalar_first=True)
    ok = c > 1e-3
    t32 = dirinv.yaw_angle(q.astype(np.float32), "x", up="y", scalar_first=True)
    assert t32.dtype == np.float32
    assert np.max(angle_distance(t32, theta)[ok]) < 1e-5 / max(np.sin(c[ok].min()), 1e-2)


def _min_clearance_deg(name: str) -> float:
    path = DEEPMIMIC / f"humanoid3d_{name}.txt"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    c = dirinv.clearance(_root_quats(path), "x", up="y", scalar_first=True)
    return float(np.degrees(c.min()))


@needs_clips
@pytest.mark.parametrize("name", ["backflip", "crawl", "getup_faceup"])
def test_facing_axis_is_near_singular_on_acrobatics(name):
    assert _min_clearance_deg(name) < 15.0


@needs_clips
@pytest.mark.parametrize("name", ["walk", "run"])
def test_facing_axis_is_far_from_singular_on_locomotion(name):
    assert _min_clearance_deg(name) > 45.0


@needs_clips
def test_bundled_samples_are_the_shared_clips():
    """The clips shipped in the package are byte-identical to the shared data."""
    for p in dirinv.samples():
        shared = DEEPMIMIC / p.name
        if shared.is_file():
            assert p.read_bytes() == shared.read_bytes(), p.name


# ================================================================== the reader


@pytest.fixture(scope="module")
def walk():
    return read_shared_walk()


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


def test_deepmimic_values_follow_the_file(walk):
    rows = np.array(json.loads((DEEPMIMIC / "humanoid3d_walk.txt").read_text())["Frames"])
    np.testing.assert_array_equal(walk.root_pos, rows[:, 1:4])
    wxyz = rows[:, 4:8]
    assert quat_close(walk.root_quat, np.concatenate([wxyz[:, 1:], wxyz[:, :1]], axis=1)) < 1e-15
    knee = walk.joint_names.index("right_knee")
    np.testing.assert_allclose(walk.local_quat[:, knee, 2], np.sin(rows[:, 20] / 2), atol=1e-15)
    np.testing.assert_array_equal(
        walk.local_quat[:, walk.joint_names.index("right_wrist")], np.tile([0.0, 0, 0, 1], (39, 1))
    )


def test_every_deepmimic_clip_reads():
    if not CLIPS:
        pytest.skip("../shared/data/deepmimic is absent")
    for p in CLIPS:
        raw = p.read_bytes()
        # The Rust fast path reads exactly the numbers Python's json module reads.
        fast = _core.deepmimic_frames(raw)
        assert np.array_equal(fast, np.array(json.loads(raw)["Frames"], dtype=np.float64))
        m = read_motion(p)
        assert m.num_joints == 15 and m.num_frames > 10
        np.testing.assert_allclose(np.linalg.norm(m.local_quat, axis=-1), 1.0, atol=1e-12)


def test_deepmimic_attach_theta(tmp_path):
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


def test_deepmimic_fast_path_takes_only_the_top_level_frames_key():
    # The first `"Frames":` anywhere used to be taken, even inside a nested object.
    arr = _core.deepmimic_frames(b'{"Info": {"Frames": [[9, 9]]}, "Frames": [[1, 2]]}')
    assert arr.tolist() == [[1.0, 2.0]]
    # Not JSON (repeated key, truncated, non-JSON numbers): the JSON route decides.
    for bad in (
        b'{"Frames": [[9]], "Frames": [[1]]}',
        b'{"Frames": [[1, 2]]',
        b'{"Frames": [[.5, +1]]}',
        b'{"Frames": [[007]]}',
    ):
        assert _core.deepmimic_frames(bad) is None, bad
