"""axis_angle_to_quat / quat_to_axis_angle: against scipy's rotation vectors, round trips,
tiny angles, layouts, dtypes and bad rows."""

from __future__ import annotations

import numpy as np
import pytest

import dirinv


def test_matches_scipy_rotvec():
    Rotation = pytest.importorskip("scipy.spatial.transform").Rotation
    rng = np.random.default_rng(0)
    v = rng.normal(size=(200, 3)) * rng.uniform(0, 3, size=(200, 1))
    q = dirinv.axis_angle_to_quat(v)
    ref = Rotation.from_rotvec(v).as_quat()  # (x, y, z, w)
    np.testing.assert_allclose(np.abs(np.sum(q * ref, axis=1)), 1, atol=1e-12)
    # Back: scipy's vector (angle folded into [0, pi]).
    np.testing.assert_allclose(dirinv.quat_to_axis_angle(q), Rotation.from_quat(q).as_rotvec(),
                               atol=1e-10)  # fmt: skip


def test_round_trip_batch_shapes_and_layout():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(4, 5, 3))
    v *= (rng.uniform(0, np.pi - 1e-3, size=(4, 5, 1))) / np.linalg.norm(v, axis=-1, keepdims=True)
    q = dirinv.axis_angle_to_quat(v, scalar_first=True)
    assert q.shape == (4, 5, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1, atol=1e-15)
    np.testing.assert_allclose(q[..., [1, 2, 3, 0]], dirinv.axis_angle_to_quat(v), atol=0)
    np.testing.assert_allclose(dirinv.quat_to_axis_angle(q, scalar_first=True), v, atol=1e-12)
    # The rotation is the one dirinv.rotate applies: about the vector, by its length.
    x = dirinv.rotate(dirinv.axis_angle_to_quat([0.0, 0.0, np.pi / 2]), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(x, [0, 1, 0], atol=1e-15)


def test_tiny_and_zero_angles_are_exact():
    v = np.array([[0.0, 0.0, 0.0], [1e-12, 0.0, 0.0], [0.0, -3e-9, 2e-9]])
    q = dirinv.axis_angle_to_quat(v)
    np.testing.assert_array_equal(q[0], [0, 0, 0, 1])
    np.testing.assert_allclose(q[1:, :3], v[1:] / 2, rtol=1e-12)
    np.testing.assert_allclose(dirinv.quat_to_axis_angle(q), v, rtol=1e-10, atol=0)


def test_quat_to_axis_angle_normalises_and_folds_the_sign():
    q = np.array([0.0, 0.0, 0.6, 0.8]) * 3.0
    a = dirinv.quat_to_axis_angle(q)
    np.testing.assert_allclose(a, [0, 0, 2 * np.arctan2(0.6, 0.8)], atol=1e-15)
    np.testing.assert_allclose(dirinv.quat_to_axis_angle(-q), a, atol=1e-15)
    big = dirinv.axis_angle_to_quat([0.0, 0.0, 1.5 * np.pi])  # beyond pi: w < 0
    assert big[3] < 0
    np.testing.assert_allclose(dirinv.quat_to_axis_angle(big), [0, 0, -0.5 * np.pi], atol=1e-12)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_dtype_is_kept(dtype):
    v = np.ones((3, 3), dtype=dtype)
    assert dirinv.axis_angle_to_quat(v).dtype == dtype
    assert dirinv.quat_to_axis_angle(dirinv.axis_angle_to_quat(v)).dtype == dtype


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="axis_angle"):
        dirinv.axis_angle_to_quat(np.zeros((2, 4)))
    with pytest.raises(ValueError, match=r"axis_angle\[1\] is not finite"):
        dirinv.axis_angle_to_quat([[0, 0, 0], [np.nan, 0, 0]])
    with pytest.raises(ValueError, match=r"quat\[1\] has zero norm"):
        dirinv.quat_to_axis_angle([[0, 0, 0, 1], [0, 0, 0, 0]])
