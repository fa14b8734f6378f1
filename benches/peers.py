"""The peers of the kernel benchmark (benches/bench.py, section (a)): the same canonicalization
(Z-up, direction +X, (x, y, z, w) quaternions) in tight NumPy, in scipy's ``Rotation``, and in
IsaacGym's PyTorch observation code (the one copy of which is ``benches/bench_torch.py``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Dict, Optional

import numpy as np

HERE = Path(__file__).resolve().parent


def numpy_closed_form(q: np.ndarray, v: np.ndarray):
    """Z-up, direction +X, (x, y, z, w): the math of dirinv in tight NumPy, fresh outputs."""
    q = q / np.sqrt(np.einsum("ij,ij->i", q, q))[:, None]
    x, y, z, w = q.T
    # Horizontal part of g(+X): first column of the rotation matrix, (r'_x, r'_y).
    hx = 1 - 2 * (y * y + z * z)
    hy = 2 * (x * y + w * z)
    n = np.hypot(hx, hy)
    ok = n > 0
    inv = np.divide(1, n, out=np.zeros_like(n), where=ok)
    c = np.where(ok, hx * inv, 1)  # theta = -heading(r')
    s = -hy * inv
    wh = np.sqrt(np.maximum(0.5 * (1 + c), 0))
    sh = np.copysign(np.sqrt(np.maximum(0.5 * (1 - c), 0)), s)
    g0 = np.stack([wh * x - sh * y, wh * y + sh * x, wh * z + sh * w, wh * w - sh * z], axis=-1)
    out = np.empty_like(v)
    c = c[:, None]
    s = s[:, None]
    vx, vy = v[..., 0], v[..., 1]
    np.multiply(c, vx, out=out[..., 0])
    out[..., 0] -= s * vy
    np.multiply(s, vx, out=out[..., 1])
    out[..., 1] += c * vy
    out[..., 2] = v[..., 2]
    return g0, out


def scipy_rotation(q: np.ndarray, v: np.ndarray):
    from scipy.spatial.transform import Rotation

    r = Rotation.from_quat(q)
    fwd = r.apply([1.0, 0.0, 0.0])
    theta = -np.arctan2(fwd[:, 1], fwd[:, 0])
    gy = Rotation.from_rotvec(theta[:, None] * np.array([0.0, 0.0, 1.0]))
    g0 = (gy * r).as_quat()
    m = gy.as_matrix()
    return g0, np.matmul(v, m.transpose(0, 2, 1))


_TORCH: Any = False


def _torch():
    global _TORCH
    if _TORCH is False:
        try:
            import torch

            _TORCH = torch
        except Exception:  # noqa: BLE001 - any import failure means "no torch"
            _TORCH = None
    return _TORCH


_TORCH_FNS: Optional[Dict[str, Any]] = None


def _torch_fns() -> Dict[str, Any]:
    """IsaacGym's torch_jit_utils heading code (MimicKit's torch_util has the same)."""
    global _TORCH_FNS
    if _TORCH_FNS is not None:
        return _TORCH_FNS
    torch = _torch()
    # The one copy of their code, in benches/bench_torch.py (section (e) runs it too).
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    from bench_torch import their_observe as observe

    # Eager: the TorchScript versions (IsaacGym decorates these with torch.jit.script) spend
    # tens of ms per call re-profiling for many calls after each new shape, which would
    # measure the JIT, not the math. Set DIRINV_BENCH_TORCH_JIT=1 to script them anyway.
    fns = {"observe": observe, "scripted": False}
    if os.environ.get("DIRINV_BENCH_TORCH_JIT") == "1":
        import warnings

        warnings.filterwarnings("ignore", category=FutureWarning, module="torch")
        fns["observe"] = torch.jit.script(observe)
        fns["scripted"] = True
    _TORCH_FNS = fns
    return fns


def torch_isaacgym(q: np.ndarray, v: np.ndarray):
    torch = _torch()
    observe = _torch_fns()["observe"]
    with torch.no_grad():
        g0, out = observe(torch.from_numpy(q), torch.from_numpy(v))
    return g0.numpy(), out.numpy()
