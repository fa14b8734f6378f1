"""dirinv's benchmark harness: one command, one process, one run.

    python benches/bench.py [--quick] [--json out.json] [--only SECTION,...] [--break SECTION,...]

What it measures, in this order, all in the same process (the section names of ``--only``
and ``--break`` in brackets):

1. [memcpy] This machine's memcpy bandwidth: ``np.copyto`` of a large float64 array (one
   thread), counted as bytes read + bytes written, the same way as every GB/s figure below.
2. [workload_a, kernel] (a) The preprocessing step of most pipelines: root quaternions
   (T, 4) -> yaw-free root quaternions, and 24 root-relative joint vectors per frame
   (T, 24, 3) -> direction-invariant vectors, float32 and float64, T = 1e3, 1e4, 1e5, 1e6
   (``--quick``: up to 1e5). Z-up, (x, y, z, w) quaternions, facing direction +X: the
   IsaacGym / MimicKit convention, so the PyTorch peer is their code as written.
   Implementations:

   - ``dirinv out=``: ``dirinv.canonicalize_with_vectors(q, v, up="z", out=(oq, ov))`` into
     preallocated arrays; ``dirinv fresh``: the same call allocating its outputs;
     ``dirinv 2-call``: ``canonicalize(q)`` + ``to_invariant(q[:, None], v)`` (fresh outputs).
   - ``numpy``: a tight NumPy closed form of the same math written for speed (not
     :mod:`dirinv.reference`, which is written for reading): normalise, cos/sin of the yaw from
     the horizontal part of g(+X), half-angle without trigonometry, g_y * g, and the vectors
     rotated in place into one preallocated output; one thread.
   - ``scipy``: ``scipy.spatial.transform.Rotation`` as users write it (``from_quat``,
     ``apply`` to +X, ``arctan2``, ``from_rotvec``, ``*``, ``as_matrix`` and one batched
     ``matmul`` for the vectors); computes in float64 whatever the input dtype.
   - ``torch``: PyTorch CPU, IsaacGym's ``calc_heading_quat_inv`` + ``quat_mul`` +
     ``quat_rotate`` (torch_jit_utils, also MimicKit's torch_util), the heading quaternion
     repeated over the joints as in
     their observation code, run eagerly (see `peers._torch_fns`). Only when torch is importable (it
     is not a dependency of dirinv).

   Each time is the best of several runs. GB/s = (bytes of inputs + bytes of outputs) / time;
   "x out=" / "x fresh" = how many times faster dirinv (out= / fresh) is than that row.
   All implementations are checked against dirinv first [agreement] (max abs difference, at
   most 1e-6).
3. [overhead] Per-call overhead: T = 1 and T = 1e3 through the public API and through the
   raw binding (``canonicalize_with_vectors``), and ``to_invariant`` / ``canonicalize``
   (out= and fresh).
4. [memory] Peak memory of one ``canonicalize_with_vectors`` call on a 1e7-frame float32 batch
   (``--quick``: 1e6), from the kernel's peak-RSS counter (reset through /proc/self/clear_refs)
   and tracemalloc: it should be the outputs plus a little.
5. [targets] The speed targets (benches/targets.py), met or MISSED.
6. The motion-direction search [search] (benches/bench_search.py), BVH parsing [bvh]
   (benches/bench_bvh.py), forward kinematics and features of a 31-joint rig [fk]
   (benches/bench_fk.py), dirinv.torch [torch] (benches/bench_torch.py, when torch is
   importable), the HumanML3D features [humanml3d] (benches/bench_humanml3d.py) and the
   corpus job [corpus] (benches/bench_corpus.py: files/s, frames/s, MB/s of ``dirinv
   features`` with 1 and 2 workers and a Dask LocalCluster, against compute-only on one
   core) benches, each ``run(quick) -> list[dict]``, when present.
7. [reference] (h) dirinv against its own pure-NumPy reference (:mod:`dirinv.reference`):
   canonicalize + to_invariant of 131,072 x 24 (``--quick``: 16,384), f64 and f32.

The run fails (exit status 1, a summary of the failures at the end of stderr) when a section
raises (its traceback goes to stderr, the other sections still run) or holds a row whose
``agree`` is false (a value off its peer or reference beyond the section's tolerance). A
MISSED speed target does not fail it (the machines are shared and noisy), nor does a section
whose optional dependency or data is absent (``skipped`` and the reason). The runner is
``benches/harness.py``. ``--break SECTION`` makes a section raise, to see a run fail.

``--quick`` (CI smoke test) finishes in well under a minute. ``--json PATH`` writes every
number, by section, and the failures. Threads: dirinv uses all cores
(``dirinv.get_num_threads()``), torch its default, NumPy and scipy one. Every time goes
through benches/timing.py.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import json
import os
import platform
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

import dirinv
from dirinv import _core

if str(Path(__file__).resolve().parent) not in sys.path:  # imported from elsewhere
    sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import Report, Section, Skipped, require, run_sections  # noqa: E402
from peers import _torch, numpy_closed_form, scipy_rotation, torch_isaacgym  # noqa: E402
from targets import check_targets  # noqa: E402
from timing import best_time, timed  # noqa: E402

JOINTS = 24
HERE = Path(__file__).resolve().parent


def machine() -> Dict[str, Any]:
    model = platform.processor() or "unknown"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    info = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": model,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "dirinv": dirinv.__version__,
        "dirinv_threads": dirinv.get_num_threads(),
    }
    try:
        import scipy

        info["scipy"] = scipy.__version__
    except ImportError:
        info["scipy"] = None
    torch = _torch()
    info["torch"] = torch.__version__ if torch is not None else None
    if torch is not None:
        info["torch_threads"] = torch.get_num_threads()
    return info


def memcpy_fn(nbytes: int, threads: int = 1) -> Tuple[Callable[[], None], int, Any]:
    """A copy of `nbytes` with np.copyto, one slice per thread (np.copyto releases the GIL):
    (the copy, bytes read + written, the thread pool to shut down or None)."""
    from concurrent.futures import ThreadPoolExecutor

    a = np.ones(nbytes // 8)
    b = np.empty_like(a)
    if threads == 1:
        return (lambda: np.copyto(b, a)), 2 * a.nbytes, None
    parts = np.array_split(np.arange(a.size), threads)
    cuts = [(int(p[0]), int(p[-1]) + 1) for p in parts]
    pool = ThreadPoolExecutor(threads)

    def copy() -> None:
        list(pool.map(lambda c: np.copyto(b[c[0] : c[1]], a[c[0] : c[1]]), cuts))

    return copy, 2 * a.nbytes, pool


def memcpy_gbs(nbytes: int, min_time: float, threads: int = 1) -> float:
    """np.copyto bandwidth in GB/s, counting bytes read + bytes written; with `threads` > 1,
    that many Python threads copy one slice each."""
    copy, moved, pool = memcpy_fn(nbytes, threads)
    try:
        t = best_time(copy, min_time, min_reps=5)
    finally:
        if pool is not None:
            pool.shutdown()
    return moved / t / 1e9


# ----------------------------------------------------------------------------- workload (a)


def inputs(frames: int, dtype, seed: int = 0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(frames, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(size=(frames, JOINTS, 3))
    return q.astype(dtype), v.astype(dtype)


#: The largest difference of a peer from dirinv (f64, values of order 1) that still agrees.
AGREE_TOL = 1e-6


def check_agreement() -> List[dict]:
    """Max abs difference of every implementation against dirinv (f64, 1000 frames), one row
    per implementation, ``agree`` when it is within :data:`AGREE_TOL`."""
    q, v = inputs(1000, np.float64, seed=1)
    g_ref, v_ref = dirinv.canonicalize_with_vectors(q, v, up="z")
    res = {}
    impls = {"numpy": numpy_closed_form, "scipy": scipy_rotation}
    if _torch() is not None:
        impls["torch"] = torch_isaacgym
    c1 = dirinv.canonicalize(q, up="z")
    v1 = dirinv.to_invariant(q[:, None], v, up="z")
    res["dirinv 2-call"] = float(max(np.abs(c1 - g_ref).max(), np.abs(v1 - v_ref).max()))
    for name, fn in impls.items():
        g, vv = fn(q, v)
        sign = np.sign(np.sum(g * g_ref, axis=1, keepdims=True))  # q ~ -q
        res[name] = float(max(np.abs(g * sign - g_ref).max(), np.abs(vv - v_ref).max()))
    return [{"impl": k, "max_abs_diff": d, "agree": d <= AGREE_TOL} for k, d in res.items()]


def _case_a(dtype, frames: int, min_time: float, gbs_memcpy: float) -> List[dict]:
    """Times every implementation of (a) on one dtype and batch size."""
    q, v = inputs(frames, dtype)
    oq, ov = np.empty_like(q), np.empty_like(v)
    qz = q[:, None]
    nbytes = 2 * (q.nbytes + v.nbytes)
    big = frames >= 1_000_000
    impls: Dict[str, Callable[[], Any]] = {
        "dirinv out=": lambda: dirinv.canonicalize_with_vectors(q, v, up="z", out=(oq, ov)),
        "dirinv fresh": lambda: dirinv.canonicalize_with_vectors(q, v, up="z"),
        "dirinv 2-call": lambda: (
            dirinv.canonicalize(q, up="z"),
            dirinv.to_invariant(qz, v, up="z"),
        ),
        "numpy": lambda: numpy_closed_form(q, v),
        "scipy": lambda: scipy_rotation(q, v),
    }
    if _torch() is not None:
        impls["torch"] = lambda: torch_isaacgym(q, v)
    times = {}
    for name, fn in impls.items():
        peer = not name.startswith("dirinv")
        # torch.jit's profiling executor specialises on the first calls of a shape.
        warm = 3 if name == "torch" else (0 if (big and peer) else 1)
        times[name] = best_time(fn, min_time, min_reps=2 if (big and peer) else 3, warmup=warm)
    return [
        {
            "dtype": np.dtype(dtype).name,
            "frames": frames,
            "impl": name,
            "seconds": t,
            "frames_per_s": frames / t,
            "gb_per_s": nbytes / t / 1e9,
            "of_memcpy": nbytes / t / 1e9 / gbs_memcpy,
            "x_out": t / times["dirinv out="],
            "x_fresh": t / times["dirinv fresh"],
        }
        for name, t in times.items()
    ]


def workload_a(sizes, min_time: float, gbs_memcpy: float, notes: List[str]) -> List[dict]:
    rows = []
    for dtype in (np.float64, np.float32):
        for frames in sizes:
            rows += _case_a(dtype, frames, min_time, gbs_memcpy)
    if _torch() is None:
        notes.append(
            "torch is not importable here: the PyTorch (IsaacGym/MimicKit) peer is skipped."
        )
    return rows


def _per_call(frames: int, min_time: float, calls: int = 200) -> Dict[str, float]:
    q, v = inputs(frames, np.float64)
    qz = q[:, None]
    oq, ov, ot = np.empty_like(q), np.empty_like(v), np.empty_like(v)
    fq, fv, foq, fov = q.reshape(-1), v.reshape(-1), oq.reshape(-1), ov.reshape(-1)
    d = (1.0, 0.0, 0.0)
    v1 = np.ascontiguousarray(v[:, 0])
    # canonicalize_with_vectors keeps the unprefixed names of the earlier harness runs.
    cases = {
        "out=": lambda: dirinv.canonicalize_with_vectors(q, v, up="z", out=(oq, ov)),
        "fresh": lambda: dirinv.canonicalize_with_vectors(q, v, up="z"),
        "raw binding": lambda: _core.canonicalize_with_vectors(
            fq, fv, JOINTS, d, "z", False, foq, fov
        ),
        "to_invariant out=": lambda: dirinv.to_invariant(qz, v, up="z", out=ot),
        "to_invariant fresh": lambda: dirinv.to_invariant(qz, v, up="z"),
        "canonicalize out=": lambda: dirinv.canonicalize(q, up="z", out=oq),
        "canonicalize fresh": lambda: dirinv.canonicalize(q, up="z"),
        # The other batch functions, in their one-vector-per-quaternion forms.
        "yaw_angle": lambda: dirinv.yaw_angle(q, up="z"),
        "yaw_quat": lambda: dirinv.yaw_quat(q, up="z"),
        "clearance": lambda: dirinv.clearance(q, up="z"),
        "to_invariant (T,4)+(T,3)": lambda: dirinv.to_invariant(q, v1, up="z"),
        "rotate (T,4)+(T,3)": lambda: dirinv.rotate(q, v1),
        "multiply": lambda: dirinv.multiply(q, q),
        "np.add (T,3)": lambda: np.add(v1, v1),
    }
    res = {}
    for name, fn in cases.items():
        res[f"T={frames} {name} us"] = best_time(fn, min_time, warmup=calls, calls=calls) * 1e6
    return res


def page_fault_floor(shapes, dtype) -> None:
    """Allocates fresh arrays of these shapes and first-touches every 4 KiB page (one write
    per page, from one thread): timed, the floor under any call that returns new outputs."""
    for shape in shapes:
        a = np.empty(shape, dtype).reshape(-1)
        a[:: 4096 // a.itemsize] = 0


def kernel_targets(
    frames: int, min_time: float, threads: int, memcpy_bytes: int, rounds: int = 5
) -> Dict[str, Dict[str, float]]:
    """Issue-12 numbers at `frames` x 24 vectors per dtype, measured side by side (rounds of
    every case in turn, best of each, so a slow spell of the machine or of its page allocator
    hits them alike): canonicalize_with_vectors with out= and fresh, to_invariant with out=
    (GB/s of bytes read + written), the page-fault floor of the fresh outputs, and memcpy of
    `memcpy_bytes` with `threads` threads (the reference of the bandwidth targets)."""
    res = {}
    copy, moved, pool = memcpy_fn(memcpy_bytes, threads)
    for dtype in (np.float64, np.float32):
        q, v = inputs(frames, dtype)
        oq, ov = np.empty_like(q), np.empty_like(v)
        qz = q[:, None]
        cases: Dict[str, Callable[[], Any]] = {
            "out": lambda q=q, v=v, oq=oq, ov=ov: dirinv.canonicalize_with_vectors(
                q, v, up="z", out=(oq, ov)
            ),
            "fresh": lambda q=q, v=v: dirinv.canonicalize_with_vectors(q, v, up="z"),
            "ti_out": lambda qz=qz, v=v, ov=ov: dirinv.to_invariant(qz, v, up="z", out=ov),
            "floor": lambda q=q, v=v, dtype=dtype: page_fault_floor([q.shape, v.shape], dtype),
            "memcpy": copy,
        }
        best = dict.fromkeys(cases, float("inf"))
        for _ in range(rounds):
            for name, fn in cases.items():
                best[name] = min(best[name], best_time(fn, min_time / rounds, min_reps=2))
        res[np.dtype(dtype).name] = {
            "cwv_out_s": best["out"],
            "cwv_fresh_s": best["fresh"],
            "cwv_out_gb_per_s": 2 * (q.nbytes + v.nbytes) / best["out"] / 1e9,
            "to_invariant_out_gb_per_s": (q.nbytes + 2 * v.nbytes) / best["ti_out"] / 1e9,
            "fresh_floor_s": best["floor"],
            "memcpy_gb_per_s": moved / best["memcpy"] / 1e9,
        }
    if pool is not None:
        pool.shutdown()
    return res


def overhead(min_time: float) -> Dict[str, float]:
    """Microseconds per call at 1 and 1000 frames (f64, 24 vectors, Z-up, facing +X):
    canonicalize_with_vectors through the public API (out= / fresh) and the raw binding,
    to_invariant (quat (T, 1, 4)) and canonicalize (out= / fresh), the other batch
    functions with one vector per quaternion, and ``np.add`` of (T, 3) arrays beside them."""
    return {**_per_call(1, min_time), **_per_call(1000, min_time)}


# ----------------------------------------------------------------------------- memory


def _rss_kib(field: str) -> Optional[int]:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def peak_memory(frames: int) -> Dict[str, Any]:
    q, v = inputs(1000, np.float32)
    q = np.resize(q, (frames, 4))  # inputs built in place, then touched
    v = np.resize(v, (frames, JOINTS, 3))
    res: Dict[str, Any] = {
        "frames": frames,
        "dtype": "float32",
        "inputs_gb": (q.nbytes + v.nbytes) / 1e9,
        "outputs_gb": (q.nbytes + v.nbytes) / 1e9,
    }
    reset = False
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")  # reset the peak-RSS counter (VmHWM)
        reset = True
    except OSError:
        pass
    base_rss = _rss_kib("VmRSS")
    base_max = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    t0 = time.perf_counter()
    oq, ov = dirinv.canonicalize_with_vectors(q, v, up="z")
    res["seconds"] = time.perf_counter() - t0
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    hwm = _rss_kib("VmHWM")
    res["tracemalloc_peak_gb"] = traced_peak / 1e9
    if reset and hwm is not None and base_rss is not None:
        res["peak_rss_delta_gb"] = (hwm - base_rss) * 1024 / 1e9
        res["method"] = "VmHWM after clear_refs reset, minus VmRSS before the call"
    else:
        now_max = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        res["peak_rss_delta_gb"] = (now_max - base_max) * 1024 / 1e9
        res["method"] = "ru_maxrss delta (a lower bound if an earlier peak was higher)"
    res["extra_over_outputs_mb"] = (res["peak_rss_delta_gb"] - res["outputs_gb"]) * 1e3
    del oq, ov
    return res


# ----------------------------------------------------------------------------- other benches


def module_section(
    name: str, module: str, title: str, quick: bool, requires: Optional[str] = None
) -> Section:
    """The section of a ``benches/<module>.py`` exposing ``run(quick) -> list[dict]``: skipped
    when the file is absent or `requires` (an optional dependency) is not importable."""

    def run(_: Dict[str, Any]) -> List[dict]:
        if not (HERE / f"{module}.py").exists():
            raise Skipped(f"benches/{module}.py is not present on this branch")
        if requires is not None:
            require(requires)
        rows = list(importlib.import_module(module).run(quick))
        print(f"\n{title} (benches/{module}.py)")
        print_rows(rows)
        return rows

    return Section(name, run)


def reference_rows(quick: bool, joints: int = JOINTS) -> List[dict]:
    """dirinv against its own pure-NumPy reference (:mod:`dirinv.reference`, written for
    reading): canonicalize the root quaternions (not unit) and rotate the root-relative joint
    vectors by g_y (to_invariant), both sides doing the same two calls, Y-up, facing +X;
    131,072 frames (``quick``: 16,384), f64 and f32. ``agree``: the same quaternions up to
    sign and the same vectors, within the dtype's tolerance."""
    from dirinv import reference

    frames = 16_384 if quick else 131_072
    rng = np.random.default_rng(0)
    rows = []
    for dtype, tol in ((np.float64, 1e-9), (np.float32, 1e-4)):
        q = rng.normal(size=(frames, 4)).astype(dtype)
        v = rng.normal(size=(frames, joints, 3)).astype(dtype)

        def ours(q=q, v=v):
            return dirinv.canonicalize(q, "x"), dirinv.to_invariant(q[:, None], v, "x")

        def ref(q=q, v=v):
            return reference.canonicalize(q, "x"), reference.to_invariant(q[:, None], v, "x")

        t_ours, (a0, a1) = timed(ours, min_reps=5, max_reps=5)
        t_ref, (b0, b1) = timed(ref, min_reps=2, max_reps=2, warmup=0)
        dots = np.abs(np.sum(a0.astype(np.float64) * b0, axis=-1))
        diff = max(float(np.abs(dots - 1).max()), float(np.abs(a1 - b1).max()))
        rows.append(
            {
                "dtype": np.dtype(dtype).name,
                "frames": frames,
                "joints": joints,
                "dirinv_s": t_ours,
                "reference_s": t_ref,
                "ratio": t_ref / t_ours,
                "max_abs_diff": diff,
                "agree": diff <= tol,
            }
        )
    return rows


