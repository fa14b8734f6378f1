"""Every path of the fused yaw kernel (``canonicalize``, ``to_invariant``,
``canonicalize_with_vectors``) gives bitwise what the default (``auto``) path gives: the
AVX2 build where the CPU has it, the portable block kernel and the per-frame formulas.

A path is forced with the private ``dirinv._core._set_kernel`` (the ``path`` fixture, which
restores the previous choice) or, at import, with ``DIRINV_KERNEL`` (``make test-kernels``
runs the kernel-exercising test files once per path that way). The paths are meant to be
indistinguishable from outside (the same IEEE operations in the same order, no FMA), so
the witness that the switch switched is ``_kernel()``, the path the dispatch reads; the
fixture checks it before and after each test.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import zlib
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from helpers import TOL, random_quats, rotation_distance

import dirinv
from dirinv import _core, reference

#: Every forced path, fastest first (``_core._kernels()`` lists the ones this CPU has).
PATHS = ["avx2", "portable", "scalar"]
AVAILABLE = _core._kernels()
DTYPES = [np.float64, np.float32]
#: (up, scalar_first): both verticals, both quaternion layouts.
CONVENTIONS = [("y", False), ("y", True), ("z", False), ("z", True)]
#: A named axis, a negative one and a root-frame vector (DIM).
DIRECTIONS = ["x", "-z", (0.3, -0.2, 0.9)]
#: The streamed stores start at outputs of this many bytes (rust/core/src/yaw/stream.rs).
STREAM_BYTES = 64 << 20


def _cpu_has_avx2() -> bool | None:
    """Whether this CPU has AVX2 by the kernel's own report (Linux), or None if unknown."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None
    flags = next((line for line in text.splitlines() if line.startswith("flags")), "")
    return "avx2" in flags.split()


@contextmanager
def _on(name: str):
    """The fused kernel forced onto ``name`` for the calls inside; the choice before restored."""
    previous = _core._set_kernel(name)
    try:
        yield
    finally:
        _core._set_kernel(previous)


@pytest.fixture(params=PATHS)
def path(request: pytest.FixtureRequest):
    """Each path this CPU can run, forced for the test (the previous choice restored)."""
    name = request.param
    if name not in AVAILABLE:
        pytest.skip(f"this CPU cannot run the {name!r} kernel (no AVX2); it has {AVAILABLE}")
    with _on(name):
        assert _core._kernel() == name
        yield name
        assert _core._kernel() == name, "the forced path did not hold for the whole test"


def _rng(*key) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def _assert_same_bits(got, want, what: str) -> None:
    """Same dtype, shape and bytes (so signed zeros and NaN payloads too)."""
    got, want = np.asarray(got), np.asarray(want)
    assert (got.dtype, got.shape) == (want.dtype, want.shape), what
    a = np.ascontiguousarray(got).view(f"u{got.itemsize}")
    b = np.ascontiguousarray(want).view(f"u{want.itemsize}")
    differ = np.flatnonzero(a != b)
    assert differ.size == 0, (
        f"{what}: {differ.size} values differ from the auto path, the first at flat index "
        f"{differ[0]}: {got.reshape(-1)[differ[0]]!r} vs {want.reshape(-1)[differ[0]]!r}"
    )


def _fused_calls(q, v, direction, **kw) -> dict:
    """The fused functions on quaternions ``q`` (T..., 4) and vectors ``v`` (T..., J, 3),
    with the row functions beside them (off the switch: they must not move either)."""
    g0, v0 = dirinv.canonicalize_with_vectors(q, v, direction, **kw)
    out = {
        "canonicalize": dirinv.canonicalize(q, direction, **kw),
        "to_invariant": dirinv.to_invariant(np.expand_dims(q, -2), v, direction, **kw),
        "to_invariant (T, 3)": dirinv.to_invariant(q, v[..., 0, :], direction, **kw),
        "cwv quat": g0,
        "cwv vectors": v0,
    }
    for name in ("yaw_angle", "yaw_quat", "clearance"):
        out[name] = getattr(dirinv, name)(q, direction, **kw)
    return out


