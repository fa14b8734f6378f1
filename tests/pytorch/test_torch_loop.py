"""dirinv.torch inside a training loop: no host synchronisation on a device.

On a tensor that is not on the CPU no function reads a value back to the host: the
``on_invalid="raise"`` check is a device-side ``torch._assert_async``. Shown here on the
"meta" device (tensors without data, where any read fails) with every torch function call
recorded, and, where a GPU exists, under ``torch.cuda.set_sync_debug_mode("error")`` and
CUDA graph capture."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="dirinv.torch needs PyTorch (pip install torch)")

from helpers import torch_calls  # noqa: E402
from torch.overrides import TorchFunctionMode  # noqa: E402

import dirinv.torch as dt  # noqa: E402
from dirinv.torch import _api, _tensors  # noqa: E402

CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
MODES = ["raise", "nan"]
#: Calls that read a tensor's value on the host (each one a synchronisation on CUDA).
SYNCS = {"__bool__", "item", "nonzero", "tolist", "cpu", "numpy", "__int__", "__float__"}


class SyncSpy(TorchFunctionMode):
    """Records the name of every torch function and Tensor method called under it."""

    def __init__(self):
        super().__init__()
        self.seen = []

    def __torch_function__(self, func, types, args=(), kwargs=None):
        self.seen.append(getattr(func, "__name__", str(func)))
        return func(*args, **(kwargs or {}))


def _inputs(device, n=6, dtype=torch.float32):
    g = torch.Generator().manual_seed(0)
    q = torch.randn(n, 4, generator=g, dtype=dtype)
    v = torch.randn(n, 3, generator=g, dtype=dtype)
    vj = torch.randn(n, 2, 3, generator=g, dtype=dtype)
    return q.to(device), v.to(device), vj.to(device)


@pytest.mark.parametrize("mode", MODES)
def test_no_host_read_on_a_device(mode):
    # Meta tensors have no data: a host read of one fails, so these calls running through
    # proves the device path reads nothing back; the spy shows no sync primitive was called.
    q, v, vj = _inputs("meta")
    for name, fn in torch_calls(mode).items():
        with SyncSpy() as spy:
            res = fn(q, v, vj)
        for t in res if isinstance(res, tuple) else (res,):
            assert t.device.type == "meta", name
        assert not SYNCS & set(spy.seen), (name, sorted(SYNCS & set(spy.seen)))
        assert ("_assert_async" in spy.seen) == (mode == "raise"), name


def test_the_cpu_check_reads_the_host_and_names_the_row():
    # The spy sees the reads on the CPU (the precise row error needs them): it would miss
    # none on a device either.
    q = torch.from_numpy(np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]))
    with SyncSpy() as spy:
        with pytest.raises(ValueError, match=r"quat\[1\] has zero norm"):
            dt.yaw_angle(q.requires_grad_())
    assert {"__bool__", "nonzero"} <= set(spy.seen)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda q, v: dt.yaw_angle(q), "quat"),
        (lambda q, v: dt.to_invariant(q.abs() + 1, v), "vectors"),
        (lambda q, v: dt.multiply(q.abs() + 1, q), "b"),
    ],
)
def test_the_device_check_raises_naming_the_argument(monkeypatch, call, name):
    # The device route, run eagerly on the CPU, where torch._assert_async raises at once.
    monkeypatch.setattr(_tensors, "device_side", lambda t: True)
    monkeypatch.setattr(_api, "use_core", lambda *xs: False)
    q = torch.randn(5, 4, dtype=torch.float64)
    v = torch.randn(5, 3, dtype=torch.float64)
    q[3] = 0.0
    v[2, 1] = float("nan")
    with pytest.raises(RuntimeError, match=f"every row of `{name}` must be a finite"):
        call(q, v)
    q[3] = 1.0
    v[2, 1] = 0.0
    call(q, v)  # good rows pass the assert


@CUDA
@pytest.mark.parametrize("mode", MODES)
def test_cuda_calls_do_not_synchronise(mode):
    q, v, vj = _inputs("cuda", 64)
    calls = torch_calls(mode)
    for fn in calls.values():
        fn(q, v, vj)  # warm up: allocator, kernels
    torch.cuda.synchronize()
    torch.cuda.set_sync_debug_mode("error")
    try:
        for fn in calls.values():
            fn(q, v, vj)
    finally:
        torch.cuda.set_sync_debug_mode("default")
    torch.cuda.synchronize()


@CUDA
@pytest.mark.parametrize("mode", MODES)
def test_cuda_graph_capture_replays_every_function(mode):
    q, v, vj = _inputs("cuda", 64)
    for name, fn in torch_calls(mode).items():
        want = fn(q, v, vj)
        stream = torch.cuda.Stream()
        stream.wait_stream(torch.cuda.current_stream())
        with torch.cuda.stream(stream):
            fn(q, v, vj)  # warm up on a side stream, as capture requires
        torch.cuda.current_stream().wait_stream(stream)
        graph = torch.cuda.CUDAGraph()
        with torch.cuda.graph(graph):
            got = fn(q, v, vj)
        graph.replay()
        torch.cuda.synchronize()
        assert torch.equal(torch.cat(_flat(got)), torch.cat(_flat(want))), name


def _flat(res):
    return [t.reshape(-1) for t in (res if isinstance(res, tuple) else (res,))]
