"""Smoke test of the installed package: the extension loads and the main job's math runs."""

import numpy as np

import dirinv


def test_pure_yaw_is_removed():
    phi = 0.7
    q = np.array([0.0, np.sin(phi / 2), 0.0, np.cos(phi / 2)])
    assert np.isclose(dirinv.yaw_angle(q), -phi)
    assert np.allclose(np.abs(dirinv.canonicalize(q)), [0, 0, 0, 1])


def test_samples_are_bundled_with_licence():
    paths = dirinv.samples()
    assert len(paths) >= 4
    assert (paths[0].parent / "LICENSE.txt").is_file()


def test_atomic_outputs_get_ordinary_permissions(tmp_path):
    import os
    import stat

    from dirinv._files import atomic_savez, atomic_write_bytes

    mask = os.umask(0o022)
    try:
        a = atomic_write_bytes(tmp_path / "a.bin", b"x")
        b = atomic_savez(tmp_path / "b.npz", x=np.zeros(3))
    finally:
        os.umask(mask)
    for p in (a, b):
        assert stat.S_IMODE(p.stat().st_mode) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.npz"]
