"""What a corpus job is and gives: :class:`Job` (a per-file function and how its outputs are
written), :class:`FileResult` and :class:`Output` (what the function returns for one file),
:class:`Outcome` (what became of a file), and the one-line message of a failure.

An input is a path, or any picklable ``os.PathLike`` (kept as given, so that it can carry
more than a path: :mod:`dirinv.humanml3d` passes rows of an index); ``str(input)`` names it
in outcomes, errors and progress, ``os.fspath(input)`` is the file whose size is counted.

Examples
--------
>>> from dirinv._job.model import failure_message
>>> failure_message("a.bvh", FileNotFoundError(2, "No such file or directory"))
'a.bvh: no such file or directory'
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np

__all__ = ["FileResult", "Item", "Job", "Outcome", "Output", "failure_message"]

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
        worker's thread pool (:func:`dirinv._job.cluster.run_one_on_dask`).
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