def _assert_same_as_auto(path: str, call) -> dict:
    """``call()`` on ``path`` (forced by the fixture) gives bitwise what it gives on auto."""
    got = call()
    with _on("auto"):
        want = call()
    assert _core._kernel() == path
    assert got.keys() == want.keys()
    for name in got:
        _assert_same_bits(got[name], want[name], f"{name} on {path}")
    return got


# ----------------------------------------------------------------------------- the switch


def test_kernels_lists_the_paths_this_cpu_can_run():
    assert "portable" in AVAILABLE and "scalar" in AVAILABLE
    assert AVAILABLE == [p for p in PATHS if p in AVAILABLE], "fastest first, no auto"
    has = _cpu_has_avx2()
    if has is not None:
        assert ("avx2" in AVAILABLE) == has


def test_auto_resolves_to_the_fastest_path():
    with _on("auto"):
        assert _core._kernel() == AVAILABLE[0]


@pytest.mark.skipif("DIRINV_KERNEL" in os.environ, reason="DIRINV_KERNEL sets the start")
def test_the_default_choice_is_auto():
    previous = _core._set_kernel("auto")
    assert previous == "auto"


def test_set_kernel_returns_the_previous_choice():
    with _on("scalar"):
        assert _core._kernel() == "scalar"
        assert _core._set_kernel("portable") == "scalar"
        assert _core._kernel() == "portable"
        assert _core._set_kernel("auto") == "portable"
        assert _core._kernel() == AVAILABLE[0]
        assert _core._set_kernel("scalar") == "auto"


@pytest.mark.parametrize("name", ["", "AVX2", "Scalar", " scalar", "fast", "sse2"])
def test_set_kernel_rejects_other_names(name):
    with _on("scalar"):
        with pytest.raises(ValueError, match=r'unknown kernel .*expected one of "auto", "avx2"'):
            _core._set_kernel(name)
        assert _core._kernel() == "scalar", "a rejected name changed the choice"
    with pytest.raises(TypeError):
        _core._set_kernel(None)


@pytest.mark.skipif("avx2" in AVAILABLE, reason="this CPU has AVX2: the refusal cannot happen")
def test_avx2_is_refused_without_avx2():
    with _on("scalar"):
        with pytest.raises(ValueError, match=r"cannot run on this CPU \(no AVX2\)"):
            _core._set_kernel("avx2")
        assert _core._kernel() == "scalar"


def _import_with(value: str | None) -> subprocess.CompletedProcess:
    """A fresh interpreter that imports dirinv with ``DIRINV_KERNEL=value`` (None: unset)
    and prints ``_kernel()``."""
    env = {k: v for k, v in os.environ.items() if k != "DIRINV_KERNEL"}
    if value is not None:
        env["DIRINV_KERNEL"] = value
    code = "import dirinv._core as c; print(c._kernel())"
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    "value,want",
    [
        ("portable", "portable"),
        ("scalar", "scalar"),
        (" scalar\n", "scalar"),
        ("auto", AVAILABLE[0]),
        ("", AVAILABLE[0]),
        (None, AVAILABLE[0]),
    ],
    ids=repr,
)
def test_dirinv_kernel_forces_a_path_at_import(value, want):
    run = _import_with(value)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == want


@pytest.mark.parametrize("value", ["bogus", "AVX"] + ([] if "avx2" in AVAILABLE else ["avx2"]))
def test_a_bad_dirinv_kernel_fails_the_import(value):
    run = _import_with(value)
    assert run.returncode != 0
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith(f'ValueError: DIRINV_KERNEL="{value}": '), run.stderr


# ----------------------------------------------------------------------------- bitwise equal


