"""studies/learning: the design's properties (clip splits, held-out headings, synthesis
metrics on constructed cases, JSON rows), the --quick path end to end, the skip without torch."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from helpers import DATA, REPO, random_quats

import dirinv

sys.path.insert(0, str(REPO))
from studies.learning import data as D  # noqa: E402
from studies.learning import metrics as M  # noqa: E402
from studies.learning import report as R  # noqa: E402
from studies.learning import run as RUN  # noqa: E402


def _motion(T=60, J=5, seed=0, name="m"):
    """A small random chain that walks and turns: every rotation random, the root moving."""
    g = np.random.default_rng(seed)
    offsets = np.r_[[[0.0, 0, 0]], g.normal(0, 0.2, (J - 1, 3))]
    parents = [-1] + list(range(J - 1))
    q = random_quats(g, (T, J))
    # smooth in time: a slow rotation of every joint from a random start
    root_pos = np.c_[np.linspace(0, 3, T), 1.0 + 0.1 * np.sin(np.arange(T) / 5), np.zeros(T)]
    return dirinv.Motion(
        [f"j{i}" for i in range(J)], parents, offsets, 1 / 30, "y", root_pos, q, name=name
    )


def _group(n, frames=100):
    clips = [D.Clip(f"c{i:02d}", "s", _motion(frames + 7 * i, seed=i)) for i in range(n)]
    return D.Group("s", "x-5j", clips)


# ---------------------------------------------------------------------------- splits
@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 27])
def test_split_by_clip_puts_no_clip_on_both_sides(n):
    g = _group(n)
    s = D.clip_split(g)
    if n == 1:
        assert s is None
        assert [x.name for x in D.splits_of(g)] == ["time"]
        return
    train = {i for i, _, _ in s.train}
    test = {i for i, _, _ in s.test}
    assert train and test and not train & test
    assert train | test == set(range(n))
    # whole clips on both sides
    assert all((a, b) == (0, g.clips[i].frames) for i, a, b in s.train + s.test)
    assert [x.name for x in D.splits_of(g)] == ["clip", "time"]


def test_time_split_holds_out_the_last_fifth_of_every_clip():
    g = _group(3)
    s = D.time_split(g)
    for (i, a, b), (j, c, d) in zip(s.train, s.test):
        assert i == j and a == 0 and b == c == int(0.8 * g.clips[i].frames)
        assert d == g.clips[i].frames


@pytest.mark.shared("corpus/dance")
def test_the_acrnn_clip_split_holds_out_every_style_and_no_training_clip():
    clips, _ = D.load_sets([f"dance={DATA / 'corpus' / 'dance'}"])
    g = next(g for g in D.rig_groups(clips) if g.rig.startswith("acrnn"))
    s = D.clip_split(g)
    held = {g.clips[i].name for i, _, _ in s.test}
    trained = {g.clips[i].name for i, _, _ in s.train}
    assert not held & trained and len(held) + len(trained) == len(g.clips) == 27
    for style in ("indian", "martial", "salsa"):
        assert any(style in n for n in held) and any(style in n for n in trained)
    # the salsa headers' 120 fps is overridden to 60: ~30 fps after the integer step
    salsa = next(c for c in g.clips if "salsa" in c.name)
    assert salsa.motion.frame_time == pytest.approx(1 / 30)


def test_load_sets_drops_duplicates_and_reports_why(tmp_path):
    m = _motion(50)
    a = tmp_path / "a.npz"
    m.save(a)
    b = tmp_path / "b.npz"
    b.write_bytes(a.read_bytes())
    clips, skipped = D.load_sets([f"x={tmp_path}", f"y={tmp_path / 'missing'}"])
    assert [c.name for c in clips] == ["a"] and clips[0].set == "x"
    assert any("same bytes as a.npz" in s for s in skipped)
    assert any("not found" in s for s in skipped)
    with pytest.raises(ValueError, match="empty set name"):
        D.parse_data_arg("=x")


# ---------------------------------------------------------------------------- headings
def _turned_rows(m, direction):
    t = D.turn(m, 2.1, [3.0, -4.0])
    return {k: (D.feature_rows(m, k, direction), D.feature_rows(t, k, direction)) for k in D.KINDS}


def test_held_out_heading_leaves_dif_and_dim_inputs_equal_and_changes_gf():
    m = _motion(80)
    direction = (0.3, -0.2, 0.9)
    rows = _turned_rows(m, direction)
    for k in ("dif", "dim"):
        a, b = rows[k]
        np.testing.assert_allclose(b.rows, a.rows, atol=1e-9)
    a, b = rows["gf"]
    assert np.abs(b.rows - a.rows).max() > 0.1
    # the turned clip is the same motion: root-relative distances kept, positions moved
    P = a.truth.global_positions
    Q = b.truth.global_positions
    dp = np.linalg.norm(P[:, 1:] - P[:, :1], axis=-1)
    dq = np.linalg.norm(Q[:, 1:] - Q[:, :1], axis=-1)
    np.testing.assert_allclose(dq, dp, atol=1e-9)
    assert np.abs(Q - P).max() > 1.0


@pytest.mark.shared("deepmimic/humanoid3d_crawl.txt")
def test_held_out_heading_on_the_crawl():
    c = D.load_clip(DATA / "deepmimic" / "humanoid3d_crawl.txt", "rotational")
    g = D.Group("rotational", "dm", [c])
    direction, same = D.group_direction(g)
    assert not same  # the crawl's facing axis goes vertical: DIM picks another direction
    rows = _turned_rows(c.motion, direction)
    for k in ("dif", "dim"):
        np.testing.assert_allclose(rows[k][1].rows, rows[k][0].rows, atol=1e-7)
    assert np.abs(rows["gf"][1].rows - rows["gf"][0].rows).max() > 0.1


def test_decode_of_the_true_rows_is_the_clip():
    m = _motion(40)
    for k in D.KINDS:
        r = D.feature_rows(m, k, (0.3, -0.2, 0.9))
        rec = D.decode(r, 10, r.rows[10:25])
        np.testing.assert_allclose(rec.global_positions, m.global_positions()[10:26], atol=1e-9)


# ---------------------------------------------------------------------------- metrics
def _clip_descriptors(m, direction=(1.0, 0, 0)):
    P = m.global_positions()
    return P, M.pose_descriptor(P, m.root_quat, direction)


def _smooth_motion(T=120, seed=0):
    """Joints rotating slowly: a pose sequence with a speed."""
    g = np.random.default_rng(seed)
    J = 5
    axis = g.normal(size=(J, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = np.linspace(0, 3, T)[:, None] * g.uniform(0.5, 1.5, J)[None]
    q = np.concatenate([axis[None] * np.sin(ang / 2)[..., None], np.cos(ang / 2)[..., None]], -1)
    offsets = np.r_[[[0.0, 0, 0]], g.normal(0, 0.3, (J - 1, 3))]
    root = np.c_[np.linspace(0, 2, T), np.ones(T), np.zeros(T)]
    return dirinv.Motion(
        [f"j{i}" for i in range(J)], [-1, 0, 1, 2, 3], offsets, 1 / 30, "y", root, q
    )


def _synth(P, desc, ref, m, **kw):
    args = dict(
        reference=ref,
        threshold=0.05,
        data_speed=float(M.pose_speed(desc, 30.0).mean()),
        data_height=1.0,
        data_root_speed=2.0 / 4.0,
        parents=m.parents,
        offsets=m.offsets,
    )
    args.update(kw)
    return dict(M.synthesis_metrics(desc, P, 30.0, **args)[0])


def test_a_copy_of_the_training_data_never_leaves_it_and_moves_at_its_speed():
    m = _smooth_motion()
    P, desc = _clip_descriptors(m)
    s = _synth(P, desc, desc, m)
    assert s["leave_s"] == pytest.approx((P.shape[0] - 1) / 30.0)  # censored at the length
    assert s["nn_dist_tail"] == pytest.approx(0.0, abs=1e-6)
    assert s["speed_ratio"] == pytest.approx(1.0)
    assert s["bone_length_error_tail"] == pytest.approx(0.0, abs=1e-9)
    assert s["root_height_drift_m"] == pytest.approx(0.0, abs=1e-12)


def test_a_frozen_sequence_scores_freezing():
    m = _smooth_motion()
    P, desc = _clip_descriptors(m)
    frozen = np.repeat(P[60:61], 90, axis=0)
    fd = np.repeat(desc[60:61], 90, axis=0)
    s = _synth(frozen, fd, desc, m, data_speed=float(M.pose_speed(desc, 30.0).mean()))
    assert s["speed_ratio"] == 0.0 and s["speed_ratio_tail"] == 0.0
    assert s["root_speed_ratio"] == 0.0
    assert s["leave_s"] == pytest.approx(89 / 30)  # a real pose: still in the data


def test_motion_that_drifts_away_leaves_the_data_when_it_passes_the_threshold():
    m = _smooth_motion()
    P, desc = _clip_descriptors(m)
    # stretch every bone by a growing factor from frame 30 on: poses the data never had
    grow = np.r_[np.ones(30), np.linspace(1, 3, P.shape[0] - 30)]
    Q = P[:, :1] + (P - P[:, :1]) * grow[:, None, None]
    qd = M.pose_descriptor(Q, m.root_quat, (1.0, 0, 0))
    d = M.nearest_distance(qd, desc)
    first = int(np.argmax(d > 0.05))
    s = _synth(Q, qd, desc, m)
    assert 30 < first < 100
    assert s["leave_s"] == pytest.approx(first / 30.0)
    assert s["bone_length_error_tail"] > 0.5
    assert s["nn_dist_tail"] > 1.0


def test_pose_descriptor_ignores_heading_and_place():
    m = _smooth_motion()
    t = D.turn(m, 1.3, [4.0, 2.0])
    a = M.pose_descriptor(m.global_positions(), m.root_quat, (1.0, 0, 0))
    b = M.pose_descriptor(t.global_positions(), t.root_quat, (1.0, 0, 0))
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_time_to_leave_needs_a_sustained_run_and_steps_to_reach():
    d = np.zeros(100)
    d[10:14] = 1.0  # a short excursion: real data does this 1 % of the time
    d[50:] = 1.0
    assert M.time_to_leave(d, 0.5, fps=30.0, hold_s=0.5) == pytest.approx(50 / 30)
    assert M.steps_to_reach([(0, 1.0), (50, 0.4), (100, 0.2)], 0.4) == 50
    with pytest.raises(ValueError, match="do not match"):
        M.nearest_distance(np.zeros((2, 6)), np.zeros((3, 9)))


# ---------------------------------------------------------------------------- report
def _rows():
    out = []
    base = dict(set="dance", group="dance/x")
    for f, v0 in (("gf", 0.3), ("dif", 0.1)):
        for seed in range(3):
            for split in ("clip", "clip+heading"):
                v = v0 * (3.0 if f == "gf" and "+" in split else 1.0) + 0.01 * seed
                key = dict(base, features=f, seed=seed, split=split)
                for clip in ("a", "all"):
                    out.append(dict(key, clip=clip, metric="next_pose_m", value=v))
                out.append(dict(key, clip="a", metric="synth_leave_s", value=2.0 + seed))
    return out


def test_tables_compare_pairs_per_seed():
    rows = _rows()
    curves = [
        dict(
            set="dance",
            group="dance/x",
            features=f,
            seed=s,
            split="clip",
            curve="val_next_pose_m",
            x=[0, 10, 20],
            y=[1.0, y, y / 2],
        )
        for f, y in (("gf", 0.6), ("dif", 0.2))
        for s in range(3)
    ]
    meta = dict(
        date_utc="d",
        machine="m",
        workers=2,
        wall_s=60.0,
        quick=False,
        config=dataclass_dict(),
        settings=dict(seeds=3, synth_s=10.0, synth_seeds=6),
        groups=[],
    )
    text = R.tables(rows, curves, meta)
    assert "| dance/x | clip | gf | 0.310 ± 0.010 |" in text
    assert "| dance/x | clip+heading | gf | 0.910 ± 0.010 |" in text
    assert "| dance/x | clip | gf − dif | 0.200 ± 0.000 |" in text
    # x = 1.1 x the worst final error (gf: 0.3): dif reaches it at step 10, gf at 20
    assert "| dance/x | | | x = 0.330 m |" in text
    assert "| 10 (3/3) |" in text and "| 20 (3/3) |" in text


def dataclass_dict():
    import dataclasses

    from studies.learning import model

    return dataclasses.asdict(model.Config())


def test_write_doc_replaces_only_the_results_block(tmp_path):
    p = tmp_path / "s.md"
    p.write_text(
        "# t\nkeep\n<!-- study:results:start -->\nold\n<!-- study:results:end -->\nafter\n"
    )
    R.write_doc(p, "new table", {})
    assert p.read_text() == (
        "# t\nkeep\n<!-- study:results:start -->\nnew table\n<!-- study:results:end -->\nafter\n"
    )
    p.write_text("no block")
    with pytest.raises(ValueError, match="no <!-- study:results"):
        R.write_doc(p, "x", {})


def test_block_pattern_alternates_truth_and_self_feeding():
    from studies.learning import model

    assert model.block_pattern(20, 5, 5) == [(True, 5), (False, 5), (True, 5), (False, 5)]
    assert sum(n for _, n in model.block_pattern(37, 5, 3)) == 37


# ---------------------------------------------------------------------------- end to end
QUICK_FILES = [
    "dance=corpus/dance/bandai_d2_001_walk-turn-right-normal.bvh",
    "dance=corpus/dance/bandai_d2_002_walk-turn-left-normal.bvh",
    "rotational=deepmimic/humanoid3d_crawl.txt",
    "rotational=deepmimic/humanoid3d_getup_faceup.txt",
]


@pytest.mark.shared("corpus/dance")
@pytest.mark.shared("deepmimic/humanoid3d_crawl.txt")
def test_quick_runs_end_to_end_and_writes_rows_figures_and_the_page(tmp_path, capsys):
    pytest.importorskip("torch")
    pytest.importorskip("matplotlib")
    data = [f"{s.split('=')[0]}={DATA / s.split('=')[1]}" for s in QUICK_FILES]
    out = tmp_path / "study.json"
    doc = tmp_path / "study.md"
    doc.write_text("x\n<!-- study:results:start -->\n<!-- study:results:end -->\n")
    args = ["--quick", "--data", *data, "--json", str(out), "--figures", str(tmp_path / "f")]
    assert RUN.main([*args, "--doc", str(doc), "--steps", "6", "--workers", "1"]) == 0
    res = json.loads(out.read_text())
    rows = res["rows"]
    fields = {"set", "group", "features", "seed", "split", "clip", "metric", "value"}
    assert all(set(r) == fields for r in rows)
    assert all(isinstance(r["value"], float) and math.isfinite(r["value"]) for r in rows)
    groups = {r["group"] for r in rows}
    assert groups == {"dance/bandai-21j", "rotational/humanoid3d-15j"}
    assert {r["split"] for r in rows} == {"clip", "clip+heading", "time", "time+heading"}
    assert {r["features"] for r in rows if r["set"] == "dance"} >= {"gf", "dif", "data"}
    assert {r["features"] for r in rows if r["set"] == "rotational"} == {"gf", "dif", "dim", "data"}
    assert {r["seed"] for r in rows if r["features"] != "data"} == {0, 1}
    metrics = {r["metric"] for r in rows}
    assert {"next_pose_m", "synth_leave_s", "synth_speed_ratio_tail"} <= metrics
    # DIF and DIM see the same inputs on the turned clips: the same next-frame error
    for f in ("dif", "dim"):
        for s in (0, 1):
            a, b = (
                next(
                    r["value"]
                    for r in rows
                    if r["group"] == "rotational/humanoid3d-15j"
                    and r["features"] == f
                    and r["seed"] == s
                    and r["split"] == sp
                    and r["clip"] == "all"
                    and r["metric"] == "next_pose_m"
                )
                for sp in ("clip", "clip+heading")
            )
            assert b == pytest.approx(a, rel=1e-4)
    curves = [c for c in res["curves"] if c["curve"] == "val_next_pose_m"]
    assert all(c["x"][0] == 0 and c["x"][-1] == 6 and len(c["x"]) == len(c["y"]) for c in curves)
    assert {p.name for p in (tmp_path / "f").iterdir()} >= {
        "training_curves.png",
        "synthesis_quality.png",
        "filmstrip_dance_bandai-21j.png",
    }
    text = doc.read_text()
    assert "| rotational/humanoid3d-15j | clip | dif − dim |" in text
    assert "wall time" in text
    assert "| rotational | dim |" not in capsys.readouterr().err


def test_without_torch_prints_a_skip_and_exits_0(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "torch", None)  # `import torch` raises ImportError
    assert RUN.main(["--quick"]) == 0
    assert "skipped, torch is not installed" in capsys.readouterr().out


def test_the_study_modules_examples_run():
    import doctest

    from studies.learning import model

    for module in (D, M, model):
        res = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert res.failed == 0 and res.attempted > 0, module.__name__


@pytest.mark.shared("deepmimic/humanoid3d_crawl.txt")
def test_splits_and_features_choose_what_is_trained(tmp_path, capsys):
    pytest.importorskip("torch")
    data = [
        f"rotational={DATA / 'deepmimic' / n}"
        for n in ("humanoid3d_crawl.txt", "humanoid3d_getup_faceup.txt")
    ]
    out = tmp_path / "s.json"
    args = ["--quick", "--steps", "2", "--seeds", "1", "--data", *data, "--json", str(out)]
    assert RUN.main([*args, "--splits", "clip", "--features", "rotational=dim"]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert {r["split"] for r in rows} == {"clip", "clip+heading"}
    assert {r["features"] for r in rows} == {"dim", "data"}
    assert RUN.COMPARE["rotational"] == ("dif", "dim", "gf")  # the run's choice stays its own
    with pytest.raises(SystemExit):
        RUN.main(["--features", "rotational=xyz"])
    assert "expected SET=K1,K2" in capsys.readouterr().err
