"""Quality of synthesised motion without ground truth, and learning speed, in NumPy.

Poses are compared as *descriptors* (:func:`pose_descriptor`): root-relative joint positions
with the root's yaw about the group's direction removed, so that the same pose at any heading
or place has the same descriptor, whatever feature set produced it. Distances are RMS per
joint, in metres.
"""

from __future__ import annotations

from typing import List, Optional, Sequence, Tuple

import numpy as np

import dirinv

Array = np.ndarray


def pose_descriptor(
    positions: Array, root_quat: Array, direction: Sequence[float], up: str = "y"
) -> Array:
    """Heading-free pose of every frame: ``yaw_quat(g_t, r) (P_tj - p_t)``, flattened.

    Parameters
    ----------
    positions : ndarray, shape (T, J, 3)
        Global joint positions, joint 0 the root, metres.
    root_quat : ndarray, shape (T, 4)
        Root orientations (x, y, z, w), need not be unit.
    direction : array_like of 3 floats
        Root-frame direction whose yaw is removed (:func:`dirinv.yaw_quat`).
    up : {"y", "z"}

    Returns
    -------
    ndarray, shape (T, 3 J)

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[[0.0, 1, 0], [1.0, 1, 0]]])
    >>> q = np.array([[0.0, np.sin(np.pi / 4), 0, np.cos(np.pi / 4)]])  # 90 deg about +y
    >>> pose_descriptor(P, q, (1.0, 0, 0)).round(6).tolist()
    [[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]
    """
    P = np.asarray(positions, dtype=np.float64)
    q = np.asarray(root_quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    gy = dirinv.yaw_quat(q, np.asarray(direction, dtype=np.float64), up=up)
    rel = P - P[:, :1]
    out = dirinv.rotate(gy[:, None, :], rel)
    return np.asarray(out).reshape(P.shape[0], -1)


def nearest_distance(queries: Array, reference: Array, chunk: int = 2048) -> Array:
    """RMS-per-joint distance (metres) of every query descriptor to its nearest reference.

    Parameters
    ----------
    queries : ndarray, shape (N, 3 J)
    reference : ndarray, shape (M, 3 J)

    Returns
    -------
    ndarray, shape (N,)

    Examples
    --------
    >>> ref = np.zeros((3, 6)); ref[1, 0] = 1.0
    >>> nearest_distance(np.array([[0.9, 0, 0, 0, 0, 0]]), ref).round(4).tolist()
    [0.0707]
    """
    Q = np.asarray(queries, dtype=np.float64)
    R = np.asarray(reference, dtype=np.float64)
    if Q.ndim != 2 or R.ndim != 2 or Q.shape[1] != R.shape[1] or R.shape[0] == 0:
        raise ValueError(f"descriptors of shapes {Q.shape} and {R.shape} do not match")
    joints = Q.shape[1] / 3.0
    r2 = np.einsum("ij,ij->i", R, R)
    out = np.empty(Q.shape[0])
    for s in range(0, Q.shape[0], chunk):
        q = Q[s : s + chunk]
        d2 = np.einsum("ij,ij->i", q, q)[:, None] + r2[None] - 2.0 * q @ R.T
        out[s : s + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0) / joints)
    return out


def time_to_leave(distance: Array, threshold: float, fps: float, hold_s: float = 0.5) -> float:
    """Seconds until the motion leaves the data; its length ``(len(distance) - 1) / fps`` if it
    never does (frame ``i`` is at ``i / fps`` s, frame 0 the seed).

    The motion has left the data at the first frame of the first run of frames, at least
    ``hold_s`` long, whose nearest-neighbour distance exceeds ``threshold`` (the 99th
    percentile of real held-out frames: real motion passes it 1 % of the time, rarely for
    half a second in a row).

    Examples
    --------
    >>> d = np.r_[np.zeros(30), np.ones(20)]
    >>> time_to_leave(d, 0.5, fps=10.0, hold_s=0.5)
    3.0
    >>> time_to_leave(np.zeros(51), 0.5, fps=10.0)
    5.0
    """
    d = np.asarray(distance, dtype=np.float64)
    hold = max(1, int(round(hold_s * fps)))
    above = d > threshold
    run = 0
    for i, a in enumerate(above):
        run = run + 1 if a else 0
        if run >= hold:
            return float((i - hold + 1) / fps)
    return float((len(d) - 1) / fps)


def pose_speed(desc: Array, fps: float) -> Array:
    """Mean joint speed of each frame step (m/s) in the heading-free pose, shape (T - 1,)."""
    D = np.asarray(desc, dtype=np.float64)
    J = D.shape[1] // 3
    v = np.diff(D.reshape(D.shape[0], J, 3), axis=0) * fps
    return np.asarray(np.linalg.norm(v, axis=-1).mean(axis=1))


