"""The rotation encodings of :mod:`dirinv.rotations`: quaternions, matrices, 6D, signs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from synthetic import same_rotation, synthetic_motion, unit_quats

import dirinv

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
    q = unit_quats(rng, 60).reshape(3, 20, 4).astype(np.float32)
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
    q = unit_quats(rng, 500)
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
    q = unit_quats(rng, 1000).reshape(10, 100, 4).astype(dtype)
    six = dirinv.quat_to_sixd(q)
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
    q = unit_quats(rng, 300)
    six = dirinv.quat_to_sixd(q)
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


def test_matrix_to_sixd_is_the_first_two_columns():
    rng = np.random.default_rng(6)
    q = unit_quats(rng, 50).reshape(5, 10, 4)
    r = dirinv.quat_to_matrix(q)
    six = dirinv.matrix_to_sixd(r)
    assert six.shape == (5, 10, 6)
    assert np.array_equal(six, dirinv.quat_to_sixd(q))
    assert np.allclose(dirinv.sixd_to_matrix(six), r, atol=1e-14)
    assert dirinv.matrix_to_sixd(r.astype(np.float32)).dtype == np.float32
    with pytest.raises(ValueError, match=r"Expected `matrix` to have shape \(\.\.\., 3, 3\)"):
        dirinv.matrix_to_sixd(np.zeros((2, 6)))
    bad = r.copy()
    bad[3, 2, 1, 1] = np.inf
    with pytest.raises(ValueError, match=r"matrix\[3, 2\] is not finite"):
        dirinv.matrix_to_sixd(bad)


def test_the_unreleased_quat_to_6d_alias_is_gone_and_quat_to_sixd_does_not_warn():
    """``quat_to_6d`` was deprecated within 0.1.0, which was never released: it is removed."""
    assert not hasattr(dirinv, "quat_to_6d") and not hasattr(dirinv.rotations, "quat_to_6d")
    assert "quat_to_sixd" in dirinv.__all__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert dirinv.quat_to_sixd([0.0, 0.0, 0.0, 1.0]).tolist() == [1.0, 0, 0, 0, 1.0, 0]


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_sign_continuous_core_pass_equals_the_numpy_one(dtype):
    """The core's pass (C-contiguous float32/float64, time first) and the NumPy path (any
    other layout or axis) give the same values and zero signs."""
    rng = np.random.default_rng(5)
    q = rng.normal(size=(300, 7, 4)).astype(dtype)
    q[::17] *= -1
    q[5, 2] = [0.0, -0.0, 0.0, -1.0]  # a flipped zero becomes -0.0
    core = dirinv.sign_continuous(q)
    strided = dirinv.sign_continuous(np.asfortranarray(q))  # the NumPy path
    moved = dirinv.sign_continuous(np.ascontiguousarray(q.transpose(1, 0, 2)), axis=1)
    for other in (strided, moved.transpose(1, 0, 2)):
        np.testing.assert_array_equal(core, other)
        assert np.array_equal(np.signbit(core), np.signbit(other))
    assert core.dtype == dtype
    assert (np.sum(core[1:] * core[:-1], axis=-1) >= 0).all() and (core[0, :, 3] >= 0).all()
    sf = dirinv.sign_continuous(q[..., [3, 0, 1, 2]], scalar_first=True)
    np.testing.assert_array_equal(sf[..., [1, 2, 3, 0]], core)
