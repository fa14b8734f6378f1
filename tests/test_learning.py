"""benches/learning.py: the --quick path on one tiny clip (schema, finite positive errors) and
the clean skip without torch."""

from __future__ import annotations

import importlib.util
import json
import math
import sys

import pytest
from helpers import REPO


def _load_learning():
    path = REPO / "benches" / "learning.py"
    spec = importlib.util.spec_from_file_location("_learning_bench", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.shared("deepmimic/humanoid3d_crawl.txt")
def test_quick_on_one_clip_writes_rows_with_finite_positive_errors(tmp_path, capsys):
    pytest.importorskip("torch")
    learning = _load_learning()
    out = tmp_path / "learning.json"
    assert learning.main(["--quick", "--clips", "crawl", "--seeds", "1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert sorted(r["features"] for r in rows) == ["dif", "dim", "gf"]
    for r in rows:
        assert r["clip"] == "crawl" and r["set"] == "rotational"
        assert r["seed"] == 0 and r["steps"] == 40
        assert math.isfinite(r["next_frame_error_m"]) and r["next_frame_error_m"] > 0
        assert set(r["rollout_error_m"]) == {"10", "30"}
        # crawl has 89 frames at 30 fps: 18 held out, room for a 10-frame rollout, not 30
        assert r["rollout_error_m"]["30"] is None
        assert math.isfinite(r["rollout_error_m"]["10"]) and r["rollout_error_m"]["10"] > 0
        assert r["rollout_error_m"]["10"] > r["next_frame_error_m"] * 0.5
        steps = [p[0] for p in r["train_loss"]]
        assert steps == sorted(steps) and steps[-1] == 40
        assert all(math.isfinite(p[1]) and p[1] > 0 for p in r["train_loss"])
        assert r["max_step_std"] > 0 and r["total_variation_std"] > 0
    by = {r["features"]: r for r in rows}
    assert by["gf"]["direction"] is None and by["gf"]["max_abs_yaw_rate"] is None
    # the crawl passes through the facing direction's singularity, not the motion direction's
    assert by["dif"]["clearance_deg"] < by["dim"]["clearance_deg"]
    assert by["dif"]["max_abs_yaw_rate"] > by["dim"]["max_abs_yaw_rate"]
    assert "| rotational | dim |" in capsys.readouterr().out


def test_without_torch_prints_a_skip_and_exits_0(monkeypatch, capsys):
    learning = _load_learning()
    monkeypatch.setitem(sys.modules, "torch", None)  # `import torch` raises ImportError
    assert learning.main(["--quick"]) == 0
    assert "skipped, torch is not installed" in capsys.readouterr().out
