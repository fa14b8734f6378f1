"""The corpus job: one plain function per file, run on every core or on a Dask cluster.

A job is a :class:`Job`: ``compute(path) -> FileResult`` (read one file, compute what to
write, return it as :class:`Output` values plus a JSON-ready ``row``), and optionally
``targets(path)``, the files ``compute`` would write (for ``skip_existing`` and to refuse two
inputs writing one output). :func:`run_job` runs it over many files:

- ``workers=1`` in this process, the next file read and computed while the previous one is
  written (a writer thread: NumPy, zlib and file writes release the GIL, as does the Rust
  core); ``workers=N`` in N processes (``spawn``: the Rust core's thread pool rules out
  ``fork``), each with one dirinv thread, so N workers use N cores and overlap each other's
  reading, computing and writing; ``scheduler=ADDRESS`` on a ``dask.distributed`` cluster.
- Outputs are written atomically (:mod:`dirinv._atomic`: complete or absent, even after
  ``kill -9``) with fixed zip dates, each to its own file: the bytes do not depend on the
  number of workers, the scheduler or the order files finish in.
- A file that fails (an exception while reading, computing or writing) becomes an
  :class:`Outcome` with ``error`` set; the others go on. Outcomes come back in input order.

An input is a path, or any picklable ``os.PathLike`` (kept as given, so that it can carry
more than a path: :mod:`dirinv.humanml3d` passes rows of an index); ``str(input)`` names it
in outcomes, errors and progress, ``os.fspath(input)`` is the file whose size is counted.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing
import os
import sys
import threading
import time
from pathlib import Path
from typing import (
    IO,
    Any,
    Callable,
    Dict,
    Iterable,
    List,
    Mapping,
    Optional,
    Sequence,
    Set,
    Tuple,
    Union,
)

import numpy as np

from . import _core
from ._atomic import atomic_write, clean_temporaries, fsync_path, is_complete
from ._npz import write_npz

__all__ = ["FileResult", "Job", "Outcome", "Output", "Progress", "run_job"]

#: One input of a job: a path, or a PathLike that carries more (see the module docstring).
Item = Union[Path, "os.PathLike[str]"]


@dataclasses.dataclass(frozen=True)
class Output:
    """One file to write: an ``.npz`` archive of ``data`` (a mapping of arrays) or a ``.npy``
    array (``data`` an ndarray), at ``path``."""

    path: Path
    data: Union[Mapping[str, Any], np.ndarray]


@dataclasses.dataclass(frozen=True)
class FileResult:
    """What ``Job.compute`` returns for one input file."""

    frames: int = 0
    outputs: Sequence[Output] = ()
    row: Any = None


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What became of one input file (in the order of the inputs)."""

    index: int
    path: str
    nbytes: int = 0  #: size of the input file
    frames: int = 0
    outputs: Sequence[str] = ()  #: files written
    row: Any = None
    error: Optional[str] = None  #: one line: the file and the reason
    skipped: bool = False  #: ``skip_existing`` and every target was already there


@dataclasses.dataclass(frozen=True)
class Job:
    """A per-file function and how its outputs are written (picklable: module-level
    functions or ``functools.partial`` of them).

    compress : zlib-deflate ``.npz`` entries (else stored: as fast as copying).
    sync : make each output durable (fsync) before it is reported: in the worker, before
        the output is put in place, with one worker; with several local workers, in the
        calling process after the worker put it in place (so no worker waits for the disk;
        a power cut can then leave a name without its data, which ``skip_existing`` sees
        and redoes); on Dask, by the task after it put the output in place, outside the
        worker's thread pool (:func:`run_one_on_dask`).
    threads : dirinv threads per worker (set in each worker before its first file).
    clean : folders whose leftover temporaries (``.*.dirinv-tmp``) are removed on start.
    """

    compute: Callable[[Any], FileResult]  #: of one input (a Path or the PathLike given)
    targets: Optional[Callable[[Any], Sequence[Path]]] = None
    compress: bool = False
    sync: bool = True
    threads: int = 1
    clean: Sequence[Path] = ()


def failure_message(path: Union[str, Item], err: BaseException) -> str:
    """``"PATH: reason"`` for a file that failed (the reason names the line if it can)."""
    if isinstance(err, OSError) and err.strerror:
        text = err.strerror[:1].lower() + err.strerror[1:]  # "no such file or directory"
    else:
        text = str(err) or type(err).__name__
    where = str(path)
    return text if text.startswith(where) else f"{where}: {text}"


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


