"""read_bvh's body root (``root=``: a static container's child, a named joint, or the file's
ROOT) and ``frame_time=``, on synthetic rigs and on Bandai Namco's files, whose
``joint_Root`` never moves while the body hangs under ``Hips``."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import DATA

import dirinv

CORPUS = DATA / "corpus" / "dance"
BANDAI = sorted(CORPUS.glob("bandai_*.bvh"))


def _joint(name, offset, body, depth):
    pad = "  " * depth
    return (
        f"{pad}JOINT {name}\n{pad}{{\n{pad}  OFFSET {offset}\n"
        f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation\n{body}{pad}}}\n"
    )


def _end(depth):
    pad = "  " * depth
    return f"{pad}End Site\n{pad}{{\n{pad}  OFFSET 0 -5 0\n{pad}}}\n"


def rig(path, frames=40, container="static", second_child=False, nested=False, seed=0):
    """A container ROOT (6 channels) above Hips (6 channels) with legs, a head and End
    Sites; the container is static, moving or turning; optionally a second child of the
    container, or a second static container level."""
    legs = _joint("LeftUpLeg", "8 0 0", _end(3), 2) + _joint("RightUpLeg", "-8 0 0", _end(3), 2)
    body = legs + _joint("Head", "0 50 0", "", 2)
    hips = (
        "  JOINT Hips\n  {\n    OFFSET 1 90 -2\n"
        "    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        f"{body}  }}\n"
    )
    if nested:
        hips = (
            "  JOINT Inner\n  {\n    OFFSET 0 0 0\n"
            "    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
            + hips.replace("\n  ", "\n    ").replace("  JOINT Hips", "    JOINT Hips", 1)
            + "  }\n"
        )
    extra = _joint("Prop", "30 0 0", "", 1) if second_child else ""
    text = (
        "HIERARCHY\nROOT Container\n{\n  OFFSET 0 0 0\n"
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        f"{hips}{extra}}}\nMOTION\nFrames: {frames}\nFrame Time: 0.0333333\n"
    )
    rng = np.random.default_rng(seed)
    lines = []
    for t in range(frames):
        cont = [0.0] * 6
        if container == "moving":
            cont[0] = 0.1 * t
        if container == "turning":
            cont[5] = 2.0 * t
        inner = [0.0] * 6 if nested else []
        hips_ch = [5.0 * np.sin(0.1 * t), 90.0, 3.0 * t, 1.0, 2.0, 9.0 * t]
        joints = rng.uniform(-30, 30, 9).tolist()
        prop = [0.0, 0.0, 0.0] if second_child else []
        lines.append(" ".join(f"{v:.6f}" for v in cont + inner + hips_ch + joints + prop))
    path.write_text(text + "\n".join(lines) + "\n")
    return path


def test_a_static_container_gives_way_to_its_child(tmp_path):
    p = rig(tmp_path / "c.bvh")
    file_root = dirinv.read_bvh(p, root=None)
    body = dirinv.read_bvh(p)
    assert file_root.joint_names[0] == "Container"
    assert body.joint_names[0] == "Hips" and body.num_joints == file_root.num_joints - 1
    assert body.parents[0] == -1 and (body.parents[1:] >= 0).all()
    # Every body joint where it was, and the root turning as Hips does.
    np.testing.assert_allclose(body.global_positions(), file_root.global_positions()[:, 1:],
                               atol=1e-10)  # fmt: skip
    np.testing.assert_allclose(
        np.abs(np.sum(body.root_quat * file_root.global_quat()[:, 1], axis=-1)), 1, atol=1e-12
    )
    yaw = np.unwrap(dirinv.yaw_angle(body.root_quat, body.facing))
    assert np.ptp(yaw) > np.radians(200)  # 9 degrees a frame for 40 frames
    assert np.ptp(dirinv.yaw_angle(file_root.root_quat, file_root.facing)) == 0
    # The same with the End Sites left out.
    short = dirinv.read_bvh(p, end_sites=False)
    assert short.joint_names == ["Hips", "LeftUpLeg", "RightUpLeg", "Head"]
    np.testing.assert_allclose(short.global_positions(), body.global_positions()[:, [0, 1, 3, 5]],
                               atol=1e-10)  # fmt: skip


def test_nested_containers_are_all_skipped(tmp_path):
    m = dirinv.read_bvh(rig(tmp_path / "n.bvh", nested=True))
    assert m.joint_names[0] == "Hips"


@pytest.mark.parametrize(
    "kw", [dict(container="moving"), dict(container="turning"), dict(second_child=True)]
)
def test_a_root_that_moves_or_branches_stays_the_root(tmp_path, kw):
    m = dirinv.read_bvh(rig(tmp_path / "r.bvh", **kw))
    assert m.joint_names[0] == "Container"


def test_a_named_root_folds_its_ancestors_in(tmp_path):
    p = rig(tmp_path / "t.bvh", container="turning")  # a moving ancestor: composed
    whole = dirinv.read_bvh(p, root=None)
    hips = dirinv.read_bvh(p, root="Hips")
    assert hips.joint_names[0] == "Hips"
    np.testing.assert_allclose(hips.global_positions(), whole.global_positions()[:, 1:],
                               atol=1e-9)  # fmt: skip
    assert dirinv.read_bvh(p, root="Container").joint_names[0] == "Container"
    with pytest.raises(ValueError, match=r"'LeftUpLeg' the root: its ancestor 'Hips' also has"):
        dirinv.read_bvh(p, root="LeftUpLeg")
    with pytest.raises(ValueError, match=r"`root`='Pelvis' is not a joint of the file"):
        dirinv.read_bvh(p, root="Pelvis")
    with pytest.raises(TypeError, match=r"`root` must be 'auto', None or a joint name"):
        dirinv.read_bvh(p, root=3)


def test_frame_time_overrides_the_header(tmp_path):
    p = rig(tmp_path / "f.bvh")
    assert dirinv.read_bvh(p).frame_time == pytest.approx(0.0333333)
    assert dirinv.read_bvh(p, frame_time=1 / 60).frame_time == 1 / 60
    assert dirinv.read_motion(p, frame_time=0.5).frame_time == 0.5
    for bad in (0, -1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="`frame_time` must be a positive number"):
            dirinv.read_bvh(p, frame_time=bad)
    with pytest.raises(TypeError, match="`frame_time` must be a number of seconds"):
        dirinv.read_bvh(p, frame_time="fast")
    walk = dirinv.sample_path("walk")  # DeepMimic: the override applies to every format
    assert dirinv.read_motion(walk, frame_time=0.25).frame_time == 0.25
    with pytest.raises(ValueError, match="`root`='Hips' is for BVH files"):
        dirinv.read_motion(walk, root="Hips")


@pytest.mark.skipif(not BANDAI, reason=f"no Bandai Namco BVH files under {CORPUS}")
@pytest.mark.parametrize("path", BANDAI, ids=lambda p: p.stem)
def test_bandai_bodies_hang_under_hips(path):
    file_root = dirinv.read_bvh(path, root=None)
    body = dirinv.read_bvh(path)
    assert file_root.joint_names[0] == "joint_Root" and body.joint_names[0] == "Hips"
    np.testing.assert_allclose(body.global_positions(), file_root.global_positions()[:, 1:],
                               atol=1e-9)  # fmt: skip
    assert np.ptp(dirinv.yaw_angle(file_root.root_quat, file_root.facing)) == 0
    # The facing axis is near horizontal in these upright clips (a dance bends to ~38 deg).
    up = dirinv.up_in_root(body.root_quat)
    tilt = np.degrees(np.arcsin(np.abs(up @ np.array(body.facing))))
    assert np.median(tilt) < 15 and tilt.max() < 45
    # So is the lateral axis: their rest pose lays every bone along +X (left-right along
    # the spine), so the axes come from the clip's mean pose instead.
    side = np.degrees(np.arcsin(np.abs(up @ np.array(body.lateral))))
    assert np.median(side) < 15
    assert abs(np.dot(body.facing, body.lateral)) < 1e-12
    if "turn" in path.stem:
        yaw = np.unwrap(dirinv.yaw_angle(body.root_quat, body.facing))
        assert np.degrees(np.ptp(yaw)) > 60
