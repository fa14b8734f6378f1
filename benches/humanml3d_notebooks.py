"""HumanML3D's three notebooks, run from a checkout of EricGuo5513/HumanML3D at run time.

Not a dependency and never copied: the notebooks' code cells are read from the checkout and
executed (they need torch, and the checkout's own ``human_body_prior``). Used by
``benches/bench_humanml3d.py`` (the whole build against theirs) and by
``tests/humanml3d/test_humanml3d_build.py`` (legacy against theirs, where ``HUMANML3D_REPO`` names a
checkout). pandas and tqdm, which the notebooks import, are replaced by two small stand-ins.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import sys
import time
import types
from pathlib import Path
from typing import Any, Dict, Iterator, List

import numpy as np


def cells(repo: Path, notebook: str) -> List[str]:
    """The code cells of one of the checkout's notebooks."""
    nb = json.loads((Path(repo) / notebook).read_text(encoding="utf-8"))
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]


def _cell(repo: Path, notebook: str, start: str) -> str:
    return next(c for c in cells(repo, notebook) if c.lstrip().startswith(start))


class _Index:
    """What the crop loop uses of ``pandas.read_csv``: ``.shape`` and ``.loc[i][column]``."""

    def __init__(self, path: str):
        with open(path, newline="", encoding="utf-8") as f:
            self.rows = list(csv.DictReader(f))
        self.shape = (len(self.rows), 4)
        self.loc = self

    def __getitem__(self, i: int) -> Dict[str, Any]:
        r: Dict[str, Any] = dict(self.rows[i])
        r["start_frame"], r["end_frame"] = int(r["start_frame"]), int(r["end_frame"])
        return r


@contextlib.contextmanager
def _inside(work: Path, repo: Path) -> Iterator[None]:
    old = os.getcwd()
    sys.path.insert(0, str(repo))
    os.chdir(work)
    try:
        yield
    finally:
        os.chdir(old)
        sys.path.remove(str(repo))


def run_notebooks(repo: Path, work: Path) -> Dict[str, float]:
    """Run the notebooks in ``work``, laid out as they expect (``amass_data/``,
    ``body_models/smplh/{male,female}/model.npz``, ``index.csv``; humanact12 rows' files
    already in ``pose_data/``): ``amass_to_pose`` on every AMASS clip, the crop-and-mirror
    loop (``joints/``), ``motion_representation``'s main cell (``HumanML3D/new_joints``,
    ``new_joint_vecs``) and ``mean_variance`` (``HumanML3D/Mean.npy``, ``Std.npy``).

    Returns seconds per stage: ``pose``, ``crop``, ``features``, ``stats``. One torch thread.
    """
    import torch  # optional: only where a checkout is given

    torch.set_num_threads(1)
    if not hasattr(np, "float"):  # their common/quaternion.py uses NumPy < 1.24's alias
        setattr(np, "float", float)  # noqa: B010
    repo, work = Path(repo).resolve(), Path(work).resolve()
    seconds: Dict[str, float] = {}
    with _inside(work, repo):
        from human_body_prior.body_model.body_model import BodyModel

        ns: Dict[str, Any] = {"np": np, "torch": torch, "comp_device": torch.device("cpu")}
        ns["num_betas"] = 10
        for g in ("male", "female"):  # their cell also loads DMPLs, which move no joint
            ns[f"{g}_bm"] = BodyModel(bm_fname=f"./body_models/smplh/{g}/model.npz", num_betas=10)
        exec(_cell(repo, "raw_pose_processing.ipynb", "trans_matrix"), ns)
        t0 = time.perf_counter()
        for src in sorted(Path("amass_data").rglob("*.npz")):
            dst = Path("pose_data", *src.parts[1:]).with_suffix(".npy")
            dst.parent.mkdir(parents=True, exist_ok=True)
            ns["amass_to_pose"]("./" + src.as_posix(), "./" + dst.as_posix())
        seconds["pose"] = time.perf_counter() - t0
        crop: Dict[str, Any] = {"np": np, "tqdm": lambda x: x, "pjoin": os.path.join}
        crop["pd"] = types.SimpleNamespace(read_csv=_Index)
        exec(_cell(repo, "raw_pose_processing.ipynb", "def swap_left_right"), crop)
        exec(_cell(repo, "raw_pose_processing.ipynb", "index_path"), crop)
        os.makedirs("joints", exist_ok=True)
        t0 = time.perf_counter()
        exec(_cell(repo, "raw_pose_processing.ipynb", "for i in tqdm"), crop)
        seconds["crop"] = time.perf_counter() - t0
        mr = cells(repo, "motion_representation.ipynb")
        rep: Dict[str, Any] = {"__name__": "__main__"}
        exec(mr[0].replace("from tqdm import tqdm", "tqdm = lambda x: x"), rep)
        for src in mr:
            if src.startswith(("def uniform_skeleton", "def process_file", "# Recover global")):
                exec(src, rep)
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(None):
            exec(next(c for c in mr if "example_id = " in c), rep)
        seconds["features"] = time.perf_counter() - t0
        stats: Dict[str, Any] = {}
        exec(cells(repo, "cal_mean_variance.ipynb")[0], stats)
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(None):
            stats["mean_variance"]("./HumanML3D/new_joint_vecs/", "./HumanML3D/", 22)
        seconds["stats"] = time.perf_counter() - t0
    return seconds
