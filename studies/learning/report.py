"""Tables, comparisons and figures from the study's JSON rows.

A *row* is ``{"set", "group", "features", "seed", "split", "clip", "metric", "value"}``;
``clip`` is a held-out clip's name, or ``"all"`` for the mean over a model's held-out rows.
Per seed a metric is first averaged over clips (or synthesis seeds), then the table gives the
mean +- standard deviation over seeds.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import metrics as M

Row = Dict[str, Any]
ORDER = ["gf", "dif", "dim", "data"]
#: (column label, metric, uses the "all" row) of the main tables.
COLUMNS = [
    ("next frame (m)", "next_pose_m", True),
    ("1-s rollout (m)", "rollout_30_m", True),
    ("leaves data (s)", "synth_leave_s", False),
    ("speed ratio, last 2 s", "synth_speed_ratio_tail", False),
    ("root height drift (m)", "synth_root_height_drift_m", False),
    ("bone length error", "synth_bone_length_error_tail", False),
]
#: The comparisons the study was designed for: (set, worse-expected, better-expected).
PAIRS = [
    ("dance", "gf", "dif"),
    ("dance", "dif", "dim"),
    ("rotational", "dif", "dim"),
    ("rotational", "gf", "dim"),
]


def _order(f: str) -> int:
    return ORDER.index(f) if f in ORDER else len(ORDER)


def per_seed(
    rows: Sequence[Row], group: str, split: str, feat: str, metric: str, all_row: bool
) -> Dict[int, float]:
    """Seed -> the metric (the "all" row, or the mean over clips / synthesis seeds)."""
    out: Dict[int, List[float]] = {}
    for r in rows:
        if (r["group"], r["split"], r["features"], r["metric"]) != (group, split, feat, metric):
            continue
        if all_row != (r["clip"] == "all"):
            continue
        out.setdefault(int(r["seed"]), []).append(float(r["value"]))
    return {s: float(np.mean(v)) for s, v in out.items()}


def _ms(v: Sequence[float], digits: int = 3) -> str:
    if not v:
        return "–"
    a = np.asarray(v, dtype=float)
    if len(a) == 1:
        return f"{a[0]:.{digits}f}"
    return f"{a.mean():.{digits}f} ± {a.std(ddof=1):.{digits}f}"


def steps_to_x(
    curves: Sequence[Row], group: str, split: str
) -> Tuple[float, Dict[str, List[Optional[int]]]]:
    """x = 1.1 x the worst feature set's final mean validation error; per feature set the
    steps each seed took to reach x (None: never)."""
    sel = [
        c
        for c in curves
        if c["group"] == group and c["split"] == split and c["curve"] == "val_next_pose_m"
    ]
    finals: Dict[str, List[float]] = {}
    for c in sel:
        finals.setdefault(c["features"], []).append(c["y"][-1])
    if not finals:
        return float("nan"), {}
    x = 1.1 * max(float(np.mean(v)) for v in finals.values())
    out: Dict[str, List[Optional[int]]] = {}
    for c in sorted(sel, key=lambda c: (c["features"], c["seed"])):
        out.setdefault(c["features"], []).append(M.steps_to_reach(list(zip(c["x"], c["y"])), x))
    return x, out


def experiments(rows: Sequence[Row]) -> List[Tuple[str, str, str]]:
    """(set, group, base split) in run order."""
    seen: Dict[Tuple[str, str, str], None] = {}
    for r in rows:
        if r["features"] != "data" and "+" not in r["split"] and r["metric"] == "next_pose_m":
            seen[(r["set"], r["group"], r["split"])] = None
    return list(seen)


def tables(rows: Sequence[Row], curves: Sequence[Row], meta: Dict[str, Any]) -> str:
    """The results block of the manual page: settings, main tables, comparisons."""
    out: List[str] = []
    out.append(
        f"Run: {meta['date_utc']}, {meta['machine']}, {meta['workers']} worker processes; "
        f"wall time **{meta['wall_s'] / 60:.1f} min**"
        + (" (`--quick`)" if meta["quick"] else "")
        + "."
    )
    cfg = meta["config"]
    cfg, st = meta["config"], meta["settings"]
    out.append(
        f"Recipe: GRU {cfg['layers']}x{cfg['hidden']}, window {cfg['window']} rows, "
        f"auto-conditioned {cfg['gt_len']} true / {cfg['self_len']} self-fed, "
        f"batch {cfg['batch']}, Adam {cfg['lr']}, {cfg['steps']} steps; {st['seeds']} seeds; "
        f"synthesis {st['synth_s']:.0f} s from {st['synth_seeds']} seeds per split."
    )
    out.append("")
    out.append("| group | clips | seconds | held out (clip split) | DIM direction |")
    out.append("|---|---:|---:|---|---|")
    for g in meta["groups"]:
        d = (
            "= facing (DIM is DIF)"
            if g["dim_is_dif"]
            else str([round(x, 3) for x in g["direction"]])
        )
        held = ", ".join(g["held_out"]) or "–"
        out.append(f"| {g['name']} | {len(g['clips'])} | {g['seconds']:.0f} | {held} | {d} |")
    out.append("")
    heads = [c[0] for c in COLUMNS] + ["steps to x"]
    for set_name in dict.fromkeys(s for s, _, _ in experiments(rows)):
        out.append(
            f"**{set_name}** (mean ± std over seeds; `data` = the real continuation of the same "
            "synthesis seeds)"
        )
        out.append("")
        out.append("| group | split | features | " + " | ".join(heads) + " |")
        out.append("|---|---|---|" + "---|" * len(heads))
        for s, group, base in experiments(rows):
            if s != set_name:
                continue
            x, reach = steps_to_x(curves, group, base)
            for split in (base, base + "+heading"):
                feats = sorted(
                    {r["features"] for r in rows if r["group"] == group and r["split"] == split},
                    key=_order,
                )
                for f in feats:
                    cells = []
                    for _, metric, all_row in COLUMNS:
                        v = per_seed(rows, group, split, f, metric, all_row)
                        cells.append(_ms(list(v.values()), 2 if "leave" in metric else 3))
                    if split == base and f in reach:
                        st = reach[f]
                        got = [v for v in st if v is not None]
                        cells.append(
                            f"{np.mean(got):.0f} ({len(got)}/{len(st)})"
                            if got
                            else f"– (0/{len(st)})"
                        )
                    else:
                        cells.append("")
                    out.append(f"| {group} | {split} | {f} | " + " | ".join(cells) + " |")
            if np.isfinite(x):
                out.append(f"| {group} | | | x = {x:.3f} m | | | | | | |")
        out.append("")
    out.append(
        "**Comparisons** (Δ = first − second, per seed then mean ± std over seeds; "
        "negative Δ for errors and positive Δ for time in the data favour the first)"
    )
    out.append("")
    out.append(
        "| group | split | pair | next frame Δ (m) | 1-s rollout Δ (m) | leaves data Δ (s) |"
    )
    out.append("|---|---|---|---|---|---|")
    for s, group, base in experiments(rows):
        for ps, a, b in PAIRS:
            if ps != s:
                continue
            for split in (base, base + "+heading"):
                cells = []
                for metric, all_row in (
                    ("next_pose_m", True),
                    ("rollout_30_m", True),
                    ("synth_leave_s", False),
                ):
                    va = per_seed(rows, group, split, a, metric, all_row)
                    vb = per_seed(rows, group, split, b, metric, all_row)
                    common = sorted(set(va) & set(vb))
                    cells.append(
                        _ms([va[k] - vb[k] for k in common], 2 if "leave" in metric else 3)
                    )
                if all(c == "–" for c in cells):
                    continue
                out.append(f"| {group} | {split} | {a} − {b} | " + " | ".join(cells) + " |")
    out.append("")
    return "\n".join(out)


def write_doc(path: Path, text: str, meta: Dict[str, Any]) -> None:
    """Replace the block between ``<!-- study:results:start -->`` and ``...:end -->``."""
    src = path.read_text()
    pat = re.compile(r"(<!-- study:results:start -->\n).*?(<!-- study:results:end -->)", re.S)
    if not pat.search(src):
        raise ValueError(f"{path} has no <!-- study:results:start/end --> block to replace")
    path.write_text(pat.sub(lambda m: m.group(1) + text + "\n" + m.group(2), src))


# ---------------------------------------------------------------------------- figures
COLOURS = {"gf": "C0", "dif": "C1", "dim": "C2", "data": "k"}


def figures(
    rows: Sequence[Row], curves: Sequence[Row], films: Sequence[Row], folder: Path
) -> List[Path]:
    """training_curves.png, synthesis_quality.png and filmstrip_<group>.png; returns the paths."""
    import matplotlib  # optional dependency: only for --figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # optional dependency: only for --figures

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    exps = experiments(rows)
    n = len(exps)
    cols = min(4, n)
    nrow = int(np.ceil(n / cols))
    fig, axes = plt.subplots(nrow, cols, figsize=(3.2 * cols, 2.5 * nrow), squeeze=False)
    for ax, (_, group, split) in zip(axes.flat, exps):
        sel = [
            c
            for c in curves
            if c["group"] == group and c["split"] == split and c["curve"] == "val_next_pose_m"
        ]
        for f in sorted({c["features"] for c in sel}, key=_order):
            ys = np.array([c["y"] for c in sel if c["features"] == f])
            xs = [c["x"] for c in sel if c["features"] == f][0]
            ax.plot(xs, ys.mean(axis=0), color=COLOURS.get(f), label=f)
            ax.fill_between(xs, ys.min(axis=0), ys.max(axis=0), color=COLOURS.get(f), alpha=0.2)
        ax.set_yscale("log")
        ax.set_title(f"{group}, {split} split", fontsize=8)
        ax.set_xlabel("step", fontsize=7)
        ax.set_ylabel("held-out next-frame error (m)", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    p = folder / "training_curves.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    paths.append(p)
    # synthesis quality over time: one column per group (its clip split when it has one),
    # rows: nearest-neighbour distance, speed ratio
    first: Dict[str, Tuple[str, str, str]] = {}
    for ex in exps:
        first.setdefault(ex[1], ex)
    sexps = list(first.values())
    n = len(sexps)
    fig, axes = plt.subplots(2, n, figsize=(2.9 * n, 4.6), squeeze=False)
    for j, (_, group, split) in enumerate(sexps):
        for i, name in enumerate(("synth_nn_dist", "synth_speed_ratio")):
            ax = axes[i][j]
            for sp, ls in ((split, "-"), (split + "+heading", "--")):
                sel = [
                    c
                    for c in curves
                    if c["group"] == group and c["split"] == sp and c["curve"] == name
                ]
                for f in sorted({c["features"] for c in sel}, key=_order):
                    ys = [c["y"] for c in sel if c["features"] == f]
                    L = min(len(y) for y in ys)
                    y = np.mean([yy[:L] for yy in ys], axis=0)
                    ax.plot(
                        np.arange(1, L + 1),
                        y,
                        ls,
                        color=COLOURS.get(f),
                        label=f"{f}{' turned' if '+' in sp else ''}",
                    )
            ax.axhline(1.0, color="k", lw=0.6, ls=":")
            ax.set_yscale("log" if i == 0 else "linear")
            ax.set_title(f"{group}, {split}", fontsize=7)
            ax.set_xlabel("seconds of synthesis", fontsize=7)
            ax.set_ylabel(
                "NN distance / threshold" if i == 0 else "pose speed / data's", fontsize=7
            )
            ax.tick_params(labelsize=6)
            if j == 0:
                ax.legend(fontsize=5)
    fig.tight_layout()
    p = folder / "synthesis_quality.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    paths.append(p)
    # filmstrips: per group and split, one row per feature set, frames one second apart
    firsts: Dict[str, Row] = {}
    for f in films:
        firsts.setdefault(f["group"], f)
    for group, f0 in firsts.items():
        fs = sorted(
            [f for f in films if f["group"] == group and f["split"] == f0["split"]],
            key=lambda f: _order(f["features"]),
        )
        fig, axes = plt.subplots(len(fs), 1, figsize=(9, 1.5 * len(fs)), squeeze=False)
        for ax, f in zip(axes[:, 0], fs):
            P = np.asarray(f["positions"])
            par = f["parents"]
            u = 1 if f["up"] == "y" else 2
            for t in range(P.shape[0]):
                Q = P[t] - P[t, 0] * np.array([1, 0, 1] if u == 1 else [1, 1, 0])
                x = Q[:, 0] + 1.2 * t
                y = Q[:, u]
                for j, pj in enumerate(par):
                    if pj >= 0:
                        ax.plot(
                            [x[j], x[pj]], [y[j], y[pj]], color=COLOURS.get(f["features"]), lw=0.8
                        )
            ax.set_aspect("equal")
            # fixed view: a pose that explodes leaves it rather than shrinking the others
            ax.set_xlim(-0.8, 1.2 * (P.shape[0] - 1) + 0.8)
            ax.set_ylim(-0.2, 2.2)
            ax.set_xticks(1.2 * np.arange(P.shape[0]))
            ax.set_xticklabels([f"{t} s" for t in range(P.shape[0])], fontsize=6)
            ax.set_yticks([])
            ax.set_ylabel(f["features"], fontsize=8)
        axes[0, 0].set_title(
            f"{group}: synthesis from {fs[0]['clip']} (frame {fs[0]['start']}), seed 0, "
            "one frame per second",
            fontsize=8,
        )
        fig.tight_layout()
        p = folder / f"filmstrip_{group.replace('/', '_')}.png"
        fig.savefig(p, dpi=70)
        plt.close(fig)
        paths.append(p)
    return paths
