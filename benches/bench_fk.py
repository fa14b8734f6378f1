"""Forward kinematics and features of a 31-joint rig: the core FK against the NumPy composition
it replaced, and against a memcpy of its output, in one run, one thread.

Rig: ``cmu_90_28_breakdance.bvh`` read without end sites (31 joints, 771 frames), tiled to
``FRAMES`` frames. Rows:

- ``fk``: ``Motion.forward_kinematics()`` (rotations and positions, outputs allocated) in
  float64 and float32, against ``numpy composition`` (one batched ``dirinv.multiply`` and
  ``dirinv.rotate`` per joint, what ``Motion.global_positions`` did before) and against
  ``memcpy``: ``np.copyto`` of as many bytes as the FK writes (its output, 7 values a joint),
  into a preallocated array: the floor of any FK that writes its output once;
- ``features``: ``dirinv.features(kind=...)`` with ``direction="auto"`` (the search included),
  against the same call with the FK swapped for the NumPy composition.

``agree`` compares the FK with the composition (1e-12 times the largest position, f64) and
the features with the composition's (1e-9). Run: ``python benches/bench_fk.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Dict, List
from unittest import mock

import numpy as np
from harness import Skipped
from timing import best_time

SHARED = Path(os.environ.get("DIRINV_SHARED") or Path(__file__).parents[1] / ".." / "shared")
CLIP = SHARED / "data" / "bvh" / "cmu_90_28_breakdance.bvh"


def numpy_composition(m):  # type: ignore[no-untyped-def]
    """The per-joint composition that Motion.global_quat/global_positions ran before."""
    import dirinv

    T, J = m.num_frames, m.num_joints
    gq = np.empty((T, J, 4), dtype=m.local_quat.dtype)
    gq[:, 0] = dirinv.multiply(m.local_quat[:, 0], [0.0, 0.0, 0.0, 1.0])
    for j in range(1, J):
        gq[:, j] = dirinv.multiply(gq[:, m.parents[j]], m.local_quat[:, j])
    pos = np.empty((T, J, 3), dtype=np.result_type(m.root_pos.dtype, gq.dtype))
    pos[:, 0] = m.root_pos
    for j in range(1, J):
        p = m.parents[j]
        off = m.offsets[j] if m.local_pos is None else m.local_pos[:, j]
        pos[:, j] = pos[:, p] + dirinv.rotate(gq[:, p], off)
    return gq, pos


def _composed_fk(local_quat, parents, offsets, root_pos, *, local_pos=None):  # type: ignore[no-untyped-def]
    import dirinv

    m = dirinv.Motion([str(i) for i in range(len(parents))], parents, offsets, 1.0, "y",
                      root_pos, local_quat, local_pos=local_pos)  # fmt: skip
    return numpy_composition(m)


def run(quick: bool) -> List[Dict]:
    import dirinv

    if not CLIP.is_file():
        raise Skipped(f"{CLIP} is absent")
    clip = dirinv.read_bvh(CLIP, end_sites=False)
    frames = 4 * clip.num_frames if quick else 40 * clip.num_frames
    m64 = clip[np.arange(frames) % clip.num_frames]
    f32 = np.float32
    m32 = dirinv.Motion(m64.joint_names, m64.parents, m64.offsets, m64.frame_time, m64.up,
                        m64.root_pos.astype(f32), m64.local_quat.astype(f32))  # fmt: skip
    reps = dict(min_reps=3 if quick else 7, max_reps=3 if quick else 7)
    rows: List[Dict] = []
    dirinv.set_num_threads(1)
    try:
        for name, m in (("float64", m64), ("float32", m32)):
            gq, pos = m.forward_kinematics()
            nq, npos = numpy_composition(m)
            tol = (1e-12 if name == "float64" else 1e-5) * max(1.0, float(np.abs(npos).max()))
            agree = bool(np.abs(pos - npos).max() <= tol and np.abs(gq - nq).max() <= tol)
            src = np.ones(gq.nbytes + pos.nbytes, np.uint8)
            dst = np.empty_like(src)
            t_fk = best_time(m.forward_kinematics, **reps)
            t_np = best_time(lambda m=m: numpy_composition(m), min_reps=2, max_reps=2)
            t_cp = best_time(lambda d=dst, s=src: np.copyto(d, s), **reps)
            rows.append({
                "row": "fk", "dtype": name, "joints": m.num_joints, "frames": frames,
                "frames_per_s": frames / t_fk, "numpy_frames_per_s": frames / t_np,
                "memcpy_frames_per_s": frames / t_cp, "x_numpy": t_np / t_fk,
                "of_memcpy": t_cp / t_fk, "agree": agree,
            })  # fmt: skip
        for kind in ("dim", "dif", "gf"):
            f = dirinv.features(m64, "auto", kind)
            t_after = best_time(lambda kind=kind: dirinv.features(m64, "auto", kind), **reps)
            with mock.patch("dirinv._features.forward_kinematics", _composed_fk):
                g = dirinv.features(m64, "auto", kind)
                t_before = best_time(
                    lambda kind=kind: dirinv.features(m64, "auto", kind), min_reps=2, max_reps=2
                )
            agree = all(np.allclose(f[k], g[k], rtol=0, atol=1e-9) for k in f.names)
            rows.append({
                "row": "features", "kind": kind, "direction": "auto", "joints": m64.num_joints,
                "frames": frames, "frames_per_s": frames / t_after,
                "before_frames_per_s": frames / t_before, "x_before": t_before / t_after,
                "agree": bool(agree),
            })  # fmt: skip
    finally:
        dirinv.set_num_threads(0)  # back to the default pool
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    for row in run(args.quick):
        print({k: round(v) if isinstance(v, float) and v > 100 else v for k, v in row.items()})


if __name__ == "__main__":
    main()
