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

Modules, one idea each:

- :mod:`.model`: what a job is and gives (:class:`Job`, :class:`FileResult`,
  :class:`Output`, :class:`Outcome`), and the one-line failure message;
- :mod:`.step`: one file, as a worker handles it (compute, write, fsync);
- :mod:`.progress`: the progress bar;
- :mod:`.local`: the runners on this machine (this process; worker processes, with a
  broken pool restarted and the file that breaks it found);
- :mod:`.cluster`: the runner on a ``dask.distributed`` cluster;
- :mod:`.run`: :func:`run_job`, which plans the files (targets, two inputs writing one
  output, resuming) and picks a runner;
- :mod:`.tasks`: the per-file functions of ``dirinv analyze`` and ``dirinv features``
  (imported on its own: it reads every format, and HumanML3D imports this package).

Examples
--------
>>> import dirinv
>>> from dirinv._job import Job, run_job
>>> from dirinv._job.tasks import analyze_file
>>> [(o.error, o.frames > 0) for o in run_job(Job(analyze_file), dirinv.samples()[:2], workers=1)]
[(None, True), (None, True)]
"""

from __future__ import annotations

from .model import FileResult, Job, Outcome, Output
from .progress import Progress
from .run import run_job
from .step import write_output

__all__ = ["FileResult", "Job", "Outcome", "Output", "Progress", "run_job", "write_output"]
