"""Rig inference (dirinv.io.rig): facing and lateral axes from the rest pose, and overrides."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import BVH_FILES, bvh_files, read_shared_bvh, read_shared_walk

from dirinv import Motion, read_bvh
from dirinv.io import infer_facing


@pytest.fixture(scope="module")
def motions():
    return read_shared_bvh()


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


def test_rest_pose_inference_agrees_with_deepmimic_axes():
    # The BVH rule applied to DeepMimic's humanoid finds DeepMimic's own convention.
    assert infer_facing(read_shared_walk()) == ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0))


@pytest.mark.parametrize(
    "left, right",
    [
        ("LeftUpLeg", "RightUpLeg"),
        ("lThigh", "rThigh"),
        ("LHipJoint", "RHipJoint"),
        ("Bip01 L Thigh", "Bip01 R Thigh"),
        ("hip.L", "hip.R"),
        ("l_shoulder", "r_shoulder"),
    ],
)
def test_left_right_names(left, right):
    """The name rules of dirinv.io.rig pair these joints (lateral: from left to right)."""
    m = Motion(
        ["pelvis", left, right, "head"],
        [-1, 0, 0, 0],
        [[0, 0, 0], [-9, 0, 0], [9, 0, 0], [0, 60, 0]],
        0.01,
        "y",
        np.zeros((1, 3)),
        np.tile([0.0, 0, 0, 1], (1, 4, 1)),
    )
    assert infer_facing(m) == ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0))
    # Words that merely contain an l or r are no sides.
    m.joint_names[1:3] = ["Leg", "Rib"]
    assert infer_facing(m) == (None, None)
