"""Benchmark of ``dirinv.humanml3d.features`` (legacy and dim) against HumanML3D's own code.

    python benches/bench_humanml3d.py                      # dirinv only
    python benches/bench_humanml3d.py --humanml3d-repo ~/HumanML3D --json out.json
    python benches/bench_humanml3d.py --quick              # CI smoke test, seconds

Input: the published HumanML3D clip 012314 (../shared/data/humanml3d, 170 frames) when
present, else a synthetic 170-frame clip; also the same clip tiled to 1,700 frames. One
thread (``dirinv.set_num_threads(1)``). ``--humanml3d-repo`` points at a checkout of
https://github.com/EricGuo5513/HumanML3D (not a dependency: it needs torch and scipy): its
``process_file`` is taken from ``motion_representation.ipynb`` and run on the same input,
with its target offsets built from dirinv's target bone lengths. Reported: frames/s of each
(median of repeats), the speed-up over HumanML3D, and the largest difference of the vectors.
"""

from __future__ import annotations

import argparse
import json
import sys
from functools import partial
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import numpy as np
from timing import best_time

import dirinv
from dirinv import humanml3d
from dirinv.humanml3d import _api, _skeleton

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "humanml3d"


def clip() -> np.ndarray:
    path = DATA / "012314_joints.npy"
    if path.is_file():
        return np.asarray(np.load(path), dtype=np.float64)
    rng = np.random.default_rng(0)
    pose = np.zeros((22, 3))
    for j in range(1, 22):
        bone = _skeleton.RAW_OFFSETS[j] * _skeleton.TARGET_LENGTHS[j]
        pose[j] = pose[_skeleton.PARENTS[j]] + bone
    return pose + np.cumsum(rng.normal(scale=0.01, size=(170, 22, 3)), axis=0) + [0, 1, 0]


def _time(fn: Callable[[], Any], repeats: int, min_time: float) -> float:
    """Median seconds per call over ``repeats`` batches of calls lasting ``min_time / 4``."""
    return best_time(fn, min_reps=repeats, max_reps=repeats, batch=min_time / 4, median=True)


def humanml3d_process_file(repo: Path) -> Callable[[np.ndarray], np.ndarray]:
    """HumanML3D's ``process_file`` from its notebook, set up as its ``__main__`` does."""
    import torch  # optional: only with --humanml3d-repo

    torch.set_num_threads(1)  # one core, as dirinv
    sys.path.insert(0, str(repo))
    if not hasattr(np, "float"):  # its common/quaternion.py still uses NumPy < 1.24's alias
        setattr(np, "float", float)  # noqa: B010
    nb = json.loads((repo / "motion_representation.ipynb").read_text())
    cells = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]
    ns: Dict[str, Any] = {}
    exec(cells[0].replace("from tqdm import tqdm", ""), ns)  # imports (tqdm unused here)
    for src in cells:
        if src.startswith("def uniform_skeleton") or src.startswith("def process_file"):
            exec(src, ns)
    ns.update(
        l_idx1=5,
        l_idx2=8,
        fid_r=[8, 11],
        fid_l=[7, 10],
        face_joint_indx=[2, 1, 17, 16],
        r_hip=2,
        l_hip=1,
        joints_num=22,
        n_raw_offsets=torch.from_numpy(ns["t2m_raw_offsets"]),
        kinematic_chain=ns["t2m_kinematic_chain"],
    )
    offsets = _skeleton.RAW_OFFSETS * _skeleton.TARGET_LENGTHS[:, None]
    ns["tgt_offsets"] = torch.from_numpy(offsets).float()
    return lambda joints: ns["process_file"](joints.copy(), 0.002)[0]


def run(quick: bool, repo: Optional[Path] = None) -> List[Dict[str, Any]]:
    dirinv.set_num_threads(1)
    base = clip()
    repeats, min_time = (3, 0.05) if quick else (7, 0.3)
    sizes = {"170": base} if quick else {"170": base, "1700": np.concatenate([base] * 10)}
    theirs = humanml3d_process_file(repo) if repo is not None else None
    rows = []
    for joints in sizes.values():
        t = len(joints)
        row: Dict[str, Any] = {"frames": t}
        for mode in humanml3d.MODES:
            sec = _time(partial(humanml3d.features, joints, mode=mode), repeats, min_time)
            row[f"{mode}_fps"] = t / sec
        numpy_only = partial(_api._features64, joints, "legacy", 0.002, rust=False)
        sec = _time(numpy_only, repeats, min_time)
        row["legacy_numpy_fps"] = t / sec
        if theirs is not None:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sec = _time(partial(theirs, joints), repeats, min_time)
                ref = theirs(joints)
            row["humanml3d_fps"] = t / sec
            row["speedup_legacy"] = row["legacy_fps"] / row["humanml3d_fps"]
            row["speedup_dim"] = row["dim_fps"] / row["humanml3d_fps"]
            row["max_abs_diff"] = float(np.abs(humanml3d.features(joints) - ref).max())
        rows.append(row)
    return rows


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one size, few repeats")
    ap.add_argument("--json", type=Path, metavar="PATH", help="also write the rows as JSON")
    ap.add_argument("--humanml3d-repo", type=Path, metavar="PATH", help="a HumanML3D checkout")
    args = ap.parse_args(argv)
    rows = run(args.quick, args.humanml3d_repo)
    print("frames/s, one thread")
    for r in rows:
        line = (
            f"T={r['frames']:5d}  legacy {r['legacy_fps']:11,.0f}  dim {r['dim_fps']:11,.0f}  "
            f"legacy (NumPy) {r['legacy_numpy_fps']:10,.0f}"
        )
        if "humanml3d_fps" in r:
            goal = "met" if r["speedup_legacy"] >= 100 else "missed"
            line += (
                f"  HumanML3D {r['humanml3d_fps']:9,.0f}  x{r['speedup_legacy']:.0f} legacy "
                f"(goal x100 {goal}), x{r['speedup_dim']:.0f} dim, "
                f"max |diff| {r['max_abs_diff']:.1e}"
            )
        print(line)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