def bone_length_error(positions: Array, parents: Sequence[int], offsets: Array) -> Array:
    """Per frame, the mean relative error of the bone lengths against the skeleton's offsets.

    Bones of zero length (coincident joints) are left out. Shape (T,).

    Examples
    --------
    >>> P = np.array([[[0.0, 0, 0], [0, 1.1, 0]]])
    >>> bone_length_error(P, [-1, 0], np.array([[0.0, 0, 0], [0, 1, 0]])).round(6).tolist()
    [0.1]
    """
    P = np.asarray(positions, dtype=np.float64)
    par = np.asarray(parents)
    rest = np.linalg.norm(np.asarray(offsets, dtype=np.float64), axis=-1)
    bones = [j for j in range(len(par)) if par[j] >= 0 and rest[j] > 1e-6]
    if not bones:
        return np.zeros(P.shape[0])
    b = np.array(bones)
    length = np.linalg.norm(P[:, b] - P[:, par[b]], axis=-1)
    return np.asarray(np.abs(length / rest[b] - 1.0).mean(axis=1))


def binned(values: Array, fps: float, seconds: float = 1.0) -> Array:
    """Means of consecutive ``seconds``-long bins (the last, partial bin dropped)."""
    n = max(1, int(round(seconds * fps)))
    v = np.asarray(values, dtype=np.float64)
    k = len(v) // n
    return np.asarray(v[: k * n].reshape(k, n).mean(axis=1))


def steps_to_reach(curve: Sequence[Tuple[int, float]], target: float) -> Optional[int]:
    """The first logged step whose value is at most ``target``; None if none is.

    Examples
    --------
    >>> steps_to_reach([(10, 0.5), (20, 0.3), (30, 0.2)], 0.3)
    20
    >>> steps_to_reach([(10, 0.5)], 0.1) is None
    True
    """
    for step, value in curve:
        if value <= target:
            return int(step)
    return None


def synthesis_metrics(
    desc: Array,
    positions: Array,
    fps: float,
    *,
    reference: Array,
    threshold: float,
    data_speed: float,
    data_height: float,
    data_root_speed: float,
    parents: Sequence[int],
    offsets: Array,
    up_axis: int = 1,
    tail_s: float = 2.0,
) -> Tuple[List[Tuple[str, float]], List[Tuple[str, List[float]]]]:
    """Scalar metrics and per-second curves of one synthesised sequence.

    Parameters
    ----------
    desc : ndarray, shape (T, 3 J)
        Its pose descriptors (:func:`pose_descriptor`).
    positions : ndarray, shape (T, J, 3)
        Its global joint positions (metres).
    fps : float
    reference : ndarray, shape (M, 3 J)
        Descriptors of the training poses.
    threshold : float
        99th percentile of the real held-out frames' nearest distance to ``reference``.
    data_speed, data_height, data_root_speed : float
        The real held-out motion's mean pose speed (m/s), mean root height (m) and mean
        horizontal root speed (m/s).
    parents, offsets : skeleton, for the bone lengths.
    up_axis : int
        Index of the vertical in positions.
    tail_s : float
        Length of the final window the tail metrics average over.

    Returns
    -------
    scalars : list of (metric, value)
        ``leave_s`` (:func:`time_to_leave`), ``nn_dist_tail`` (mean distance over the tail,
        in units of ``threshold``), ``speed_ratio`` and ``speed_ratio_tail`` (pose speed over
        all / the tail, relative to the data's: near 0 is freezing), ``root_height_drift_m``
        (mean |root height - data's| over the tail), ``root_speed_ratio`` (horizontal root
        speed over the tail, relative to the data's), ``bone_length_error_tail`` (mean
        relative bone-length error over the tail).
    curves : list of (name, per-second values)
        ``nn_dist`` (in units of ``threshold``), ``speed_ratio``, ``bone_length_error``.
    """
    dist = nearest_distance(desc, reference)
    speed = pose_speed(desc, fps)
    P = np.asarray(positions, dtype=np.float64)
    tail = max(1, int(round(tail_s * fps)))
    h = [i for i in range(3) if i != up_axis]
    root = P[:, 0]
    root_speed = np.linalg.norm(np.diff(root[:, h], axis=0), axis=-1) * fps
    bones = bone_length_error(P, parents, offsets)
    scalars = [
        ("leave_s", time_to_leave(dist, threshold, fps)),
        ("nn_dist_tail", float(dist[-tail:].mean() / threshold)),
        ("speed_ratio", float(speed.mean() / data_speed)),
        ("speed_ratio_tail", float(speed[-tail:].mean() / data_speed)),
        ("root_height_drift_m", float(np.abs(root[-tail:, up_axis] - data_height).mean())),
        ("root_speed_ratio", float(root_speed[-tail:].mean() / max(data_root_speed, 1e-6))),
        ("bone_length_error_tail", float(bones[-tail:].mean())),
    ]
    curves = [
        ("nn_dist", (binned(dist, fps) / threshold).tolist()),
        ("speed_ratio", (binned(speed, fps) / data_speed).tolist()),
        ("bone_length_error", binned(bones, fps).tolist()),
    ]
    return scalars, curves