# ----------------------------------------------------------------------------- printing


def fmt_time(t: float) -> str:
    if t < 1e-3:
        return f"{t * 1e6:8.1f} us"
    if t < 1:
        return f"{t * 1e3:8.2f} ms"
    return f"{t:8.3f} s "


def print_rows(rows: List[dict]) -> None:
    if not rows:
        return
    keys: List[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)

    def cell(x: Any) -> str:
        if isinstance(x, float):
            return f"{x:.4g}"
        return str(x)

    table = [[cell(r.get(k, "")) for k in keys] for r in rows]
    widths = [max(len(k), *(len(t[i]) for t in table)) for i, k in enumerate(keys)]
    print("  " + "  ".join(k.ljust(w) for k, w in zip(keys, widths)))
    for t in table:
        print("  " + "  ".join(c.ljust(w) for c, w in zip(t, widths)))


# ----------------------------------------------------------------------------- sections


def _row(rows: List[dict], impl: str, frames: int, dtype: str) -> dict:
    return next(r for r in rows if (r["impl"], r["frames"], r["dtype"]) == (impl, frames, dtype))


def section_memcpy(quick: bool) -> Dict[str, Any]:
    mib = 512 if quick else 1024
    gbs = memcpy_gbs(mib << 20, 0.2 if quick else 1.0)
    threads = max(2, dirinv.get_num_threads())
    gbs2 = memcpy_gbs(mib << 20, 0.2 if quick else 1.0, threads=threads)
    print(
        f"memcpy (np.copyto of {mib} MiB, read + write): {gbs:.1f} GB/s with "
        f"1 thread (the reference of every %memcpy below), {gbs2:.1f} GB/s with {threads} "
        "threads (the kernel targets measure it again, in the same rounds as the kernel)\n"
    )
    return {"bytes": mib << 20, "gb_per_s": gbs, "threads": threads, "threads_gb_per_s": gbs2}


