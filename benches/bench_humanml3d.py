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

Rows: ``features`` at 40, 200 and 1,000 frames (cut from, or tiled from, the clip), and
``build``: the whole ``dirinv.humanml3d.build`` (legacy, one worker) of a synthetic AMASS corpus
made for the first 200 AMASS rows of HumanML3D's real index.csv (their paths, trims and frame
ranges; ``--quick``: 24 rows) without fsync, as their notebooks write (and its time with
the default fsync of every file), with frames/s per stage (AMASS read and body-model FK,
features of a clip and its mirror, writing the six files of a row without fsync), the
projection of the full build (the index's 13,425 AMASS rows, 1.98 M frames, twice with the
mirrors; humanact12's rows left out) on 1 and 16 cores (16: the one-core rate times 16, the
job being one independent task per row), and with a checkout (``--humanml3d-repo`` or
``HUMANML3D_REPO``) their three notebooks run on the same corpus (``humanml3d_notebooks``).
HumanML3D-272 rows (:func:`rep272_rows`): ``features272`` and its decoders, their shipped
example with ``MOTIONSTREAMER_272_REPO``, and ``build(rep=272)`` of the same kind of corpus.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from functools import partial
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import numpy as np
from timing import best_time

import dirinv
from dirinv import humanml3d
from dirinv.humanml3d import _reference, _skeleton

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("DIRINV_SHARED") or HERE.parent / ".." / "shared") / "data" / "humanml3d"
#: The full build's size, from HumanML3D's index.csv: AMASS rows and their 20-fps frames.
FULL_ROWS, FULL_FRAMES = 13_425, 1_983_213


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


