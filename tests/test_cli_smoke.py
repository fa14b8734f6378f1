"""The README's main-job command, ``dirinv analyze``, runs on the bundled samples."""

from __future__ import annotations

import json
import subprocess
import sys

import dirinv


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "dirinv", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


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
