"""BVH parsing throughput: dirinv (Rust) against independent PyPI readers, in one run.

Each reader turns the file into per-frame joint data:

- ``dirinv.read_bvh``: the whole public call (read the file, parse in Rust, Euler channels to
  quaternions, build the Motion, infer facing), default threads and one thread;
- ``dirinv._core.parse_bvh``: the Rust parse alone, bytes already in memory;
- ``bvhio.readAsBvh``: a pure-Python parser (it also converts each joint's Euler angles to
  quaternions) -- the target is dirinv >= 20x faster than this one;
- ``pybvh.read_bvh_file``: Python for the hierarchy, ``numpy.loadtxt`` (C) for the frames,
  Euler angles only (no quaternions): less work, reported for reference.

Also, without ``--quick``: DeepMimic JSON (``dirinv.read_deepmimic``, frames read in Rust, with
forward-kinematics setup) against ``json.loads`` + ``np.array`` of the frames alone.

Throughput is the file's size in MB (1e6 bytes) over the best time of a few repeats
(bvhio: a single run per file, it is slow). Run: ``python benches/bench_bvh.py [--quick]``
(build with ``maturin develop --release`` first).
"""

from __future__ import annotations

import argparse
import os
import warnings
from pathlib import Path
from typing import Callable, Dict, List

from harness import Skipped
from timing import best_time

# The real motion capture, as in tests/helpers.py: $DIRINV_SHARED/data, else ../shared/data.
SHARED = Path(os.environ.get("DIRINV_SHARED") or Path(__file__).parents[1] / ".." / "shared")
DATA = SHARED / "data" / "bvh"


def _best(fn: Callable[[], object], repeats: int) -> float:
    """Best of `repeats` runs (the callers warm up first)."""
    return best_time(fn, min_reps=repeats, max_reps=repeats, warmup=0)


def run(quick: bool) -> List[Dict]:
    """Throughput of each reader on each shared BVH file, plus totals and ratios.

    Returns one dict per (reader, file) with ``reader``, ``file``, ``mb``, ``seconds``,
    ``mb_per_s``, and one per reader with ``file == "ALL"`` (total MB over total seconds)
    carrying ``ratio_vs_bvhio`` and ``ratio_vs_pybvh`` for the dirinv rows.
    """
    import dirinv
    from dirinv import _core

    files = sorted(DATA.glob("*.bvh"))
    if not files:
        raise Skipped(f"no BVH files in {DATA}")
    if quick:
        files = [f for f in files if f.name == "mass_walk.bvh"] or files[:1]
    repeats = 3 if quick else 10

    readers: Dict[str, Callable[[Path, bytes], object]] = {}

    def dirinv_default(p: Path, b: bytes) -> object:
        return dirinv.read_bvh(p)

    readers["dirinv.read_bvh"] = dirinv_default
    readers["dirinv._core.parse_bvh"] = lambda p, b: _core.parse_bvh(b)
    readers["dirinv.read_bvh (1 thread)"] = dirinv_default
    try:
        import bvhio

        readers["bvhio.readAsBvh"] = lambda p, b: bvhio.readAsBvh(str(p))
    except ImportError:
        pass
    try:
        import pybvh

        def read_pybvh(p: Path, b: bytes) -> object:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return pybvh.read_bvh_file(p, world_up="+y")

        readers["pybvh.read_bvh_file"] = read_pybvh
    except ImportError:
        pass

    rows: List[Dict] = []
    for name, fn in readers.items():
        one_thread = "1 thread" in name
        if one_thread:
            dirinv.set_num_threads(1)
        try:
            for f in files:
                data = f.read_bytes()
                fn(f, data)  # warm up (imports, caches, thread pool)
                reps = 1 if name.startswith("bvhio") else repeats
                sec = _best(lambda f=f, data=data, fn=fn: fn(f, data), reps)
                mb = len(data) / 1e6
                rows.append(
                    {"reader": name, "file": f.name, "mb": mb, "seconds": sec, "mb_per_s": mb / sec}
                )
        finally:
            if one_thread:
                dirinv.set_num_threads(0)
    totals: Dict[str, Dict] = {}
    for name in readers:
        rs = [r for r in rows if r["reader"] == name]
        mb = sum(r["mb"] for r in rs)
        sec = sum(r["seconds"] for r in rs)
        totals[name] = {
            "reader": name,
            "file": "ALL",
            "mb": mb,
            "seconds": sec,
            "mb_per_s": mb / sec,
        }
    for name, t in totals.items():
        if name.startswith("dirinv"):
            for ref, key in (
                ("bvhio.readAsBvh", "ratio_vs_bvhio"),
                ("pybvh.read_bvh_file", "ratio_vs_pybvh"),
            ):
                if ref in totals:
                    t[key] = t["mb_per_s"] / totals[ref]["mb_per_s"]
    out = rows + list(totals.values())
    if not quick:
        out += _deepmimic_rows(repeats)
    return out


def _deepmimic_rows(repeats: int) -> List[Dict]:
    """DeepMimic JSON (the longest shared clip): dirinv.read_deepmimic vs json + NumPy."""
    import json

    import numpy as np

    import dirinv

    path = DATA.parent / "deepmimic" / "humanoid3d_long_walk1.txt"
    if not path.is_file():
        return []
    mb = path.stat().st_size / 1e6

    def by_json() -> object:
        return np.array(json.loads(path.read_bytes())["Frames"], dtype=np.float64)

    rows = []
    for name, fn in (
        ("dirinv.read_deepmimic", lambda: dirinv.read_deepmimic(path)),
        ("json.loads + np.array", by_json),
    ):
        fn()
        sec = _best(fn, repeats)
        rows.append(
            {"reader": name, "file": path.name, "mb": mb, "seconds": sec, "mb_per_s": mb / sec}
        )
    rows[0]["ratio_vs_json"] = rows[0]["mb_per_s"] / rows[1]["mb_per_s"]
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one file, few repeats")
    args = ap.parse_args()
    rows = run(args.quick)
    print(f"{'reader':28s} {'file':26s} {'MB':>7s} {'ms':>9s} {'MB/s':>9s}  ratio")
    for r in rows:
        ratio = ""
        if "ratio_vs_bvhio" in r:
            ratio = f"{r['ratio_vs_bvhio']:.0f}x bvhio"
        if "ratio_vs_pybvh" in r:
            ratio += f", {r['ratio_vs_pybvh']:.1f}x pybvh"
        if "ratio_vs_json" in r:
            ratio = f"{r['ratio_vs_json']:.1f}x json+numpy"
        print(
            f"{r['reader']:28s} {r['file']:26s} {r['mb']:7.3f} {1e3 * r['seconds']:9.2f} "
            f"{r['mb_per_s']:9.1f}  {ratio}"
        )


if __name__ == "__main__":
    main()
