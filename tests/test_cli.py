"""The ``dirinv`` command line: analyze, features, plots, failures, atomicity, and what a new
user hits first (argument mistakes give a message naming the argument, exit status 2 for bad
arguments, never a traceback)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import DATA, REPO

import dirinv
from dirinv import cli

SAMPLE = dirinv.samples()[0]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "dirinv", *args], capture_output=True, text=True, timeout=300
    )


def test_help_explains_the_conventions():
    res = _run("--help")
    assert res.returncode == 0
    for word in ("(w, x, y, z)", "(x, y, z, w)", "Y-up", "Clearance", "analyze", "features"):
        assert word in res.stdout


@pytest.mark.shared
def test_analyze_every_shared_clip_as_json():
    res = _run("analyze", str(DATA), "--json")
    assert res.returncode == 0, res.stderr
    rows = {r["clip"]: r for r in json.loads(res.stdout)}
    # The folder is walked recursively: bvh/ and every clip of corpus/ too.
    expected = {p.name for p in DATA.rglob("*.bvh")} | {
        p.name for p in (DATA / "deepmimic").glob("humanoid3d_*.txt") if "character" not in p.name
    }
    assert set(rows) == expected  # the character file, READMEs and licences are skipped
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


@pytest.mark.shared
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


@pytest.mark.shared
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


@pytest.mark.shared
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
    from dirinv import _npz

    def boom(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(np.lib.format, "write_array", boom)
    with pytest.raises(KeyboardInterrupt):
        _npz.atomic_savez(tmp_path / "x.npz", a=np.zeros(3))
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


def test_readme_python_example_runs_as_written_from_any_folder(tmp_path, monkeypatch):
    """The README's Python example, exactly as printed, from a folder with nothing beside it."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    start = readme.index("```python\n") + len("```python\n")
    code = readme[start : readme.index("```", start)]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - the README's own code
    back, m = namespace["back"], namespace["m"]
    np.testing.assert_allclose(back.global_positions, m.global_positions(), atol=1e-9)


# ----------------------------------------------------------------------------- the main job


def test_analyze_prints_every_sample_clip():
    res = _run("analyze")
    assert res.returncode == 0, res.stderr
    names = [p.name for p in dirinv.samples()]
    assert names, "no bundled samples"
    for name in names:
        assert name in res.stdout, f"{name} missing from:\n{res.stdout}"
    assert "Traceback" not in res.stderr


def test_analyze_json_matches_the_library():
    res = _run("analyze", "--json")
    assert res.returncode == 0, res.stderr
    rows = {r["clip"]: r for r in json.loads(res.stdout)}
    assert set(rows) == {p.name for p in dirinv.samples()}
    walk = dirinv.sample_path("walk")
    frames = json.loads(walk.read_text(encoding="utf-8"))["Frames"]
    root = [f[4:8] for f in frames]
    want = float(dirinv.clearance(root, "x", scalar_first=True).min())
    assert abs(rows[walk.name]["clearance_x_deg"] - want * 180 / 3.141592653589793) < 1e-9
    assert rows[walk.name]["frames"] == len(frames)


def test_version_flag():
    res = _run("--version")
    assert res.returncode == 0
    assert dirinv.__version__ in res.stdout


# ----------------------------------------------------------------------------- argument mistakes


def _main(capsys, *args):
    rc = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return rc, out.out, out.err