def section_agreement() -> List[dict]:
    rows = check_agreement()
    print(
        "agreement with dirinv (max abs diff, f64, 1000 frames, q ~ -q): "
        + ", ".join(f"{r['impl']} {r['max_abs_diff']:.1e}" for r in rows)
        + f" (tolerance {AGREE_TOL:.0e})"
    )
    return rows


def section_a(quick: bool, gbs: float, notes: List[str]) -> Dict[str, Any]:
    sizes = [1_000, 10_000, 100_000] if quick else [1_000, 10_000, 100_000, 1_000_000]
    rows = workload_a(sizes, 0.05 if quick else 0.5, gbs, notes)
    print(
        "\n(a) canonicalize + to_invariant, root + 24 joint vectors, Z-up (x,y,z,w); "
        "GB/s = bytes in + out; x out= / x fresh = times slower than dirinv out= / fresh"
    )
    print(
        f"  {'dtype':7} {'frames':>9} {'impl':14} {'time':>11} {'Mframes/s':>10} "
        f"{'GB/s':>6} {'%memcpy':>8} {'x out=':>8} {'x fresh':>8}"
    )
    for r in rows:
        print(
            f"  {r['dtype']:7} {r['frames']:>9} {r['impl']:14} {fmt_time(r['seconds']):>11} "
            f"{r['frames_per_s'] / 1e6:10.2f} {r['gb_per_s']:6.2f} {100 * r['of_memcpy']:7.0f}% "
            f"{r['x_out']:8.2f} {r['x_fresh']:8.2f}"
        )
    ratio = {}
    for impl in ("dirinv out=", "dirinv fresh"):
        for frames in sizes:
            f64, f32 = (_row(rows, impl, frames, dt) for dt in ("float64", "float32"))
            ratio[f"{impl} T={frames}"] = f32["frames_per_s"] / f64["frames_per_s"]
    print(
        "\nfloat32 / float64 frames per second: "
        + ", ".join(f"{k} {x:.2f}" for k, x in ratio.items())
    )
    return {"rows": rows, "f32_over_f64_frames_per_s": ratio}


