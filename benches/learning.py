"""Learning study: next-frame models on global (GF), facing (DIF) and motion-direction (DIM)
features, and on HumanML3D's 263-dim vectors (legacy vs dim), compared in metres.

    python benches/learning.py [--quick] [--json PATH] [--plot PATH] [--clips NAME ...]

The claim of Ma et al. (PG 2019) as a number: a model learns rotational motion better on DIM
features than on DIF, and both better than on GF. For every clip and feature set the same
recipe is trained:

- **rows.** Row ``r`` of a clip is the state of frame ``r + 1`` and how it got there: the
  per-frame arrays of :func:`dirinv.features` (root height, root-relative joint positions,
  joint rotations) at frame ``r + 1``, then the velocities from frame ``r`` to ``r + 1``
  (GF: root and joint velocities; DIF/DIM: yaw rate, planar root velocity, joint
  velocities). HumanML3D vectors are shifted the same way (yaw rate, XZ velocity, local
  velocities and foot contacts of ``r``, height, ric and rotations of ``r + 1``).
- **split.** Frames before 80 % of each clip train, the rest is held out.
- **normalisation.** Per-column mean and standard deviation of the training rows, the
  standard deviation floored at 1 % of its median (constant columns).
- **model.** A 1-layer GRU (hidden 128) and a linear head that predicts the change of the
  next normalised row (acRNN-style next-frame prediction, teacher forcing on 32-row
  windows), Adam (lr 2e-3), batch 16, gradient norm clipped at 1, the same number of steps.
- **metrics, in metres** (each prediction decoded with :func:`dirinv.reconstruct`, or
  :func:`dirinv.humanml3d.recover_joints`, starting from the true state): the mean joint
  position error of the next frame given the true history, and of k = 10 and 30 frame
  autoregressive rollouts started at held-out frames (the model fed its own predictions),
  averaged over the rollout; the training loss against steps; and, per clip and feature
  set, the smoothness of the normalised rows (largest per-row step of any column, in
  standard deviations, and the mean absolute step) and the largest ``|yaw_rate|``.

Clips (``../shared/data``, ``DIRINV_SHARED`` overrides): resampled to ~30 fps; BVH rescaled so
the rest skeleton is 1.7 m tall (DeepMimic is in metres). ``rotational``: MASS backflip, CMU
breakdance, CMU martial arts (acRNN's), DeepMimic crawl and get-up; ``locomotion``: DeepMimic
long_walk1 (the first 20 s); ``humanml3d``: the published clip 012314. Clips too short to
hold a k-frame rollout after the split report that k as missing.

``--quick`` is the same code path with 40 steps and 2 seeds (CI). Without torch the script
prints why it skipped and exits 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

import dirinv
import dirinv.humanml3d as hml

Array = np.ndarray
REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("DIRINV_SHARED") or REPO / ".." / "shared") / "data"
KS = (10, 30)
FPS = 30.0
HEIGHT = 1.7
#: name -> (set, relative path, seconds to keep or None)
CLIPS: Dict[str, Tuple[str, str, Optional[float]]] = {
    "mass_backflip": ("rotational", "bvh/mass_backflip.bvh", None),
    "breakdance": ("rotational", "bvh/cmu_90_28_breakdance.bvh", None),
    "martial_04": ("rotational", "bvh/cmu_martial_04.bvh", None),
    "crawl": ("rotational", "deepmimic/humanoid3d_crawl.txt", None),
    "getup": ("rotational", "deepmimic/humanoid3d_getup_faceup.txt", None),
    "long_walk": ("locomotion", "deepmimic/humanoid3d_long_walk1.txt", 20.0),
    "hml_012314": ("humanml3d", "humanml3d/012314_joints.npy", None),
}
KINDS = ("gf", "dif", "dim")
HML_MODES = ("legacy", "dim")


@dataclasses.dataclass
class Config:
    steps: int = 400
    seeds: int = 3
    hidden: int = 128
    window: int = 32
    batch: int = 16
    lr: float = 2e-3
    log_every: int = 10
    max_starts: int = 6


@dataclasses.dataclass
class Clip:
    """One clip in one feature set: its rows and how to decode predicted rows to metres."""

    name: str
    group: str
    features: str
    rows: Array  # (T - 1, D) float64
    truth: Array  # (T, J, 3) true joint positions, metres
    decode: Callable[[int, Array], Array]  # (t0, rows (k, D)) -> positions (k, J, 3)
    extra: Dict[str, Any]

    @property
    def split(self) -> int:
        """The first held-out frame."""
        return int(0.8 * self.truth.shape[0])


# ---------------------------------------------------------------------------- data
def load_motion(path: Path, seconds: Optional[float]) -> dirinv.Motion:
    """A clip at ~30 fps, in metres (BVH rescaled to a 1.7 m rest skeleton)."""
    m = dirinv.read_motion(path)
    step = max(1, int(round(1.0 / (m.frame_time * FPS))))
    if seconds is not None:
        m = m[: int(round(seconds / m.frame_time))]
    m = dataclasses.replace(m[::step], frame_time=m.frame_time * step)
    if path.suffix == ".bvh":
        rest = m.rest_positions()
        s = HEIGHT / float(np.ptp(rest[:, 1]))
        lp = None if m.local_pos is None else m.local_pos * s
        m = dataclasses.replace(m, root_pos=m.root_pos * s, offsets=m.offsets * s, local_pos=lp)
    return m


def dirinv_clip(name: str, group: str, m: dirinv.Motion, kind: str) -> Clip:
    """Rows of ``dirinv.features(m, kind=kind)`` and their decoder (``dirinv.reconstruct``)."""
    f = dirinv.features(m, "auto", kind=kind, dtype=np.float64)
    names = list(f.arrays)
    per_frame = [n for n in names if n in ("root_height", "joint_pos", "joint_rot")]
    vel = [n for n in names if n not in per_frame]
    T = f.num_frames
    shapes = {n: f.arrays[n].shape[1:] for n in names}
    sizes = {n: int(np.prod(shapes[n])) for n in names}
    parts = [f.arrays[n][1:].reshape(T - 1, -1) for n in per_frame]
    parts += [f.arrays[n][: T - 1].reshape(T - 1, -1) for n in vel]
    rows = np.concatenate(parts, axis=1)
    true = dirinv.reconstruct(f)
    order = per_frame + vel

    def decode(t0: int, pred: Array) -> Array:
        k = pred.shape[0]
        arrays: Dict[str, Array] = {}
        col = 0
        for n in order:
            block = pred[:, col : col + sizes[n]].reshape((k,) + shapes[n])
            col += sizes[n]
            if n in per_frame:
                block = np.concatenate([f.arrays[n][t0 : t0 + 1], block])
            arrays[n] = block
        g = dataclasses.replace(f, arrays=arrays)
        init: Dict[str, Any] = {"root_pos": true.root_pos[t0]}
        if true.yaw is not None:
            init["yaw"] = float(true.yaw[t0])
        return dirinv.reconstruct(g, initial=init).global_positions[1:]

    yaw_rate = f.arrays.get("yaw_rate")
    extra = {
        "direction": None if f.direction is None else [round(x, 4) for x in f.direction],
        "clearance_deg": None if math.isnan(f.clearance) else math.degrees(f.clearance),
        "max_abs_yaw_rate": None if yaw_rate is None else float(np.abs(yaw_rate).max()),
        "frames": T,
        "fps": 1.0 / f.frame_time,
    }
    return Clip(name, group, kind, rows, true.global_positions, decode, extra)


def hml_clip(name: str, joints: Array, mode: str) -> Clip:
    """HumanML3D rows (shifted as the dirinv rows) and their decoder (``recover_joints``)."""
    v = hml.features(joints.astype(np.float64), mode=mode)  # (T, 263), T + 1 joint frames
    T = v.shape[0]  # frames recovered: T
    vel = np.r_[0:3, 193:263]
    pose = np.r_[3:193]
    rows = np.zeros((T - 1, v.shape[1]))
    rows[:, vel] = v[:-1][:, vel]
    rows[:, pose] = v[1:][:, pose]
    truth = hml.recover_joints(v)

    def decode(t0: int, pred: Array) -> Array:
        k = pred.shape[0]
        w = np.zeros((t0 + k + 1, v.shape[1]))
        w[: t0 + 1] = v[: t0 + 1]
        w[t0 : t0 + k, vel] = pred[:, vel]
        w[t0 + 1 : t0 + k + 1, pose] = pred[:, pose]
        return hml.recover_joints(w)[t0 + 1 :]

    extra = {
        "direction": None,
        "clearance_deg": None,
        "max_abs_yaw_rate": float(np.abs(v[:, 0]).max() * 2 * 20.0),  # rad/s at 20 fps
        "frames": T,
        "fps": 20.0,
    }
    return Clip(name, "humanml3d", f"hml_{mode}", rows, truth, decode, extra)


def load_clips(names: Sequence[str]) -> List[Clip]:
    clips: List[Clip] = []
    for name in names:
        group, rel, seconds = CLIPS[name]
        path = DATA / rel
        if not path.is_file():
            print(f"  (skipping {name}: {path} not found)")
            continue
        if group == "humanml3d":
            joints = np.load(path)
            clips += [hml_clip(name, joints, mode) for mode in HML_MODES]
        else:
            m = load_motion(path, seconds)
            clips += [dirinv_clip(name, group, m, kind) for kind in KINDS]
    return clips


# ---------------------------------------------------------------------------- model
def smoothness(z: Array) -> Tuple[float, float]:
    """(largest |step| of any column, mean |step|) of normalised rows, in std units."""
    d = np.abs(np.diff(z, axis=0))
    return float(d.max()), float(d.mean())


def run_one(clip: Clip, seed: int, cfg: Config) -> Dict[str, Any]:
    """Train one model on the clip's training rows and evaluate it on the held-out frames."""
    import torch  # optional dependency: only this benchmark needs it

    S = clip.split
    rows = clip.rows
    train = rows[: S - 1]  # rows whose target frame precedes the split
    mean = train.mean(axis=0)
    std = train.std(axis=0)
    std = np.maximum(std, 0.01 * float(np.median(std[std > 0])) if (std > 0).any() else 1.0)
    z = (rows - mean) / std
    zt = torch.tensor(z, dtype=torch.float32)
    n_train = train.shape[0]
    W = min(cfg.window, n_train - 1)
    D = z.shape[1]

    torch.manual_seed(seed)
    gen = np.random.default_rng(seed)
    gru = torch.nn.GRU(D, cfg.hidden, batch_first=True)
    head = torch.nn.Linear(cfg.hidden, D)
    params = list(gru.parameters()) + list(head.parameters())
    opt = torch.optim.Adam(params, lr=cfg.lr)

    def step_model(x: Any, h: Any = None) -> Tuple[Any, Any]:
        out, h = gru(x, h)
        return x + head(out), h

    curve: List[List[float]] = []
    t_start = time.perf_counter()
    running = 0.0
    for it in range(1, cfg.steps + 1):
        starts = gen.integers(0, n_train - W, size=cfg.batch)
        idx = torch.as_tensor(starts[:, None] + np.arange(W + 1)[None], dtype=torch.long)
        win = zt[idx]
        pred, _ = step_model(win[:, :-1])
        loss = torch.mean((pred - win[:, 1:]) ** 2)
        opt.zero_grad()
        loss.backward()  # type: ignore[no-untyped-call]
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        running += float(loss.detach())
        if it % cfg.log_every == 0 or it == cfg.steps:
            n = it % cfg.log_every or cfg.log_every
            curve.append([it, running / n])
            running = 0.0
    train_seconds = time.perf_counter() - t_start

    def unnorm(p: Any) -> Array:
        arr = np.asarray(p.detach().numpy(), dtype=np.float64)
        return np.asarray(arr * std + mean)

    T = clip.truth.shape[0]
    with torch.no_grad():
        # next frame: teacher forcing over the whole clip; prediction of row r from rows < r
        pred_all, _ = step_model(zt[None, :-1])
        pred_rows = unnorm(pred_all[0])  # pred_rows[r - 1] predicts row r
        errs = []
        for r in range(S - 1, T - 1):  # row r -> frame r + 1, decoded from true frame r
            pos = clip.decode(r, pred_rows[r - 1 : r])
            errs.append(np.linalg.norm(pos - clip.truth[r + 1 : r + 2], axis=-1).mean())
        next_err = float(np.mean(errs))
        rollout: Dict[str, Optional[float]] = {}
        for k in KS:
            last = T - 1 - k  # the last start frame t0 with t0 + k <= T - 1
            if last < S - 1:
                rollout[str(k)] = None
                continue
            starts_k = np.unique(np.linspace(S - 1, last, cfg.max_starts).round().astype(int))
            e = []
            for t0 in starts_k:
                out, h = step_model(zt[None, :t0])  # rows < t0 -> prediction of row t0
                x = out[:, -1:]
                preds = [x]
                for _ in range(k - 1):
                    x, h = step_model(x, h)
                    preds.append(x)
                seq = unnorm(torch.cat(preds, dim=1)[0])
                pos = clip.decode(int(t0), seq)
                e.append(np.linalg.norm(pos - clip.truth[t0 + 1 : t0 + k + 1], axis=-1).mean())
            rollout[str(k)] = float(np.mean(e))
    max_step, tv = smoothness(z)
    return {
        "features": clip.features,
        "seed": seed,
        "clip": clip.name,
        "set": clip.group,
        "steps": cfg.steps,
        "next_frame_error_m": next_err,
        "rollout_error_m": rollout,
        "final_train_loss": curve[-1][1],
        "train_loss": curve,
        "max_step_std": max_step,
        "total_variation_std": tv,
        "train_seconds": train_seconds,
        "held_out_frames": T - S,
        **clip.extra,
    }