@pytest.mark.parametrize("n,k", [(0, 2), (1, 1), (31, 3), (33, 24), (10_001, 5), (40_003, 2)])
@pytest.mark.parametrize("up,sf", CONVENTIONS)
@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_every_path_gives_the_auto_bits(path, dtype, up, sf, n, k):
    """Odd lengths (a partial block of 32, parallel chunks), 1 to 24 vectors per frame."""
    rng = _rng("bits", dtype, up, sf, n, k)
    q = random_quats(rng, (n,), dtype)
    v = rng.normal(size=(n, k, 3)).astype(dtype)
    for d in DIRECTIONS:
        _assert_same_as_auto(path, lambda d=d: _fused_calls(q, v, d, up=up, scalar_first=sf))


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_non_contiguous_inputs_and_unaligned_outputs(path, dtype):
    """Strided, reversed and transposed inputs, batch shapes of several axes, and ``out=``
    arrays that start 1 element into their buffer (not 16- or 32-byte aligned)."""
    rng = _rng("layout", dtype)
    big = random_quats(rng, (2 * 333, 2), dtype)
    q = big[::2, 1, :][::-1]  # (333, 4), strided, negative stride
    v = rng.normal(size=(3, 333, 3)).astype(dtype).transpose(1, 0, 2)  # (333, 3, 3) view
    assert not q.flags.c_contiguous and not v.flags.c_contiguous
    qb, vb = q[:330].reshape(11, 30, 4), v[:330].reshape(11, 30, 3, 3)

    def calls():
        out = _fused_calls(qb, vb, (0.1, 0.7, -0.4), up="z")
        buf_q = np.full(4 * 333 + 1, 9.0, dtype)
        buf_v = np.full(9 * 333 + 1, 9.0, dtype)
        oq, ov = buf_q[1:].reshape(333, 4), buf_v[1:].reshape(333, 3, 3)
        assert oq.ctypes.data % 16 and ov.ctypes.data % 16
        dirinv.canonicalize_with_vectors(q, v, "x", scalar_first=True, out=(oq, ov))
        out["cwv out= quat"], out["cwv out= vectors"] = buf_q.copy(), buf_v.copy()
        dirinv.to_invariant(q[:, None], v, "-y", out=ov)
        out["to_invariant out="] = buf_v
        return out

    got = _assert_same_as_auto(path, calls)
    assert got["cwv out= quat"][0] == got["to_invariant out="][0] == 9.0, "wrote outside out="


def _bad_rows(dtype):
    """Quaternions and vectors with every kind of row the fused kernel leaves its fast loop
    for: zero, NaN and infinite quaternions, non-finite vectors, norms 1e-30 and 1e30, signed
    zeros and exactly vertical directions."""
    n, k = 1_003, 4
    rng = _rng("bad", dtype)
    q = random_quats(rng, (n,), np.float64)
    v = rng.normal(size=(n, k, 3))
    q[5] = 0.0
    q[6] = -0.0
    q[40, 1] = np.nan
    q[41, 3] = np.inf
    q[42, 0] = -np.inf
    q[100:110] *= 1e-30
    q[110:120] *= 1e30
    q[200] = [-0.0, 0.0, -0.0, 1.0]  # identity with signed zeros
    q[201] = [0.0, -0.0, 0.0, -1.0]
    q[202] = [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]  # +X turned vertical (y-up)
    q[300:340] = q[300]  # a whole block of one frame
    v[7, 2] = np.nan
    v[8, 0, 1] = -np.inf
    v[9] = -0.0
    v[500:532, 1] = np.nan  # a whole block's vectors
    return q.astype(dtype), v.astype(dtype)