def section_kernel(quick: bool, mem: Dict[str, Any], rows: List[dict]) -> Dict[str, Any]:
    big = max(r["frames"] for r in rows)
    kern = kernel_targets(big, 0.05 if quick else 0.5, mem["threads"], mem["bytes"])
    for dt in ("float64", "float32"):
        o, f = _row(rows, "dirinv out=", big, dt), _row(rows, "dirinv fresh", big, dt)
        out_mb = o["gb_per_s"] * o["seconds"] / 2 * 1e3
        print(
            f"page faults of fresh outputs, {dt} T={big}: fresh - out= = "
            f"{(f['seconds'] - o['seconds']) * 1e3:.1f} ms for {out_mb:.0f} MB of new output; "
            "side by side: "
            f"out= {kern[dt]['cwv_out_s'] * 1e3:.1f} ms, "
            f"fresh {kern[dt]['cwv_fresh_s'] * 1e3:.1f} ms, "
            f"floor (allocate + first touch, 1 thread) {kern[dt]['fresh_floor_s'] * 1e3:.1f} ms; "
            f"to_invariant out= {kern[dt]['to_invariant_out_gb_per_s']:.1f} GB/s"
        )
    return kern


def section_overhead(quick: bool) -> Dict[str, float]:
    ov = overhead(0.05 if quick else 0.3)
    print("\nper-call cost (f64, 24 vectors per frame, us):")
    for frames in (1, 1000):
        at = {k[len(f"T={frames} ") : -3]: x for k, x in ov.items() if k.startswith(f"T={frames} ")}
        print(f"  T={frames}: " + ", ".join(f"{k} {x:.2f}" for k, x in at.items()))
    return ov


