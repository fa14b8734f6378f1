"""dirinv on PyTorch tensors: the NumPy API's functions, tensors in, tensors out.

``import dirinv.torch`` (opt-in; ``pip install "dirinv[torch]"``) gives :func:`yaw_angle`,
:func:`yaw_quat`, :func:`canonicalize`, :func:`clearance`, :func:`rotate`, :func:`multiply`,
:func:`to_invariant`, :func:`canonicalize_with_vectors` and :func:`motion_direction` with
the names, conventions (``up``, ``scalar_first``, ``direction``), defaults, broadcasting and
error messages of :mod:`dirinv`, and drop-ins that give the originals' outputs element for
element (signed zeros included) with a guard on singular frames and a ``direction=``:
:mod:`dirinv.torch.isaacgym` (IsaacGymEnvs, ASE, PHC, MimicKit: :func:`calc_heading`,
:func:`calc_heading_quat`, :func:`calc_heading_quat_inv`, also exported here),
:mod:`dirinv.torch.protomotions` (the same with ProtoMotions' ``w_last``) and
:mod:`dirinv.torch.isaaclab` (IsaacLab 2 and 3: ``yaw_quat``, which returns the yaw, and
``quat_apply_yaw``). Results keep the input's dtype and device.

Two paths, chosen per call:

- **the Rust core**, for CPU tensors that need no gradient: the tensors are handed to the
  core as NumPy views (``Tensor.numpy()``, no copy), results come back as views
  (``torch.from_numpy``) and ``out=`` tensors are written in place; a non-contiguous input
  is made contiguous once. Results are bitwise those of the NumPy API.
- **pure torch** (:mod:`dirinv.torch._pure`), for any other device (CUDA, ...), tensors
  that require grad under grad mode, float16/bfloat16 (computed in float32) and code being
  traced by ``torch.compile``: the same math and guards as the core, batched, with finite
  gradients on singular frames. With ``on_invalid="raise"`` rows are checked as in the NumPy
  API on the CPU (zero-norm and non-finite rows named by index, ``ValueError``). On any other
  device, and under ``torch.compile``, the check is ``torch._assert_async`` on the device:
  nothing is read back to the host (no ``.item()``, ``bool(tensor)``, ``nonzero``), so a call
  neither synchronises nor breaks a CUDA graph capture or a ``fullgraph=True`` compile; a
  bad row then fails with a ``RuntimeError`` that names the argument, not the row.
  ``on_invalid="nan"`` checks nothing and gives NaN rows.

Host reads that remain, by request only: ``direction="auto"``, ``"exact"`` and ``"grid"``
(a search on the CPU) and a ``direction`` given as a tensor (read once); pass the search's
result (a :class:`dirinv.MotionDirection` or a tuple) inside a training loop.

The searches run on a CPU NumPy copy of the quaternions (all rows as one clip);
:func:`motion_direction` does the same and returns the NumPy API's :class:`dirinv.MotionDirection`.

Examples
--------
>>> import math, torch, dirinv.torch as dt
>>> q = torch.tensor([[0.0, math.sin(0.25), 0.0, math.cos(0.25)]], requires_grad=True)
>>> theta = dt.yaw_angle(q)            # pure torch: q requires grad
>>> theta.sum().backward()
>>> theta.detach(), q.grad.abs().max() > 0
(tensor([-0.5000]), tensor(True))
"""

from __future__ import annotations

try:
    import torch  # noqa: F401 - optional: say what to install when it is missing
except ImportError as e:
    raise ImportError(
        'dirinv.torch needs PyTorch: pip install "dirinv[torch]" (or torch itself, see '
        "https://pytorch.org)."
    ) from e

from . import isaacgym, isaaclab, protomotions
from ._api import (
    canonicalize,
    canonicalize_with_vectors,
    clearance,
    motion_direction,
    multiply,
    rotate,
    to_invariant,
    yaw_angle,
    yaw_quat,
)
from .isaacgym import calc_heading, calc_heading_quat, calc_heading_quat_inv

__all__ = [
    "yaw_angle",
    "yaw_quat",
    "canonicalize",
    "clearance",
    "rotate",
    "multiply",
    "to_invariant",
    "canonicalize_with_vectors",
    "motion_direction",
    "calc_heading",
    "calc_heading_quat",
    "calc_heading_quat_inv",
    "isaacgym",
    "isaaclab",
    "protomotions",
]
