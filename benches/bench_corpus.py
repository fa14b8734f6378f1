"""Corpus throughput of ``dirinv features``: files/s, frames/s and MB/s, in one run.

The corpus is ``../shared/data/corpus`` (40 real BVH clips, five rigs; every 8th file with
``--quick``), copied to a temporary folder; where it is absent, copies of the shared clips
(``../shared/data/bvh/*.bvh`` and the DeepMimic clips, not the character file). Rows, all
on the same files and in the same process:

- one row per stage of the path (:func:`stages`: raw read, parse, FK against a memcpy of
  its output, search, features, write with its fsync share), one thread;

- ``compute-only, 1 core``: read + features of every file with one dirinv thread, nothing
  written, in one fresh worker process started the way the job starts its workers
  (``spawn``, the same initializer): the reference of every ratio, measured under the
  workers' own conditions;
- ``compute-only, 1 core (this process)``: the same loop in this process, for comparison
  (4-5% faster than in the worker process in every run so far: 4.71 against 4.90 s in the
  full harness, 5.57 against 5.78 s standalone);
- ``job, 1 worker`` (in this process, its default dirinv threads, writes overlapped by a
  writer thread) / ``job, 2 workers``: :func:`dirinv._job.run_job` end to end (read,
  compute, write ``.npz``), stored entries (``--compress none``, the CLI default), and
  ``2 workers, zlib`` for the cost of deflating;
- ``dask LocalCluster 2x1``: the same job on ``dask.distributed.LocalCluster(n_workers=2,
  threads_per_worker=1)`` (when dask is installed), cluster start-up not counted.

Both compute-only rows and the 1- and 2-worker jobs run in two alternated rounds (one with
``--quick``), best of each. MB are input megabytes (1e6 bytes); ``x_compute`` = frames/s
over the compute-only row. Outputs are fsynced (the job's default, durable across a power
cut): with several workers by the calling process, while the workers compute (about 5% of
the 2-worker job here; fsync in the workers cost it 10-25%). Stored ``.npz`` files are
written by dirinv's own zip writer (the same bytes as zipfile's, CRC-32 in Rust).
Target: 2 workers end to end >= 1.6x compute-only on one core. Every job's outputs are
compared with the 1-worker job's: ``same_bytes_as_1_worker`` (the files), ``agree`` (their
members uncompressed, so zlib's too; False fails the harness run).

    python benches/bench_corpus.py [--quick] [--json out.json]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import functools
import json
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from harness import Skipped

SHARED = Path(os.environ.get("DIRINV_SHARED") or Path(__file__).parents[1] / ".." / "shared")
DATA = SHARED / "data"


#: The issue's corpus: 40 real BVH clips (dance, locomotion, rotational motion; five rigs).
CORPUS = DATA / "corpus"
#: Files of ``--quick``: every QUICK_EVERY-th corpus file (by name).
QUICK_EVERY = 8


def _corpus(quick: bool) -> List[Path]:
    """The corpus files (all, or a subset with ``quick``); empty where it is absent."""
    files = sorted(CORPUS.glob("**/*.bvh"))
    return files[::QUICK_EVERY] if quick else files


def _clips() -> List[Path]:
    bvh = sorted((DATA / "bvh").glob("*.bvh"))
    dm = [p for p in sorted((DATA / "deepmimic").glob("*.txt")) if "character" not in p.name]
    dm = [p for p in dm if not p.name.upper().startswith("LICENSE")]
    return bvh + dm


def make_corpus(folder: Path, copies: int, clips: Optional[List[Path]] = None) -> List[Path]:
    clips = _clips() if clips is None else clips
    if not clips:
        raise Skipped(f"no clips in {DATA}")
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for k in range(copies):
        for p in clips:
            q = folder / f"{k:03d}_{p.name}"
            shutil.copyfile(p, q)
            out.append(q)
    return sorted(out)


def _compute_only(paths: List[Path], out: Path) -> Tuple[float, int]:
    """Seconds and frames of read + features of every file, one after another, nothing
    written (``features_file`` only computes; the job writes)."""
    from dirinv._job import tasks as _tasks

    t0 = time.perf_counter()
    frames = sum(_tasks.features_file(p, out_dir=out).frames for p in paths)
    return time.perf_counter() - t0, frames


def _digest(folder: Path) -> Dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _members(folder: Path) -> Dict[str, Dict[str, bytes]]:
    """Every ``.npz`` file's members, uncompressed: the arrays, whatever the compression."""
    out = {}
    for p in sorted(folder.iterdir()):
        with zipfile.ZipFile(p) as z:
            out[p.name] = {n: z.read(n) for n in z.namelist()}
    return out


