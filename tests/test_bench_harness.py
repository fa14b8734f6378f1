"""benches/: the one timing loop of the benchmarks (benches/timing.py).

Skipped when the source tree's benches/ is absent (``DIRINV_REPO`` points at it for a run of
the tests copied out of the tree).
"""

from __future__ import annotations

import importlib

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
