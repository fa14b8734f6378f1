"""The first benchmark: dirinv against its own pure-NumPy reference (dirinv.reference).

131,072 frames x 24 joint vectors, float64 and float32: canonicalize the root quaternions
and rotate the root-relative joint vectors by g_y (to_invariant), both sides doing the same
two operations, in one run. ``python benches/bench_reference.py [--frames N] [--repeats R]``.
"""

from __future__ import annotations

import argparse
from typing import Callable, Dict, List

import numpy as np
from timing import best_time

import dirinv
from dirinv import reference


def _best(fn: Callable[[], object], repeats: int) -> float:
    """Best of `repeats` runs (the caller has run `fn` once)."""
    return best_time(fn, min_reps=repeats, max_reps=repeats, warmup=0)


def run(frames: int = 131_072, joints: int = 24, repeats: int = 5) -> List[Dict]:
    """Times both sides; checks they agree first. Returns one row per dtype."""
    rng = np.random.default_rng(0)
    rows = []
    for dtype in (np.float64, np.float32):
        q = rng.normal(size=(frames, 4)).astype(dtype)
        v = rng.normal(size=(frames, joints, 3)).astype(dtype)

        def ours(q=q, v=v):
            return dirinv.canonicalize(q, "x"), dirinv.to_invariant(q[:, None], v, "x")

        def ref(q=q, v=v):
            return reference.canonicalize(q, "x"), reference.to_invariant(q[:, None], v, "x")

        (a0, a1), (b0, b1) = ours(), ref()
        dots = np.abs(np.sum(a0.astype(np.float64) * b0, axis=-1))
        ok = np.allclose(dots, 1, atol=1e-5) and np.allclose(a1, b1, atol=1e-3)
        t_ours, t_ref = _best(ours, repeats), _best(ref, max(2, repeats // 2))
        rows.append(
            {
                "dtype": np.dtype(dtype).name,
                "frames": frames,
                "joints": joints,
                "dirinv_s": t_ours,
                "reference_s": t_ref,
                "ratio": t_ref / t_ours,
                "agree": bool(ok),
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=131_072)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"dirinv {dirinv.__version__}, threads {dirinv.get_num_threads()}")
    for r in run(args.frames, repeats=args.repeats):
        print(
            f"{r['dtype']:8s} {r['frames']} x {r['joints']}: dirinv {r['dirinv_s'] * 1e3:8.2f} ms"
            f"   reference {r['reference_s'] * 1e3:8.1f} ms   ratio {r['ratio']:6.1f}x"
            f"   agree {r['agree']}"
        )


if __name__ == "__main__":
    main()