def stages(paths: List[Path], out: Path, rounds: int) -> List[Dict[str, Any]]:
    """Each stage of the corpus path on every file, one dirinv thread, in this process, in
    alternated rounds (best of each), against its limit on this machine:

    - ``raw read``: the files' bytes from the page cache (``Path.read_bytes``): the limit
      of ``parse``;
    - ``parse``: ``read_motion`` (the core's parser, the Motion, its facing), MB/s;
    - ``fk``: ``Motion.forward_kinematics()``, frames/s, against ``memcpy``, a copy of as
      many bytes as it writes (7 float64 a joint a frame);
    - ``search``: ``motion_direction(method="auto")``; ``features``: ``features(kind="dim")``
      (the search, FK and the arrays, what the job computes);
    - ``write``: the features' ``.npz`` written as the job does (stored, fsynced), MB/s of
      output, and how much of that is the fsync.
    """
    import numpy as np

    import dirinv
    from dirinv import _job
    from dirinv._job import tasks as _tasks

    motions = [_tasks.read_clip(p, None) for p in paths]
    feats = [_tasks.features_file(p, out_dir=out) for p in paths]
    mb_in = sum(p.stat().st_size for p in paths) / 1e6
    frames = sum(m.num_frames for m in motions)
    fk_bytes = sum(m.num_frames * m.num_joints * 7 * 8 for m in motions)
    src = np.ones(fk_bytes // 8)
    dst = np.empty_like(src)
    out.mkdir(parents=True, exist_ok=True)

    def write(sync: bool) -> None:
        for r in feats:
            for o in r.outputs:
                _job.write_output(o, compress=False, sync=sync)

    cases = {
        "raw read": lambda: [p.read_bytes() for p in paths],
        "parse": lambda: [_tasks.read_clip(p, None) for p in paths],
        "fk": lambda: [m.forward_kinematics() for m in motions],
        "memcpy of the fk output": lambda: np.copyto(dst, src),
        "search (auto)": lambda: [dirinv.motion_direction(m) for m in motions],
        "features (dim, auto)": lambda: [dirinv.features(m) for m in motions],
        "write (stored, fsync)": lambda: write(True),
        "write (stored, no fsync)": lambda: write(False),
    }
    best = dict.fromkeys(cases, float("inf"))
    threads = dirinv.get_num_threads()
    dirinv.set_num_threads(1)
    try:
        for _ in range(rounds):
            for name, fn in cases.items():
                t0 = time.perf_counter()
                fn()
                best[name] = min(best[name], time.perf_counter() - t0)
    finally:
        dirinv.set_num_threads(threads)
    out_mb = sum(p.stat().st_size for p in out.iterdir()) / 1e6
    t = best
    rows = [
        {"stage": "raw read", "seconds": t["raw read"], "mb_per_s": mb_in / t["raw read"]},
        {
            "stage": "parse",
            "seconds": t["parse"],
            "mb_per_s": mb_in / t["parse"],
            "frames_per_s": frames / t["parse"],
            "of_raw_read": t["raw read"] / t["parse"],
        },
        {
            "stage": "fk",
            "seconds": t["fk"],
            "frames_per_s": frames / t["fk"],
            "gb_per_s_out": fk_bytes / t["fk"] / 1e9,
            "of_memcpy": t["memcpy of the fk output"] / t["fk"],
        },
        {
            "stage": "search (auto)",
            "seconds": t["search (auto)"],
            "frames_per_s": frames / t["search (auto)"],
        },  # fmt: skip
        {
            "stage": "features (dim, auto)",
            "seconds": t["features (dim, auto)"],
            "frames_per_s": frames / t["features (dim, auto)"],
        },  # fmt: skip
        {
            "stage": "write (stored, fsync)",
            "seconds": t["write (stored, fsync)"],
            "mb_per_s_out": out_mb / t["write (stored, fsync)"],
            "fsync_share": 1 - t["write (stored, no fsync)"] / t["write (stored, fsync)"],
        },
    ]
    for r in rows:
        r.update(files=len(paths), frames=frames, mb=round(mb_in, 1))
    return rows


def run(quick: bool) -> List[Dict[str, Any]]:
    """One row per configuration (see the module docstring), then a target row."""
    import dirinv
    from dirinv import _job
    from dirinv._job import tasks as _tasks

    corpus = _corpus(quick)
    # The real corpus once where it is (../shared/data/corpus), else copies of the clips.
    copies = 1 if corpus else (4 if quick else 40)
    rows: List[Dict[str, Any]] = []
    tmp = Path(tempfile.mkdtemp(prefix="dirinv-bench-corpus-"))
    threads = dirinv.get_num_threads()
    try:
        paths = make_corpus(tmp / "in", copies, corpus or None)
        mb = sum(p.stat().st_size for p in paths) / 1e6
        rows.extend(stages(paths, tmp / "stages", 1 if quick else 3))
        shutil.rmtree(tmp / "stages")

        def row(config: str, seconds: float, frames: int, **extra: Any) -> Dict[str, Any]:
            r = {
                "config": config,
                "files": len(paths),
                "frames": frames,
                "mb": round(mb, 1),
                "seconds": seconds,
                "files_per_s": len(paths) / seconds,
                "frames_per_s": frames / seconds,
                "mb_per_s": mb / seconds,
            }
            r.update(extra)
            # A configuration run again (the rounds below) keeps its best time.
            old = next((i for i, x in enumerate(rows) if x.get("config") == config), None)
            if old is None:
                rows.append(r)
            elif seconds < rows[old]["seconds"]:
                rows[old] = r
            return rows[old] if old is not None else r

        def compute_only() -> None:
            # In a worker process of the job's own kind: spawned, one dirinv thread.
            ctx = multiprocessing.get_context("spawn")
            with cf.ProcessPoolExecutor(
                1, mp_context=ctx, initializer=_job.step.use_threads, initargs=(1,)
            ) as pool:
                seconds, frames = pool.submit(_compute_only, paths, tmp / "unused").result()
            row("compute-only, 1 core", seconds, frames)
            dirinv.set_num_threads(1)
            try:
                row("compute-only, 1 core (this process)", *_compute_only(paths, tmp / "unused"))
            finally:
                dirinv.set_num_threads(threads)  # the job's own threads: the user's default

        def job(config: str, out: Path, **kw: Any) -> None:
            compress = kw.pop("compress", False)
            j = _job.Job(
                functools.partial(_tasks.features_file, out_dir=out),
                functools.partial(_tasks.features_targets, out_dir=out),
                compress=compress,
            )
            t0 = time.perf_counter()
            res = _job.run_job(j, paths, **kw)
            dt = time.perf_counter() - t0
            bad = [r.error for r in res if r.error]
            if bad:
                raise RuntimeError(f"{config}: {bad[0]}")
            out_mb = sum(p.stat().st_size for p in out.iterdir()) / 1e6
            first = out == tmp / "w1"
            same = None if first else _digest(out) == _digest(tmp / "w1")
            agree = None if first else _members(out) == _members(tmp / "w1")
            row(
                config,
                dt,
                sum(r.frames for r in res),
                out_mb=round(out_mb, 1),
                same_bytes_as_1_worker=same,
                agree=agree,
            )
            if out != tmp / "w1":
                shutil.rmtree(out)

        # Compute-only and the 1- and 2-worker jobs in alternated rounds, best of each, so
        # a slow spell of this shared machine does not decide the ratio.
        for _ in range(1 if quick else 2):
            compute_only()
            job("job, 1 worker (this process)", tmp / "w1", workers=1)
            job("job, 2 workers", tmp / "w2", workers=2)
        base = next(r for r in rows if r.get("config") == "compute-only, 1 core")
        job("job, 2 workers, zlib", tmp / "z2", workers=2, compress=True)
        try:
            import distributed
        except ImportError:
            distributed = None
        if distributed is not None:
            with distributed.LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=40,
            ) as cluster:
                job("dask LocalCluster 2x1", tmp / "dk", scheduler=cluster.scheduler_address)
        for r in rows:
            if "config" in r:
                r["x_compute"] = r["frames_per_s"] / base["frames_per_s"]
        two = next(r for r in rows if r.get("config") == "job, 2 workers")
        rows.append(
            {
                "config": "target: compute-only 1 core >= 250k frames/s",
                "frames_per_s": base["frames_per_s"],
                "met": bool(base["frames_per_s"] >= 250e3),
            }
        )
        rows.append(
            {
                "config": "target: 2 workers end to end >= 1.6x compute-only 1 core",
                "x_compute": two["x_compute"],
                "met": bool(two["x_compute"] >= 1.6),
            }
        )
    finally:
        dirinv.set_num_threads(threads)
        shutil.rmtree(tmp, ignore_errors=True)
    return rows


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a small corpus (CI smoke test)")
    ap.add_argument("--json", type=Path, help="write the rows to this JSON file")
    args = ap.parse_args(argv)
    rows = run(args.quick)
    for r in rows:
        print(
            "  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items())
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
