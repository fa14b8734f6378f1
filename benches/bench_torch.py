"""Benchmark of dirinv.torch against the IsaacGym family's heading code, on the same tensors.

    python benches/bench_torch.py [--quick] [--device cpu|cuda] [--json out.json]

The workload is the observation step of IsaacGymEnvs / ASE / MimicKit: root quaternions
(T, 4), Z-up, (x, y, z, w), and 24 root-relative body vectors per frame (T, 24, 3) become
the heading-free root quaternion and heading-free vectors. Rows, float32 and float64,
T = 1e3 .. 1e6 (``--quick``: up to 1e5):

- ``isaacgym``: their formulas, written here from their definitions (torch_jit_utils /
  torch_utils): ``calc_heading_quat_inv`` (``quat_rotate`` of +X, ``atan2``,
  ``quat_from_angle_axis``), ``quat_mul`` with the root, and ``quat_rotate`` of the vectors by
  the heading quaternion repeated over the bodies, eager torch;
- ``dirinv.torch core``: ``dirinv.torch.canonicalize_with_vectors(q, v, up="z")`` on CPU
  tensors (the Rust core through NumPy views, all cores);
- ``dirinv.torch pure``: the same call forced onto the pure-torch path (the one CUDA
  tensors and autograd take), eager, which also normalises the quaternions, checks every
  row and guards singular frames.

On CUDA, when a device is present, ``isaacgym`` and ``pure`` again (else "no CUDA device").
"ratio" is isaacgym seconds / row seconds (> 1: faster than theirs). The targets: core >= 10x
theirs on CPU at 1e6 frames, pure no slower than theirs.

Compiled rows (not under ``--quick``: each graph takes minutes to build on a shared core):
``isaacgym compiled`` and ``dirinv.torch pure compiled``, the same two calls through
``torch.compile(dynamic=True)`` with the default (inductor) backend, one graph per
implementation and dtype for every size; "ratio" is theirs compiled over ours compiled. Goal:
no slower than theirs at any size, while normalising, checking rows (a device-side assert)
and guarding singular frames. ``--device cuda`` runs the eager and compiled rows on the GPU,
or says there is none.

It also measures, on the shared clips (DeepMimic backflip converted to Z-up, the BVH
breakdance), the largest per-frame jump of the facing heading (``calc_heading``, theirs)
against that of the motion-direction heading (``calc_heading(q, direction=r)``).

``run(quick) -> list[dict]`` for the harness (benches/bench.py).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any, Callable, Dict, List, Sequence

import numpy as np
import torch
from timing import best_time

import dirinv
import dirinv.torch as dt
from dirinv.torch import _api

JOINTS = 24
#: The largest difference from their formulas that agrees (vectors of order 1; float32 rows
#: differ by up to 9e-5 at 1e6 frames, float64 ones by 2e-13).
AGREE_TOL = {torch.float32: 1e-3, torch.float64: 1e-9}
SHARED = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"


# ----------------------------------------------------------------------------- theirs


def their_quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """q (N, 4) unit (x, y, z, w) applied to v (N, 3), as in torch_jit_utils."""
    w = q[:, -1]
    u = q[:, :3]
    a = v * (2.0 * w**2 - 1.0).unsqueeze(-1)
    b = torch.cross(u, v, dim=-1) * w.unsqueeze(-1) * 2.0
    c = u * torch.bmm(u.view(-1, 1, 3), v.view(-1, 3, 1)).squeeze(-1) * 2.0
    return a + b + c


def their_quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    x1, y1, z1, w1 = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    x2, y2, z2, w2 = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    ww = (z1 + x1) * (x2 + y2)
    yy = (w1 - y1) * (w2 + z2)
    zz = (w1 + y1) * (w2 - z2)
    xx = ww + yy + zz
    qq = 0.5 * (xx + (z1 - x1) * (x2 - y2))
    w = qq - ww + (z1 - y1) * (y2 - z2)
    x = qq - xx + (x1 + w1) * (x2 + w2)
    y = qq - yy + (w1 - x1) * (y2 + z2)
    z = qq - zz + (z1 + y1) * (w2 - x2)
    return torch.stack([x, y, z, w], dim=-1)


def their_heading(q: torch.Tensor) -> torch.Tensor:
    ref = torch.zeros_like(q[:, :3])
    ref[:, 0] = 1.0
    d = their_quat_rotate(q, ref)
    return torch.atan2(d[:, 1], d[:, 0])


def their_heading_quat_inv(q: torch.Tensor) -> torch.Tensor:
    half = (-their_heading(q) / 2).unsqueeze(-1)
    axis = torch.zeros_like(q[:, :3])
    axis[:, 2] = 1.0
    xyz = axis / axis.norm(p=2, dim=-1, keepdim=True).clamp(min=1e-9) * half.sin()
    quat = torch.cat([xyz, half.cos()], dim=-1)
    return quat / quat.norm(p=2, dim=-1, keepdim=True).clamp(min=1e-9)


def their_observe(q: torch.Tensor, v: torch.Tensor):
    heading = their_heading_quat_inv(q)
    root = their_quat_mul(heading, q)
    t, j = v.shape[0], v.shape[1]
    flat = heading.unsqueeze(-2).repeat((1, j, 1)).view(t * j, 4)
    return root, their_quat_rotate(flat, v.reshape(t * j, 3)).view(t, j, 3)


# ----------------------------------------------------------------------------- ours


def pure_observe(q: torch.Tensor, v: torch.Tensor):
    saved = _api.use_core
    _api.use_core = lambda *xs: False  # the path CUDA tensors and autograd take
    try:
        return dt.canonicalize_with_vectors(q, v, up="z")
    finally:
        _api.use_core = saved


def core_observe(q: torch.Tensor, v: torch.Tensor):
    return dt.canonicalize_with_vectors(q, v, up="z")


# ----------------------------------------------------------------------------- timing


def best(fn: Callable[[], Any], min_time: float, sync: Callable[[], None]) -> float:
    """Best of >= 3 runs lasting >= `min_time` (at most 50), `sync` inside the timing."""
    return best_time(fn, min_time, max_reps=50, sync=sync)


def inputs(frames: int, dtype: torch.dtype, device: str):
    g = torch.Generator().manual_seed(frames)
    q = torch.randn(frames, 4, generator=g, dtype=torch.float64)
    q = q / q.norm(dim=-1, keepdim=True)  # theirs need unit quaternions
    v = torch.randn(frames, JOINTS, 3, generator=g, dtype=torch.float64)
    return q.to(device, dtype), v.to(device, dtype)


def _agree(a, b) -> float:
    return max(float((x.double() - y.double()).abs().max()) for x, y in zip(a, b))


def _row(
    name: str, device: str, dtype: torch.dtype, n: int, s: float, base: float, diff: float
) -> Dict[str, Any]:
    """One speed row: `s` seconds for `n` frames, `base` those of theirs, `diff` from theirs."""
    return {
        "impl": name,
        "device": device,
        "dtype": str(dtype).replace("torch.", ""),
        "frames": n,
        "seconds": s,
        "frames_per_s": n / s,
        "ratio": base / s,
        "max_abs_diff": diff,
        "agree": diff <= AGREE_TOL[dtype],
    }


def speed_rows(quick: bool, devices: Sequence[str] = ()) -> List[Dict[str, Any]]:
    sizes = [10**3, 10**4, 10**5] if quick else [10**3, 10**4, 10**5, 10**6]
    min_time = 0.05 if quick else 0.3
    devices = list(devices) or ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    rows: List[Dict[str, Any]] = []
    with torch.no_grad():
        for device in devices:
            sync = torch.cuda.synchronize if device == "cuda" else (lambda: None)
            impls = {"isaacgym": their_observe, "dirinv.torch pure": pure_observe}
            if device == "cpu":
                impls["dirinv.torch core"] = core_observe
            for dtype in (torch.float32, torch.float64):
                for n in sizes:
                    q, v = inputs(n, dtype, device)
                    want = their_observe(q, v)
                    base = None
                    for name, fn in impls.items():
                        s = best(lambda fn=fn, q=q, v=v: fn(q, v), min_time, sync)
                        base = s if base is None else base
                        diff = _agree(fn(q, v), want)
                        rows.append(_row(name, device, dtype, n, s, base, diff))
                    del q, v, want
    return rows


# ----------------------------------------------------------------------------- compiled


def compiled_observe(q: torch.Tensor, v: torch.Tensor):
    """The pure path as a compiled training loop calls it (tracing: never the core)."""
    return dt.canonicalize_with_vectors(q, v, up="z")


def compiled_rows(quick: bool, device: str = "cpu") -> List[Dict[str, Any]]:
    """Theirs and ours through ``torch.compile(dynamic=True)`` (inductor), per dtype and size;
    none under `quick` (the compiles take minutes)."""
    if quick:
        return []
    sizes = [10**3, 10**4, 10**5, 10**6]
    sync = torch.cuda.synchronize if device == "cuda" else (lambda: None)
    rows: List[Dict[str, Any]] = []
    with torch.no_grad():
        for dtype in (torch.float32, torch.float64):
            torch._dynamo.reset()
            impls = {
                "isaacgym compiled": torch.compile(their_observe, dynamic=True),
                "dirinv.torch pure compiled": torch.compile(
                    compiled_observe, dynamic=True, fullgraph=True
                ),
            }
            for n in sizes:
                q, v = inputs(n, dtype, device)
                want = their_observe(q, v)
                base = None
                for name, fn in impls.items():
                    s = best(lambda fn=fn, q=q, v=v: fn(q, v), 0.3, sync)
                    base = s if base is None else base
                    rows.append(_row(name, device, dtype, n, s, base, _agree(fn(q, v), want)))
                del q, v, want
    return rows


# ----------------------------------------------------------------------------- jumps


def _zup(q_xyzw: np.ndarray) -> np.ndarray:
    """A Y-up clip's root orientations seen in a Z-up world (+90 degrees about X first)."""
    s = math.sqrt(0.5)
    return dirinv.multiply(np.array([s, 0.0, 0.0, s]), q_xyzw)


