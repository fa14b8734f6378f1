"""The one-argument switches for migrating users, against the peers' formulas (written here
from their published math; no peer is imported): ``layout="rows"`` is pytorch3d's 6D
(``matrix_to_rotation_6d``, ``rotation_6d_to_matrix``), the default ``"columns"`` is
HumanML3D's ``cont6d``, and ``quat_to_tan_norm`` is ASE's (AMP, PHC, MimicKit, ProtoMotions).
And every dirinv name that docs/conventions.md gives exists."""

from __future__ import annotations

import importlib
import re

import numpy as np
import pytest
from helpers import REPO, random_quats

import dirinv


def _p3d_matrix(q_wxyz):
    """pytorch3d's quaternion_to_matrix: real part first, any norm."""
    r, i, j, k = np.moveaxis(q_wxyz, -1, 0)
    two_s = 2.0 / (q_wxyz * q_wxyz).sum(-1)
    o = np.stack(
        [
            1 - two_s * (j * j + k * k),
            two_s * (i * j - k * r),
            two_s * (i * k + j * r),
            two_s * (i * j + k * r),
            1 - two_s * (i * i + k * k),
            two_s * (j * k - i * r),
            two_s * (i * k - j * r),
            two_s * (j * k + i * r),
            1 - two_s * (i * i + j * j),
        ],
        -1,
    )
    return o.reshape(q_wxyz.shape[:-1] + (3, 3))


def _p3d_to_6d(m):
    """pytorch3d's matrix_to_rotation_6d: the first two rows."""
    return m[..., :2, :].reshape(m.shape[:-2] + (6,))


def _p3d_from_6d(d6):
    """pytorch3d's rotation_6d_to_matrix: Gram-Schmidt, the results stacked as rows."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = a1 / np.linalg.norm(a1, axis=-1, keepdims=True)
    b2 = a2 - (b1 * a2).sum(-1, keepdims=True) * b1
    b2 = b2 / np.linalg.norm(b2, axis=-1, keepdims=True)
    b3 = np.cross(b1, b2)
    return np.stack((b1, b2, b3), axis=-2)


def _their_rotate(q_xyzw, v):
    """IsaacGym's quat_rotate (unit q): v (2 w^2 - 1) + 2 w (u x v) + 2 u (u . v)."""
    w, u = q_xyzw[..., 3:], q_xyzw[..., :3]
    return v * (2.0 * w**2 - 1.0) + np.cross(u, v) * w * 2.0 + u * (u * v).sum(-1)[..., None] * 2


def _ase_tan_norm(q_xyzw):
    tan = _their_rotate(q_xyzw, np.broadcast_to([1.0, 0.0, 0.0], q_xyzw.shape[:-1] + (3,)))
    norm = _their_rotate(q_xyzw, np.broadcast_to([0.0, 0.0, 1.0], q_xyzw.shape[:-1] + (3,)))
    return np.concatenate([tan, norm], -1)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_sixd_rows_is_pytorch3d(dtype):
    q = random_quats(np.random.default_rng(30), (7, 11), dtype)
    wxyz = q[..., [3, 0, 1, 2]]
    tol = 1e-12 if dtype == np.float64 else 2e-6
    want = _p3d_to_6d(_p3d_matrix(wxyz.astype(np.float64)))
    for got in (
        dirinv.quat_to_sixd(q, layout="rows"),
        dirinv.quat_to_sixd(wxyz, scalar_first=True, layout="rows"),
        dirinv.matrix_to_sixd(_p3d_matrix(wxyz), layout="rows"),
    ):
        assert got.dtype == dtype and np.abs(got - want).max() <= tol
    # The trap: the default (columns) is the 6D of the inverse rotation in pytorch3d's terms.
    assert np.abs(dirinv.quat_to_sixd(q) - want).max() > 0.1
    noisy = want + np.random.default_rng(31).normal(scale=0.1, size=want.shape)
    m = dirinv.sixd_to_matrix(noisy, layout="rows")
    assert np.abs(m - _p3d_from_6d(noisy)).max() <= 1e-12
    back = dirinv.sixd_to_quat(want, layout="rows")
    assert (
        np.abs(np.abs((back * q / np.linalg.norm(q, axis=-1, keepdims=True)).sum(-1)) - 1).max()
        < tol
    )
    with pytest.raises(ValueError, match="layout"):
        dirinv.quat_to_sixd(q, layout="row")


def test_sixd_columns_is_humanml3ds_cont6d():
    q = random_quats(np.random.default_rng(32), (50,))
    m = _p3d_matrix(q[..., [3, 0, 1, 2]])  # HumanML3D's quaternion_to_matrix is the same
    cont6d = np.concatenate([m[..., 0], m[..., 1]], -1)
    assert np.abs(dirinv.quat_to_sixd(q) - cont6d).max() <= 1e-12
    assert np.abs(dirinv.sixd_to_matrix(cont6d) - m).max() <= 1e-12


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_quat_to_tan_norm_is_ases(dtype):
    q = random_quats(np.random.default_rng(33), (40,), dtype)
    unit = (q / np.linalg.norm(q, axis=-1, keepdims=True)).astype(np.float64)
    want = _ase_tan_norm(unit)
    got = dirinv.quat_to_tan_norm(q)
    assert got.dtype == dtype and got.shape == (40, 6)
    assert np.abs(got - want).max() <= (1e-12 if dtype == np.float64 else 2e-6)
    wxyz = q[:, [3, 0, 1, 2]]
    assert np.abs(dirinv.quat_to_tan_norm(wxyz, scalar_first=True) - got).max() <= 1e-6
    # The trap: quat_to_sixd's second half is R[:, 1], not ASE's R[:, 2].
    assert np.abs(dirinv.quat_to_sixd(q)[:, :3] - want[:, :3]).max() <= 2e-6
    assert np.abs(dirinv.quat_to_sixd(q)[:, 3:] - want[:, 3:]).max() > 0.1
    with pytest.raises(ValueError, match="zero norm"):
        dirinv.quat_to_tan_norm(np.zeros(4))


def test_every_dirinv_name_in_the_conventions_page_exists():
    text = (REPO / "docs" / "conventions.md").read_text()
    for project in (
        "IsaacGym",
        "IsaacLab 2",
        "IsaacLab 3",
        "ProtoMotions",
        "MimicKit",
        "legged_gym",
        "pytorch3d",
        "roma",
        "scipy",
        "HumanML3D",
    ):
        assert project in text, project
    names = sorted(set(re.findall(r"`(dirinv(?:\.\w+)+)", text)))
    assert len(names) > 10
    for name in names:
        parts = name.split(".")
        if parts[1] == "torch":
            pytest.importorskip("torch", reason="dirinv.torch needs PyTorch")
        for i in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            for attr in parts[i:]:
                obj = getattr(obj, attr)
            break
        assert obj is not None, name