def section_memory(quick: bool) -> Dict[str, Any]:
    mem = peak_memory(1_000_000 if quick else 10_000_000)
    print(
        f"\npeak memory, canonicalize_with_vectors of {mem['frames']:.0e} frames float32 "
        f"(fresh outputs): inputs {mem['inputs_gb']:.2f} GB, outputs {mem['outputs_gb']:.2f} GB, "
        f"peak RSS delta {mem['peak_rss_delta_gb']:.3f} GB "
        f"({mem['extra_over_outputs_mb']:+.1f} MB over the outputs), tracemalloc peak "
        f"{mem['tracemalloc_peak_gb']:.3f} GB, {mem['seconds'] * 1e3:.0f} ms [{mem['method']}]"
    )
    return mem


def section_targets(r: Dict[str, Any]) -> List[dict]:
    """The speed targets, met or MISSED: reported, never a failure (shared, noisy machines)."""
    a = r["workload_a"]
    targets = check_targets(
        a["rows"],
        r["memcpy"]["gb_per_s"],
        a["f32_over_f64_frames_per_s"],
        r["overhead"],
        r["memory"],
        r["kernel"],
        r["memcpy"]["threads"],
    )
    print(f"\ntargets at the largest batch (T = {max(x['frames'] for x in a['rows'])}):")
    for t in targets:
        print(f"  [{'met' if t['met'] else 'MISSED'}] {t['target']}: {t['value']}")
    return targets