def heading_jumps() -> List[Dict[str, Any]]:
    clips = {}
    backflip = SHARED / "deepmimic" / "humanoid3d_backflip.txt"
    if backflip.is_file():
        clips["deepmimic backflip (Z-up)"] = _zup(dirinv.read_deepmimic(backflip).root_quat)
    dance = SHARED / "bvh" / "cmu_90_28_breakdance.bvh"
    if dance.is_file():
        clips["cmu 90_28 breakdance (Z-up)"] = _zup(dirinv.read_bvh(dance).root_quat)
    rows = []
    for name, q in clips.items():
        t = torch.from_numpy(q)
        res = dt.motion_direction(t, up="z")
        row: Dict[str, Any] = {"clip": name, "frames": len(q)}
        for label, d in (("facing", "x"), ("motion", res.direction)):
            h = dt.calc_heading(t, d).numpy()
            jump = np.abs(np.angle(np.exp(1j * np.diff(h))))
            row[f"{label}_max_jump_deg"] = float(np.degrees(jump.max()))
            row[f"{label}_clearance_deg"] = math.degrees(float(dt.clearance(t, d, up="z").min()))
        rows.append(row)
    return rows


def run(quick: bool = False) -> List[Dict[str, Any]]:
    """Every speed row (eager, then compiled), then one row per clip of the heading jumps."""
    return speed_rows(quick) + compiled_rows(quick) + heading_jumps()


