"""DeepMimic's own heading formula on its own clips (../shared/data/deepmimic, skipped when
absent) agrees with ``yaw_angle(root, "x", scalar_first=True)``, and the clips have the
clearances the paper reports: the facing axis X nearly vertical on backflip, crawl and
get-up, far from it on walk and run.

DeepMimic (cMathUtil::CalcHeading / CalcHeadingRot, Y-up, quaternions (w, x, y, z)):
``r' = q (+X)``, ``heading = atan2(-r'_z, r'_x)``, ``CalcHeadingRot = rotation about +Y by
-heading``. The JSON is parsed here directly: frame rows are
``[duration, root_pos(3), root_rot(w, x, y, z), joints...]``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import DEEPMIMIC, angle_distance, deepmimic_clips, rotation_distance

import dirinv

CLIPS = deepmimic_clips()
pytestmark = pytest.mark.skipif(not CLIPS, reason=f"no DeepMimic clips in {DEEPMIMIC}")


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


@pytest.mark.parametrize("name", ["backflip", "crawl", "getup_faceup"])
def test_facing_axis_is_near_singular_on_acrobatics(name):
    assert _min_clearance_deg(name) < 15.0


@pytest.mark.parametrize("name", ["walk", "run"])
def test_facing_axis_is_far_from_singular_on_locomotion(name):
    assert _min_clearance_deg(name) > 45.0


def test_bundled_samples_are_the_shared_clips():
    """The clips shipped in the package are byte-identical to the shared data."""
    for p in dirinv.samples():
        shared = DEEPMIMIC / p.name
        if shared.is_file():
            assert p.read_bytes() == shared.read_bytes(), p.name
