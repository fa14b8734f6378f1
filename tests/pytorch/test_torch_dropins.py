"""The drop-ins of dirinv.torch against their originals, element for element: the IsaacGym
family (IsaacGymEnvs, ASE, PHC, MimicKit: ``torch_utils``), ProtoMotions
(``utils.rotations``, ``w_last``) and IsaacLab 2 and 3 (``utils.math``: ``yaw_quat``,
``quat_apply_yaw``).

Their formulas are written here from the published math, in the order of operations the
originals document (no code of theirs is copied or imported): the quaternion rotation
``v (2 w^2 - 1) + 2 w (u x v) + 2 u (u . v)``, ``quat_from_angle_axis`` as
``(axis sin(a/2), cos(a/2))`` normalised, the yaw of the Z-Y-X Euler angles and the
rotation ``v + w t + u x t``, ``t = 2 u x v``. Inputs: random, pure yaw, headings of +-180
degrees (exact and one ulp off), pitched and rolled, and non-unit quaternions (theirs assume
unit ones: compared on the normalised input). Equality is element for element, the sign of
every zero included, up to a few ulps where the rounding differs."""

from __future__ import annotations

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="dirinv.torch needs PyTorch (pip install torch)")

from helpers import random_quats  # noqa: E402

import dirinv  # noqa: E402
import dirinv.torch as dt  # noqa: E402
from dirinv.torch import isaacgym, isaaclab, protomotions  # noqa: E402

#: Largest element-wise difference allowed (unit quaternions, heading in radians).
ULPS = {torch.float64: 4e-15, torch.float32: 2e-6}

# ----------------------------------------------------------------------------- theirs


def _normalize(x):
    return x / x.norm(p=2, dim=-1).clamp(min=1e-9).unsqueeze(-1)


def _split(q, w_last):
    return (q[..., 3], q[..., :3]) if w_last else (q[..., 0], q[..., 1:])


def their_rotate(q, v, w_last=True):
    """IsaacGym's quat_rotate: unit q applied to v, (N, 4) and (N, 3)."""
    w, u = _split(q, w_last)
    a = v * (2.0 * w**2 - 1.0).unsqueeze(-1)
    b = torch.cross(u, v, dim=-1) * w.unsqueeze(-1) * 2.0
    c = u * torch.bmm(u.reshape(-1, 1, 3), v.reshape(-1, 3, 1)).squeeze(-1) * 2.0
    return a + b + c


def their_heading(q, w_last=True):
    ref = torch.zeros_like(q[..., 0:3])
    ref[..., 0] = 1
    d = their_rotate(q, ref, w_last)
    return torch.atan2(d[..., 1], d[..., 0])


def their_from_angle_axis(angle, axis, w_last=True):
    theta = (angle / 2).unsqueeze(-1)
    xyz = _normalize(axis) * theta.sin()
    w = theta.cos()
    return _normalize(torch.cat([xyz, w] if w_last else [w, xyz], dim=-1))


def their_heading_quat(q, sign, w_last=True):
    axis = torch.zeros_like(q[..., 0:3])
    axis[..., 2] = 1
    return their_from_angle_axis(sign * their_heading(q, w_last), axis, w_last)


def lab_yaw_quat(q, w_first):
    """IsaacLab's yaw_quat: IsaacLab 2 (w, x, y, z) or 3 (x, y, z, w)."""
    shape = q.shape
    flat = q.reshape(-1, 4)
    if w_first:
        qw, qx, qy, qz = flat[:, 0], flat[:, 1], flat[:, 2], flat[:, 3]
    else:
        qx, qy, qz, qw = flat[:, 0], flat[:, 1], flat[:, 2], flat[:, 3]
    yaw = torch.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    out = torch.zeros_like(flat)
    out[:, 3 if w_first else 2] = torch.sin(yaw / 2)
    out[:, 0 if w_first else 3] = torch.cos(yaw / 2)
    return _normalize(out).reshape(shape)


def lab_apply(q, v, w_first):
    w, u = (q[..., 0:1], q[..., 1:]) if w_first else (q[..., 3:4], q[..., :3])
    t = u.cross(v, dim=-1) * 2
    return v + w * t + u.cross(t, dim=-1)


def lab_apply_yaw(q, v, w_first):
    return lab_apply(lab_yaw_quat(q, w_first), v, w_first)


# ----------------------------------------------------------------------------- inputs


