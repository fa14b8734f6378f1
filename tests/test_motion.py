"""The Motion container: construction checks that name the bad argument, conventions checked
even when a Motion brings its own, .npz round trip and its refusals."""

from __future__ import annotations

import numpy as np
import pytest

import dirinv

SAMPLE = dirinv.samples()[0]


def _motion(**kw):
    args = dict(
        joint_names=["root", "head"],
        parents=[-1, 0],
        offsets=[[0, 0, 0], [0, 1, 0]],
        frame_time=1 / 30,
        up="y",
        root_pos=np.zeros((2, 3)),
        local_quat=np.tile([0.0, 0, 0, 1], (2, 2, 1)),
    )
    args.update(kw)
    return dirinv.Motion(**args)


def test_motion_constructor_misuse_names_the_argument():
    _motion()  # the valid one
    bad_q = np.tile([0.0, 0, 0, 1], (2, 2, 1))
    bad_q[1, 1, 2] = np.nan
    zero_q = np.tile([0.0, 0, 0, 1], (2, 2, 1))
    zero_q[1, 1] = 0
    cases = [
        (dict(joint_names="ab"), TypeError, "`joint_names` must be a list"),
        (dict(offsets=[0, 0, 0]), ValueError, r"Expected `offsets` to have shape \(2, 3\)"),
        (dict(offsets="abc"), TypeError, "`offsets` must hold real numbers"),
        (dict(parents=[-1, 0.5]), ValueError, "`parents` must hold integer joint indices"),
        (dict(parents=["a", "b"]), TypeError, "`parents` must hold real numbers"),
        (dict(frame_time="fast"), TypeError, "`frame_time` must be a number of seconds"),
        (dict(root_pos=[["a"] * 3] * 2), TypeError, "`root_pos` must hold real numbers"),
        (dict(local_quat=bad_q), ValueError, r"local_quat\[1, 1\] is not finite"),
        (dict(local_quat=zero_q), ValueError, r"local_quat\[1, 1\] has zero norm"),
        (dict(root_pos=[[0, 0, 0], [0, np.inf, 0]]), ValueError, r"root_pos\[1\] is not finite"),
    ]
    for kw, exc, msg in cases:
        with pytest.raises(exc, match=msg):
            _motion(**kw)


@pytest.mark.parametrize("frames", [3, 300, 5000])
def test_the_first_bad_row_is_named_in_every_dtype_and_layout(frames):
    """The core's one-pass check (float32/float64, C-contiguous) and NumPy's (other dtypes,
    strided arrays) name the same first bad row, across the core's groups of rows."""
    rng = np.random.default_rng(frames)
    for where in (0, frames // 2, frames - 1):
        for kind in ("nan", "inf", "zero"):
            q = rng.normal(size=(frames, 2, 4))
            q[where, 1] = 0.0 if kind == "zero" else 0.5
            if kind != "zero":
                q[where, 1, 3] = np.nan if kind == "nan" else -np.inf
            q[-1, 0, 0] = np.nan if where < frames - 1 else q[-1, 0, 0]  # a later bad row
            msg = (
                rf"local_quat\[{where}, 1\] has zero norm"
                if kind == "zero"
                else rf"local_quat\[{where}, 1\] is not finite"
            )
            for arr in (q, q.astype(np.float32), np.asfortranarray(q), q.astype(np.float16)):
                with pytest.raises(ValueError, match=msg):
                    _motion(root_pos=np.zeros((frames, 3)), local_quat=arr)
        root = np.zeros((frames, 3))
        root[where, 2] = np.inf
        with pytest.raises(ValueError, match=rf"root_pos\[{where}\] is not finite"):
            _motion(root_pos=root, local_quat=np.tile([0.0, 0, 0, 1], (frames, 2, 1)))
    zero_root = np.zeros((frames, 3))  # zero vectors are fine, only quaternions need a norm
    _motion(root_pos=zero_root, local_quat=np.tile([0.0, 0, 0, 1.0], (frames, 2, 1)))


def test_convention_arguments_are_checked_even_for_a_motion():
    m = dirinv.read_motion(SAMPLE)
    q = m.root_quat
    for fn in (dirinv.canonicalize, dirinv.clearance, dirinv.motion_direction):
        for x in (m, q):
            with pytest.raises(ValueError, match=r"`up` must be"):
                fn(x, up="q")
    # bool("False") is True: a string flag must not slip through
    for x in (m, q, [q, q]):
        with pytest.raises(TypeError, match=r"`scalar_first` must be True or False"):
            dirinv.motion_direction(x, scalar_first="False")
    with pytest.raises(TypeError, match=r"`scalar_first` must be True or False"):
        dirinv.clearance_report(q, scalar_first="no")


def test_loading_a_file_that_is_not_an_npz(tmp_path):
    npy = tmp_path / "a.npy"
    np.save(npy, np.zeros(3))
    for path in (SAMPLE, npy):
        with pytest.raises(ValueError, match=r"not a dirinv Motion file \((not an|a single)"):
            dirinv.Motion.load(path)
        with pytest.raises(ValueError, match=r"not a dirinv Features file \((not an|a single)"):
            dirinv.Features.load(path)
    with pytest.raises(FileNotFoundError):
        dirinv.Motion.load(tmp_path / "missing.npz")
