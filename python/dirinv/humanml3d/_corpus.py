"""The build job: :func:`build` runs one task per row of the index on the corpus job
(:mod:`dirinv._job`) for either representation, HumanML3D's 263 (the rules:
:mod:`dirinv.humanml3d._build`) or MotionStreamer's 272 (:mod:`dirinv.humanml3d._build272`),
then merges Mean/Std from per-file moments in name order, so the bytes do not depend on the
number of workers."""

from __future__ import annotations

import dataclasses
import functools
import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .._atomic import is_complete
from .._job import Job, Outcome, Output, Progress, run_job, write_output
from ..motion import PathLike
from ._build import (
    FOLDERS,
    TARGET_CLIP,
    IndexRow,
    _moments,
    mean_std,
    read_index,
    row_file,
    row_joints,
    row_targets,
    target_lengths_of,
)
from ._build272 import FOLDER272, row_file272, row_targets272
from ._rep272 import LAYOUT272
from ._skeleton import TARGET_LENGTHS

__all__ = ["BuildResult", "build"]


@dataclasses.dataclass(frozen=True)
class BuildResult:
    """What :func:`build` did.

    Attributes
    ----------
    out : Path
        The HumanML3D folder.
    outcomes : list of Outcome
        One per index row, in index order (``error`` set for rows that failed, ``skipped``
        for rows left out by ``skip_existing``).
    mean, std : ndarray, shape (263,), float32, or None
        The statistics written as ``Mean.npy`` and ``Std.npy`` (None if no row succeeded).
    target_lengths : ndarray, shape (22,)
        The target skeleton's bone lengths used.
    """

    out: Path
    outcomes: List[Outcome]
    mean: Optional[np.ndarray]
    std: Optional[np.ndarray]
    target_lengths: np.ndarray

    @property
    def errors(self) -> List[str]:
        """One line per failed row: the row of index.csv and the reason."""
        return [o.error for o in self.outcomes if o.error is not None]

    @property
    def frames(self) -> int:
        """Feature vectors written by this run (mirrors included)."""
        return sum(o.frames for o in self.outcomes)


def _target_lengths(rows: Sequence[IndexRow], out: Path, model: PathLike, mode: str,
                    skip_existing: bool) -> np.ndarray:  # fmt: skip
    row = next((r for r in rows if Path(r.new_name).stem == TARGET_CLIP), None)
    if row is None:
        return np.array(TARGET_LENGTHS)
    done = out / "joints" / f"{TARGET_CLIP}.npy"
    if skip_existing and is_complete(done):
        return target_lengths_of(np.load(done))
    try:
        return target_lengths_of(row_joints(row, model=model, mode=mode))
    except Exception as e:
        raise ValueError(f"{row}: the target skeleton comes from clip {TARGET_CLIP}, which "
                         f"cannot be read: {e}") from e  # fmt: skip


def _stored_moments(paths: Sequence[Path]) -> List[Tuple[int, np.ndarray, np.ndarray]]:
    return [_moments(np.load(p, allow_pickle=False)) for p in paths]


