"""Synthetic AMASS clips and SMPL-H / SMPL-X body-model files with the real keys and shapes.

The body models are random but valid: a plausible rest skeleton (Y-up, +Z forward, +X the
body's left, metres), a template whose regressed joints land on it, random shape and pose
directions, skinning weights that sum to one, faces and (SMPL-X) landmarks in range. They
load in the ``smplx`` package, which is what the comparisons need; nothing here is a real
body model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: (joints, vertices, faces, shape directions, pose width) of the real files.
SMPLH = {"J": 52, "V": 6890, "F": 13776, "S": 16, "width": 156}
SMPLX = {"J": 55, "V": 10475, "F": 20908, "S": 400, "width": 165}

_BODY_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
# Rest joints of a standing SMPL body (Y up, +Z forward, +X left), roughly to scale.
_BODY_REST = np.array([
    [0.0, -0.35, 0.02], [0.06, -0.44, 0.01], [-0.06, -0.44, 0.01], [0.0, -0.24, -0.01],
    [0.1, -0.82, 0.0], [-0.1, -0.82, 0.0], [0.0, -0.1, 0.02], [0.09, -1.22, -0.04],
    [-0.09, -1.22, -0.04], [0.0, -0.05, 0.03], [0.11, -1.28, 0.08], [-0.11, -1.28, 0.08],
    [0.0, 0.18, -0.01], [0.08, 0.09, 0.0], [-0.08, 0.09, 0.0], [0.0, 0.27, 0.04],
    [0.18, 0.12, -0.01], [-0.18, 0.12, -0.01], [0.44, 0.1, -0.03], [-0.44, 0.1, -0.03],
    [0.7, 0.1, -0.02], [-0.7, 0.1, -0.02],
])  # fmt: skip


def parents(J: int) -> np.ndarray:
    """SMPL-H (52) or SMPL-X (55) kinematic tree, as kintree_table[0] (root -1)."""
    p = list(_BODY_PARENTS)
    first = 22
    if J == 55:
        p += [15, 15, 15]  # jaw, eyes
        first = 25
    for wrist, base in ((20, first), (21, first + 15)):
        for f in range(5):
            b = base + 3 * f
            p += [wrist, b, b + 1]
    return np.array(p)


def rest_joints(J: int) -> np.ndarray:
    """A plausible rest skeleton: the body above, fingers and face joints beyond it (J = 24:
    the body and two hand joints, as humanact12's files)."""
    rest = np.zeros((J, 3))
    rest[:22] = _BODY_REST
    if J == 24:
        rest[22:] = _BODY_REST[20:22] * [1.1, 1, 1]
        return rest
    par = parents(J)
    for j in range(22, J):
        p = par[j]
        if p == 15:  # jaw and eyes, in front of the head
            rest[j] = rest[15] + [0.03 * (j - 23), 0.02, 0.08]
        else:
            side = np.sign(rest[p, 0]) if p in (20, 21) else np.sign(rest[p, 0] or 1)
            finger = (j - (22 if J == 52 else 25)) % 15 // 3
            rest[j] = rest[p] + [side * 0.03, -0.004 * finger, 0.02 * (finger - 2)]
    return rest


def write_body_model(path: Path, J: int, seed: int = 0) -> Path:
    """An SMPL-H (J=52) or SMPL-X (J=55) model ``.npz`` with the real keys and shapes."""
    spec = SMPLH if J == 52 else SMPLX
    rng = np.random.default_rng(seed)
    V, F, S = spec["V"], spec["F"], spec["S"]
    v = rng.normal(scale=0.3, size=(V, 3))
    jr = np.zeros((J, V))
    target = rest_joints(J)
    for j in range(J):  # each joint regresses from its own 40 vertices
        idx = np.arange(40 * j, 40 * (j + 1))
        w = rng.uniform(0.1, 1.0, size=40)
        w /= w.sum()
        jr[j, idx] = w
        v[idx] += target[j] - w @ v[idx]
    weights = rng.uniform(size=(V, J))
    weights /= weights.sum(axis=1, keepdims=True)
    kt = np.stack([parents(J), np.arange(J)]).astype(np.int64)
    kt[0, 0] = 4294967295  # as the real files store the root's parent
    # float32 values (stored as float64): smplx rounds a model to float32 even when asked
    # for float64, so exact comparisons need numbers that survive it.
    arrays = {
        "v_template": v.astype(np.float32).astype(np.float64),
        "shapedirs": rng.normal(scale=0.01, size=(V, 3, S)).astype(np.float32).astype(np.float64),
        "J_regressor": jr.astype(np.float32).astype(np.float64),
        "kintree_table": kt,
        "weights": weights.astype(np.float32),
        "posedirs": np.zeros((V, 3, 9 * (J - 1)), dtype=np.float32),
        "f": rng.integers(0, V, size=(F, 3)).astype(np.uint32),
        "hands_componentsl": np.eye(45),
        "hands_componentsr": np.eye(45),
        "hands_meanl": rng.normal(scale=0.1, size=45),
        "hands_meanr": rng.normal(scale=0.1, size=45),
    }
    if J == 55:
        arrays["lmk_faces_idx"] = rng.integers(0, F, size=51).astype(np.int64)
        bary = rng.uniform(size=(51, 3))
        arrays["lmk_bary_coords"] = bary / bary.sum(axis=1, keepdims=True)
    np.savez(path, **arrays)
    return path


def amass_poses(T: int, width: int, seed: int = 1, dtype=np.float64) -> np.ndarray:
    """Smooth random axis-angle poses, the root standing up (a +90 degree turn about X)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, T)[:, None]
    amp = rng.uniform(0.1, 0.6, size=(1, width))
    phase = rng.uniform(0, 2 * np.pi, size=(1, width))
    poses = amp * np.sin(t * rng.uniform(0.5, 2.0, size=(1, width)) + phase)
    poses[:, :3] = [np.pi / 2, 0, 0] + 0.2 * poses[:, :3]
    return poses.astype(dtype)


def write_amass(
    path: Path,
    T: int = 60,
    width: int = 156,
    fps: float = 120.0,
    rate_key: str = "mocap_framerate",
    gender="male",
    seed: int = 1,
    dtype=np.float64,
    **override,
) -> Path:
    """An AMASS clip ``.npz``; ``override`` replaces (or, as None, removes) keys."""
    rng = np.random.default_rng(seed + 100)
    arrays = {
        "poses": amass_poses(T, width, seed, dtype),
        "trans": np.cumsum(rng.normal(scale=0.01, size=(T, 3)), axis=0).astype(dtype),
        "betas": rng.normal(size=16),
        "gender": np.array(gender),
        rate_key: np.array(fps),
    }
    if width == 165:
        arrays["surface_model_type"] = np.array("smplx")
    arrays.update(override)
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})
    return path


def write_humanml3d_corpus(work: Path, rows, rates=(120.0, 100.0, 60.0, 150.0), seed: int = 0):
    """A synthetic AMASS corpus laid out as HumanML3D's notebooks expect, for index ``rows``
    ((source_path, start_frame, end_frame, new_name), e.g. real ones from its index.csv):
    ``work/amass_data/X/NAME_poses.npz`` long enough for every row's trim and crop (rates
    taken in turn from ``rates``, gender male or female in turn), SMPL-H models
    ``work/body_models/smplh/{male,female}/model.npz`` and ``work/index.csv``. humanact12
    rows get a (T, 24, 3) joints file in ``work/pose_data/humanact12/humanact12/``.
    Returns the index path."""
    from dirinv.humanml3d._build import TRIMS

    work = Path(work)
    for g, s in (("male", seed), ("female", seed + 5)):
        (work / "body_models" / "smplh" / g).mkdir(parents=True, exist_ok=True)
        write_body_model(work / "body_models" / "smplh" / g / "model.npz", 52, seed=s)
    need = {}
    for src, start, end, _ in rows:
        trim = sum(n for name, n in TRIMS if name in src)
        need[src] = max(need.get(src, 0), trim + max(int(end), int(start) + 2) + 1)
    rng = np.random.default_rng(seed)
    for k, (src, frames) in enumerate(sorted(need.items())):
        rel = src.replace("./pose_data/", "", 1)
        if "humanact12" in src:
            path = work / "pose_data" / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            walk = np.cumsum(rng.normal(scale=0.01, size=(60, 24, 3)), axis=0)
            np.save(path, (walk + rest_joints(24)).astype(np.float32))
            continue
        fps = rates[k % len(rates)]
        path = (work / "amass_data" / rel).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        T = int(frames * int(fps / 20)) + 1
        write_amass(path, T=T, fps=fps, gender=("male", "female")[k % 2], seed=seed + k)
    index = work / "index.csv"
    lines = ["source_path,start_frame,end_frame,new_name"] + [",".join(map(str, r)) for r in rows]
    index.write_text("\n".join(lines) + "\n")
    return index
