"""Reconstruction: features integrated back into the global trajectory, exactly."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import deepmimic_clips
from synthetic import rotated_about_vertical, same_rotation, synthetic_motion, yaw_quat_about

import dirinv

# ----------------------------------------------------------------------------- synthetic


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


def test_reconstruct_bad_inputs():
    m = synthetic_motion(16, T=10)
    f = dirinv.features(m, "z")
    with pytest.raises(TypeError, match="`features` must be a dirinv.Features, got dict"):
        dirinv.reconstruct(f.to_dict())
    with pytest.raises(ValueError, match="Unknown keys in `initial`: \\['heading'\\]"):
        dirinv.reconstruct(f, initial={"heading": 0.0})
    with pytest.raises(ValueError, match="Expected `initial` to be None, 'origin'"):
        dirinv.reconstruct(f, initial="start")
    broken = dirinv.Features(**{**f.__dict__, "arrays": {**f.arrays, "yaw_rate": np.zeros(3)}})
    with pytest.raises(ValueError, match=r"features\['yaw_rate'\] to have shape \(9,\) or \(10,\)"):
        dirinv.reconstruct(broken)
    del broken.arrays["yaw_rate"]
    with pytest.raises(ValueError, match="lacks the array 'yaw_rate'"):
        dirinv.reconstruct(broken)


# ----------------------------------------------------------------------------- real clips


@pytest.mark.parametrize("path", deepmimic_clips(), ids=lambda p: p.stem)
def test_deepmimic_round_trip_and_invariance(path):
    m = dirinv.read_deepmimic(path)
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


def test_reconstruction_repr_is_one_line():
    m = dirinv.read_motion(dirinv.samples()[0])
    r = repr(dirinv.reconstruct(dirinv.features(m, "z")))
    assert r == f"Reconstruction({m.name!r}, frames={m.num_frames}, joints={m.num_joints}, " + (
        "kind='dim', dtype=float64)"
    )
