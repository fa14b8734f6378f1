"""One file of a corpus job, as a worker handles it: compute (:func:`compute_one`), write
atomically (:func:`write_one`, :func:`write_output`), and make durable (:func:`synced`).
A bad file never raises here: it becomes an :class:`~dirinv._job.model.Outcome` with
``error`` set.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import IO, Any, Iterable

import numpy as np

from .. import _core
from .._atomic import atomic_write, fsync_path
from .._npz import write_npz
from .model import Item, Job, Outcome, Output, failure_message

__all__ = [
    "compute_one",
    "fsync_folders",
    "run_one",
    "size",
    "synced",
    "use_threads",
    "write_one",
    "write_output",
]


def write_output(out: Output, compress: bool = False, sync: bool = True) -> Path:
    """Write one :class:`Output` atomically; returns its path."""
    data = out.data
    if isinstance(data, np.ndarray):
        arr = data

        def write(f: IO[bytes]) -> None:
            np.lib.format.write_array(f, arr, allow_pickle=False)

    else:
        arrays = data

        def write(f: IO[bytes]) -> None:
            write_npz(f, arrays, compress)

    return atomic_write(Path(out.path), write, sync)


def size(path: Item) -> int:
    try:
        return os.stat(path).st_size
    except OSError:
        return 0


def use_threads(n: int) -> None:
    if n > 0 and _core.get_num_threads() != n:
        _core.set_num_threads(n)


def compute_one(job: Job, index: int, path: Item) -> Any:
    """Step 1 of a file: ``job.compute(path)``; an Outcome if it failed, else the result."""
    use_threads(job.threads)
    try:
        return job.compute(path)
    except Exception as e:  # noqa: BLE001 - one bad file must not stop the rest
        return Outcome(index, str(path), size(path), error=failure_message(path, e))


def write_one(job: Job, index: int, path: Item, res: Any) -> Outcome:
    """Step 2 of a file: write what :func:`compute_one` returned."""
    if isinstance(res, Outcome):
        return res
    try:
        written = [str(write_output(o, job.compress, job.sync)) for o in res.outputs]
    except Exception as e:  # noqa: BLE001
        return Outcome(index, str(path), size(path), error=failure_message(path, e))
    return Outcome(index, str(path), size(path), int(res.frames), written, res.row)


def run_one(job: Job, index: int, path: Item) -> Outcome:
    """Compute and write one file (what each worker runs); never raises for a bad file."""
    return write_one(job, index, path, compute_one(job, index, path))


def synced(o: Outcome, folders: bool = False) -> Outcome:
    """``o`` once its outputs are fsynced (and, with ``folders``, their folders: the names
    too); ``o`` as failed, naming the file, if one cannot be synced."""
    for path in o.outputs:
        try:
            fsync_path(path)
        except OSError as e:
            return dataclasses.replace(o, error=failure_message(path, e))
    if folders:
        fsync_folders(os.path.dirname(os.path.abspath(p)) for p in o.outputs)
    return o


def fsync_folders(folders: Iterable[str]) -> None:
    """fsync each folder once (the names of the files in it)."""
    for folder in sorted(set(folders)):
        try:
            fsync_path(folder)
        except OSError:
            pass  # a folder some filesystems cannot fsync; its files are synced
