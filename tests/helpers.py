"""Shared helpers of the test suite: random inputs, comparisons, paths to the real data."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import dirinv

#: The source tree (README.md lives there). ``DIRINV_REPO`` overrides it, for a run of the
#: tests copied out of the tree against an installed wheel (``make test-wheel``).
REPO = Path(os.environ.get("DIRINV_REPO") or Path(__file__).resolve().parents[1])
#: The real motion capture: ``$DIRINV_SHARED/data``, by default ``../shared/data`` beside the
#: repository. Tests that need it skip cleanly when it is absent.
SHARED = Path(os.environ.get("DIRINV_SHARED") or REPO / ".." / "shared")
DATA = SHARED / "data"
DEEPMIMIC = DATA / "deepmimic"
BVH_DIR = DATA / "bvh"
BVH_FILES = sorted(BVH_DIR.glob("*.bvh")) if BVH_DIR.is_dir() else []

needs_bvh = pytest.mark.shared("bvh")
#: Parametrises a test's ``path`` over the shared BVH files (one skipped case without them).
bvh_files = pytest.mark.parametrize(
    "path", BVH_FILES or [pytest.param(None, marks=needs_bvh)], ids=lambda p: getattr(p, "stem", "")
)

#: Named root axes, negative ones included.
AXES = ["x", "y", "z", "-x", "-y", "-z"]
#: Arbitrary (non-unit, mixed-sign) motion directions in the root frame.
VECTORS = [(0.3, -0.2, 0.9), (1.0, 2.0, -3.0), (-0.05, 1.0, 0.02)]
DIRECTIONS = AXES + VECTORS

#: Tolerances per dtype: (absolute, relative) for values of order 1.
TOL = {np.float64: 1e-12, np.float32: 1e-5}


def random_quats(rng: np.random.Generator, shape, dtype=np.float64) -> np.ndarray:
    """Random rotations, deliberately not unit (norms spread over [0.2, 5])."""
    q = rng.normal(size=tuple(shape) + (4,))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q *= np.exp(rng.uniform(np.log(0.2), np.log(5.0), size=tuple(shape) + (1,)))
    return q.astype(dtype)


def yaw_about_up(phi, up: str) -> np.ndarray:
    """Rotation(s) about +up by ``phi``, (x, y, z, w)."""
    phi = np.asarray(phi, dtype=np.float64)
    s, c = np.sin(phi / 2), np.cos(phi / 2)
    z = np.zeros_like(phi)
    parts = [z, s, z, c] if up == "y" else [z, z, s, c]
    return np.stack(parts, axis=-1)


def to_xyzw(q: np.ndarray, scalar_first: bool) -> np.ndarray:
    return np.asarray(q)[..., [1, 2, 3, 0]] if scalar_first else np.asarray(q)


def to_layout(q_xyzw: np.ndarray, scalar_first: bool) -> np.ndarray:
    return np.asarray(q_xyzw)[..., [3, 0, 1, 2]] if scalar_first else np.asarray(q_xyzw)


def rotation_distance(a, b) -> np.ndarray:
    """Distance between quaternions as rotations, blind to the sign: min(|a - b|, |a + b|)
    of the normalised inputs (any layout, as long as both share it)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def angle_distance(a, b) -> np.ndarray:
    """|a - b| on the circle (so pi and -pi + tiny are close)."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return np.abs(np.angle(np.exp(1j * d)))


def assert_rotations_close(a, b, atol: float, mask=None) -> None:
    d = rotation_distance(a, b)
    if mask is not None:
        d = d[mask]
    if d.size:
        worst = int(np.argmax(d))
        assert d.max() <= atol, f"max rotation distance {d.max():.3g} > {atol:g} at {worst}"


def assert_angles_close(a, b, atol: float, mask=None) -> None:
    d = angle_distance(a, b)
    if mask is not None:
        d = d[mask]
    if d.size:
        assert d.max() <= atol, f"max angle distance {d.max():.3g} > {atol:g}"


def deepmimic_clips():
    """The motion clips of ../shared/data/deepmimic (not the character file), sorted."""
    if not DEEPMIMIC.is_dir():
        return []
    return sorted(p for p in DEEPMIMIC.glob("humanoid3d_*.txt") if "character" not in p.name)


def quat_close(a, b):
    """Largest 1 - |a . b| over rows: 0 when a and b are the same rotations (q ~ -q)."""
    a = np.asarray(a) / np.linalg.norm(a, axis=-1, keepdims=True)
    b = np.asarray(b) / np.linalg.norm(b, axis=-1, keepdims=True)
    return float(np.max(1.0 - np.abs(np.sum(a * b, axis=-1))))


def read_shared_bvh():
    """Every shared BVH file read with the defaults, by stem (for module-scoped fixtures)."""
    return {p.stem: dirinv.read_bvh(p) for p in BVH_FILES}


def read_shared_walk():
    """The shared DeepMimic walk clip as a Motion; skips the test when it is absent."""
    path = DEEPMIMIC / "humanoid3d_walk.txt"
    if not path.is_file():
        pytest.skip("../shared/data/deepmimic is absent")
    return dirinv.read_deepmimic(path)


def torch_calls(mode):
    """Every function and drop-in of dirinv.torch (but motion_direction, a search on the CPU)
    with ``on_invalid=mode``, as a function of (q (N, 4), v (N, 3), vj (N, 2, 3)), by name.
    Conventions and directions vary across the calls; the direction vectors are literals, as
    in a training loop's code (a float that dynamo reads from outside the compiled function
    is traced symbolically under ``dynamic=True``). Needs torch (imported here)."""
    import dirinv.torch as dt
    from dirinv.torch import isaaclab, protomotions

    kw = {"on_invalid": mode}
    return {
        "yaw_angle": lambda q, v, vj: dt.yaw_angle(q, (0.3, -0.2, 0.9), up="z", **kw),
        "yaw_quat": lambda q, v, vj: dt.yaw_quat(q, "x", **kw),
        "canonicalize": lambda q, v, vj: dt.canonicalize(q, "-z", scalar_first=True, **kw),
        "clearance": lambda q, v, vj: dt.clearance(q, (1.0, 2.0, -3.0), **kw),
        "rotate": lambda q, v, vj: dt.rotate(q, v, **kw),
        "multiply": lambda q, v, vj: dt.multiply(q, q.flip(0), **kw),
        "to_invariant": lambda q, v, vj: dt.to_invariant(q[:, None], vj, up="z", **kw),
        "canonicalize_with_vectors": lambda q, v, vj: dt.canonicalize_with_vectors(q, vj, **kw),
        "calc_heading": lambda q, v, vj: dt.calc_heading(q, **kw),
        "calc_heading_quat": lambda q, v, vj: dt.calc_heading_quat(q, (0.3, -0.2, 0.9), **kw),
        "calc_heading_quat_inv": lambda q, v, vj: dt.calc_heading_quat_inv(q, up="y", **kw),
        "protomotions.calc_heading_quat_inv": lambda q, v, vj: protomotions.calc_heading_quat_inv(
            q, True, **kw
        ),
        "isaaclab.yaw_quat": lambda q, v, vj: isaaclab.yaw_quat(q, scalar_first=True, **kw),
        "isaaclab.quat_apply_yaw": lambda q, v, vj: isaaclab.quat_apply_yaw(
            q, v, (-0.05, 1.0, 0.02), **kw
        ),
    }


#: The identity quaternion (x, y, z, w).
IDENT = [0.0, 0.0, 0.0, 1.0]
#: The per-row yaw functions.
ROW_FUNCS = [dirinv.yaw_angle, dirinv.yaw_quat, dirinv.canonicalize, dirinv.clearance]


def _quat_calls():
    """Every public function as f(quat) with the other arguments fixed and valid."""
    calls = {f.__name__: f for f in ROW_FUNCS}
    calls["rotate"] = lambda q, **kw: dirinv.rotate(q, np.ones(np.shape(q)[:-1] + (3,)), **kw)
    calls["to_invariant"] = lambda q, **kw: dirinv.to_invariant(
        q, np.ones(np.shape(q)[:-1] + (3,)), **kw
    )
    calls["cwv"] = lambda q, **kw: dirinv.canonicalize_with_vectors(
        q, np.ones(np.shape(q)[:-1] + (2, 3)), **kw
    )
    calls["multiply a"] = lambda q, **kw: dirinv.multiply(q, np.ones(np.shape(q)), **kw)
    return calls


#: Every batch function as ``f(quat, **conventions)``, by name (tests of bad arguments and rows).
QUAT_CALLS = _quat_calls()
_NAME_OF = {"multiply a": "a"}


def arg_name(call: str) -> str:
    """The argument a call of QUAT_CALLS passes its quaternions as (``a`` for multiply)."""
    return _NAME_OF.get(call, "quat")
