"""The study's command line: prepare the experiments, train and evaluate every model, report.

    python -m studies.learning [--quick] [--data [SET=]PATH ...] [--json PATH]
                               [--figures DIR] [--doc docs/study.md] [--workers N]

An *experiment* is one (rig group, split, feature set); a *job* one (experiment, seed). The
main process prepares every experiment (features, normalisation, reference poses,
thresholds, synthesis seeds) for the report; the jobs run in ``--workers`` *spawned* processes
(torch with one thread each), which load the clips once and prepare the experiment of each job
they take, since dirinv's thread pool does not survive a fork. A job returns JSON rows, curves
and one synthesis for the filmstrips.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import os
import platform
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import data as D
from . import metrics as M
from . import model as N

Array = np.ndarray
REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("DIRINV_SHARED") or REPO / ".." / "shared") / "data"


def default_data(shared: Path = SHARED) -> List[str]:
    """The corpus's dance and rotational folders, and the rotational clips of ../shared/data
    (the BVH ones are the same bytes as corpus files and are dropped as duplicates)."""
    return [
        f"dance={shared / 'corpus' / 'dance'}",
        f"rotational={shared / 'corpus' / 'rotational'}",
        f"rotational={shared / 'deepmimic' / 'humanoid3d_crawl.txt'}",
        f"rotational={shared / 'deepmimic' / 'humanoid3d_getup_faceup.txt'}",
        f"rotational={shared / 'deepmimic' / 'humanoid3d_backflip.txt'}",
        f"rotational={shared / 'bvh' / 'mass_backflip.bvh'}",
        f"rotational={shared / 'bvh' / 'cmu_90_28_breakdance.bvh'}",
    ]


#: Feature sets compared per set; a set not listed compares all three.
COMPARE = {"dance": ("gf", "dif", "dim"), "rotational": ("dif", "dim", "gf")}
#: Rig groups of the default data shorter than this (seconds) are left out, per set (budget:
#: the full run must finish in 30 minutes on a shared 2-core machine). dance keeps acRNN's rig
#: (710 s) and the CMU conversion rig (105 s), not SFU (74 s), Bandai (70 s) and MASS (3 s);
#: rotational leaves out MASS's 1.7 s backflip (a one-clip rig: 1.3 s to train on).
MIN_SECONDS = {"dance": 100.0, "rotational": 5.0}


@dataclasses.dataclass
class Settings:
    """Everything besides the training recipe that sizes a run."""

    seeds: int = 3
    synth_s: float = 10.0
    synth_seeds: int = 6
    rollout_k: int = 30
    rollout_starts: int = 3
    max_reference: int = 6000
    max_clips: Optional[int] = None
    max_groups: Optional[int] = None


@dataclasses.dataclass
class Experiment:
    """One (group, split, feature set): its rows and everything its jobs evaluate against."""

    key: str
    group: D.Group
    split: D.Split
    kind: str
    z: Array  # (N, D) normalised rows: every clip, then the turned held-out clips
    mean: Array
    std: Array
    pose_cols: Array
    train_ranges: List[Tuple[int, int]]
    tests: List[Tuple[str, str, D.Rows, int, int, int]]  # (split, clip, rows, offset, a, b)
    reference: Array
    threshold: float
    data_stats: Tuple[float, float, float]
    synth_starts: List[Tuple[str, str, D.Rows, int, int]]  # (split, clip, rows, offset, row)


EXPERIMENTS: Dict[str, Experiment] = {}


# ---------------------------------------------------------------------------- preparation
def descriptors(r: D.Rows, frames: slice, direction: Sequence[float], up: str) -> Array:
    """Pose descriptors of a clip's true frames."""
    t = r.truth
    return M.pose_descriptor(t.global_positions[frames], t.global_quat[frames, 0], direction, up)