def _size(path: Item) -> int:
    try:
        return os.stat(path).st_size
    except OSError:
        return 0


def _use_threads(n: int) -> None:
    if n > 0 and _core.get_num_threads() != n:
        _core.set_num_threads(n)


def compute_one(job: Job, index: int, path: Item) -> Any:
    """Step 1 of a file: ``job.compute(path)``; an Outcome if it failed, else the result."""
    _use_threads(job.threads)
    try:
        return job.compute(path)
    except Exception as e:  # noqa: BLE001 - one bad file must not stop the rest
        return Outcome(index, str(path), _size(path), error=failure_message(path, e))


def write_one(job: Job, index: int, path: Item, res: Any) -> Outcome:
    """Step 2 of a file: write what :func:`compute_one` returned."""
    if isinstance(res, Outcome):
        return res
    try:
        written = [str(write_output(o, job.compress, job.sync)) for o in res.outputs]
    except Exception as e:  # noqa: BLE001
        return Outcome(index, str(path), _size(path), error=failure_message(path, e))
    return Outcome(index, str(path), _size(path), int(res.frames), written, res.row)


def run_one(job: Job, index: int, path: Item) -> Outcome:
    """Compute and write one file (what each worker runs); never raises for a bad file."""
    return write_one(job, index, path, compute_one(job, index, path))


# ----------------------------------------------------------------------------- progress


class Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal): files done, input
    frames per second and the time left (from the bytes of input still to go)."""

    def __init__(self, total: int, what: str, enabled: Optional[bool] = None, total_bytes: int = 0):
        self.total = total
        self.what = what
        self.done = 0
        self.frames = 0
        self.bytes = 0
        self.total_bytes = total_bytes
        self.start = time.perf_counter()
        self.enabled = sys.stderr.isatty() if enabled is None else enabled

    def eta(self) -> float:
        """Seconds left, by input bytes (else files) done so far; NaN before the first."""
        el = time.perf_counter() - self.start
        if self.total_bytes and self.bytes:
            return el * max(self.total_bytes - self.bytes, 0) / self.bytes
        return el * (self.total - self.done) / self.done if self.done else float("nan")

    def line(self, label: str = "") -> str:
        """The bar as it is drawn now."""
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        bar = "#" * filled + "-" * (width - filled)
        el = time.perf_counter() - self.start
        rate = self.frames / el if el > 0 else 0.0
        eta = self.eta()
        left = "--" if eta != eta else f"{eta:.0f}s"
        return (
            f"{self.what} [{bar}] {self.done}/{self.total} files, {rate:,.0f} frames/s, "
            f"{el:.1f}s, ETA {left} {label[:30]:30s}"
        )

    def step(self, label: str, frames: int = 0, nbytes: int = 0) -> None:
        self.done += 1
        self.frames += frames
        self.bytes += nbytes
        if not self.enabled or self.total <= 1:
            return
        sys.stderr.write("\r" + self.line(label))
        if self.done == self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


# ----------------------------------------------------------------------------- runners


Todo = Sequence[Tuple[int, Item]]
Emit = Callable[["Outcome"], None]


def _in_process(job: Job, todo: Todo, emit: Emit) -> None:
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


def _init_worker(threads: int) -> None:
    _use_threads(threads)


def synced(o: Outcome, folders: bool = False) -> Outcome:
    """``o`` once its outputs are fsynced (and, with ``folders``, their folders: the names
    too); ``o`` as failed, naming the file, if one cannot be synced."""
    for path in o.outputs:
        try:
            fsync_path(path)
        except OSError as e:
            return dataclasses.replace(o, error=failure_message(path, e))
    if folders:
        _fsync_folders(os.path.dirname(os.path.abspath(p)) for p in o.outputs)
    return o


def _fsync_folders(folders: Iterable[str]) -> None:
    """fsync each folder once (the names of the files in it)."""
    for folder in sorted(set(folders)):
        try:
            fsync_path(folder)
        except OSError:
            pass  # a folder some filesystems cannot fsync; its files are synced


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
        _fsync_folders(self.folders)


def _in_processes(job: Job, todo: Todo, workers: int, emit: Emit) -> None:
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
            workers, mp_context=ctx, initializer=_init_worker, initargs=(job.threads,)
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
                    1, mp_context=ctx, initializer=_init_worker, initargs=(job.threads,)
                )
            try:
                emit(pool.submit(run_one, job, i, p).result())
            except cf.process.BrokenProcessPool:
                emit(Outcome(i, str(p), _size(p), error=f"{p}: a worker process died"))
                pool.shutdown(wait=True)
                pool = None
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def _on_dask(job: Job, todo: Todo, scheduler: str, emit: Emit) -> None:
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
                emit(Outcome(i, str(p), _size(p), error=failure_message(p, e)))


def run_job(
    job: Job,
    paths: Sequence[Union[str, Item]],
    *,
    workers: Optional[int] = None,
    scheduler: Optional[str] = None,
    skip_existing: bool = False,
    progress: Optional[Progress] = None,
    on_outcome: Optional[Callable[[Outcome], None]] = None,
) -> List[Outcome]:
    """Run ``job`` over ``paths``; one :class:`Outcome` per path, in input order.

    Parameters
    ----------
    job : Job
    paths : sequence of Path (or str, or PathLike inputs kept as given)
    workers : int, optional
        Worker processes (default: every core; 1 runs in this process).
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler (``tcp://host:8786``); overrides
        ``workers``.
    skip_existing : bool
        Leave out files whose every target (``job.targets``) exists and is whole
        (:func:`dirinv._atomic.is_complete`); such files give an Outcome with
        ``skipped=True``. Outputs are written atomically, so a job killed at any moment
        leaves only whole ones, and a name left without its data by a power cut is redone:
        this resumes an interrupted job.
    progress : Progress, optional
        Stepped once per file, with its frames and input bytes.
    on_outcome : callable, optional
        Called with each Outcome as it arrives (in completion order), e.g. to report errors.

    Returns
    -------
    list of Outcome

    Examples
    --------
    >>> import functools, tempfile, dirinv
    >>> from pathlib import Path
    >>> from dirinv import _jobs, _tasks
    >>> out = Path(tempfile.mkdtemp())
    >>> job = _jobs.Job(functools.partial(_tasks.features_file, out_dir=out),
    ...                 functools.partial(_tasks.features_targets, out_dir=out))
    >>> res = _jobs.run_job(job, dirinv.samples()[:2], workers=1)
    >>> [(Path(r.outputs[0]).name, r.frames > 0, r.error) for r in res]
    [('humanoid3d_backflip.npz', True, None), ('humanoid3d_crawl.npz', True, None)]
    """
    for folder in job.clean:
        clean_temporaries(folder)
    results: Dict[int, Outcome] = {}
    lock = threading.Lock()

    def emit(o: Outcome) -> None:
        with lock:
            if o.index in results:  # a retried task reports once
                return
            results[o.index] = o
            if progress is not None:
                progress.step(Path(o.path).name, o.frames, o.nbytes)
            if on_outcome is not None:
                on_outcome(o)

    todo = []
    claimed: Dict[str, str] = {}
    for i, given in enumerate(paths):
        p: Item = given if isinstance(given, os.PathLike) else Path(given)
        targets = [Path(t) for t in job.targets(p)] if job.targets is not None else []
        clash = next((claimed[str(t)] for t in targets if str(t) in claimed), None)
        if clash is not None:
            msg = f"{p}: same output file as {clash}; rename one"
            emit(Outcome(i, str(p), _size(p), error=msg))
            continue
        claimed.update((str(t), str(p)) for t in targets)
        if skip_existing and targets and all(is_complete(t) for t in targets):
            emit(Outcome(i, str(p), _size(p), outputs=[str(t) for t in targets], skipped=True))
            continue
        todo.append((i, p))
    if scheduler:
        _on_dask(job, todo, scheduler, emit)
    else:
        n = workers if workers is not None else (os.cpu_count() or 1)
        if n < 1:
            raise ValueError(f"`workers` must be at least 1, got {n}.")
        n = min(n, max(len(todo), 1))
        if n == 1:  # here, with this process's dirinv threads (job.threads is per worker)
            _in_process(dataclasses.replace(job, threads=0), todo, emit)
        else:
            _in_processes(job, todo, n, emit)
    return [results[i] for i in sorted(results)]