@pytest.mark.parametrize("up,sf", CONVENTIONS)
@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_on_invalid_nan_gives_the_auto_bits(path, dtype, up, sf):
    q, v = _bad_rows(dtype)
    for d in DIRECTIONS:
        got = _assert_same_as_auto(
            path, lambda d=d: _fused_calls(q, v, d, up=up, scalar_first=sf, on_invalid="nan")
        )
        assert np.isnan(got["cwv quat"][[5, 6, 40, 41, 42]]).all()
        assert np.isnan(got["cwv vectors"][7, 2]).all() and not np.isnan(got["cwv quat"][7]).any()
        assert np.isfinite(got["cwv vectors"][100:120]).all()


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_on_invalid_raise_names_the_same_row(path, dtype):
    q, v = _bad_rows(dtype)
    q[5:7] = 1.0  # the first bad quaternion is now row 40, after the bad vectors of row 7
    for fn, args, match in [
        (dirinv.canonicalize, (q,), r"quat\[40\] is not finite"),
        (dirinv.to_invariant, (q[:, None], v), r"vectors\[7, 2\] is not finite"),
        (dirinv.canonicalize_with_vectors, (q, v), r"vectors\[7, 2\] is not finite"),
    ]:
        with pytest.raises(ValueError, match=match):
            fn(*args, "x", up="z")


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_streamed_outputs_give_the_auto_bits(path, dtype):
    """Outputs of 64 MiB and more take the non-temporal stores (AVX2: every dtype, portable:
    float64); the per-frame path writes plainly. Bad vectors included, under "nan"."""
    k = 24
    n = STREAM_BYTES // (3 * k * np.dtype(dtype).itemsize) + 1_001
    rng = _rng("stream", dtype)
    q = random_quats(rng, (n,), dtype)
    v = rng.standard_normal(size=(n, k, 3), dtype=np.float64).astype(dtype)
    v[100::50_111, 3, 1] = np.nan
    # The binding cuts calls into chunks of 2^26 values (rust/python/src/interrupt.rs): this
    # one is a single chunk, so the core sees the whole output.
    assert n * (8 + 2 * 3 * k) <= 1 << 26

    def calls():
        g0, v0 = dirinv.canonicalize_with_vectors(q, v, (0.3, 0.1, 0.9), up="z", on_invalid="nan")
        return {"cwv quat": g0, "cwv vectors": v0}

    got = _assert_same_as_auto(path, calls)
    assert got["cwv vectors"].nbytes >= STREAM_BYTES
    assert np.isnan(got["cwv vectors"][100, 3]).all() and np.isfinite(got["cwv vectors"][101]).all()


# ----------------------------------------------------------------------------- the reference


def _vector_error(got, ref) -> np.ndarray:
    """The worst error of each frame's vectors (T, J, 3), relative to 1 + |vector|."""
    scale = 1 + np.linalg.norm(ref, axis=-1)
    return (np.abs(got - ref).max(axis=-1) / scale).max(axis=-1)


@pytest.mark.parametrize("up,sf", CONVENTIONS)
@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
def test_every_path_matches_the_reference(path, dtype, up, sf):
    """The tolerances of tests/test_reference.py: TOL + 16 eps / sin(clearance) for the
    yaw-dependent values, float32 frames with clearance < 1e-3 left out."""
    n, k = 1_001, 3
    rng = _rng("reference", dtype, up, sf)
    q = random_quats(rng, (n,), dtype)
    v = rng.normal(size=(n, k, 3)).astype(dtype)
    q64, v64 = q.astype(np.float64), v.astype(np.float64)
    kw = dict(up=up, scalar_first=sf)
    for d in DIRECTIONS:
        c = reference.clearance(q64, d, **kw)
        tol = TOL[dtype] + 16 * float(np.finfo(dtype).eps) / np.maximum(np.sin(c), 1e-300)
        keep = c >= 1e-3 if dtype == np.float32 else np.ones(n, bool)
        ref_q = reference.canonicalize(q64, d, **kw)
        ref_v = reference.to_invariant(q64[:, None], v64, d, **kw)
        g0, v0 = dirinv.canonicalize_with_vectors(q, v, d, **kw)
        errors = {
            "canonicalize": rotation_distance(dirinv.canonicalize(q, d, **kw), ref_q),
            "cwv quat": rotation_distance(g0, ref_q),
            "cwv vectors": _vector_error(v0, ref_v),
            "to_invariant": _vector_error(dirinv.to_invariant(q[:, None], v, d, **kw), ref_v),
        }
        for what, err in errors.items():
            worst = np.argmax(np.where(keep, err - tol, -np.inf))
            assert err[worst] <= tol[worst], f"{what} {d}: {err[worst]:.3g} > {tol[worst]:.3g}"
