"""The one timing loop of the benchmarks: every ``benches/*.py`` times its calls through here.

:func:`timed` runs ``fn`` a few times untimed (``warmup``), then times runs until it has at
least ``min_reps`` of them and, below ``max_reps``, until they add up to ``min_time`` seconds.
A run is ``calls`` back-to-back calls (or, with ``batch`` > 0, as many as last ``batch``
seconds, found by doubling from one call after the warm-up), and its time is per call. It
returns the best run (or the median, with ``median=True``) and the last result of ``fn``.
``sync`` is called after each run and inside the timing (a CUDA synchronisation).

    best_time(fn, 0.5)                                  # >= 3 runs and >= 0.5 s, best
    best_time(fn, min_reps=5, max_reps=5, warmup=0)     # exactly 5 runs, best
    best_time(fn, min_reps=7, max_reps=7, batch=0.05, median=True)  # short calls, median
"""

from __future__ import annotations

import statistics
from time import perf_counter
from typing import Any, Callable, List, Optional, Tuple


def _calls_lasting(fn: Callable[[], Any], seconds: float, most: int = 1 << 17) -> int:
    """How many back-to-back calls of `fn` last more than `seconds` (1, 2, 4, ... at most
    `most`)."""
    n = 1
    while n < most:
        t0 = perf_counter()
        for _ in range(n):
            fn()
        if perf_counter() - t0 > seconds:
            break
        n *= 2
    return n


def timed(
    fn: Callable[[], Any],
    min_time: float = 0.0,
    *,
    min_reps: int = 3,
    max_reps: int = 200,
    warmup: int = 1,
    calls: int = 1,
    batch: float = 0.0,
    median: bool = False,
    sync: Optional[Callable[[], None]] = None,
) -> Tuple[float, Any]:
    """Seconds per call of `fn` (best or median run, see the module docstring) and the last
    value `fn` returned."""
    out = None
    for _ in range(warmup):
        out = fn()
        if sync is not None:
            sync()
    if batch > 0:
        calls = _calls_lasting(fn, batch)
    samples: List[float] = []
    spent = 0.0
    while len(samples) < min_reps or (spent < min_time and len(samples) < max_reps):
        t0 = perf_counter()
        for _ in range(calls):
            out = fn()
        if sync is not None:
            sync()
        dt = perf_counter() - t0
        samples.append(dt / calls)
        spent += dt
    return (statistics.median(samples) if median else min(samples)), out


def best_time(fn: Callable[[], Any], min_time: float = 0.0, **kw: Any) -> float:
    """Seconds per call of `fn`: :func:`timed` without the result."""
    return timed(fn, min_time, **kw)[0]