def _about(axis, angle):
    """Unit (x, y, z, w) rotations by `angle` (array) about a unit axis."""
    angle = np.asarray(angle, dtype=np.float64)
    s, c = np.sin(angle / 2), np.cos(angle / 2)
    return np.stack([axis[0] * s, axis[1] * s, axis[2] * s, c], -1)


def _cases():
    """name -> unit (x, y, z, w) quaternions (float64) of one kind."""
    rng = np.random.default_rng(20)
    yaws = np.concatenate(
        [
            np.linspace(-math.pi, math.pi, 25),
            [0.0, math.pi / 2, -math.pi / 2, np.nextafter(math.pi, 0), -np.nextafter(math.pi, 0)],
        ]
    )
    half = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],  # 180 degrees about Z
            [0.0, 0.0, -1.0, 0.0],  # the same rotation, other sign
            [0.0, 0.0, 1.0, 1e-17],
            [0.0, 0.0, 1.0, -1e-17],
            [0.0, 0.0, -1.0, 1e-12],
            [0.0, 1.0, 0.0, 0.0],  # 180 degrees about Y: q(+X) = -X
            [1.0, 0.0, 0.0, 0.0],  # 180 degrees about X: q(+X) = +X
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, -1.0],
        ]
    )
    yaw = _about((0, 0, 1), rng.uniform(-math.pi, math.pi, 40))
    pitched = dirinv.multiply(yaw, _about((0, 1, 0), rng.uniform(-1.4, 1.4, 40)))
    rolled = dirinv.multiply(yaw, _about((1, 0, 0), rng.uniform(-math.pi, math.pi, 40)))
    both = dirinv.multiply(pitched, _about((1, 0, 0), rng.uniform(-math.pi, math.pi, 40)))
    rand = random_quats(rng, (200,))
    return {
        "random": rand / np.linalg.norm(rand, axis=-1, keepdims=True),
        "pure_yaw": _about((0, 0, 1), yaws),
        "pm180": half,
        "pitched": pitched,
        "rolled": rolled,
        "pitched_and_rolled": both,
    }


CASES = _cases()
DTYPES = [torch.float64, torch.float32]


def _defined(q64):
    """Frames where theirs is defined: q(+X) clear of the vertical."""
    v = their_rotate(q64, torch.tensor([[1.0, 0.0, 0.0]], dtype=torch.float64).expand(len(q64), 3))
    return (v[:, 0] ** 2 + v[:, 1] ** 2) > 1e-8


def _assert_elementwise(got, want, dtype, what):
    """Equal element for element to ULPS, every exact zero with the same sign."""
    assert got.shape == want.shape and got.dtype == want.dtype, what
    diff = (got - want).abs().max() if got.numel() else torch.tensor(0.0)
    assert float(diff) <= ULPS[dtype], (what, float(diff))
    zeros = (want == 0) | (got == 0)
    assert torch.equal(got[zeros], want[zeros]), what
    assert torch.equal(torch.signbit(got[zeros]), torch.signbit(want[zeros])), (
        what,
        got[zeros],
        want[zeros],
    )


def _wxyz(q):
    return q[..., [3, 0, 1, 2]]


def _compare(name, q, fn_ours, fn_theirs, dtype):
    """Ours on `q` (and 3x `q`, a non-unit input) against theirs on `q`."""
    want = fn_theirs(q)
    _assert_elementwise(fn_ours(q), want, dtype, name)
    _assert_elementwise(fn_ours(q * 3.0), want, dtype, name + " (non-unit)")