def section_reference(quick: bool) -> List[dict]:
    rows = reference_rows(quick)
    print("\n(h) dirinv against dirinv.reference, canonicalize + to_invariant (pure NumPy)")
    print_rows(rows)
    return rows


def sections(quick: bool, notes: List[str]) -> List[Section]:
    """Every section of a run, in order; ``needs`` names the results a section reads."""
    return [
        Section("memcpy", lambda r: section_memcpy(quick)),
        Section("agreement", lambda r: section_agreement()),
        Section(
            "workload_a",
            lambda r: section_a(quick, r["memcpy"]["gb_per_s"], notes),
            needs=("memcpy",),
        ),
        Section(
            "kernel",
            lambda r: section_kernel(quick, r["memcpy"], r["workload_a"]["rows"]),
            needs=("memcpy", "workload_a"),
        ),
        Section("overhead", lambda r: section_overhead(quick)),
        Section("memory", lambda r: section_memory(quick)),
        Section(
            "targets",
            section_targets,
            needs=("memcpy", "workload_a", "kernel", "overhead", "memory"),
        ),
        module_section("search", "bench_search", "(b, c) motion-direction search", quick),
        module_section("bvh", "bench_bvh", "(d) BVH parsing", quick),
        module_section("fk", "bench_fk", "forward kinematics and features, 31 joints", quick),
        module_section(
            "torch",
            "bench_torch",
            "(e) dirinv.torch against IsaacGym's formulas",
            quick,
            requires="torch",
        ),
        module_section(
            "humanml3d", "bench_humanml3d", "(f) HumanML3D 263- and 272-dim features", quick
        ),
        module_section(
            "corpus", "bench_corpus", "(g) corpus job, dirinv features end to end", quick
        ),
        Section("reference", lambda r: section_reference(quick)),
    ]


