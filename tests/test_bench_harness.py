"""benches/: the harness fails a run when a section raises or disagrees with its peer, and only
then (a missed speed target or an absent optional dependency does not); the one timing loop.

Skipped when the source tree's benches/ is absent (``DIRINV_REPO`` points at it for a run of
the tests copied out of the tree).
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from helpers import REPO

BENCHES = REPO / "benches"
pytestmark = pytest.mark.skipif(
    not (BENCHES / "bench.py").is_file(), reason=f"no {BENCHES}/bench.py (set DIRINV_REPO)"
)


@pytest.fixture
def benches(monkeypatch):
    """Imports a module of benches/ by name, as bench.py does."""
    monkeypatch.syspath_prepend(str(BENCHES))
    return importlib.import_module


# ----------------------------------------------------------------------------- the runner


def _rows(*rows):
    return lambda results: list(rows)


def test_a_section_that_raises_fails_the_run_and_the_others_still_run(benches, capsys):
    h = benches("harness")

    def boom(results):
        raise ValueError("boom")

    report = h.run_sections([h.Section("first", boom), h.Section("second", _rows({"x": 1}))])
    assert report.failures == ["first: raised ValueError: boom"]
    assert report.results == {"second": [{"x": 1}]}
    err = capsys.readouterr().err
    assert "section first FAILED" in err and "Traceback" in err and "ValueError: boom" in err


def test_a_row_that_disagrees_fails_the_run(benches):
    h = benches("harness")
    good = _rows({"name": "grid", "agree": True}, {"name": "first", "agree": None}, {"x": 1})
    bad = _rows(
        {"name": "grid", "agree": np.True_},
        {"name": "exact", "dtype": "float32", "agree": False},
        {"impl": "numpy", "frames": 10, "agree": np.False_},  # a NumPy bool too
    )
    report = h.run_sections([h.Section("search", good), h.Section("search2", bad)])
    assert report.failures == [
        "search2: disagrees: exact, float32",
        "search2: disagrees: numpy, 10",
    ]
    assert set(report.results) == {"search", "search2"}


def test_missed_targets_skips_and_their_dependents_do_not_fail(benches):
    h = benches("harness")

    def absent(results):
        raise h.Skipped("torch is not importable")

    report = h.run_sections(
        [
            h.Section("targets", _rows({"target": "fast", "met": False})),
            h.Section("torch", absent),
            h.Section("after", _rows(), needs=("torch",)),
        ]
    )
    assert report.failures == []
    assert report.skipped == [
        "torch: torch is not importable",
        "after: needs torch, which did not run",
    ]
    assert report.results == {"targets": [{"target": "fast", "met": False}]}


def test_a_broken_section_raises_instead_of_running(benches):
    h = benches("harness")
    ran = []
    report = h.run_sections([h.Section("s", lambda r: ran.append(1))], broken=["s"])
    assert ran == []
    assert report.failures == ["s: raised RuntimeError: broken on purpose (--break s)"]


def test_require_skips_an_absent_module(benches):
    h = benches("harness")
    h.require("numpy")
    with pytest.raises(h.Skipped, match="dirinv_no_such_module is not importable"):
        h.require("dirinv_no_such_module")


def test_module_sections_skip_an_absent_file_or_dependency(benches):
    bench = benches("bench")
    with pytest.raises(bench.Skipped, match="bench_no_such.py is not present"):
        bench.module_section("x", "bench_no_such", "(x)", True).run({})
    section = bench.module_section("x", "bench_search", "(x)", True, requires="no_such_dep")
    with pytest.raises(bench.Skipped, match="no_such_dep is not importable"):
        section.run({})


def test_bvh_section_skips_without_the_data(benches, monkeypatch, tmp_path):
    bench_bvh = benches("bench_bvh")
    monkeypatch.setattr(bench_bvh, "DATA", tmp_path)
    with pytest.raises(benches("harness").Skipped, match="no BVH files"):
        bench_bvh.run(True)


# ----------------------------------------------------------------------------- bench.py


def test_break_exits_1_naming_the_section_and_runs_the_others():
    cmd = [sys.executable, str(BENCHES / "bench.py"), "--quick", "--only", "agreement,overhead"]
    res = subprocess.run([*cmd, "--break", "agreement"], capture_output=True, text=True)
    assert res.returncode == 1, res.stderr
    assert "section agreement FAILED" in res.stderr
    assert res.stderr.rstrip().endswith(
        "FAILED: 1 failure(s)\n  agreement: raised RuntimeError: broken on purpose "
        "(--break agreement)"
    )
    assert "per-call cost" in res.stdout  # the next section ran


def test_a_peer_that_disagrees_exits_1(benches, monkeypatch, tmp_path, capsys):
    bench = benches("bench")
    out = tmp_path / "q.json"
    assert bench.main(["--quick", "--only", "agreement", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["failures"] == []

    numpy_closed_form = bench.numpy_closed_form

    def off(q, v):
        g, vv = numpy_closed_form(q, v)
        return g, vv + 1e-5

    monkeypatch.setattr(bench, "numpy_closed_form", off)
    capsys.readouterr()
    assert bench.main(["--quick", "--only", "agreement", "--json", str(out)]) == 1
    err = capsys.readouterr().err
    assert "agreement: disagrees: numpy" in err
    assert json.loads(out.read_text())["failures"] == ["agreement: disagrees: numpy"]


def test_unknown_section_names_are_refused(benches, capsys):
    with pytest.raises(SystemExit) as e:
        benches("bench").main(["--only", "agreement,nope"])
    assert e.value.code == 2
    assert "no section nope" in capsys.readouterr().err


def test_reference_section_flags_a_wrong_reference(benches, monkeypatch):
    from dirinv import reference

    bench = benches("bench")
    assert all(r["agree"] for r in bench.reference_rows(True, joints=2))
    to_invariant = reference.to_invariant
    monkeypatch.setattr(reference, "to_invariant", lambda *a: to_invariant(*a) + 1e-3)
    rows = bench.reference_rows(True, joints=2)
    assert [r["agree"] for r in rows] == [False, False]


def test_corpus_agreement_compares_arrays_whatever_the_compression(benches, tmp_path):
    bench_corpus = benches("bench_corpus")
    for name, compression, value in (
        ("a", zipfile.ZIP_STORED, 1.0),
        ("b", zipfile.ZIP_DEFLATED, 1.0),
    ):
        (tmp_path / name).mkdir()
        np.savez(tmp_path / name / "clip.npz", x=np.full(100, value))
        with zipfile.ZipFile(tmp_path / name / "clip.npz") as z:
            data = {n: z.read(n) for n in z.namelist()}
        with zipfile.ZipFile(tmp_path / name / "clip.npz", "w", compression) as z:
            for n, b in data.items():
                z.writestr(n, b)
    a, b = (bench_corpus._members(tmp_path / n) for n in "ab")
    assert a == b
    assert bench_corpus._digest(tmp_path / "a") != bench_corpus._digest(tmp_path / "b")
    np.savez(tmp_path / "b" / "clip.npz", x=np.full(100, 2.0))
    assert bench_corpus._members(tmp_path / "b") != a


# ----------------------------------------------------------------------------- timing


class Clock:
    """A fake perf_counter: the timed functions move it."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


