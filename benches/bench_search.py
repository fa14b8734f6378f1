"""Benchmark of the motion-direction search against the NumPy / scipy references.

    python benches/bench_search.py          # full sizes (~3 min: scipy dominates)
    python benches/bench_search.py --quick  # smaller sizes, seconds

Cases: the grid search (Algorithm 1) with N = 4,096 lattice directions over
T = 100,000 frames against ``dirinv.reference.grid_direction`` (blocked NumPy), and the
exact optimum at T = 1e4, 1e5, 1e6 against ``dirinv.reference.hull_direction``
(scipy.spatial.ConvexHull of {+-p_t}), on the same points in one run.

Data: "mocap" frames are root orientations drawn from the bundled DeepMimic clips (walk, run,
backflip, crawl, get-up) with a small random rotation (3 degrees rms) and a random world yaw
each, a long and varied but realistic clip; "uniform" frames are uniformly random rotations,
the worst case for both searches (p_t cover the whole sphere, the optimum is a tiny empty cap).

``run(quick)`` returns one dict per case (for a general harness); ``main`` prints the table.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any, Callable, Dict, List, Tuple

import numpy as np
from timing import timed

import dirinv
from dirinv import reference as ref


def _mocap_pool() -> np.ndarray:
    """Root orientations (x, y, z, w) of the bundled sample clips."""
    pool = []
    for path in dirinv.samples():
        frames = np.asarray(json.loads(path.read_text())["Frames"], dtype=np.float64)
        pool.append(frames[:, [5, 6, 7, 4]])  # (w, x, y, z) -> (x, y, z, w)
    return np.concatenate(pool)


def _random_rotations(rng: np.random.Generator, n: int, angle_sd: float) -> np.ndarray:
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.normal(size=n) * angle_sd if angle_sd else rng.uniform(-np.pi, np.pi, n)
    return np.concatenate([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)[:, None]], 1)


def make_clip(kind: str, frames: int, seed: int = 0) -> np.ndarray:
    """A (frames, 4) float64 clip, (x, y, z, w), Y-up."""
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return rng.normal(size=(frames, 4))
    pool = _mocap_pool()
    q = pool[rng.integers(0, len(pool), frames)]
    noise = _random_rotations(rng, frames, math.radians(3.0))
    yaw = rng.uniform(-np.pi, np.pi, frames)
    world = np.stack([0 * yaw, np.sin(yaw / 2), 0 * yaw, np.cos(yaw / 2)], axis=1)
    return dirinv.multiply(world, dirinv.multiply(q, noise))


def _best(fn: Callable[[], object], repeat: int) -> Tuple[float, Any]:
    """Best of `repeat` runs (no warm-up) and the last result."""
    return timed(fn, min_reps=repeat, max_reps=repeat, warmup=0)


def run(quick: bool = False) -> List[Dict[str, object]]:
    """Times every case; returns dicts with name, dirinv_s, reference_s, ratio, agree."""
    rows: List[Dict[str, object]] = []
    threads = dirinv.get_num_threads()
    grid_t = 20_000 if quick else 100_000
    for kind in ("mocap", "uniform"):
        q = make_clip(kind, grid_t)
        dirinv.motion_direction(q[:1000], method="grid")  # warm up the pool
        t_rust, g = _best(lambda q=q: dirinv.motion_direction(q, method="grid", samples=4096), 5)
        t_ref, r = _best(lambda q=q: ref.grid_direction(q, 4096), 1)
        rows.append(
            {
                "name": f"grid N=4096 T={grid_t:,} {kind}",
                "dirinv_s": t_rust,
                "reference_s": t_ref,
                "reference": "NumPy Algorithm 1",
                "ratio": t_ref / t_rust,
                "agree": g.lattice_index == r[0] and abs(g.clearance - r[4]) < 1e-12,
                "threads": threads,
            }
        )
    sizes = [10_000, 100_000] if quick else [10_000, 100_000, 1_000_000]
    for kind in ("mocap", "uniform"):
        for n in sizes:
            q = make_clip(kind, n, seed=n)
            p = ref.up_in_root(q)
            t_rust, e = _best(lambda q=q: dirinv.motion_direction(q), 3 if n < 10**6 else 2)
            t_ref, h = _best(lambda p=p: ref.hull_direction(None, points=p), 1)
            rows.append(
                {
                    "name": f"exact T={n:,} {kind}",
                    "dirinv_s": t_rust,
                    "reference_s": t_ref,
                    "reference": "scipy ConvexHull",
                    "ratio": t_ref / t_rust,
                    "agree": abs(e.clearance - h[3]) < 1e-9,
                    "threads": threads,
                }
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    args = ap.parse_args()
    rows = run(args.quick)
    print(f"dirinv {dirinv.__version__}, {rows[0]['threads']} threads")
    print(f"{'case':<34}{'dirinv':>12}{'reference':>13}{'ratio':>9}  agree  reference")
    for r in rows:
        print(
            f"{r['name']:<34}{1e3 * r['dirinv_s']:>9.2f} ms{1e3 * r['reference_s']:>10.1f} ms"
            f"{r['ratio']:>8.0f}x  {'yes' if r['agree'] else 'NO ':<5}  {r['reference']}"
        )


if __name__ == "__main__":
    main()
