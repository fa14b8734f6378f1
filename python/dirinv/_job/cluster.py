"""The corpus job's runner on a ``dask.distributed`` cluster (``pip install "dirinv[dask]"``):
each file is a task (:func:`run_one_on_dask`), and the workers must see the paths.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from .local import Emit, Todo
from .model import Item, Job, Outcome, failure_message
from .step import run_one, size, synced

__all__ = ["on_dask", "run_one_on_dask"]


def _leave_thread_pool() -> None:
    """``distributed.secede()`` when running as a Dask task: the worker starts its next task
    on a new thread while this one waits (for the disk); elsewhere nothing."""
    try:
        import distributed
    except ImportError:
        return
    secede: Any = distributed.secede  # untyped library
    try:
        secede()
    except ValueError:  # "No worker found": not inside a Dask task
        pass


def run_one_on_dask(job: Job, index: int, path: Item) -> Outcome:
    """:func:`run_one` as a Dask task: compute and write, then (with ``job.sync``) leave the
    worker's thread pool and fsync the outputs and their folder, so the worker computes
    its next file while this one waits for the disk (a network filesystem's fsync is
    mostly waiting). The Outcome still comes back only once its files are durable.
    Measured on a 2-vCPU VM, where fsync is mostly CPU time in the guest's writeback, the
    2-worker LocalCluster job did not get faster (5.5-6.0 s synced against 5.1-5.9 s with
    the fsync inside the task, 4.6 s unsynced): there the next file needs that CPU."""
    o = run_one(dataclasses.replace(job, sync=False), index, path)
    if not job.sync or o.error is not None or not o.outputs:
        return o
    _leave_thread_pool()
    return synced(o, folders=True)


def on_dask(job: Job, todo: Todo, scheduler: str, emit: Emit) -> None:
    """The files as tasks of a ``dask.distributed`` cluster (workers must see the paths)."""
    try:  # optional dependency: only --scheduler needs it
        import distributed
    except ImportError:
        raise ImportError(
            'running on a Dask cluster needs dask.distributed: pip install "dirinv[dask]"'
        ) from None
    client_cls: Any = distributed.Client  # untyped library
    as_completed: Any = distributed.as_completed
    with client_cls(scheduler, set_as_default=False) as client:
        futures = [client.submit(run_one_on_dask, job, i, p, pure=False) for i, p in todo]
        where = {f.key: (i, p) for f, (i, p) in zip(futures, todo)}
        for fut in as_completed(futures, loop=client.loop):
            i, p = where[fut.key]
            try:
                emit(fut.result())
            except Exception as e:  # noqa: BLE001 - e.g. KilledWorker after its retries
                emit(Outcome(i, str(p), size(p), error=failure_message(p, e)))
