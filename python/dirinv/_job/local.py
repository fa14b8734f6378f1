"""The corpus job's runners on this machine: :func:`in_process` (one worker here, the next
file computed while the previous one is written) and :func:`in_processes` (N spawned worker
processes; a pool broken by a dying worker is started again, and a file that breaks it
twice runs alone, where it fails by name). Worker processes write without fsync; this
process syncs their outputs off their critical path (:class:`_Syncer`).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing
import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Set, Tuple

from .model import Item, Job, Outcome
from .step import compute_one, fsync_folders, run_one, size, synced, use_threads, write_one

__all__ = ["Emit", "Todo", "in_process", "in_processes"]

Todo = Sequence[Tuple[int, Item]]
Emit = Callable[[Outcome], None]


def in_process(job: Job, todo: Todo, emit: Emit) -> None:
    """One worker here: file k+1 is read and computed while file k is written."""
    with cf.ThreadPoolExecutor(1, thread_name_prefix="dirinv-writer") as writer:
        pending: Optional[cf.Future[Outcome]] = None
        for i, p in todo:
            res = compute_one(job, i, p)
            if pending is not None:
                emit(pending.result())
            pending = writer.submit(write_one, job, i, p, res)
        if pending is not None:
            emit(pending.result())


class _Syncer:
    """Makes the workers' outputs durable in this process, off their critical path: each
    Outcome with outputs is reported once its files are fsynced (by one thread here, while
    the workers compute the next files), and the output folders are fsynced at the end.
    A file that cannot be synced is reported as failed."""

    def __init__(self, emit: Emit, enabled: bool):
        self.emit = emit
        self.enabled = enabled
        self.folders: Set[str] = set()
        self.pool = cf.ThreadPoolExecutor(1, thread_name_prefix="dirinv-sync")

    def __call__(self, o: Outcome) -> None:
        if self.enabled and o.outputs and o.error is None:
            self.pool.submit(self._sync, o)
        else:
            self.emit(o)

    def _sync(self, o: Outcome) -> None:
        o = synced(o)
        if o.error is None:
            self.folders.update(os.path.dirname(os.path.abspath(p)) for p in o.outputs)
        self.emit(o)

    def close(self) -> None:
        self.pool.shutdown(wait=True)
        fsync_folders(self.folders)


def in_processes(job: Job, todo: Todo, workers: int, emit: Emit) -> None:
    """N spawned worker processes; a pool broken by a dying worker is started again for the
    files not done, and a file in flight during two breaks runs again alone, failing if it
    kills its worker then. The
    workers write without fsync and this process syncs (:class:`_Syncer`), so a worker
    never waits for the disk."""
    syncer = _Syncer(emit, job.sync)
    try:
        _pools(dataclasses.replace(job, sync=False), todo, workers, syncer)
    finally:
        syncer.close()


def _pools(job: Job, todo: Todo, workers: int, emit: Emit) -> None:
    """Parallel rounds until no file is left or every one left broke a pool twice; those
    then run one at a time (:func:`_alone`), where a break names its file."""
    ctx = multiprocessing.get_context("spawn")
    left = list(todo)
    breaks: Dict[int, int] = {}
    suspects: List[Tuple[int, Item]] = []
    while left:
        with cf.ProcessPoolExecutor(
            workers, mp_context=ctx, initializer=use_threads, initargs=(job.threads,)
        ) as pool:
            futures = {pool.submit(run_one, job, i, p): (i, p) for i, p in left}
            again: List[Tuple[int, Item]] = []
            for fut in cf.as_completed(futures):
                i, p = futures[fut]
                try:
                    emit(fut.result())
                except cf.process.BrokenProcessPool:
                    # Every pending file of a broken pool fails, not only the one whose
                    # worker died (a neighbour in flight, or queued): run it again.
                    breaks[i] = breaks.get(i, 0) + 1
                    (suspects if breaks[i] >= 2 else again).append((i, p))
            left = sorted(again)
    _alone(job, sorted(suspects), ctx, emit)


def _alone(job: Job, todo: Todo, ctx: Any, emit: Emit) -> None:
    """Each file by itself in a one-worker pool (a new pool after each break): a file whose
    worker dies here is the one that kills it, and fails; the others complete."""
    pool = None
    try:
        for i, p in todo:
            if pool is None:
                pool = cf.ProcessPoolExecutor(
                    1, mp_context=ctx, initializer=use_threads, initargs=(job.threads,)
                )
            try:
                emit(pool.submit(run_one, job, i, p).result())
            except cf.process.BrokenProcessPool:
                emit(Outcome(i, str(p), size(p), error=f"{p}: a worker process died"))
                pool.shutdown(wait=True)
                pool = None
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