NAMES = [s.name for s in sections(False, [])]


def _names(text: str) -> List[str]:
    """A comma-separated list of section names (an argparse type)."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in NAMES]
    if unknown:
        raise argparse.ArgumentTypeError(
            f"no section {', '.join(unknown)} (the sections: {', '.join(NAMES)})"
        )
    return names


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the sections; 1 when one raised or disagreed (see benches/harness.py), else 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="CI smoke test (< 60 s)")
    ap.add_argument("--json", type=Path, help="write every number to this JSON file")
    ap.add_argument(
        "--only",
        type=_names,
        metavar="SECTION[,...]",
        help=f"run only these sections ({', '.join(NAMES)})",
    )
    ap.add_argument(
        "--break",
        dest="broken",
        type=_names,
        default=[],
        metavar="SECTION[,...]",
        help="make these sections raise instead of running, to see the run fail",
    )
    args = ap.parse_args(argv)
    quick = args.quick
    start = time.perf_counter()
    notes: List[str] = []

    info = machine()
    print(f"dirinv {info['dirinv']} benchmarks, {info['date']}")
    print(
        f"machine: {info['cpu']}, {info['cores']} cores; dirinv threads {info['dirinv_threads']}; "
        f"numpy {info['numpy']}, scipy {info['scipy']}, torch {info['torch']}"
    )
    todo = [s for s in sections(quick, notes) if args.only is None or s.name in args.only]
    report: Report = run_sections(todo, args.broken)

    elapsed = time.perf_counter() - start
    print()
    for n in notes:
        print(f"note: {n}")
    for s in report.skipped:
        print(f"skipped {s}")
    print(f"total {elapsed:.1f} s")
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "machine": info,
                    **report.results,
                    "failures": report.failures,
                    "skipped": report.skipped,
                    "notes": notes,
                    "seconds": elapsed,
                    "quick": quick,
                },
                indent=1,
            )
        )
        print(f"wrote {args.json}")
    if not report.failures:
        return 0
    sys.stdout.flush()
    print(f"FAILED: {len(report.failures)} failure(s)", file=sys.stderr)
    for f in report.failures:
        print(f"  {f}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
