"""``run_job``: a corpus job over many files, planned here (targets, two inputs writing one
output, resuming with ``skip_existing``) and run in this process, in worker processes or on
a Dask cluster (:mod:`.local`, :mod:`.cluster`); outcomes come back in input order.
"""

from __future__ import annotations

import dataclasses
import os
import threading
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Union

from .._atomic import clean_temporaries, is_complete
from .cluster import on_dask
from .local import in_process, in_processes
from .model import Item, Job, Outcome
from .progress import Progress
from .step import size

__all__ = ["run_job"]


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
    >>> from dirinv._job import Job, run_job, tasks
    >>> out = Path(tempfile.mkdtemp())
    >>> job = Job(functools.partial(tasks.features_file, out_dir=out),
    ...           functools.partial(tasks.features_targets, out_dir=out))
    >>> res = run_job(job, dirinv.samples()[:2], workers=1)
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
            emit(Outcome(i, str(p), size(p), error=msg))
            continue
        claimed.update((str(t), str(p)) for t in targets)
        if skip_existing and targets and all(is_complete(t) for t in targets):
            emit(Outcome(i, str(p), size(p), outputs=[str(t) for t in targets], skipped=True))
            continue
        todo.append((i, p))
    if scheduler:
        on_dask(job, todo, scheduler, emit)
    else:
        n = workers if workers is not None else (os.cpu_count() or 1)
        if n < 1:
            raise ValueError(f"`workers` must be at least 1, got {n}.")
        n = min(n, max(len(todo), 1))
        if n == 1:  # here, with this process's dirinv threads (job.threads is per worker)
            in_process(dataclasses.replace(job, threads=0), todo, emit)
        else:
            in_processes(job, todo, n, emit)
    return [results[i] for i in sorted(results)]
