"""dirinv: robust direction invariance for character animation.

Removes the root's rotation about the vertical axis from motion-capture features, about
the conventional facing direction (DIF) or about a *motion direction* chosen to stay far
from vertical over the clip (DIM), after Ma, Yang, Guo and Yin, "Towards Robust Direction
Invariance in Character Animation" (Pacific Graphics 2019). The hot loops are Rust
(``dirinv._core``); :mod:`dirinv.reference` is a pure-NumPy reference of the same math.

Conventions (keyword arguments of every function): ``up="y"`` or ``"z"``;
``scalar_first=False`` for (x, y, z, w) quaternions, ``True`` for (w, x, y, z).
"""

import importlib
import os
from typing import Any

from . import _core

# A forked child (multiprocessing's "fork", torch DataLoader workers, os.fork) has none of
# the parent's pool threads: without this, its first parallel call would wait forever.
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_core._after_fork_in_child)
from ._core import get_num_threads, set_num_threads
from ._feature_set import Features
from ._features import features
from ._kinematics import ForwardKinematics, forward_kinematics
from ._quat import multiply, rotate, up_in_root
from ._reconstruct import Reconstruction, reconstruct
from ._samples import sample_path, samples
from ._yaw import (
    canonicalize,
    canonicalize_with_vectors,
    clearance,
    to_invariant,
    yaw_angle,
    yaw_quat,
)
from .io import MotionFileError, read_amass, read_bvh, read_deepmimic, read_motion
from .motion import Motion
from .rotations import (
    axis_angle_to_quat,
    matrix_to_quat,
    matrix_to_sixd,
    quat_to_axis_angle,
    quat_to_matrix,
    quat_to_sixd,
    quat_to_tan_norm,
    sign_continuous,
    sixd_to_matrix,
    sixd_to_quat,
)
from .search import (
    ClearanceReport,
    MotionDirection,
    clearance_report,
    fibonacci_sphere,
    motion_direction,
)

__version__ = _core.__version__


def __getattr__(name: str) -> Any:
    # ``dirinv.plot`` on first use, so that importing dirinv never imports matplotlib.
    if name == "plot":
        return importlib.import_module(".plot", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "axis_angle_to_quat",
    "canonicalize",
    "canonicalize_with_vectors",
    "clearance",
    "features",
    "Features",
    "clearance_report",
    "ClearanceReport",
    "fibonacci_sphere",
    "forward_kinematics",
    "ForwardKinematics",
    "get_num_threads",
    "matrix_to_quat",
    "matrix_to_sixd",
    "Motion",
    "MotionFileError",
    "motion_direction",
    "MotionDirection",
    "multiply",
    "quat_to_axis_angle",
    "quat_to_matrix",
    "quat_to_sixd",
    "quat_to_tan_norm",
    "reconstruct",
    "Reconstruction",
    "read_amass",
    "read_bvh",
    "read_deepmimic",
    "read_motion",
    "rotate",
    "sample_path",
    "samples",
    "set_num_threads",
    "sign_continuous",
    "sixd_to_matrix",
    "sixd_to_quat",
    "to_invariant",
    "up_in_root",
    "yaw_angle",
    "yaw_quat",
]
