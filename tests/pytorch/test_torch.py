"""dirinv.torch: the core path (CPU tensors, no grad) equals the NumPy API bitwise, the
pure-torch path (autograd, other devices, torch.compile) equals the core to 1e-12 / 1e-5,
gradients are right and finite on singular frames, errors are the NumPy API's, and the
IsaacGym-family drop-ins equal their formulas (written here from their definitions; element
for element, signed zeros included, in test_torch_dropins.py)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="dirinv.torch needs PyTorch (pip install torch)")

from helpers import (  # noqa: E402
    BVH_FILES,
    DIRECTIONS,
    angle_distance,
    deepmimic_clips,
    random_quats,
)

import dirinv  # noqa: E402
import dirinv.torch as dt  # noqa: E402
from dirinv.torch import _api, _core_path, _pure  # noqa: E402

ROWS = ["yaw_angle", "yaw_quat", "canonicalize", "clearance"]
ANGLES = {"yaw_angle"}
CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
TOL = {torch.float64: 1e-12, torch.float32: 1e-5}


@pytest.fixture
def pure(monkeypatch):
    """Forces the pure-torch path for every call made while it is active."""
    monkeypatch.setattr(_api, "use_core", lambda *xs: False)


def _pure_call(fn, *args, **kw):
    saved = _api.use_core
    _api.use_core = lambda *xs: False
    try:
        return fn(*args, **kw)
    finally:
        _api.use_core = saved


def _clips():
    clips = {"random": random_quats(np.random.default_rng(1), (500,))}
    for p in deepmimic_clips():
        clips[p.stem] = dirinv.read_deepmimic(p).root_quat
    for p in BVH_FILES:
        clips[p.stem] = dirinv.read_bvh(p).root_quat
    return clips


CLIPS = _clips()


def _close(name, a, b, tol, mask=None):
    a = a.detach().double().cpu().numpy()
    b = b.detach().double().cpu().numpy()
    d = angle_distance(a, b) if name in ANGLES else np.abs(a - b)
    if d.ndim > (a.ndim - (0 if name in ANGLES or name == "clearance" else 1)):
        pass
    if mask is not None:
        d = d[mask]
    assert d.size == 0 or d.max() <= tol, f"{name}: max difference {d.max():.3g} > {tol:g}"


# ----------------------------------------------------------------------- the core path


@pytest.mark.parametrize("name", ROWS)
@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("sf", [False, True])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_core_path_is_the_numpy_api_bitwise(name, up, sf, dtype):
    q = random_quats(np.random.default_rng(2), (7, 33), dtype)
    for d in DIRECTIONS + ["auto"]:
        want = getattr(dirinv, name)(q, d, up=up, scalar_first=sf)
        got = getattr(dt, name)(torch.from_numpy(q), d, up=up, scalar_first=sf)
        assert got.dtype == torch.from_numpy(want).dtype
        assert torch.equal(got, torch.from_numpy(want)), (name, d)


def test_core_path_vector_functions_are_the_numpy_api_bitwise():
    rng = np.random.default_rng(3)
    q = random_quats(rng, (20,))
    v = rng.normal(size=(20, 6, 3))
    for sf in (False, True):
        for d in ("x", (0.3, -0.2, 0.9)):
            g0, v0 = dirinv.canonicalize_with_vectors(q, v, d, up="z", scalar_first=sf)
            tg, tv = dt.canonicalize_with_vectors(
                torch.from_numpy(q), torch.from_numpy(v), d, up="z", scalar_first=sf
            )
            assert torch.equal(tg, torch.from_numpy(g0)) and torch.equal(tv, torch.from_numpy(v0))
            inv = dirinv.to_invariant(q[:, None], v, d, scalar_first=sf)
            got = dt.to_invariant(
                torch.from_numpy(q)[:, None], torch.from_numpy(v), d, scalar_first=sf
            )
            assert torch.equal(got, torch.from_numpy(inv))
        r = dirinv.rotate(q[:, None], v, scalar_first=sf)
        assert torch.equal(
            dt.rotate(torch.from_numpy(q)[:, None], torch.from_numpy(v), scalar_first=sf),
            torch.from_numpy(r),
        )
        m = dirinv.multiply(q[:, None], q[:4], scalar_first=sf)
        assert torch.equal(
            dt.multiply(torch.from_numpy(q)[:, None], torch.from_numpy(q)[:4], scalar_first=sf),
            torch.from_numpy(m),
        )


def test_core_path_hands_the_core_views_and_returns_views(monkeypatch):
    q = torch.from_numpy(random_quats(np.random.default_rng(4), (100,)))
    seen = []
    real = _core_path.view

    def spy(x):
        arr = real(x)
        seen.append(arr)
        return arr

    monkeypatch.setattr(_core_path, "view", spy)
    res = dt.canonicalize(q)
    assert np.shares_memory(seen[0], q.numpy())  # no copy in
    out = torch.empty(100, 4, dtype=torch.float64)
    ptr = out.data_ptr()
    assert dt.canonicalize(q, out=out) is out and out.data_ptr() == ptr  # in place
    assert torch.equal(out, res)
    o1, o2 = torch.empty(100), torch.empty(100, 4, dtype=torch.float64)
    with pytest.raises(ValueError, match="dtype float64, got float32"):
        dt.yaw_angle(q, out=o1)
    assert dt.yaw_angle(q, out=o1.double()).dtype == torch.float64
    assert (
        dt.canonicalize_with_vectors(
            q,
            torch.zeros(100, 2, 3, dtype=torch.float64),
            out=(o2, torch.empty(100, 2, 3, dtype=torch.float64)),
        )[0]
        is o2
    )


def test_the_path_is_chosen_per_tensor():
    q = torch.from_numpy(random_quats(np.random.default_rng(5), (10,)))
    assert dt.yaw_angle(q).grad_fn is None
    qg = q.clone().requires_grad_()
    assert dt.yaw_angle(qg).grad_fn is not None
    with torch.no_grad():
        assert dt.yaw_angle(qg).grad_fn is None  # no grad needed: the core again
    half = dt.yaw_angle(q.half())
    assert half.dtype == torch.float16
    assert torch.allclose(half.double(), dt.yaw_angle(q), atol=2e-3)


# ----------------------------------------------------------------------- the pure path


@pytest.mark.parametrize("clip", sorted(CLIPS))
@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_pure_path_equals_the_core_on_every_clip(clip, up, dtype):
    q = torch.from_numpy(CLIPS[clip]).to(dtype)
    for sf in (False, True):
        qq = q[..., [3, 0, 1, 2]] if sf else q
        for d in DIRECTIONS + ["auto"]:
            clear = dt.clearance(qq, d, up=up, scalar_first=sf).double().numpy()
            # Headings are ill-conditioned next to a singular frame: compare away from them.
            mask = clear > (1e-6 if dtype == torch.float64 else 1e-2)
            for name in ROWS:
                core = getattr(dt, name)(qq, d, up=up, scalar_first=sf)
                got = _pure_call(getattr(dt, name), qq, d, up=up, scalar_first=sf)
                assert got.dtype == dtype and got.shape == core.shape
                _close(name, got, core, TOL[dtype], None if name == "clearance" else mask)


@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("sf", [False, True])
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_pure_vector_functions_equal_the_core(pure, up, sf, dtype):
    rng = np.random.default_rng(6)
    q = torch.from_numpy(random_quats(rng, (40,))).to(dtype)
    v = torch.from_numpy(rng.normal(size=(40, 5, 3))).to(dtype)
    tol = TOL[dtype] * 10
    for d in ("x", "-y", (1.0, 2.0, -3.0)):
        g0, v0 = dt.canonicalize_with_vectors(q, v, d, up=up, scalar_first=sf)
        cg, cv = dirinv.canonicalize_with_vectors(q.numpy(), v.numpy(), d, up=up, scalar_first=sf)
        assert g0.dtype == dtype and v0.dtype == dtype
        assert (g0 - torch.from_numpy(cg)).abs().max() <= tol
        assert (v0 - torch.from_numpy(cv)).abs().max() <= tol
        inv = dt.to_invariant(q[:, None], v, d, up=up, scalar_first=sf)
        assert (inv - torch.from_numpy(cv)).abs().max() <= tol
    r = dt.rotate(q[:, None], v, scalar_first=sf)
    want = dirinv.rotate(q.numpy()[:, None], v.numpy(), scalar_first=sf)
    assert (r - torch.from_numpy(want)).abs().max() <= tol
    m = dt.multiply(q[:, None], q[:3], scalar_first=sf)
    want = dirinv.multiply(q.numpy()[:, None], q.numpy()[:3], scalar_first=sf)
    assert m.shape == (40, 3, 4) and (m - torch.from_numpy(want)).abs().max() <= tol


def test_pure_path_takes_non_contiguous_and_broadcast_inputs(pure):
    rng = np.random.default_rng(7)
    base = torch.from_numpy(random_quats(rng, (6, 10)))
    q = base.transpose(0, 1)  # (10, 6, 4), not contiguous
    assert not q.is_contiguous()
    want = dirinv.canonicalize(q.numpy(), "z")
    assert (dt.canonicalize(q, "z") - torch.from_numpy(want)).abs().max() < 1e-12
    v = torch.from_numpy(rng.normal(size=(3,)))
    qq = base[:, :1].expand(6, 5, 4)  # stride-0 broadcast
    got = dt.to_invariant(qq, v, "x")
    want = dirinv.to_invariant(qq.numpy(), v.numpy(), "x")
    assert got.shape == (6, 5, 3) and (got - torch.from_numpy(want)).abs().max() < 1e-12
    assert dt.yaw_angle(torch.zeros(0, 4)).shape == (0,)


def test_core_path_takes_non_contiguous_and_broadcast_inputs():
    rng = np.random.default_rng(8)
    base = torch.from_numpy(random_quats(rng, (6, 10)))
    q = base.transpose(0, 1)
    assert torch.equal(
        dt.canonicalize(q, "z"), torch.from_numpy(dirinv.canonicalize(q.numpy(), "z"))
    )
    qq = base[:, :1].expand(6, 5, 4)
    v = torch.from_numpy(rng.normal(size=(6, 5, 3)))
    want = dirinv.to_invariant(qq.numpy(), v.numpy())
    assert torch.equal(dt.to_invariant(qq, v), torch.from_numpy(want))


def test_pure_out_is_written_in_place_and_checked(pure):
    q = torch.from_numpy(random_quats(np.random.default_rng(9), (8,)))
    out = torch.empty(8, 4, dtype=torch.float64)
    ptr = out.data_ptr()
    assert dt.yaw_quat(q, out=out) is out and out.data_ptr() == ptr
    assert (out - torch.from_numpy(dirinv.yaw_quat(q.numpy()))).abs().max() < 1e-12
    with pytest.raises(ValueError, match=r"Expected `out` to have shape \(8, 4\), got \(8, 3\)"):
        dt.canonicalize(q, out=torch.empty(8, 3, dtype=torch.float64))
    with pytest.raises(TypeError, match="`out` must be a torch.Tensor"):
        dt.canonicalize(q, out=np.empty((8, 4)))
    with pytest.raises(ValueError, match="contiguous"):
        dt.canonicalize(q, out=torch.empty(4, 8, dtype=torch.float64).t())


@pytest.mark.parametrize("name", ROWS)
def test_pure_results_keep_the_dtype(pure, name):
    q = torch.from_numpy(random_quats(np.random.default_rng(10), (5,)))
    for dtype in (torch.float32, torch.float64, torch.float16, torch.bfloat16):
        assert getattr(dt, name)(q.to(dtype)).dtype == dtype
    assert getattr(dt, name)(q.to(torch.int64) + 1).dtype == torch.float64


@CUDA
def test_cuda_tensors_stay_on_the_device():
    q = torch.from_numpy(random_quats(np.random.default_rng(11), (50,))).cuda()
    v = torch.randn(50, 4, 3, dtype=torch.float64, device="cuda")
    for name in ROWS:
        got = getattr(dt, name)(q, "auto", up="z")
        assert got.device == q.device
        want = getattr(dt, name)(q.cpu(), "auto", up="z")
        _close(name, got, want, 1e-12)
    g0, v0 = dt.canonicalize_with_vectors(q, v)
    assert g0.is_cuda and v0.is_cuda


# ----------------------------------------------------------------------- gradients


@pytest.mark.parametrize("up", ["y", "z"])
def test_gradcheck_away_from_singular_frames(up):
    rng = np.random.default_rng(12)
    q = torch.from_numpy(random_quats(rng, (6,))).requires_grad_()
    v = torch.from_numpy(rng.normal(size=(6, 2, 3))).requires_grad_()
    for d in ("x", (0.3, -0.2, 0.9)):
        for name in ROWS:
            fn = getattr(dt, name)
            assert torch.autograd.gradcheck(lambda q, fn=fn, d=d: fn(q, d, up=up), (q,))
        assert torch.autograd.gradcheck(
            lambda q, v, d=d: dt.to_invariant(q[:, None], v, d, up=up), (q, v)
        )
        assert torch.autograd.gradcheck(
            lambda q, v, d=d: dt.canonicalize_with_vectors(q, v, d, up=up, scalar_first=True),
            (q, v),
        )
    assert torch.autograd.gradcheck(lambda q, v: dt.rotate(q[:, None], v), (q, v))
    # The functional (autograd) form gives the values of the core, as the in-place one does.
    for d in ("x", (0.3, -0.2, 0.9)):
        got = dt.canonicalize_with_vectors(q, v, d, up=up)
        want = dirinv.canonicalize_with_vectors(q.detach().numpy(), v.detach().numpy(), d, up=up)
        assert got[1].grad_fn is not None
        assert (got[1].detach() - torch.from_numpy(want[1])).abs().max() < 1e-12
    b = q.detach()[[1, 2, 3, 4, 5, 0]].requires_grad_()
    assert torch.autograd.gradcheck(lambda a, b: dt.multiply(a, b), (q, b))


@pytest.mark.parametrize("up", ["y", "z"])
def test_singular_frames_give_zero_and_finite_gradients(up):
    # Frame 0 turns +X exactly onto the vertical (q unnormalised, so the rotation is exact);
    # frame 1 is a pure yaw, which leaves a vertical direction vertical.
    axis = [0.0, 0.0, 1.0, 1.0] if up == "y" else [0.0, -1.0, 0.0, 1.0]
    yaw = [0.0, 0.6, 0.0, 0.8] if up == "y" else [0.0, 0.0, 0.6, 0.8]
    q = torch.tensor([axis, yaw], dtype=torch.float64, requires_grad=True)
    for d, frame in (("x", 0), (up, 1)):
        assert float(dt.clearance(q.detach(), d, up=up)[frame]) == 0.0
        for name in ROWS + ["to_invariant", "canonicalize_with_vectors"]:
            q.grad = None
            if name == "to_invariant":
                res = dt.to_invariant(q, torch.ones(2, 3, dtype=torch.float64), d, up=up)
            elif name == "canonicalize_with_vectors":
                res = dt.canonicalize_with_vectors(
                    q, torch.ones(2, 1, 3, dtype=torch.float64), d, up=up
                )[1]
            else:
                res = getattr(dt, name)(q, d, up=up)
            assert torch.isfinite(res).all(), name
            res.sum().backward()
            assert torch.isfinite(q.grad).all(), (name, d, q.grad)
        assert float(dt.yaw_angle(q.detach(), d, up=up)[frame]) == 0.0


# ----------------------------------------------------------------------- errors


def _same_error(np_call, torch_call):
    with pytest.raises((ValueError, TypeError)) as want:
        np_call()
    with pytest.raises(want.type) as got:
        torch_call()
    assert str(got.value) == str(want.value)


@pytest.mark.parametrize("path", ["core", "pure"])
def test_errors_are_the_numpy_apis(path, monkeypatch):
    if path == "pure":
        monkeypatch.setattr(_api, "use_core", lambda *xs: False)
    rng = np.random.default_rng(13)
    q = random_quats(rng, (5, 9))
    zero, nan = q.copy(), q.copy()
    zero[3, 7] = 0.0
    nan[2, 1, 0] = np.nan
    v = rng.normal(size=(5, 9, 3))
    badv = v.copy()
    badv[4, 2, 1] = np.inf
    T = torch.from_numpy
    for name in ROWS:
        np_fn, t_fn = getattr(dirinv, name), getattr(dt, name)
        for bad in (zero, nan, q[..., :3]):
            _same_error(lambda b=bad, f=np_fn: f(b), lambda b=bad, f=t_fn: f(T(b)))
        _same_error(lambda f=np_fn: f(q, "w"), lambda f=t_fn: f(T(q), "w"))
        _same_error(lambda f=np_fn: f(q, [0, 0, 0]), lambda f=t_fn: f(T(q), [0, 0, 0]))
        _same_error(lambda f=np_fn: f(q, up="x"), lambda f=t_fn: f(T(q), up="x"))
        _same_error(lambda f=np_fn: f(q, "facing"), lambda f=t_fn: f(T(q), "facing"))
        _same_error(
            lambda f=np_fn: f(q, scalar_first="no"), lambda f=t_fn: f(T(q), scalar_first="no")
        )
    with pytest.raises(ValueError, match=r"quat\[3, 7\] has zero norm"):
        dt.yaw_angle(T(zero))
    _same_error(lambda: dirinv.to_invariant(q, badv), lambda: dt.to_invariant(T(q), T(badv)))
    _same_error(lambda: dirinv.to_invariant(q, v[:4]), lambda: dt.to_invariant(T(q), T(v[:4])))
    _same_error(lambda: dirinv.rotate(zero, v), lambda: dt.rotate(T(zero), T(v)))
    _same_error(lambda: dirinv.multiply(q, zero), lambda: dt.multiply(T(q), T(zero)))
    _same_error(lambda: dirinv.multiply(q, q[:2]), lambda: dt.multiply(T(q), T(q[:2])))
    _same_error(
        lambda: dirinv.canonicalize_with_vectors(q, v),
        lambda: dt.canonicalize_with_vectors(T(q), T(v)),
    )
    _same_error(
        lambda: dirinv.canonicalize_with_vectors(zero, v[..., None, :]),
        lambda: dt.canonicalize_with_vectors(T(zero), T(v[..., None, :])),
    )
    _same_error(lambda: dirinv.yaw_angle(q.astype(bool)), lambda: dt.yaw_angle(T(q.astype(bool))))
    _same_error(
        lambda: dirinv.yaw_angle(q, out=np.empty(3)),
        lambda: dt.yaw_angle(T(q), out=torch.empty(3, dtype=torch.float64)),
    )


def test_errors_under_autograd_are_kept():
    q = torch.zeros(3, 4, dtype=torch.float64, requires_grad=True)
    with pytest.raises(ValueError, match=r"quat\[0\] has zero norm"):
        dt.canonicalize(q)


# ----------------------------------------------------------------------- directions


def test_searches_and_motion_direction_on_tensors():
    q = CLIPS.get("humanoid3d_backflip", CLIPS["random"])
    t = torch.from_numpy(q)
    for method in ("exact", "auto", "grid"):
        want = dirinv.motion_direction(q, method=method)
        got = dt.motion_direction(t, method=method)
        assert type(got) is type(want) and np.array_equal(got.direction, want.direction)
        assert torch.equal(
            dt.yaw_angle(t, method), torch.from_numpy(dirinv.yaw_angle(q, want.direction))
        )
        pure = _pure_call(dt.yaw_angle, t, method)
        _close("yaw_angle", pure, dt.yaw_angle(t, want.direction), 1e-12)
    many = dt.motion_direction([t, t[:5]])
    assert len(many) == 2
    # A direction given as a tensor, and a MotionDirection.
    d = torch.tensor([0.3, -0.2, 0.9], dtype=torch.float64)
    assert torch.equal(dt.yaw_angle(t, d), dt.yaw_angle(t, (0.3, -0.2, 0.9)))
    res = dt.motion_direction(t)
    assert torch.equal(dt.canonicalize(t, res), dt.canonicalize(t, res.direction))


# ----------------------------------------------------------------------- tracing


def test_torch_compile():
    q = torch.from_numpy(random_quats(np.random.default_rng(14), (64,)))
    v = torch.randn(64, 3, 3, dtype=torch.float64)

    def f(q, v):
        return dt.canonicalize_with_vectors(q, v, (0.3, -0.2, 0.9), up="z")

    compiled = torch.compile(f, backend="aot_eager")  # inductor needs a C compiler
    g0, v0 = compiled(q, v)
    w0, w1 = f(q, v)
    assert (g0 - w0).abs().max() < 1e-12 and (v0 - w1).abs().max() < 1e-12


@pytest.mark.skipif(
    not hasattr(torch.jit, "script"),
    reason=f"torch {torch.__version__} has no torch.jit.script (TorchScript was removed)",
)
def test_pure_kernels_script():
    q = torch.from_numpy(random_quats(np.random.default_rng(15), (20,)))
    v = torch.randn(20, 2, 3, dtype=torch.float64)
    for name in ROWS:
        scripted = torch.jit.script(getattr(_pure, name))
        got = scripted(q, [1.0, 0.0, 0.0], [1.0, 0.0], True, False)
        _close(name, got, torch.from_numpy(getattr(dirinv, name)(q.numpy(), up="z")), 1e-12)
    g0, v0 = torch.jit.script(_pure.canonicalize_with_vectors)(
        q, v, [1.0, 0.0, 0.0], [1.0, 0.0], True, False
    )
    want = dirinv.canonicalize_with_vectors(q.numpy(), v.numpy(), up="z")
    assert (v0 - torch.from_numpy(want[1])).abs().max() < 1e-12


# ----------------------------------------------------------------------- drop-ins


def _their_rotate(q, v):
    """Theirs: q applied to v, unit (x, y, z, w) q, (N, 4) and (N, 3)."""
    w = q[:, 3:4]
    u = q[:, :3]
    return (
        v * (2.0 * w**2 - 1.0)
        + torch.cross(u, v, dim=-1) * w * 2.0
        + u * (u * v).sum(-1, keepdim=True) * 2.0
    )


def _their_heading(q):
    ref = torch.zeros_like(q[:, :3])
    ref[:, 0] = 1.0
    d = _their_rotate(q, ref)
    return torch.atan2(d[:, 1], d[:, 0])


def _their_heading_quat(q, sign):
    h = sign * _their_heading(q) / 2
    z = torch.zeros_like(h)
    return torch.stack([z, z, torch.sin(h), torch.cos(h)], -1)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("grad", [False, True])
def test_drop_ins_equal_their_formulas(dtype, grad):
    q = torch.from_numpy(random_quats(np.random.default_rng(16), (300,))).to(dtype)
    q = q / q.norm(dim=-1, keepdim=True)  # theirs need unit quaternions
    x = q.clone().requires_grad_(grad)
    tol = TOL[dtype] * 10
    h = dt.calc_heading(x)
    assert angle_distance(h.detach().numpy(), _their_heading(q).numpy()).max() <= tol
    assert (dt.calc_heading_quat(x) - _their_heading_quat(q, 1.0)).abs().max() <= tol
    assert (dt.calc_heading_quat_inv(x) - _their_heading_quat(q, -1.0)).abs().max() <= tol
    # Any batch shape, and (w, x, y, z).
    qb = q.reshape(3, 10, 10, 4)
    assert torch.equal(dt.calc_heading(qb).reshape(-1), dt.calc_heading(q))
    wxyz = q[:, [3, 0, 1, 2]]
    got = dt.calc_heading_quat(wxyz, scalar_first=True)
    assert (got[:, [1, 2, 3, 0]] - _their_heading_quat(q, 1.0)).abs().max() <= tol


def test_drop_ins_with_a_motion_direction():
    q = torch.from_numpy(random_quats(np.random.default_rng(17), (50,)))
    r = (0.3, -0.2, 0.9)
    theta = dt.yaw_angle(q, r, up="z")
    assert angle_distance(dt.calc_heading(q, r).numpy(), -theta.numpy()).max() < 1e-12
    # The rotation of yaw_quat, with their zeros' signs: (-0, -0, s, c) where yaw_quat has +0.
    inv = dt.calc_heading_quat_inv(q, r)
    assert ((inv - dt.yaw_quat(q, r, up="z")).abs().max()) < 1e-12
    prod = dt.multiply(dt.calc_heading_quat(q, r), dt.calc_heading_quat_inv(q, r))
    assert (
        prod.abs() - torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.float64)
    ).abs().max() < 1e-12
    assert float(dt.calc_heading(q, "z", up="y").abs().max()) <= math.pi


def test_drop_ins_are_guarded_on_singular_frames():
    up90 = torch.tensor([[0.0, -1.0, 0.0, 1.0]], dtype=torch.float64, requires_grad=True)
    h = dt.calc_heading(up90)
    h.sum().backward()
    assert float(h) == 0.0 and torch.isfinite(up90.grad).all()
    assert torch.equal(
        dt.calc_heading_quat(up90.detach()),
        torch.tensor([[0.0, 0.0, 0.0, 1.0]], dtype=torch.float64),
    )


# ----------------------------------------------------------------------- imports


def test_import_dirinv_does_not_import_torch():
    code = "import sys, dirinv; sys.exit(1 if 'torch' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_import_without_torch_says_what_to_install():
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "try:\n    import dirinv.torch\nexcept ImportError as e:\n    print(e)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert 'pip install "dirinv[torch]"' in res.stdout, res.stdout + res.stderr
