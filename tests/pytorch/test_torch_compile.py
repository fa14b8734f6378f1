"""dirinv.torch under ``torch.compile(fullgraph=True)``: every function and drop-in, in both
``on_invalid`` modes, with no graph break (kornia's dynamo trace tests), equal to eager to
1e-6 in float32 (relative to values above 1), static and ``dynamic=True``.

Inductor takes seconds per call on a shared CI core (about 6 s each here), so the suite
splits the work to stay within its budget:

- every call, both modes: ``torch._dynamo.explain`` finds no graph break (dynamo only);
- every call, both modes, in one graph: ``fullgraph=True`` with the ``aot_eager`` backend
  (dynamo, AOT autograd, functionalisation, decompositions), static and dynamic;
- the default (inductor) backend, static and ``dynamic=True``, on one call in both modes
  (``canonicalize_with_vectors``: the normalisation, the yaw kernel, the vector rotation,
  the checks of both modes) and its device-side assert on a bad row;
- ``DIRINV_INDUCTOR_ALL=1``: inductor on a graph with a call of every kind of kernel (about
  6 minutes with a cold cache here), and on every call in both modes, static and dynamic
  (longer); skipped otherwise, with that reason.

Good rows go through ``on_invalid="raise"`` and bad ones (zero, NaN, infinite) through
``on_invalid="nan"``."""

from __future__ import annotations

import os

import pytest

torch = pytest.importorskip("torch", reason="dirinv.torch needs PyTorch (pip install torch)")

from helpers import torch_calls  # noqa: E402

MODES = ["raise", "nan"]
NAMES = list(torch_calls("raise"))
#: A call of every kind of kernel the package has (see the module docstring).
KINDS = [
    "canonicalize_with_vectors",
    "clearance",
    "multiply",
    "rotate",
    "calc_heading_quat_inv",
    "isaaclab.quat_apply_yaw",
]
ALL = os.environ.get("DIRINV_INDUCTOR_ALL") == "1"
DYNAMIC = pytest.mark.parametrize("dynamic", [False, True], ids=["static", "dynamic"])


def _flat(res):
    return [t.reshape(-1) for t in (res if isinstance(res, tuple) else (res,))]


def _bundle(names):
    """One function of (q, v, vj, qb, vb, vjb) returning every output of the `names` calls
    flattened into a tuple: good rows with "raise", bad rows with "nan"."""
    raise_calls = [torch_calls("raise")[n] for n in names]
    nan_calls = [torch_calls("nan")[n] for n in names]

    def bundle(q, v, vj, qb, vb, vjb):
        out = []
        for fn in raise_calls:
            out += _flat(fn(q, v, vj))
        for fn in nan_calls:
            out += _flat(fn(qb, vb, vjb))
        return tuple(out)

    return bundle


def _inputs(n, seed=0):
    g = torch.Generator().manual_seed(seed)
    q = torch.randn(n, 4, generator=g)
    v = torch.randn(n, 3, generator=g)
    vj = torch.randn(n, 2, 3, generator=g)
    qb, vb, vjb = q.clone(), v.clone(), vj.clone()
    qb[1] = 0.0
    qb[2, 0] = float("nan")
    vb[3, 1] = float("inf")
    vjb[4, 1, 2] = float("nan")
    return q, v, vj, qb, vb, vjb


def _assert_equal_to_eager(got, want):
    assert len(got) == len(want)
    for i, (a, b) in enumerate(zip(got, want)):
        assert a.dtype == b.dtype == torch.float32 and a.shape == b.shape, i
        assert torch.equal(torch.isnan(a), torch.isnan(b)), i
        d = ((a - b).abs() / b.abs().clamp(min=1.0)).nan_to_num(0.0)
        assert float(d.max()) <= 1e-6, (i, float(d.max()))


def _compiled_equals_eager(names, dynamic, backend):
    torch._dynamo.reset()
    bundle = _bundle(names)
    compiled = torch.compile(bundle, fullgraph=True, dynamic=dynamic, backend=backend)
    for n in (16, 23) if dynamic else (16,):
        args = _inputs(n, seed=n)
        _assert_equal_to_eager(compiled(*args), bundle(*args))
    return compiled


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", NAMES)
def test_no_graph_break(name, mode):
    fn = torch_calls(mode)[name]
    q, v, vj = _inputs(8)[:3]
    torch._dynamo.reset()
    explained = torch._dynamo.explain(fn)(q, v, vj)
    assert explained.graph_break_count == 0, [str(b.reason) for b in explained.break_reasons]
    assert explained.graph_count == 1


@DYNAMIC
def test_every_call_fullgraph_aot_eager(dynamic):
    _compiled_equals_eager(NAMES, dynamic, "aot_eager")


@DYNAMIC
def test_inductor_equals_eager(dynamic):
    # One call in both modes by default: a cold inductor cache costs about a minute for its
    # first graph and tens of seconds per kind of kernel after it.
    compiled = _compiled_equals_eager(["canonicalize_with_vectors"], dynamic, "inductor")
    args = list(_inputs(16, seed=16))
    args[0] = args[3]  # bad rows into the "raise" call: the device-side assert fires
    with pytest.raises(RuntimeError, match="every row of `quat` must be a finite, non-zero"):
        compiled(*args)


@pytest.mark.skipif(not ALL, reason="inductor on every kind of kernel: DIRINV_INDUCTOR_ALL=1")
def test_inductor_on_every_kind_of_kernel():
    _compiled_equals_eager(KINDS, False, "inductor")


@pytest.mark.skipif(not ALL, reason="inductor on every call takes minutes: DIRINV_INDUCTOR_ALL=1")
@DYNAMIC
def test_inductor_on_every_call(dynamic):
    _compiled_equals_eager(NAMES, dynamic, "inductor")