# ----------------------------------------------------------------------------- the tests


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("case", sorted(CASES))
def test_isaacgym_element_for_element(case, dtype):
    q64 = torch.from_numpy(CASES[case])
    q = q64[_defined(q64)].to(dtype)
    _compare("calc_heading", q, isaacgym.calc_heading, their_heading, dtype)
    for sign, ours in ((1.0, isaacgym.calc_heading_quat), (-1.0, isaacgym.calc_heading_quat_inv)):
        _compare(ours.__name__, q, ours, lambda x, s=sign: their_heading_quat(x, s), dtype)
        _compare(
            ours.__name__ + " (w, x, y, z)",
            _wxyz(q),
            lambda x, f=ours: f(x, scalar_first=True),
            lambda x, s=sign: their_heading_quat(x, s, w_last=False),
            dtype,
        )


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("case", sorted(CASES))
def test_protomotions_element_for_element(case, dtype):
    q64 = torch.from_numpy(CASES[case])
    q = q64[_defined(q64)].to(dtype)
    for w_last, x in ((True, q), (False, _wxyz(q))):
        _compare(
            "calc_heading",
            x,
            lambda t, w=w_last: protomotions.calc_heading(t, w),
            lambda t, w=w_last: their_heading(t, w),
            dtype,
        )
        _compare(
            "calc_heading_quat",
            x,
            lambda t, w=w_last: protomotions.calc_heading_quat(t, w),
            lambda t, w=w_last: their_heading_quat(t, 1.0, w),
            dtype,
        )
        _compare(
            "calc_heading_quat_inv",
            x,
            lambda t, w=w_last: protomotions.calc_heading_quat_inv(t, w),
            lambda t, w=w_last: their_heading_quat(t, -1.0, w),
            dtype,
        )
    # Their default: w_last=False, (w, x, y, z).
    wx = _wxyz(q)
    _assert_elementwise(
        protomotions.calc_heading_quat_inv(wx), their_heading_quat(wx, -1.0, False), dtype, "dflt"
    )


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("case", sorted(CASES))
def test_isaaclab_element_for_element(case, dtype):
    q64 = torch.from_numpy(CASES[case])
    q = q64[_defined(q64)].to(dtype)
    v = torch.randn(len(q), 3, generator=torch.Generator().manual_seed(3), dtype=dtype)
    for w_first, x in ((False, q), (True, _wxyz(q))):  # IsaacLab 3, IsaacLab 2
        _compare(
            "yaw_quat",
            x,
            lambda t, s=w_first: isaaclab.yaw_quat(t, scalar_first=s),
            lambda t, s=w_first: lab_yaw_quat(t, s),
            dtype,
        )
        got = isaaclab.quat_apply_yaw(x * 2.0, v, scalar_first=w_first)
        _assert_elementwise(got, lab_apply_yaw(x, v, w_first), dtype, "quat_apply_yaw")


def test_the_180_degree_heading_of_the_issue():
    q = torch.tensor([[0.0, 0.0, 1.0, 0.0]], dtype=torch.float64)
    want = torch.tensor([[0.0, 0.0, 1.0, math.cos(math.pi / 2)]], dtype=torch.float64)
    assert torch.equal(isaacgym.calc_heading_quat(q), want)
    assert torch.equal(isaacgym.calc_heading_quat(q), their_heading_quat(q, 1.0))
    inv = isaacgym.calc_heading_quat_inv(q)
    assert inv.tolist() == [[-0.0, -0.0, -1.0, math.cos(math.pi / 2)]]
    assert torch.signbit(inv[0, :2]).all()
    assert (
        torch.equal(isaaclab.yaw_quat(-q), want) and not torch.signbit(isaaclab.yaw_quat(-q)).any()
    )


@pytest.mark.parametrize(
    "fn",
    [
        lambda q, d: isaacgym.calc_heading(q, d),
        lambda q, d: isaacgym.calc_heading_quat(q, d),
        lambda q, d: isaacgym.calc_heading_quat_inv(q, d),
        lambda q, d: protomotions.calc_heading_quat_inv(q, True, d),
        lambda q, d: isaaclab.yaw_quat(q, d),
        lambda q, d: isaaclab.quat_apply_yaw(q, torch.ones(3, dtype=q.dtype), d),
    ],
)
def test_singular_frames_give_zero_heading_and_finite_gradients(fn):
    # Frame 0: +X exactly vertical (a pitch of -90 degrees about Y, not unit: 2w^2 - 1 of
    # the normalised q is a rounding error); frame 1: a pure yaw, under which +Z stays
    # vertical (singular for direction "z").
    q = torch.tensor([[0.0, -1.0, 0.0, 1.0], [0.0, 0.0, 0.6, 0.8]], dtype=torch.float64)
    for d, frame in (("x", 0), ("z", 1)):
        x = q.clone().requires_grad_()
        res = fn(x, d)
        res.sum().backward()
        assert torch.isfinite(res).all() and torch.isfinite(x.grad).all()
        ident = isaacgym.calc_heading(q, d)[frame]
        assert float(ident) == 0.0, d
        if res.shape[-1] == 4:
            assert res[frame].abs().tolist() == [0.0, 0.0, 0.0, 1.0]