def build(
    amass: PathLike,
    index: PathLike,
    model: PathLike,
    out: PathLike,
    *,
    humanact12: Optional[PathLike] = None,
    mode: str = "legacy",
    rep: Union[int, str] = 263,
    workers: Optional[int] = None,
    scheduler: Optional[str] = None,
    skip_existing: bool = False,
    sync: bool = True,
    progress: Union[bool, Progress, None] = None,
    on_outcome: Optional[Callable[[Outcome], None]] = None,
) -> BuildResult:
    """The HumanML3D folder from AMASS and HumanML3D's ``index.csv``, in one call.

    Writes ``OUT/joints/``, ``OUT/new_joints/``, ``OUT/new_joint_vecs/`` (each clip
    ``NEW_NAME`` and its mirror ``M NEW_NAME``), ``OUT/Mean.npy`` and ``OUT/Std.npy``, the
    folder HumanML3D's loaders read. ``mode="legacy"`` is HumanML3D's three notebooks, quirks
    included; ``mode="dim"`` the same layout with the motion-direction yaw, exact 20-fps
    resampling and gender-true body models (the rules: :mod:`dirinv.humanml3d._build`).

    Parameters
    ----------
    amass : str or Path
        The AMASS folder: row ``./pose_data/X/NAME_poses.npy`` is read from
        ``AMASS/X/NAME_poses.npz``.
    index : str or Path
        HumanML3D's ``index.csv`` (``source_path,start_frame,end_frame,new_name``).
    model : str or Path
        A folder with ``male/model.npz`` and ``female/model.npz`` (SMPL-H, as HumanML3D lays
        them out), and ``neutral/model.npz`` for neutral clips in ``mode="dim"``.
    out : str or Path
        The HumanML3D folder to write (created).
    humanact12 : str or Path, optional
        The humanact12 joints folder (rows ``./pose_data/humanact12/...``); without it
        those rows fail, each with its reason.
    mode : {"legacy", "dim"}
    rep : {263, 272}
        263: HumanML3D's vectors (the folders above). 272: MotionStreamer's HumanML3D-272,
        ``OUT/Representation_272/`` (float64 (T, 272) per clip and mirror) and its own
        float64 ``Mean.npy``/``Std.npy``, from an index at 30 fps (UniMoCap's), joints from
        ``model/neutral/model.npz`` (theirs: SMPL-X neutral); the rules:
        :mod:`dirinv.humanml3d._build272`.
    workers : int, optional
        Worker processes (default every core); the bytes written do not depend on it.
    scheduler : str, optional
        A ``dask.distributed`` scheduler address (workers must see the same paths).
    skip_existing : bool
        Leave out rows whose six files are whole (resumes a killed build; every write is
        atomic). Their vectors still enter Mean/Std.
    sync : bool
        fsync every file before its row is reported (the corpus job's default). False is
        faster where fsync is slow (six files a row): a killed build still leaves only whole
        files, but a power cut can leave a name without its data, which ``skip_existing``
        sees and redoes.
    progress : bool or Progress, optional
        A progress line on stderr (default: when stderr is a terminal).
    on_outcome : callable, optional
        Called with each row's :class:`~dirinv._job.Outcome` as it finishes.

    Returns
    -------
    BuildResult
        The outcome of every row (failures name their row of index.csv and the reason),
        Mean and Std, the target bone lengths.

    Raises
    ------
    ValueError
        A bad ``mode``, an index without HumanML3D's columns, a clip 000021 that cannot be
        read (it sets the target skeleton). Bad rows do not raise: they are in ``errors``.

    Examples
    --------
    >>> import tempfile, os
    >>> from dirinv import humanml3d
    >>> d = tempfile.mkdtemp()
    >>> with open(os.path.join(d, "index.csv"), "w") as f:
    ...     _ = f.write("source_path,start_frame,end_frame,new_name\\n"
    ...                 "./pose_data/KIT/3/gone_poses.npy,0,10,000000.npy\\n")
    >>> res = humanml3d.build(d, os.path.join(d, "index.csv"), d, os.path.join(d, "H"),
    ...                       workers=1, progress=False)
    >>> res.errors[0].split(": ", 1)[0].endswith("index.csv line 2 (000000.npy)")
    True
    """
    if mode not in ("legacy", "dim"):
        raise ValueError(f"`mode` must be 'legacy' or 'dim', got {mode!r}")
    if str(rep) not in ("263", "272"):
        raise ValueError(f"`rep` must be 263 or 272, got {rep!r}")
    is272 = str(rep) == "272"
    out_dir = Path(out)
    rows = read_index(index, amass, humanact12)
    folders = (FOLDER272,) if is272 else FOLDERS
    for d in folders:
        (out_dir / d).mkdir(parents=True, exist_ok=True)
    if is272:
        lengths = np.zeros(0)
        targets = functools.partial(row_targets272, out=out_dir)
        compute = functools.partial(row_file272, out=out_dir, model=Path(model), mode=mode)
    else:
        lengths = _target_lengths(rows, out_dir, model, mode, skip_existing)
        options: Dict[str, Any] = dict(out=out_dir, model=Path(model), mode=mode,
                                       lengths=tuple(float(x) for x in lengths))  # fmt: skip
        targets = functools.partial(row_targets, out=out_dir)
        compute = functools.partial(row_file, **options)
    job = Job(compute, targets, sync=sync, clean=[out_dir / d for d in folders])
    if not isinstance(progress, Progress):
        sizes = sum(os.stat(r).st_size for r in rows if os.path.isfile(r))
        enabled = None if progress is None else bool(progress)
        label = f"humanml3d{'-272' if is272 else ''} {mode}"
        progress = Progress(len(rows), label, enabled, total_bytes=sizes)
    outcomes = run_job(job, rows, workers=workers, scheduler=scheduler,
                       skip_existing=skip_existing, progress=progress,
                       on_outcome=on_outcome)  # fmt: skip
    named: List[Tuple[str, Tuple[int, np.ndarray, np.ndarray]]] = []
    for row, o in zip(rows, outcomes):
        if o.error is not None:
            continue
        vec_paths = targets(row)[:] if is272 else targets(row)[4:]
        got = o.row["moments"] if o.row is not None else _stored_moments(vec_paths)
        named.extend(zip((p.name for p in vec_paths), got))
    named.sort(key=lambda t: t[0])
    mean = std = None
    if named:
        if is272:
            mean, std = mean_std([m for _, m in named], LAYOUT272, np.float64)
        else:
            mean, std = mean_std([m for _, m in named])
        write_output(Output(out_dir / "Mean.npy", mean), sync=sync)
        write_output(Output(out_dir / "Std.npy", std), sync=sync)
    return BuildResult(out_dir, outcomes, mean, std, np.asarray(lengths))