# ---------------------------------------------------------------------------- report
def _ms(values: Sequence[float]) -> str:
    a = np.asarray(values, dtype=float)
    return f"{a.mean():.4f} ± {a.std():.4f}" if len(a) > 1 else f"{a.mean():.4f}"


def summary(rows: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """Per set and feature set: per seed the mean over clips, then mean and std over seeds."""
    out = []
    keys = sorted({(r["set"], r["features"]) for r in rows}, key=lambda k: (k[0], _order(k[1])))
    for group, feat in keys:
        sel = [r for r in rows if r["set"] == group and r["features"] == feat]
        seeds = sorted({r["seed"] for r in sel})
        item: Dict[str, Any] = {"set": group, "features": feat, "seeds": len(seeds)}
        metrics: Dict[str, Callable[[Dict[str, Any]], Optional[float]]] = {
            "next_frame_error_m": lambda r: r["next_frame_error_m"],
            "final_train_loss": lambda r: r["final_train_loss"],
        }
        for k in KS:
            metrics[f"rollout_{k}_error_m"] = _rollout_getter(k)
        for key, get in metrics.items():
            per_seed = []
            for s in seeds:
                vals = [get(r) for r in sel if r["seed"] == s]
                vals_f = [v for v in vals if v is not None]
                if vals_f:
                    per_seed.append(float(np.mean(vals_f)))
            item[key] = per_seed
        out.append(item)
    return out


def _rollout_getter(k: int) -> Callable[[Dict[str, Any]], Optional[float]]:
    def get(r: Dict[str, Any]) -> Optional[float]:
        v = r["rollout_error_m"][str(k)]
        return None if v is None else float(v)

    return get


def _order(feat: str) -> int:
    order = ["gf", "dif", "dim", "hml_legacy", "hml_dim"]
    return order.index(feat) if feat in order else len(order)


def print_tables(rows: List[Dict[str, Any]], summ: List[Dict[str, Any]]) -> str:
    lines = []
    cols = ["next_frame_error_m"] + [f"rollout_{k}_error_m" for k in KS] + ["final_train_loss"]
    heads = ["next frame (m)"] + [f"rollout {k} (m)" for k in KS] + ["train loss"]
    lines.append("| set | features | " + " | ".join(heads) + " |")
    lines.append("|---|---|" + "---|" * len(heads))
    for s in summ:
        cells = [_ms(s[c]) if s[c] else "–" for c in cols]
        lines.append(f"| {s['set']} | {s['features']} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        "| clip | features | next frame (m) | rollout 10 (m) | rollout 30 (m) | max step (std) "
        "| mean step (std) | max abs yaw rate (rad/s) | clearance (deg) |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|")
    clips = sorted({(r["set"], r["clip"]) for r in rows})
    for _, clip in clips:
        feats = sorted({r["features"] for r in rows if r["clip"] == clip}, key=_order)
        for feat in feats:
            sel = [r for r in rows if r["clip"] == clip and r["features"] == feat]
            roll = []
            for k in KS:
                v = [r["rollout_error_m"][str(k)] for r in sel]
                roll.append(_ms([x for x in v if x is not None]) if v[0] is not None else "–")
            r0 = sel[0]
            yaw = "–" if r0["max_abs_yaw_rate"] is None else f"{r0['max_abs_yaw_rate']:.1f}"
            clr = "–" if r0["clearance_deg"] is None else f"{r0['clearance_deg']:.1f}"
            lines.append(
                f"| {clip} | {feat} | {_ms([r['next_frame_error_m'] for r in sel])} | "
                + " | ".join(roll)
                + f" | {r0['max_step_std']:.2f} | {r0['total_variation_std']:.3f} | {yaw} | {clr} |"
            )
    text = "\n".join(lines)
    print(text)
    return text


def plot(rows: List[Dict[str, Any]], summ: List[Dict[str, Any]], path: Path) -> None:
    import matplotlib  # optional dependency: only for --plot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # optional dependency: only for --plot

    groups = sorted({r["set"] for r in rows})
    fig, axes = plt.subplots(2, len(groups), figsize=(3.6 * len(groups), 5.6), squeeze=False)
    colours = {"gf": "C0", "dif": "C1", "dim": "C2", "hml_legacy": "C1", "hml_dim": "C2"}
    for gi, group in enumerate(groups):
        ax = axes[0][gi]
        feats = sorted({r["features"] for r in rows if r["set"] == group}, key=_order)
        for feat in feats:
            sel = [r for r in rows if r["set"] == group and r["features"] == feat]
            curves = np.array([[p[1] for p in r["train_loss"]] for r in sel])
            steps = [p[0] for p in sel[0]["train_loss"]]
            m = curves.mean(axis=0)
            ax.plot(steps, m, color=colours.get(feat), label=feat)
            ax.fill_between(
                steps, curves.min(axis=0), curves.max(axis=0), color=colours.get(feat), alpha=0.2
            )
        ax.set_yscale("log")
        ax.set_title(f"{group}: training loss", fontsize=9)
        ax.set_xlabel("step", fontsize=8)
        ax.legend(fontsize=7)
        ax = axes[1][gi]
        items = [s for s in summ if s["set"] == group]
        labels = ["next"] + [f"k={k}" for k in KS]
        cols = ["next_frame_error_m"] + [f"rollout_{k}_error_m" for k in KS]
        width = 0.8 / max(1, len(items))
        for i, s in enumerate(items):
            means = [np.mean(s[c]) if s[c] else np.nan for c in cols]
            errs = [np.std(s[c]) if s[c] else 0.0 for c in cols]
            x = np.arange(len(cols)) + i * width
            ax.bar(
                x,
                means,
                width,
                yerr=errs,
                color=colours.get(s["features"]),
                label=s["features"],
                capsize=2,
            )
        ax.set_xticks(np.arange(len(cols)) + 0.4 - width / 2)
        ax.set_xticklabels(labels, fontsize=8)
        ax.set_title(f"{group}: joint error (m)", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


# ---------------------------------------------------------------------------- main
def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="40 steps, 2 seeds (CI)")
    p.add_argument("--json", type=Path, help="write the rows as JSON")
    p.add_argument("--plot", type=Path, help="write the training curves and errors (PNG)")
    p.add_argument("--clips", nargs="+", choices=sorted(CLIPS), help="default: all")
    p.add_argument("--steps", type=int, help="training steps (default 400, quick 40)")
    p.add_argument("--seeds", type=int, help="seeds per feature set (default 3, quick 2)")
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (default 1: on a shared 2-core machine 2 threads were ~9x slower)",
    )
    args = p.parse_args(argv)
    try:
        import torch  # optional dependency: only this benchmark needs it
    except ImportError:
        print('benches/learning.py: skipped, torch is not installed (pip install "dirinv[torch]")')
        return 0
    torch.set_num_threads(args.threads)
    cfg = Config()
    if args.quick:
        cfg = dataclasses.replace(cfg, steps=40, seeds=2, max_starts=2)
    if args.steps is not None:
        cfg = dataclasses.replace(cfg, steps=args.steps)
    if args.seeds is not None:
        cfg = dataclasses.replace(cfg, seeds=args.seeds)
    if args.quick and args.clips is None:
        args.clips = ["crawl", "long_walk", "hml_012314"]
    t0 = time.perf_counter()
    clips = load_clips(args.clips or list(CLIPS))
    if not clips:
        print(f"benches/learning.py: skipped, no clips found under {DATA}")
        return 0
    print(f"{len(clips)} clip feature sets, {cfg.seeds} seeds, {cfg.steps} steps")
    rows = []
    for clip in clips:
        for seed in range(cfg.seeds):
            rows.append(run_one(clip, seed, cfg))
        r = rows[-1]
        print(
            f"  {clip.name:14s} {clip.features:10s} next {r['next_frame_error_m']:.4f} m  "
            f"rollout {r['rollout_error_m']}  ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    summ = summary(rows)
    print()
    print_tables(rows, summ)
    wall = time.perf_counter() - t0
    print(f"\nwall time {wall:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    if args.plot:
        plot(rows, summ, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