def test_a_motion_direction_is_the_heading_of_that_direction():
    q = torch.from_numpy(random_quats(np.random.default_rng(21), (50,)))
    r = (0.3, -0.2, 0.9)
    theta = dt.yaw_angle(q, r, up="z")
    h = isaacgym.calc_heading(q, r)
    assert float(torch.remainder(h + theta + math.pi, 2 * math.pi).sub(math.pi).abs().max()) < 1e-12
    # The same rotation as dirinv's yaw remover, up to the quaternion's sign.
    inv = isaacgym.calc_heading_quat_inv(q, r)
    dot = (inv * dt.yaw_quat(q, r, up="z")).sum(-1).abs()
    assert float((dot - 1).abs().max()) < 1e-12
    lab = isaaclab.yaw_quat(q, r)
    assert float(((lab * isaacgym.calc_heading_quat(q, r)).sum(-1).abs() - 1).abs().max()) < 1e-12
    v = torch.randn(50, 3, dtype=torch.float64)
    want = dt.rotate(isaacgym.calc_heading_quat(q, r), v)
    assert float((isaaclab.quat_apply_yaw(q, v, r) - want).abs().max()) < 1e-12
    # A motion direction keeps the heading defined where the facing axis is vertical.
    up90 = torch.tensor([[0.0, -1.0, 0.0, 1.0]], dtype=torch.float64)
    assert float(isaacgym.calc_heading(up90, "z")) != 0.0


def test_drop_ins_take_any_batch_shape_on_invalid_and_keep_the_dtype():
    q = torch.from_numpy(random_quats(np.random.default_rng(22), (3, 5)))
    flat = isaacgym.calc_heading_quat(q.reshape(-1, 4))
    assert torch.equal(isaacgym.calc_heading_quat(q).reshape(-1, 4), flat)
    bad = q.clone()
    bad[1, 2] = 0.0
    with pytest.raises(ValueError, match=r"q\[1, 2\] has zero norm"):
        isaacgym.calc_heading(bad)
    got = isaaclab.yaw_quat(bad, on_invalid="nan")
    assert torch.isnan(got[1, 2]).all() and not torch.isnan(got[0]).any()
    v = torch.ones(3, 5, 3, dtype=torch.float64)
    v[0, 1, 2] = float("inf")
    with pytest.raises(ValueError, match=r"vec\[0, 1\] is not finite"):
        isaaclab.quat_apply_yaw(q, v)
    res = isaaclab.quat_apply_yaw(q, v, on_invalid="nan")
    assert torch.isnan(res[0, 1]).all() and int(torch.isnan(res).any(-1).sum()) == 1
    res = isaaclab.quat_apply_yaw(bad, v, on_invalid="nan")
    assert torch.isnan(res[1, 2]).all() and int(torch.isnan(res).any(-1).sum()) == 2
    for dtype in (torch.float32, torch.float16, torch.bfloat16):
        assert protomotions.calc_heading(q.to(dtype), True).dtype == dtype
    with pytest.raises(TypeError, match="`w_last` must be True or False"):
        protomotions.calc_heading(q, "yes")


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_mimickits_closed_form_heading_equals_the_isaacgym_drop_in(dtype):
    """MimicKit's ``torch_util.calc_heading`` is ASE's angle in closed form,
    ``atan2(2 (x y + w z), 1 - 2 (y^2 + z^2))``, and its heading quaternion
    ``(0, 0, sin(h/2), cos(h/2))``: the drop-in gives the same to rounding (the table in
    docs/conventions.md says so)."""
    q = _normalize(torch.as_tensor(random_quats(np.random.default_rng(9), (500,)), dtype=dtype))
    x, y, z, w = q.unbind(-1)  # theirs assume unit quaternions
    h = torch.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))
    theirs_q = torch.stack([0 * h, 0 * h, torch.sin(h / 2), torch.cos(h / 2)], dim=-1)
    tol = 1e-12 if dtype == torch.float64 else 5e-6
    d = torch.remainder(isaacgym.calc_heading(q) - h + math.pi, 2 * math.pi) - math.pi
    assert d.abs().max() < tol
    ours = isaacgym.calc_heading_quat(q)
    same = torch.minimum((ours - theirs_q).abs().amax(-1), (ours + theirs_q).abs().amax(-1))
    assert same.max() < tol