@pytest.fixture
def timing(benches, monkeypatch):
    mod = benches("timing")
    clock = Clock()
    monkeypatch.setattr(mod, "perf_counter", clock)
    return mod, clock


def _taking(clock, durations):
    """A function whose n-th call lasts durations[n] (the last one from then on) and returns
    how many calls there were."""
    calls = []

    def fn():
        clock.now += durations[min(len(calls), len(durations) - 1)]
        calls.append(1)
        return len(calls)

    return fn, calls


def test_timed_is_the_best_run_after_the_warmup_and_returns_the_last_result(timing):
    t, clock = timing
    fn, calls = _taking(clock, [100.0, 3.0, 1.0, 2.0])
    assert t.timed(fn) == (1.0, 4)  # the 100 s warm-up is not a run
    fn, calls = _taking(clock, [100.0, 3.0, 1.0, 2.0])
    assert t.best_time(fn, median=True) == 2.0
    fn, calls = _taking(clock, [3.0, 1.0, 2.0])
    assert t.best_time(fn, min_reps=2, max_reps=2, warmup=0) == 1.0 and len(calls) == 2


def test_timed_runs_until_min_time_up_to_max_reps(timing):
    t, clock = timing
    fn, calls = _taking(clock, [0.25])
    t.best_time(fn, 1.0, warmup=0)
    assert len(calls) == 4
    fn, calls = _taking(clock, [0.25])
    t.best_time(fn, 100.0, max_reps=6, warmup=0)
    assert len(calls) == 6


def test_timed_is_per_call_over_batches(timing):
    t, clock = timing
    fn, calls = _taking(clock, [1.0, 0.5])
    assert t.best_time(fn, calls=4) == 0.5 and len(calls) == 1 + 3 * 4
    fn, calls = _taking(clock, [0.01])
    # after the warm-up, batches of 1, 2, 4, 8 calls until one lasts > 0.05 s, then 3 of 8
    assert t.best_time(fn, batch=0.05) == pytest.approx(0.01)
    assert len(calls) == 1 + (1 + 2 + 4 + 8) + 3 * 8


def test_timed_syncs_inside_the_timing(timing):
    t, clock = timing
    synced = []

    def sync():
        clock.now += 1.0
        synced.append(1)

    assert t.best_time(lambda: None, sync=sync) == 1.0
    assert len(synced) == 1 + 3


def test_torch_compiled_rows_compare_with_theirs_and_skip_under_quick(benches, monkeypatch):
    pytest.importorskip("torch", reason="bench_torch needs PyTorch")
    import torch

    bt = benches("bench_torch")
    assert bt.compiled_rows(True) == []  # --quick stays fast: no inductor compile
    # One small size through the eager backend: the rows' fields, agreement and ratios.
    monkeypatch.setattr(torch, "compile", lambda fn, **kw: fn)
    monkeypatch.setattr(bt, "best", lambda fn, min_time, sync: (fn(), 1e-3)[1])
    small = bt.inputs
    monkeypatch.setattr(bt, "inputs", lambda n, dtype, device: small(8, dtype, device))
    rows = bt.compiled_rows(False)
    assert {r["impl"] for r in rows} == {"isaacgym compiled", "dirinv.torch pure compiled"}
    assert len(rows) == 2 * 2 * 4 and all(r["agree"] for r in rows)


def test_torch_bench_says_when_there_is_no_gpu():
    pytest.importorskip("torch", reason="bench_torch needs PyTorch")
    import torch

    if torch.cuda.is_available():
        pytest.skip("a CUDA device is present: the no-GPU message does not apply")
    res = subprocess.run(
        [sys.executable, str(BENCHES / "bench_torch.py"), "--device", "cuda"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0 and "no CUDA device" in res.stdout, res.stdout + res.stderr
