"""read_motion: the format from the suffix or the content, axis overrides, the .npz round trip."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import BVH_FILES, read_shared_bvh, read_shared_walk

import dirinv
from dirinv import Motion, MotionFileError, read_bvh, read_motion


@pytest.fixture(scope="module")
def motions():
    return read_shared_bvh()


@pytest.fixture(scope="module")
def walk():
    return read_shared_walk()


def test_read_motion_dispatch(tmp_path, walk):
    if BVH_FILES:
        assert read_motion(BVH_FILES[0]).num_joints == read_bvh(BVH_FILES[0]).num_joints
        odd = tmp_path / "clip.mocap"
        odd.write_bytes(BVH_FILES[0].read_bytes())
        assert read_motion(odd).name == "clip"
    assert read_motion(dirinv.sample_path("walk")).num_frames == walk.num_frames
    npz = walk.save(tmp_path / "walk.npz")
    assert read_motion(npz).num_frames == walk.num_frames
    turned = read_motion(npz, facing="-z")
    assert turned.facing == (0.0, 0.0, -1.0) and turned.lateral == pytest.approx((1.0, 0.0, 0.0))
    assert read_motion(dirinv.sample_path("walk"), lateral="-x").facing == pytest.approx((0, 0, 1))
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK not really")
    with pytest.raises(MotionFileError, match="broken.npz"):
        read_motion(broken)
    bad = tmp_path / "x.dat"
    bad.write_text("garbage")
    with pytest.raises(MotionFileError, match="unknown motion format"):
        read_motion(bad)


@pytest.mark.parametrize("which", ["bvh", "deepmimic"])
def test_npz_round_trip(which, tmp_path, motions, walk):
    if which == "bvh":
        if "mass_walk" not in motions:
            pytest.skip("mass_walk.bvh is absent")
        m = motions["mass_walk"]
    else:
        m = walk
    back = Motion.load(m.save(tmp_path / f"{which}.npz"))
    assert back.joint_names == m.joint_names
    for field in ("parents", "offsets", "root_pos", "local_quat"):
        np.testing.assert_array_equal(getattr(back, field), getattr(m, field))
    assert back.local_pos is None
    assert (back.frame_time, back.up, back.facing, back.lateral, back.name, back.source) == (
        m.frame_time,
        m.up,
        m.facing,
        m.lateral,
        m.name,
        m.source,
    )
    np.testing.assert_array_equal(back.global_positions(), m.global_positions())


def test_a_new_format_joins_the_registry(tmp_path, monkeypatch):
    """A format added to FORMATS is chosen by its suffix, or by its content when it shares the
    suffix with another (two kinds of .npz) or when the suffix is nobody's."""
    from dirinv.io import _dispatch

    seen = []

    def read(path, opts):
        seen.append((path.name, opts.up))
        return dirinv.read_deepmimic(dirinv.sample_path("walk"))

    mine = _dispatch.Format("my format", (".mine", ".npz"), lambda h: h[:4] == b"MINE", read)
    monkeypatch.setattr(_dispatch, "FORMATS", [*_dispatch.FORMATS, mine])
    (tmp_path / "a.mine").write_bytes(b"anything")
    (tmp_path / "b.npz").write_bytes(b"MINE, zipped or not")
    (tmp_path / "c.dat").write_bytes(b"  MINE too")
    for name in ("a.mine", "b.npz", "c.dat"):
        assert read_motion(tmp_path / name, up="z").num_joints == 15
    assert seen == [("a.mine", "z"), ("b.npz", "z"), ("c.dat", "z")]
    # A shared suffix whose file no format recognises goes to the first claimant.
    (tmp_path / "d.npz").write_bytes(b"neither")
    with pytest.raises(MotionFileError, match="not a readable dirinv .npz"):
        read_motion(tmp_path / "d.npz")
    # And the error for an unknown format lists it.
    (tmp_path / "x.dat").write_text("?")
    expected = r"expected BVH, DeepMimic JSON, a dirinv .npz, AMASS .npz or my"
    with pytest.raises(MotionFileError, match=expected):
        read_motion(tmp_path / "x.dat")


def test_missing_files_are_os_errors(tmp_path):
    for name in ("gone.bvh", "gone.npz", "gone.txt"):
        with pytest.raises(FileNotFoundError):
            read_motion(tmp_path / name)
    with pytest.raises(IsADirectoryError):
        read_motion(tmp_path)


def test_one_function_decides_what_a_dirinv_npz_is(tmp_path):
    """``motion.is_saved_motion`` (on ``_npz.dirinv_format``) is the only test of a saved
    Motion: ``read_motion``'s dispatch and the CLI's folder scan agree on every kind of file."""
    from amass_synthetic import write_amass

    from dirinv import _npz, cli
    from dirinv.io import _dispatch
    from dirinv.motion import is_saved_motion

    m = read_motion(dirinv.sample_path("run"))
    files = {
        "motion.npz": m.save(tmp_path / "motion.npz"),
        "features.npz": dirinv.features(m).save(tmp_path / "features.npz"),
        "amass.npz": write_amass(tmp_path / "amass.npz", T=10, width=165),
        "other.npz": tmp_path / "other.npz",
        "tagged.npz": tmp_path / "tagged.npz",
        "text.npz": tmp_path / "text.npz",
    }
    np.savez(files["other.npz"], format=np.arange(3))
    np.savez(files["tagged.npz"], format="someone.else/1")
    files["text.npz"].write_text("not a zip")
    formats = {k: _npz.dirinv_format(p) for k, p in files.items()}
    assert formats == {
        "motion.npz": "dirinv.Motion/1",
        "features.npz": "dirinv.Features/1",
        "amass.npz": None,
        "other.npz": None,
        "tagged.npz": None,
        "text.npz": None,
    }
    saved = {k for k, p in files.items() if is_saved_motion(p)}
    assert saved == {"motion.npz"}
    dirinv_reader = next(f for f in _dispatch.FORMATS if f.read is _dispatch._read_dirinv_npz)
    head = b"PK"
    assert {k for k, p in files.items() if dirinv_reader.accepts(p, head)} == saved
    scanned = {p.name for p in cli.collect_paths([tmp_path])}
    assert scanned == saved | {"amass.npz"}
    assert read_motion(files["motion.npz"]).num_frames == m.num_frames
    with pytest.raises(MotionFileError, match="not a readable dirinv .npz"):
        read_motion(files["features.npz"])  # the first .npz claimant names the problem