def print_rows(rows: List[Dict[str, Any]]) -> None:
    print(
        f"{'impl':<28}{'device':<7}{'dtype':<9}{'frames':>9}{'ms':>10}{'Mframes/s':>11}"
        f"{'ratio':>10}{'max diff':>10}"
    )
    for r in rows:
        print(
            f"{r['impl']:<28}{r['device']:<7}{r['dtype']:<9}{r['frames']:>9}"
            f"{1e3 * r['seconds']:>10.2f}{r['frames_per_s'] / 1e6:>11.2f}"
            f"{r['ratio']:>9.2f}x{r['max_abs_diff']:>10.1e}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="up to 1e5 frames, no compiled rows")
    ap.add_argument("--device", choices=["cpu", "cuda"], default="cpu", help="where to run")
    ap.add_argument("--json", type=Path, help="write every number to this JSON file")
    args = ap.parse_args()
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} torch threads, "
        f"dirinv {dirinv.get_num_threads()} threads"
    )
    if args.device == "cuda" and not torch.cuda.is_available():
        print("no CUDA device on this machine: nothing to run with --device cuda")
        return
    rows = speed_rows(args.quick, [args.device])
    print_rows(rows)
    compiled = compiled_rows(args.quick, args.device)
    if compiled:
        print("torch.compile(dynamic=True), inductor; ratio = theirs compiled / row")
        print_rows(compiled)
    elif args.quick:
        print("compiled rows: not under --quick (inductor compiles take minutes)")
    rows += compiled
    jumps = heading_jumps()
    for j in jumps:
        print(
            f"{j['clip']}: {j['frames']} frames, max per-frame heading jump "
            f"{j['facing_max_jump_deg']:.1f} deg facing (min clearance "
            f"{j['facing_clearance_deg']:.1f}) vs {j['motion_max_jump_deg']:.1f} deg motion "
            f"direction (min clearance {j['motion_clearance_deg']:.1f})"
        )
    if args.json:
        args.json.write_text(json.dumps({"speed": rows, "heading_jumps": jumps}, indent=1))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