def test_features_out_is_a_file(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    rc, _, err = _main(capsys, "features", SAMPLE, "--out", target)
    assert rc == 2
    assert f"--out {target}: cannot create the folder: a file of that name exists" in err


def test_analyze_plot_is_a_file(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    rc, out, err = _main(capsys, "analyze", SAMPLE, "--plot", target)
    assert rc == 2 and out == ""
    assert "--plot" in err and "cannot create the folder" in err


@pytest.mark.parametrize(
    "direction, words",
    [("foo", "got 'foo'"), ("0,0,0", "non-zero 3-vector"), ("1,2", "got shape (2,)")],
)
def test_features_bad_direction_is_checked_once_up_front(tmp_path, capsys, direction, words):
    rc, out, err = _main(
        capsys, "features", SAMPLE, "--out", tmp_path / "o", "--direction", direction
    )
    assert rc == 2 and out == ""
    assert err.startswith("error: --direction") and words in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("deg", ["-5", "120"])
def test_analyze_min_clearance_out_of_range(capsys, deg):
    rc, out, err = _main(capsys, "analyze", SAMPLE, "--min-clearance", deg)
    assert rc == 2 and out == ""
    assert "--min-clearance must be between 0 and 90 degrees" in err


def test_missing_file_reason_is_not_repeated(tmp_path, capsys):
    missing = tmp_path / "nope.bvh"
    rc, _, err = _main(capsys, "analyze", missing)
    assert rc == 1
    assert f"error: {missing}: no such file or directory" in err
    assert "Errno" not in err


def test_table_has_no_trailing_spaces(capsys):
    rc, out, _ = _main(capsys, "analyze", SAMPLE)
    assert rc == 0
    assert all(line == line.rstrip() for line in out.splitlines())


def test_readme_sample_output_matches_the_command(capsys):
    readme = REPO / "README.md"
    text = readme.read_text()
    block = re.search(r"```text\n\$ dirinv analyze[^\n]*\n(.*?)```", text, re.S)
    assert block, "README lost its `dirinv analyze` sample output"
    rc, out, _ = _main(capsys, "analyze")
    assert rc == 0
    assert block.group(1) == out, "README's `dirinv analyze` output is stale: paste the new one"


def test_features_npz_metadata_is_self_describing(tmp_path, capsys):
    rc, out, _ = _main(capsys, "features", SAMPLE, "--out", tmp_path)
    assert rc == 0
    z = np.load(out.split()[0])
    assert z["direction"].shape == (3,) and 0 <= float(z["clearance"]) <= np.pi / 2
    assert str(z["source"]) == str(Path(SAMPLE).resolve())
    assert str(z["version"]) == dirinv.__version__
    conv = str(z["conventions"])
    for words in ("(x, y, z, w)", "clearance: min over frames", "radians", "up='y'"):
        assert words in conv


def test_analyze_table_says_where_the_plots_went(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    rc, out, _ = _main(capsys, "analyze", SAMPLE, "--plot", tmp_path / "plots")
    assert rc == 0
    assert out.splitlines()[-1] == f"plots: 3 PNG files in {tmp_path / 'plots'}"
    assert len(list((tmp_path / "plots").glob("*.png"))) == 3


@pytest.mark.parametrize("kind, direction", [("gf", "z"), ("gf", "1,0,0"), ("dif", "exact")])
def test_features_direction_with_gf_or_dif_is_a_usage_error(tmp_path, capsys, kind, direction):
    args = ["features", SAMPLE, "--out", tmp_path / "o", "--kind", kind]
    rc, out, err = _main(capsys, *args, "--direction", direction)
    assert rc == 2 and out == ""
    assert "--direction applies to --kind dim only" in err
    rc, out, _ = _main(capsys, *args)
    assert rc == 0 and out.strip().endswith(".npz")


def test_the_folder_scan_takes_its_suffixes_from_the_formats(tmp_path, monkeypatch):
    """``collect_paths`` collects what ``dirinv.io``'s FORMATS name, nothing hard-coded: a
    format added there is found in folders at once."""
    from dirinv.io import _dispatch

    claimed = [s for f in _dispatch.FORMATS for s in f.suffixes + f.found_as]
    assert set(_dispatch.motion_suffixes()) == set(claimed)
    (tmp_path / "a.bvh").write_text("HIERARCHY\n")
    (tmp_path / "b.xyz").write_text("xyz")
    assert [p.name for p in cli.collect_paths([tmp_path])] == ["a.bvh"]
    extra = _dispatch.Format("XYZ", (".xyz",), lambda head: True, lambda p, o: None)
    monkeypatch.setattr(_dispatch, "FORMATS", _dispatch.FORMATS + [extra])
    assert [p.name for p in cli.collect_paths([tmp_path])] == ["a.bvh", "b.xyz"]
