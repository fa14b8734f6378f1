"""Batch calls release the GIL, and results do not depend on the number of threads.

GIL: a worker thread makes calls into the core and stamps the time just before and after
each; meanwhile the main thread keeps stamping the time in a Python loop. If the GIL were
held inside the core, no main-thread stamp could fall strictly inside a call (only at its
edges, where the GIL can change hands), so we count stamps in the middle half of the calls:
zero means the GIL is held. This does not depend on how fast or loaded the machine is, only
on each call lasting much longer than the interpreter's switch interval.
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
import pytest
from helpers import random_quats

import dirinv
from dirinv import _core


@pytest.fixture
def restore_threads():
    yield
    dirinv.set_num_threads(0)


def _inputs(n: int, J: int, dtype=np.float32):
    rng = np.random.default_rng(0)
    q = random_quats(rng, (n,), dtype)
    v = rng.normal(size=(n, J, 3)).astype(dtype)
    return q, v


CALLS = {
    "to_invariant": lambda q, v: dirinv.to_invariant(q[:, None], v, "z"),
    "canonicalize_with_vectors": lambda q, v: dirinv.canonicalize_with_vectors(q, v, "z"),
    "rotate": lambda q, v: dirinv.rotate(q[:, None], v),
    "yaw_angle": lambda q, v: dirinv.yaw_angle(q, "z"),
    "yaw_quat": lambda q, v: dirinv.yaw_quat(q, "z"),
    "canonicalize": lambda q, v: dirinv.canonicalize(q, "z"),
    "clearance": lambda q, v: dirinv.clearance(q, "z"),
    "multiply": lambda q, v: dirinv.multiply(q, q),
}

#: Shortest call we accept, well above the 5 ms switch interval.
MIN_CALL = max(0.025, 5 * sys.getswitchinterval())


VECTOR_CALLS = {"to_invariant", "canonicalize_with_vectors", "rotate"}


def _sized(name, n0=20_000, limit=8_000_000):
    """Inputs big enough that one call lasts about 3 MIN_CALL (capped at ``limit`` rows)."""
    n, J = n0, (8 if name in VECTOR_CALLS else 0)
    while True:
        q, v = _inputs(n, J)
        t = time.perf_counter()
        CALLS[name](q, v)
        dt = time.perf_counter() - t
        if dt >= 2 * MIN_CALL or n >= limit:
            return q, v
        n = min(limit, int(n * max(2.0, 3 * MIN_CALL / max(dt, 1e-4))))


def _long(windows):
    return [(t0, t1) for t0, t1 in list(windows) if t1 - t0 >= MIN_CALL]


def _stamps_inside(call, q, v, max_calls=6, wanted=3):
    """Runs ``call`` in a worker up to ``max_calls`` times while the main thread stamps the
    time; returns (stamps in the middle halves of the calls, the call windows)."""
    windows = []
    done = threading.Event()
    go = threading.Event()
    stop = threading.Event()

    def worker():
        go.wait()
        for _ in range(max_calls):
            t0 = time.perf_counter()
            call(q, v)
            windows.append((t0, time.perf_counter()))
            if stop.is_set():
                break
        done.set()

    th = threading.Thread(target=worker, daemon=True)
    th.start()
    stamps = []
    go.set()
    inside = 0
    while not done.is_set():
        stamps.append(time.perf_counter())
        time.sleep(0.0002)
        if len(stamps) % 64 == 0:
            inside = _count(stamps, windows)
            if inside >= wanted:
                stop.set()
    th.join()
    return _count(stamps, windows), windows


def _count(stamps, windows) -> int:
    """Stamps strictly inside the middle half of a call window (of at least MIN_CALL)."""
    s = np.asarray(stamps)
    n = 0
    for t0, t1 in _long(windows):
        quarter = (t1 - t0) / 4
        n += int(np.count_nonzero((s > t0 + quarter) & (s < t1 - quarter)))
    return n


@pytest.mark.parametrize("name", list(CALLS))
def test_gil_is_released_during_batch_calls(name, restore_threads):
    dirinv.set_num_threads(1)  # one core for the worker, the other one for the main thread
    q, v = _sized(name)
    inside, windows = _stamps_inside(CALLS[name], q, v)
    long = _long(windows)
    if not long:
        pytest.skip(f"calls too short to judge: {[round(b - a, 3) for a, b in windows]} s")
    assert inside >= 1, (
        f"the main thread made no progress during {len(long)} calls of {name} "
        f"({MIN_CALL * 1e3:.0f} ms or more each): the GIL is held"
    )


def test_the_detector_sees_a_held_gil():
    """The same harness on a call that holds the GIL (a pure-Python loop) counts nothing,
    so a passing GIL test means something."""

    # A Python loop lets other threads in at every switch interval, so the control holds
    # the GIL in C instead: sorting a large list of Python floats never releases it.
    data = list(np.random.default_rng(0).random(200_000))

    def held(q, v):
        sorted(data)

    t = time.perf_counter()
    held(None, None)
    if time.perf_counter() - t < MIN_CALL:
        pytest.skip("machine too fast for the control")
    inside, windows = _stamps_inside(held, None, None, max_calls=2)
    assert inside == 0, f"{inside} stamps inside calls that hold the GIL"


# ----------------------------------------------------------------------------- threads


RESULTS = {
    "to_invariant": lambda q, v: dirinv.to_invariant(q[:, None], v, (0.3, -0.2, 0.9), up="z"),
    "canonicalize_with_vectors": lambda q, v: dirinv.canonicalize_with_vectors(
        q, v, "-x", scalar_first=True
    ),
    "rotate": lambda q, v: dirinv.rotate(q[:, None], v),
    "yaw_angle": lambda q, v: dirinv.yaw_angle(q, "z"),
    "yaw_quat": lambda q, v: dirinv.yaw_quat(q, "y", up="z"),
    "canonicalize": lambda q, v: dirinv.canonicalize(q, (1.0, 2.0, -3.0)),
    "clearance": lambda q, v: dirinv.clearance(q, "x"),
    "multiply": lambda q, v: dirinv.multiply(q, q[::-1]),
}


def _as_tuple(res):
    return res if isinstance(res, tuple) else (res,)


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=lambda d: d.__name__)
def test_results_are_bitwise_identical_for_any_thread_count(dtype, restore_threads):
    # 100,000 frames of 3 vectors: 1.3e6 input values for the vector functions, far beyond
    # the serial threshold (2^16 values touched); 1e6 quaternion values for two of the others.
    q, v = _inputs(100_000, 3, dtype)
    big, _ = _inputs(250_000, 0, dtype)
    inputs = {name: (q, v) for name in RESULTS}
    inputs["canonicalize"] = inputs["yaw_angle"] = (big, None)
    base = {}
    dirinv.set_num_threads(1)
    assert dirinv.get_num_threads() == 1
    for name, fn in RESULTS.items():
        base[name] = _as_tuple(fn(*inputs[name]))
    for n in (4, 2):
        dirinv.set_num_threads(n)
        assert dirinv.get_num_threads() == n
        for name, fn in RESULTS.items():
            if n == 2 and name not in ("to_invariant", "canonicalize"):
                continue  # keep the suite fast: two threads on the two main kernels only
            for a, b in zip(base[name], _as_tuple(fn(*inputs[name]))):
                assert a.dtype == b.dtype and a.shape == b.shape
                assert np.array_equal(a.view(np.uint8), b.view(np.uint8)), (name, n)


def test_first_bad_row_does_not_depend_on_thread_count(restore_threads):
    q, v = _inputs(120_000, 2, np.float64)
    for bad in (119_000, 70_001, 4_097):
        q[bad] = 0.0
    v[100_000, 1, 2] = np.nan
    for n in (1, 4):
        dirinv.set_num_threads(n)
        with pytest.raises(ValueError, match=r"quat\[4097\] has zero norm"):
            dirinv.canonicalize(q)
        with pytest.raises(ValueError, match=r"quat\[4097, 0\] has zero norm"):
            dirinv.to_invariant(q[:, None], v)
        q2 = q.copy()
        q2[[4_097, 70_001, 119_000]] = [0.0, 0.0, 0.0, 1.0]
        with pytest.raises(ValueError, match=r"vectors\[100000, 1\] is not finite"):
            dirinv.to_invariant(q2[:, None], v)
        with pytest.raises(ValueError, match=r"vectors\[100000, 1\] is not finite"):
            dirinv.canonicalize_with_vectors(q2, v)


def test_concurrent_callers_get_their_own_results(restore_threads):
    """Several Python threads on shared read-only inputs, each with its own direction."""
    dirinv.set_num_threads(2)
    q, v = _inputs(30_000, 4, np.float64)
    dirs = ["x", "-y", "z", (0.3, -0.2, 0.9)]
    want = {d: dirinv.to_invariant(q[:, None], v, d) for d in dirs}
    got, errors = {}, []

    def run(d):
        try:
            for _ in range(2):
                got[d] = dirinv.to_invariant(q[:, None], v, d)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(d,)) for d in dirs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for d in dirs:
        assert np.array_equal(got[d], want[d]), d


def test_absurd_thread_counts_are_refused(restore_threads):
    with pytest.raises(ValueError, match="between 0 and 1024"):
        dirinv.set_num_threads(10**6)
    with pytest.raises(OverflowError):
        dirinv.set_num_threads(-1)


def test_search_on_array_written_by_another_thread_is_not_a_panic():
    # rust-numpy's `extract` panics when the array is borrowed for writing elsewhere.
    n = 1 << 19
    q = np.tile(np.array([0, 0, 0, 1.0]), n)
    out = np.zeros(n)
    seen = set()

    def writer():
        for _ in range(4):
            _core.yaw_angle(q, [1.0, 0, 0], "y", False, out)

    t = threading.Thread(target=writer)
    t.start()
    while t.is_alive():
        try:
            _core.search_clips([out], "y", False, "score", 64, [1.0, 0, 0], [0, 0, 1.0], 0.1)
            seen.add("ran")
        except ValueError as e:
            assert "already borrowed" in str(e)
            seen.add("busy")
    t.join()
    assert seen


#: Every batch function and the searches, for the stress test.
STRESS = {
    **RESULTS,
    "search_exact": lambda q, v: dirinv.motion_direction(q[:4000], method="exact").direction,
    "search_grid": lambda q, v: (
        dirinv.motion_direction(q[:4000], method="grid", samples=512).direction
    ),
    "search_auto": lambda q, v: dirinv.motion_direction(q[:4000], method="auto").direction,
}


def test_many_threads_on_every_function_while_the_pool_size_changes(restore_threads):
    """12 Python threads call every batch function and search at once, on inputs above and
    below the parallel threshold, while another thread keeps changing set_num_threads: every
    answer is bitwise the serial one, and nothing deadlocks (each join has a timeout)."""
    big = _inputs(40_000, 3, np.float64)
    small = _inputs(300, 3, np.float32)
    sizes = {"big": big, "small": small}
    dirinv.set_num_threads(1)
    want = {(n, s): _as_tuple(f(*sizes[s])) for n, f in STRESS.items() for s in sizes}
    dirinv.set_num_threads(0)
    names = list(STRESS)
    errors: list = []
    mismatches: list = []
    stop = threading.Event()

    def caller(i):
        try:
            for k in range(len(names)):
                name = names[(i + k) % len(names)]
                s = "big" if (i + k) % 2 else "small"
                got = _as_tuple(STRESS[name](*sizes[s]))
                for a, b in zip(want[name, s], got):
                    if not np.array_equal(np.asarray(a), np.asarray(b)):
                        mismatches.append((name, s))
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    def resizer():
        counts = (1, 3, 2, 0, 4)
        k = 0
        while not stop.is_set():
            dirinv.set_num_threads(counts[k % len(counts)])
            k += 1
            time.sleep(0.002)

    r = threading.Thread(target=resizer, daemon=True)
    r.start()
    threads = [threading.Thread(target=caller, args=(i,), daemon=True) for i in range(12)]
    for t in threads:
        t.start()
    deadline = time.monotonic() + 60
    for t in threads:
        t.join(max(0.0, deadline - time.monotonic()))
    stop.set()
    r.join(5)
    assert not any(t.is_alive() for t in threads), "a caller is stuck (deadlock?)"
    assert not errors, errors
    assert not mismatches, mismatches


def _run_in_fork(child, timeout: float = 60.0) -> int:
    """Forks; the child runs ``child()`` and exits with its return code (1 on an exception).
    Returns the child's exit code, or fails when it has not finished within ``timeout``."""
    import os

    pid = os.fork()
    if pid == 0:  # pragma: no cover - runs in the child
        code = 1
        try:
            code = child()
        finally:
            os._exit(code)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        time.sleep(0.02)
    os.kill(pid, 9)
    os.waitpid(pid, 0)
    pytest.fail(f"a forked child's dirinv call did not finish within {timeout:.0f} s (hung)")


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="no os.fork on this platform")
@pytest.mark.parametrize("threads", [0, 2])
def test_a_forked_child_gets_a_pool_of_its_own(threads, restore_threads):
    # The parent's pool threads are not copied by fork: before dirinv registered an
    # at-fork handler, the child's first parallel call waited forever for them (found by
    # the learning study's forked workers; torch DataLoader workers fork too).
    dirinv.set_num_threads(threads)
    q, v = _inputs(400_000, 8, np.float64)
    parent = dirinv.to_invariant(q[:, None], v, "z")  # parallel: the pool is running

    def child() -> int:
        got = dirinv.to_invariant(q[:, None], v, "z")
        dirinv.set_num_threads(0)  # "the default" must not mean the dead global pool
        again = dirinv.canonicalize_with_vectors(q, v, "z")[1]
        ok = np.array_equal(got, parent) and np.array_equal(again, parent)
        n = dirinv.get_num_threads()
        return 0 if ok and n >= 1 else 3

    assert _run_in_fork(child) == 0
