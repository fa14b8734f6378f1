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