def prepare(group: D.Group, split: D.Split, kinds: Sequence[str], st: Settings) -> List[str]:
    """Build the experiments of one (group, split), one per feature set; return their keys."""
    clips = group.clips
    up = clips[0].motion.up
    test_clips = sorted({i for i, _, _ in split.test})
    headings = dict(zip(test_clips, D.random_headings(len(test_clips), seed=len(test_clips))))
    turned = {i: D.turn(clips[i].motion, headings[i][0], headings[i][1]) for i in test_clips}
    keys = []
    for kind in kinds:
        rows = [D.feature_rows(c.motion, kind, group.direction) for c in clips]
        trows = {i: D.feature_rows(turned[i], kind, group.direction) for i in test_clips}
        blocks = [r.rows for r in rows] + [trows[i].rows for i in test_clips]
        offsets = np.cumsum([0] + [b.shape[0] for b in blocks])
        allrows = np.concatenate(blocks)
        toff = {i: int(offsets[len(rows) + n]) for n, i in enumerate(test_clips)}
        # frames [a, b) of a clip hold rows [a, b - 1) (row r: frame r -> r + 1)
        train_ranges = [(int(offsets[i]) + a, int(offsets[i]) + b - 1) for i, a, b in split.train]
        tr = np.concatenate([allrows[a:b] for a, b in train_ranges])
        mean = tr.mean(axis=0)
        std = tr.std(axis=0)
        pos = std[std > 0]
        std = np.maximum(std, 0.01 * float(np.median(pos)) if pos.size else 1.0)
        z = (allrows - mean) / std
        tests = []
        for i, a, b in split.test:
            tests.append((split.name, clips[i].name, rows[i], int(offsets[i]), a, b - 1))
            tests.append((split.name + "+heading", clips[i].name, trows[i], toff[i], a, b - 1))
        # reference poses: the training frames; threshold: real held-out frames' distances
        ref = np.concatenate(
            [descriptors(rows[i], slice(a, b), group.direction, up) for i, a, b in split.train]
        )
        ref = ref[:: max(1, ref.shape[0] // st.max_reference)]
        held = [descriptors(rows[i], slice(a, b), group.direction, up) for i, a, b in split.test]
        held_d = np.concatenate(held)
        hd = held_d[:: max(1, held_d.shape[0] // 3000)]
        threshold = float(np.percentile(M.nearest_distance(hd, ref), 99))
        speed = float(np.mean(np.concatenate([M.pose_speed(h, D.FPS) for h in held])))
        uax = 1 if up == "y" else 2
        hax = [k for k in range(3) if k != uax]
        heights, rspeeds = [], []
        for i, a, b in split.test:
            root = rows[i].truth.global_positions[a:b, 0]
            heights.append(root[:, uax])
            rspeeds.append(np.linalg.norm(np.diff(root[:, hax], axis=0), axis=-1) * D.FPS)
        stats = (
            speed,
            float(np.concatenate(heights).mean()),
            float(np.concatenate(rspeeds).mean()),
        )
        # synthesis seeds: spread over the held-out ranges, each after a warm-up
        starts: List[Tuple[int, int]] = []
        per = max(1, int(np.ceil(st.synth_seeds / len(split.test))))
        for i, a, b in split.test:
            lo, hi = a + N.Config.warmup + 1, b - 2
            if hi <= lo:
                continue
            for s in np.linspace(lo, hi, per + 2)[1:-1]:
                starts.append((i, int(s)))
        starts = starts[:: max(1, len(starts) // st.synth_seeds)][: st.synth_seeds]
        synth = []
        for i, s in starts:
            synth.append((split.name, clips[i].name, rows[i], int(offsets[i]), s))
            synth.append((split.name + "+heading", clips[i].name, trows[i], toff[i], s))
        key = f"{group.name}|{split.name}|{kind}"
        EXPERIMENTS[key] = Experiment(
            key,
            group,
            split,
            kind,
            z.astype(np.float32),
            mean,
            std,
            rows[0].pose_cols,
            train_ranges,
            tests,
            ref,
            threshold,
            stats,
            synth,
        )
        keys.append(key)
    return keys


def select_groups(
    clips: Sequence[D.Clip], st: Settings, default_data: bool, log: Any = None
) -> List[D.Group]:
    """The rig groups the run trains on (budget rules: ``MIN_SECONDS`` for the default data,
    ``max_groups`` and ``max_clips``), each with its DIM direction."""
    groups: List[D.Group] = []
    for g in D.rig_groups(clips):
        secs = sum(c.frames for c in g.clips) / D.FPS
        n_set = sum(1 for h in groups if h.set == g.set)
        floor = MIN_SECONDS.get(g.set, 0.0) if default_data else 0.0
        if secs < floor or (st.max_groups is not None and n_set >= st.max_groups):
            if log:
                log(f"  left out {g.name}: {len(g.clips)} clips, {secs:.0f} s (budget)")
            continue
        if st.max_clips is not None:
            g.clips = g.clips[: st.max_clips]
        g.direction, g.dim_is_dif = D.group_direction(g)
        groups.append(g)
    return groups


def kinds_of(g: D.Group, compare: Dict[str, Tuple[str, ...]]) -> List[str]:
    """The feature sets trained on a group (DIM left out where it equals DIF)."""
    return [k for k in compare.get(g.set, D.KINDS) if not (k == "dim" and g.dim_is_dif)]


#: In a worker process: the groups, from ``_init_worker``.
_GROUPS: List[D.Group] = []


def _init_worker(items: List[str], st_d: Dict[str, Any], default_data: bool) -> None:
    """Worker start (spawned: dirinv's thread pool does not survive a fork): load the clips
    and groups once; the experiments are prepared on demand by :func:`ensure`."""
    import torch  # optional dependency: the study's models need it

    torch.set_num_threads(1)
    clips, _ = D.load_sets(items)
    _GROUPS[:] = select_groups(clips, Settings(**st_d), default_data)


def ensure(key: str, st: Settings) -> Experiment:
    """The experiment ``key``, prepared in this process if it is not there yet (a worker keeps
    one (group, split) at a time)."""
    if key not in EXPERIMENTS:
        group, split, kind = key.split("|")
        EXPERIMENTS.clear()
        g = next(g for g in _GROUPS if g.name == group)
        sp = next(s for s in D.splits_of(g) if s.name == split)
        prepare(g, sp, [kind], st)
    return EXPERIMENTS[key]


# ---------------------------------------------------------------------------- one job
def pose_error(e: Experiment, pred_z: Array, true_z: Array) -> Array:
    """Per row, the mean joint error (m) of the root-relative joint positions."""
    c = e.pose_cols
    d = (pred_z[:, c] - true_z[:, c]) * e.std[c]
    return np.asarray(np.linalg.norm(d.reshape(d.shape[0], -1, 3), axis=-1).mean(axis=1))


def score(e: Experiment, r: D.Rows, P: Array, root_quat: Array) -> Tuple[Any, Any]:
    """:func:`metrics.synthesis_metrics` of one sequence (positions ``P``, root orientations)
    against the experiment's reference poses, threshold and data statistics."""
    up = e.group.clips[0].motion.up
    desc = M.pose_descriptor(P, root_quat, e.group.direction, up)
    return M.synthesis_metrics(
        desc,
        P,
        D.FPS,
        reference=e.reference,
        threshold=e.threshold,
        data_speed=e.data_stats[0],
        data_height=e.data_stats[1],
        data_root_speed=e.data_stats[2],
        parents=r.parents,
        offsets=r.offsets,
        up_axis=1 if up == "y" else 2,
    )


def run_job(job: Tuple[str, int, Dict[str, Any], Dict[str, Any]]) -> Dict[str, Any]:
    """Train one model and evaluate it; returns ``{"rows", "curves", "film"}``."""
    import torch  # optional dependency: the study's models need it

    key, seed, cfg_d, st_d = job
    cfg = N.Config(**cfg_d)
    st = Settings(**st_d)
    torch.set_num_threads(1)
    e = ensure(key, st)
    t0 = time.perf_counter()
    net = N.make_net(e.z.shape[1], cfg, seed)
    val = [(o + a, o + b) for s, _, _, o, a, b in e.tests if "+" not in s]

    def val_error(preds: List[Array]) -> float:
        errs = [pose_error(e, p, e.z[a + 1 : b]) for p, (a, b) in zip(preds, val)]
        return float(np.concatenate(errs).mean())

    curve = N.train(net, e.z, e.train_ranges, val, val_error, cfg, seed)
    train_s = time.perf_counter() - t0
    base = {"set": e.group.set, "group": e.group.name, "features": e.kind, "seed": seed}
    rows: List[Dict[str, Any]] = []

    def add(split: str, clip: str, metric: str, value: float) -> None:
        rows.append({**base, "split": split, "clip": clip, "metric": metric, "value": value})

    unnorm = lambda zz: zz * e.std + e.mean  # noqa: E731
    import torch as _t  # optional dependency (already imported above)

    zt = _t.tensor(e.z)
    per_split: Dict[str, Dict[str, List[float]]] = {}
    for split, clip, r, off, a, b in e.tests:
        (pred,) = N.teacher_forced(net, zt, [(off + a, off + b)])
        err = pose_error(e, pred, e.z[off + a + 1 : off + b])
        add(split, clip, "next_pose_m", float(err.mean()))
        per_split.setdefault(split, {}).setdefault("next_pose_m", []).extend(err.tolist())
        k, w = st.rollout_k, cfg.warmup
        lo, hi = a + w, b - k
        if hi >= lo:
            t0s = np.unique(np.linspace(lo, hi, st.rollout_starts).round().astype(int))
            seq = unnorm(N.rollout(net, e.z, off + t0s, k, w))
            errs = []
            for t, s in zip(t0s, seq):
                g = D.decode(r, int(t), s).global_positions[1:]
                truth = r.truth.global_positions[t + 1 : t + k + 1]
                errs.append(float(np.linalg.norm(g - truth, axis=-1).mean()))
            add(split, clip, f"rollout_{k}_m", float(np.mean(errs)))
            per_split[split].setdefault(f"rollout_{k}_m", []).extend(errs)
    for split, ms in per_split.items():
        for metric, vals in ms.items():
            add(split, "all", metric, float(np.mean(vals)))
    add("clip" if e.split.name == "clip" else "time", "all", "train_seconds", train_s)
    curves = [
        {
            **base,
            "split": e.split.name,
            "curve": "val_next_pose_m",
            "x": [c[0] for c in curve],
            "y": [c[1] for c in curve],
        }
    ]
    # long synthesis
    T = int(round(st.synth_s * D.FPS))
    up = e.group.clips[0].motion.up
    m0 = e.group.clips[0].motion
    film = None
    sums: Dict[str, Dict[str, List[List[float]]]] = {}
    for split, clip, r, off, s in e.synth_starts:
        seq = unnorm(N.rollout(net, e.z, [off + s], T, cfg.warmup))[0]
        rec = D.decode(r, s, seq)
        P = rec.global_positions
        scal, curv = score(e, r, P, rec.global_quat[:, 0])
        for metric, value in scal:
            add(split, clip, "synth_" + metric, value)
        for name, ys in curv:
            sums.setdefault(split, {}).setdefault(name, []).append(ys)
        if film is None and "+" not in split:
            film = {
                **base,
                "split": split,
                "clip": clip,
                "start": s,
                "positions": P[:: int(D.FPS)].tolist(),
                "parents": [int(p) for p in m0.parents],
                "up": up,
            }
    for split, cs in sums.items():
        for name, ys in cs.items():
            L = min(len(y) for y in ys)
            y = np.mean([yy[:L] for yy in ys], axis=0)
            curves.append(
                {
                    **base,
                    "split": split,
                    "curve": "synth_" + name,
                    "x": list(range(1, L + 1)),
                    "y": y.tolist(),
                }
            )
    return {
        "key": key,
        "seed": seed,
        "rows": rows,
        "curves": curves,
        "film": film if seed == 0 else None,
        "seconds": time.perf_counter() - t0,
    }


def data_rows(e: Experiment, st: Settings) -> List[Dict[str, Any]]:
    """The synthesis metrics of the real continuation of every synthesis seed ("data")."""
    T = int(round(st.synth_s * D.FPS))
    base = {"set": e.group.set, "group": e.group.name, "features": "data", "seed": 0}
    rows = []
    for split, clip, r, _, s in e.synth_starts:
        P = r.truth.global_positions[s : s + T + 1]
        if P.shape[0] < D.FPS + 1:  # under a second of real continuation: no reference
            continue
        scal, _ = score(e, r, P, r.truth.global_quat[s : s + T + 1, 0])
        scal.append(("length_s", (P.shape[0] - 1) / D.FPS))
        for metric, value in scal:
            rows.append(
                {**base, "split": split, "clip": clip, "metric": "synth_" + metric, "value": value}
            )
    return rows


# ---------------------------------------------------------------------------- main
def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the study; see ``python -m studies.learning --help``."""
    p = argparse.ArgumentParser(
        prog="python -m studies.learning", description=__doc__.split("\n\n")[0]
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="CI: 2 seeds, 20 steps, 2 s synthesis, the first group of each set, 3 clips",
    )
    p.add_argument(
        "--data",
        nargs="+",
        metavar="[SET=]PATH",
        help="folders or files (default: the corpus, see README)",
    )
    p.add_argument("--json", type=Path, help="write the rows, curves and run metadata as JSON")
    p.add_argument("--figures", type=Path, help="write the PNG figures into this folder")
    p.add_argument("--doc", type=Path, help="replace the results block of this Markdown page")
    p.add_argument("--steps", type=int, help="training steps (default 500, quick 20)")
    p.add_argument("--seeds", type=int, help="seeds per feature set (default 3, quick 2)")
    p.add_argument("--max-clips", type=int, help="clips per rig group (default all, quick 3)")
    p.add_argument(
        "--workers",
        type=int,
        help="spawned worker processes, one torch thread each (default 2; quick 1: a worker's "
        "start, which loads the clips again, costs more than the quick models)",
    )
    p.add_argument(
        "--splits",
        nargs="+",
        choices=("clip", "time"),
        help="splits to run (default both; the time split of a large group costs the most)",
    )
    p.add_argument(
        "--features",
        nargs="+",
        metavar="SET=K1,K2",
        help="feature sets to train per set (default: dance=gf,dif,dim rotational=dif,dim,gf)",
    )
    args = p.parse_args(argv)
    compare = dict(COMPARE)
    for item in args.features or []:
        name, _, kinds = item.partition("=")
        ks = tuple(k for k in kinds.split(",") if k)
        if not name or not ks or any(k not in D.KINDS for k in ks):
            p.error(f"--features {item!r}: expected SET=K1,K2 with kinds from {D.KINDS}")
        compare[name] = ks
    try:
        import torch  # noqa: F401  optional dependency: the study's models need it
    except ImportError:
        print('studies.learning: skipped, torch is not installed (pip install "dirinv[learning]")')
        return 0
    from . import report as R

    cfg = N.Config()
    st = Settings()
    if args.quick:
        cfg = dataclasses.replace(cfg, steps=20, eval_every=10)
        st = dataclasses.replace(
            st,
            seeds=2,
            synth_s=2.0,
            synth_seeds=2,
            rollout_starts=2,
            max_clips=3,
            max_groups=1,
            max_reference=2000,
        )
    if args.workers is None:
        args.workers = 1 if args.quick else 2
    if args.steps is not None:
        cfg = dataclasses.replace(
            cfg, steps=args.steps, eval_every=max(1, min(cfg.eval_every, args.steps // 3))
        )
    if args.seeds is not None:
        st = dataclasses.replace(st, seeds=args.seeds)
    if args.max_clips is not None:
        st = dataclasses.replace(st, max_clips=args.max_clips)
    t_start = time.perf_counter()
    items = args.data or default_data()
    clips, skipped = D.load_sets(items)
    for s in skipped:
        print(f"  skipped {s}")
    if not clips:
        print("studies.learning: skipped, no clips found (--data, or ../shared/data)")
        return 0
    groups = select_groups(clips, st, args.data is None, log=print)
    jobs = []
    EXPERIMENTS.clear()
    for g in groups:
        for split in D.splits_of(g):
            if args.splits and split.name not in args.splits:
                continue
            for key in prepare(g, split, kinds_of(g, compare), st):
                jobs += [
                    (key, s, dataclasses.asdict(cfg), dataclasses.asdict(st))
                    for s in range(st.seeds)
                ]
        secs = sum(c.frames for c in g.clips) / D.FPS
        print(
            f"  {g.name}: {len(g.clips)} clips, {secs:.0f} s, "
            f"DIM direction {np.round(g.direction, 3).tolist()}"
            + (" (= facing: DIM is DIF)" if g.dim_is_dif else ""),
            flush=True,
        )
    prep_s = time.perf_counter() - t_start
    print(
        f"{len(EXPERIMENTS)} experiments, {len(jobs)} models ({prep_s:.0f} s to prepare)",
        flush=True,
    )
    results = []
    ctx = multiprocessing.get_context("spawn")
    # the heaviest jobs (most rows) first, so that the workers finish together; a key's
    # seeds one after the other, so that a worker prepares each experiment once or twice
    jobs.sort(key=lambda j: (-EXPERIMENTS[j[0]].z.shape[0], j[0], j[1]))
    if args.workers > 1:
        # one thread per worker for NumPy's BLAS and dirinv's pool too: on a shared machine
        # their default (all cores, per worker) made a job several times slower
        for var in (
            "OPENBLAS_NUM_THREADS",
            "OMP_NUM_THREADS",
            "MKL_NUM_THREADS",
            "RAYON_NUM_THREADS",
        ):
            os.environ.setdefault(var, "1")
        init = (list(items), dataclasses.asdict(st), args.data is None)
        with ctx.Pool(args.workers, initializer=_init_worker, initargs=init) as pool:
            for n, res in enumerate(pool.imap_unordered(run_job, jobs), 1):
                results.append(res)
                print(
                    f"  [{n}/{len(jobs)}] {res['key']} seed {res['seed']}: {res['seconds']:.0f} s "
                    f"({time.perf_counter() - t_start:.0f} s)",
                    flush=True,
                )
    else:
        for n, job in enumerate(jobs, 1):
            results.append(run_job(job))
            print(
                f"  [{n}/{len(jobs)}] {job[0]} seed {job[1]} "
                f"({time.perf_counter() - t_start:.0f} s)",
                flush=True,
            )
    order = {k: i for i, k in enumerate(EXPERIMENTS)}
    results.sort(key=lambda res: (order[res["key"]], res["seed"]))
    rows = [r for res in results for r in res["rows"]]
    seen = set()
    for e in EXPERIMENTS.values():
        k = (e.group.name, e.split.name)
        if k not in seen:
            seen.add(k)
            rows += data_rows(e, st)
    curves = [c for res in results for c in res["curves"]]
    films = [res["film"] for res in results if res["film"] is not None]
    wall = time.perf_counter() - t_start
    meta = {
        "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": (
            f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
            f"{platform.python_version()}, torch {torch.__version__}"
        ),
        "wall_s": wall,
        "workers": args.workers,
        "quick": bool(args.quick),
        "config": dataclasses.asdict(cfg),
        "settings": dataclasses.asdict(st),
        "groups": [
            {
                "name": g.name,
                "set": g.set,
                "clips": [c.name for c in g.clips],
                "seconds": sum(c.frames for c in g.clips) / D.FPS,
                "direction": list(g.direction),
                "dim_is_dif": g.dim_is_dif,
                "held_out": [g.clips[i].name for i in sorted({i for i, _, _ in s.test})]
                if (s := D.clip_split(g))
                else [],
            }
            for g in groups
        ],
        "thresholds": {k: e.threshold for k, e in EXPERIMENTS.items()},
        "skipped": skipped,
    }
    text = R.tables(rows, curves, meta)
    print()
    print(text)
    print(f"\nwall time {wall:.0f} s")
    if args.json:
        args.json.write_text(
            json.dumps({"meta": meta, "rows": rows, "curves": curves, "films": films})
        )
    if args.figures:
        R.figures(rows, curves, films, args.figures)
    if args.doc:
        R.write_doc(args.doc, text, meta)
    return 0
