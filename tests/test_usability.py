"""Features misuse that a new user hits first (to be folded into the features tests)."""

from __future__ import annotations

import re

import pytest

import dirinv

SAMPLE = dirinv.samples()[0]


def test_features_of_a_path_says_read_it_first():
    with pytest.raises(TypeError, match=re.escape("read it first with dirinv.read_motion")):
        dirinv.features(str(SAMPLE))


def test_reconstruction_repr_is_one_line():
    m = dirinv.read_motion(SAMPLE)
    r = repr(dirinv.reconstruct(dirinv.features(m, "z")))
    assert r == f"Reconstruction({m.name!r}, frames={m.num_frames}, joints={m.num_joints}, " + (
        "kind='dim', dtype=float64)"
    )
