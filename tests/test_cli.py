"""The ``dirinv`` command line on real data: analyze, features, plots, failures, atomicity."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import DATA

import dirinv
from dirinv import cli

needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="../shared/data is absent")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "dirinv", *args], capture_output=True, text=True, timeout=300
    )


def test_help_explains_the_conventions():
    res = _run("--help")
    assert res.returncode == 0
    for word in ("(w, x, y, z)", "(x, y, z, w)", "Y-up", "Clearance", "analyze", "features"):
        assert word in res.stdout


@needs_data
def test_analyze_every_shared_clip_as_json():
    res = _run("analyze", str(DATA), "--json")
    assert res.returncode == 0, res.stderr
    rows = {r["clip"]: r for r in json.loads(res.stdout)}
    expected = {p.name for p in (DATA / "bvh").glob("*.bvh")} | {
        p.name for p in (DATA / "deepmimic").glob("humanoid3d_*.txt") if "character" not in p.name
    }
    assert set(rows) == expected  # the character file and licences are skipped
    back = rows["humanoid3d_backflip.txt"]
    assert back["facing_near_singular"] and back["clearance_x_deg"] < 15
    assert back["auto"]["rule"] == "lateral"
    walk = rows["humanoid3d_walk.txt"]
    assert not walk["facing_near_singular"] and walk["auto"]["rule"] == "facing"
    for r in rows.values():
        # the optimum is never worse than any axis or the auto choice
        best_axis = max(r[f"clearance_{a}_deg"] for a in "xyz")
        assert r["exact"]["clearance_deg"] >= best_axis - 1e-9
        assert r["exact"]["clearance_deg"] >= r["auto"]["clearance_deg"] - 1e-9


@needs_data
def test_features_one_corrupt_file_among_good_ones(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    good = ["mass_walk.bvh", "cmu_martial_04.bvh"]
    for name in good:
        (src / name).write_bytes((DATA / "bvh" / name).read_bytes())
    text = (DATA / "bvh" / "mass_walk.bvh").read_text()
    lines = text.splitlines()
    lines[-3] = lines[-3] + " oops"  # a bad number on a known line
    (src / "broken.bvh").write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    res = _run("features", str(src), "--kind", "dim", "--direction", "auto", "--out", str(out))
    assert res.returncode == 1
    assert "broken.bvh" in res.stderr and f":{len(lines) - 2}:" in res.stderr
    assert "1 of 3 files failed" in res.stderr
    written = sorted(p.name for p in out.iterdir())
    assert written == ["cmu_martial_04.npz", "mass_walk.npz"]  # no partial or temp file
    f = dirinv.Features.load(out / "mass_walk.npz")
    assert f.kind == "dim"
    assert np.all(np.isfinite(f["joint_pos"]))


@needs_data
def test_features_explicit_exact_direction_and_dif(tmp_path):
    clip = DATA / "deepmimic" / "humanoid3d_backflip.txt"
    for extra, kind in ((["--direction", "exact"], "dim"), (["--direction", "x"], "dif")):
        out = tmp_path / kind
        res = _run("features", str(clip), "--kind", kind, *extra, "--out", str(out))
        assert res.returncode == 0, res.stderr
        f = dirinv.Features.load(out / "humanoid3d_backflip.npz")
        assert f.kind == kind
    dim = dirinv.Features.load(tmp_path / "dim" / "humanoid3d_backflip.npz")
    exact = dirinv.motion_direction(dirinv.read_motion(clip), method="exact")
    assert np.allclose(dim.direction, exact.direction)


@needs_data
def test_analyze_plot_writes_three_pngs(tmp_path):
    clip = DATA / "deepmimic" / "humanoid3d_backflip.txt"
    res = _run("analyze", str(clip), "--plot", str(tmp_path), "--json")
    assert res.returncode == 0, res.stderr
    row = json.loads(res.stdout)[0]
    for kind in ("sphere", "clearance", "features"):
        p = Path(row["plots"][kind])
        assert p.is_file() and p.stat().st_size > 10_000, p


def test_explicit_character_file_is_reported_not_crashed():
    res = _run("analyze", str(dirinv.sample_path("character")), str(dirinv.sample_path("walk")))
    assert res.returncode == 1
    assert "character file, not a motion" in res.stderr
    assert "humanoid3d_walk.txt" in res.stdout
    assert "Traceback" not in res.stderr


def test_missing_file_is_reported(tmp_path):
    res = _run("analyze", str(tmp_path / "nope.bvh"))
    assert res.returncode == 1
    assert "nope.bvh" in res.stderr and "Traceback" not in res.stderr


def test_collect_paths_skips_non_motion_files(tmp_path):
    (tmp_path / "a.bvh").write_text("HIERARCHY\n")
    (tmp_path / "LICENSE.txt").write_text("MIT")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "char.txt").write_text('{"Skeleton": {"Joints": []}}')
    (tmp_path / "sub" / "clip.txt").write_text('{"Loop": "none", "Frames": []}')
    found = [p.name for p in cli.collect_paths([tmp_path])]
    assert found == ["a.bvh", "clip.txt"]


def test_interrupted_save_leaves_no_file(tmp_path, monkeypatch):
    from dirinv import _files

    def boom(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(KeyboardInterrupt):
        _files.atomic_savez(tmp_path / "x.npz", a=np.zeros(3))
    assert list(tmp_path.iterdir()) == []


def test_progress_bar_draws_on_a_terminal(capsys):
    prog = cli.Progress(3, "features", enabled=True)
    for name in ("a", "b", "c"):
        prog.step(name)
    err = capsys.readouterr().err
    assert "3/3" in err and "#" in err


def test_motion_axis_names_and_search_results_as_direction():
    m = dirinv.read_motion(dirinv.sample_path("backflip"))
    res = dirinv.motion_direction(m)
    assert np.array_equal(dirinv.clearance(m, res), dirinv.clearance(m, res.direction))
    assert np.array_equal(dirinv.yaw_angle(m, "facing"), dirinv.yaw_angle(m, m.facing))
    assert np.array_equal(dirinv.yaw_angle(m, "lateral"), dirinv.yaw_angle(m, m.lateral))
    with pytest.raises(ValueError, match="names an axis of a Motion"):
        dirinv.yaw_angle(m.root_quat, "facing")