def _cut(base: np.ndarray, frames: int) -> np.ndarray:
    return np.concatenate([base] * (frames // len(base) + 1))[:frames]


def run(quick: bool, repo: Optional[Path] = None) -> List[Dict[str, Any]]:
    if repo is None and os.environ.get("HUMANML3D_REPO"):
        repo = Path(os.environ["HUMANML3D_REPO"])
    dirinv.set_num_threads(1)
    try:
        return feature_rows(quick, repo) + build_rows(quick, repo) + rep272_rows(quick)
    finally:
        dirinv.set_num_threads(0)


def feature_rows(quick: bool, repo: Optional[Path]) -> List[Dict[str, Any]]:
    base = clip()
    repeats, min_time = (3, 0.05) if quick else (7, 0.3)
    sizes = [200] if quick else [40, 200, 1000]
    theirs = humanml3d_process_file(repo) if repo is not None else None
    rows = []
    for joints in (_cut(base, n) for n in sizes):
        t = len(joints)
        row: Dict[str, Any] = {"row": "features", "frames": t}
        for mode in humanml3d.MODES:
            sec = _time(partial(humanml3d.features, joints, mode=mode), repeats, min_time)
            row[f"{mode}_fps"] = t / sec
        numpy_only = partial(_reference.features64, joints, "legacy", 0.002)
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


def _index_rows(n: int) -> List[tuple]:
    """The first ``n`` AMASS rows of HumanML3D's index.csv (a synthetic stand-in without it)."""
    import csv

    path = DATA / "index.csv"
    if not path.is_file():
        return [(f"./pose_data/KIT/{i}/clip_poses.npy", 0, 150, f"{i:06d}.npy") for i in range(n)]
    with open(path, newline="", encoding="utf-8") as f:
        real = [r for r in csv.DictReader(f) if "humanact12" not in r["source_path"]]
    return [(r["source_path"], r["start_frame"], r["end_frame"], r["new_name"]) for r in real[:n]]


def build_rows(quick: bool, repo: Optional[Path]) -> List[Dict[str, Any]]:
    sys.path.insert(0, str(HERE.parent / "tests"))
    from amass_synthetic import write_humanml3d_corpus

    from dirinv._job import write_output
    from dirinv.humanml3d import _build

    n = 24 if quick else 200
    with tempfile.TemporaryDirectory(prefix="dirinv-hml3d-") as tmp:
        work = Path(tmp)
        index = write_humanml3d_corpus(work, _index_rows(n))
        amass, model = work / "amass_data", work / "body_models" / "smplh"
        rows = _build.read_index(index, amass)
        t0 = time.perf_counter()
        joints = [_build.row_joints(r, model=model) for r in rows]
        t_read = time.perf_counter() - t0
        frames = sum(len(j) for j in joints)
        t0 = time.perf_counter()
        for j in joints:
            humanml3d.features(j[:, :22])
            humanml3d.features(_build.swap_left_right(j)[:, :22])
        t_feat = time.perf_counter() - t0
        done = [_build.row_file(r, out=work / "W", model=model) for r in rows]
        t0 = time.perf_counter()
        for d in done:
            for o in d.outputs:
                write_output(o, sync=False)
        t_write = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = humanml3d.build(amass, index, model, work / "S", workers=1, progress=False)
        t_synced = time.perf_counter() - t0
        t0 = time.perf_counter()  # as their notebooks write: np.save, no fsync
        res = humanml3d.build(amass, index, model, work / "H", workers=1, progress=False,
                              sync=False)  # fmt: skip
        t_build = time.perf_counter() - t0
        assert not res.errors, res.errors[:3]
        vectors = res.frames
        row: Dict[str, Any] = {
            "row": "build", "mode": "legacy", "clips": len(rows), "frames": frames,
            "vectors": vectors, "seconds": t_build, "synced_seconds": t_synced,
            "read_fk_fps": frames / t_read,
            "features_fps": 2 * frames / t_feat,
            "write_fps": 2 * frames / t_write,
            "build_fps": frames / t_build,
        }  # fmt: skip
        one_core = FULL_FRAMES / row["build_fps"]
        row["projected_full_1_core_s"] = one_core
        row["projected_full_16_cores_s"] = one_core / 16
        if repo is not None:
            import warnings

            from humanml3d_notebooks import run_notebooks

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                theirs = run_notebooks(repo, work)
            total = sum(theirs.values())
            row.update({f"theirs_{k}_s": v for k, v in theirs.items()})
            row["theirs_seconds"] = total
            row["speedup"] = total / t_build
            row["theirs_projected_full_1_core_s"] = total * FULL_FRAMES / frames
            ours = np.load(work / "H" / "Std.npy")
            row["agree"] = bool(np.allclose(ours, np.load(work / "HumanML3D" / "Std.npy"),
                                            rtol=1e-4, atol=1e-5))  # fmt: skip
    return [row]


def _walk272(T: int, bm: Any) -> tuple:
    """A turning, swinging SMPL clip (poses (T, 22, 3), Y-up) and its joints."""
    a = np.linspace(0, 1, T)
    rng = np.random.default_rng(0)
    poses = np.zeros((T, 22, 3))
    poses[:, 0, 1] = 1.5 * a
    poses[:, 1:] = 0.3 * np.sin(a[:, None, None] * rng.uniform(2, 9, (1, 21, 3)) * T / 40)
    full = np.zeros((T, bm.pose_width))
    full[:, :66] = poses.reshape(T, 66)
    trans = np.stack([np.sin(2 * a), 0.9 + 0 * a, 2 * a], -1)
    return poses, bm.joints(full, trans)[:, :22]


def rep272_rows(quick: bool) -> List[Dict[str, Any]]:
    """HumanML3D-272: features272 (legacy, dim) and both decoders at 40, 200 and 1,000
    frames of a synthetic SMPL-X clip; their shipped example (``MOTIONSTREAMER_272_REPO``,
    a checkout of Li-xingXiao/272-dim-Motion-Representation) against their output; the whole
    ``build(rep=272)`` of a synthetic corpus made for HumanML3D's first index rows."""
    sys.path.insert(0, str(HERE.parent / "tests"))
    from amass_synthetic import write_body_model, write_humanml3d_corpus

    from dirinv.humanml3d import _build, _build272
    from dirinv.io.body_model import load_body_model

    repeats, min_time = (3, 0.05) if quick else (7, 0.3)
    rows: List[Dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="dirinv-hml272-") as tmp:
        work = Path(tmp)
        bm = load_body_model(write_body_model(work / "neutral.npz", 55, seed=9))
        for t in [200] if quick else [40, 200, 1000]:
            poses, joints = _walk272(t, bm)
            row: Dict[str, Any] = {"row": "features272", "frames": t}
            for mode in humanml3d.MODES:
                enc = partial(humanml3d.features272, joints, poses, mode=mode)
                row[f"{mode}_fps"] = t / _time(enc, repeats, min_time)
            vecs = humanml3d.features272(joints, poses)
            row["recover_fps"] = t / _time(partial(humanml3d.recover272, vecs), repeats, min_time)
            smpl = partial(humanml3d.recover272_smpl, vecs)
            row["recover_smpl_fps"] = t / _time(smpl, repeats, min_time)
            rows.append(row)
        checkout = os.environ.get("MOTIONSTREAMER_272_REPO")
        out = Path(checkout or ".") / "output"
        if checkout and (out / "Representation_272" / "000000.npy").is_file():
            j = np.load(out / "smpl_85_face_z_transform_joints" / "000000.npy")[:, :22]
            p = np.load(out / "smpl_85_face_z_transform" / "000000.npy")[:, :66]
            theirs = np.load(out / "Representation_272" / "000000.npy")
            sec = _time(partial(humanml3d.features272, j, p), repeats, min_time)
            diff = float(np.abs(humanml3d.features272(j, p) - theirs).max())
            rows.append({"row": "features272_example", "frames": len(j), "legacy_fps":
                         len(j) / sec, "max_abs_diff": diff, "agree": diff < 2e-6})  # fmt: skip
        n = 24 if quick else 200
        index = write_humanml3d_corpus(work, _index_rows(n))
        amass, model = work / "amass_data", work / "body_models" / "smplh"
        (model / "neutral").mkdir(parents=True, exist_ok=True)
        write_body_model(model / "neutral" / "model.npz", 55, seed=9)
        idx = _build.read_index(index, amass)
        t0 = time.perf_counter()
        params = [_build272.row_smpl(r, "legacy") for r in idx]
        t_read = time.perf_counter() - t0
        frames = sum(len(p) for p, _, _ in params)
        t0 = time.perf_counter()
        for _ in range(2):  # a clip and its mirror
            for r in idx:
                _build272.row_file272(r, out=work / "W", model=model)
        t_rows = (time.perf_counter() - t0) / 2
        t0 = time.perf_counter()
        res = humanml3d.build(amass, index, model, work / "H272", rep=272, workers=1,
                              progress=False, sync=False)  # fmt: skip
        t_build = time.perf_counter() - t0
        assert not res.errors, res.errors[:3]
        full = FULL_FRAMES * 30 / 20  # the same clips at 30 fps
        one_core = full / (frames / t_build)
        rows.append({
            "row": "build272", "mode": "legacy", "clips": len(idx), "frames": frames,
            "vectors": res.frames, "seconds": t_build, "read_fps": frames / t_read,
            "fk_features_fps": 2 * frames / t_rows, "build_fps": frames / t_build,
            "projected_full_1_core_s": one_core, "projected_full_16_cores_s": one_core / 16,
        })  # fmt: skip
    return rows


def _print272(r: Dict[str, Any]) -> None:
    if r["row"] == "features272":
        print(f"272  T={r['frames']:5d}  legacy {r['legacy_fps']:11,.0f}  dim {r['dim_fps']:11,.0f}"
              f"  recover {r['recover_fps']:11,.0f}  recover_smpl "
              f"{r['recover_smpl_fps']:10,.0f}")  # fmt: skip
    elif r["row"] == "features272_example":
        print(f"272  their example ({r['frames']} frames): legacy {r['legacy_fps']:,.0f} "
              f"frames/s, max |diff| {r['max_abs_diff']:.1e}")  # fmt: skip
    else:
        print(f"build --rep 272 of {r['clips']} clips ({r['frames']} frames at 30 fps, "
              f"{r['vectors']} vectors with mirrors): {r['seconds']:.2f} s, "
              f"{r['build_fps']:,.0f} frames/s; stages: read {r['read_fps']:,.0f}, FK + features "
              f"{r['fk_features_fps']:,.0f} frames/s; full build projected "
              f"{r['projected_full_1_core_s'] / 60:.1f} min on 1 core, "
              f"{r['projected_full_16_cores_s']:.0f} s on 16")  # fmt: skip


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one size, few repeats")
    ap.add_argument("--json", type=Path, metavar="PATH", help="also write the rows as JSON")
    ap.add_argument("--humanml3d-repo", type=Path, metavar="PATH", help="a HumanML3D checkout")
    args = ap.parse_args(argv)
    rows = run(args.quick, args.humanml3d_repo)
    print("frames/s, one thread")
    for r in rows:
        if r["row"].startswith(("features272", "build272")):
            _print272(r)
            continue
        if r["row"] == "build":
            print(
                f"build of {r['clips']} clips ({r['frames']} frames, {r['vectors']} vectors with "
                f"mirrors): {r['seconds']:.2f} s ({r['synced_seconds']:.2f} s with fsync), "
                f"{r['build_fps']:,.0f} frames/s; stages: read+FK "
                f"{r['read_fk_fps']:,.0f}, features {r['features_fps']:,.0f}, write "
                f"{r['write_fps']:,.0f} frames/s; full build projected "
                f"{r['projected_full_1_core_s'] / 60:.1f} min on 1 core, "
                f"{r['projected_full_16_cores_s']:.0f} s on 16"
            )
            if "speedup" in r:
                print(
                    f"  their notebooks: {r['theirs_seconds']:.1f} s (pose "
                    f"{r['theirs_pose_s']:.1f}, crop {r['theirs_crop_s']:.1f}, features "
                    f"{r['theirs_features_s']:.1f}, stats {r['theirs_stats_s']:.1f}); x"
                    f"{r['speedup']:.0f}; theirs projected "
                    f"{r['theirs_projected_full_1_core_s'] / 3600:.1f} h on 1 core"
                )
            continue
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
