"""The sample clips shipped inside the package, with their licence."""

import dirinv


def test_samples_are_bundled_with_licence():
    paths = dirinv.samples()
    assert len(paths) >= 4
    assert (paths[0].parent / "LICENSE.txt").is_file()


def test_sample_path_finds_a_clip_by_short_name():
    p = dirinv.sample_path("walk")
    assert p.is_file() and p.name == "humanoid3d_walk.txt"
    assert p in dirinv.samples()
