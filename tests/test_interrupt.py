"""Ctrl-C inside long calls: a SIGINT in the middle of a big canonicalization, a grid or an
exact search, or a big BVH parse raises KeyboardInterrupt promptly (checked in a
subprocess; the delay is from the parent's ``send_signal`` to the child's
``except KeyboardInterrupt``, on the wall clock both share: a handler's own timestamp would
only say when Python got control back)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import dirinv

pytestmark = pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")

# The child: sets up the work, prints "ready", runs the call, and reports as JSON the wall
# time it caught KeyboardInterrupt (and whether its Python-level handler ran).
CHILD = textwrap.dedent(
    """
    import json, signal, sys, time
    import numpy as np
    import dirinv

    kind = sys.argv[1]
    handled = []

    def handler(signum, frame):
        handled.append(True)
        raise KeyboardInterrupt

    rng = np.random.default_rng(0)
    if kind == "canonicalize":
        q = np.empty((50_000_000, 4), np.float32)
        q[:] = (0.1, 0.2, 0.3, 0.9)
        out = np.empty_like(q)
        work = lambda: [dirinv.canonicalize(q, (1.0, 0.0, 0.0), out=out) for _ in range(50)]
    elif kind == "bvh":
        frames = 3_000_000  # about half a second a parse: the stop must come from inside it
        head = ("HIERARCHY|ROOT a|{|OFFSET 0 0 0|CHANNELS 6 Xposition Yposition Zposition "
                "Zrotation Xrotation Yrotation|JOINT b|{|OFFSET 0 1 0|CHANNELS 3 Zrotation "
                "Xrotation Yrotation|End Site|{|OFFSET 0 1 0|}|}|}|MOTION|Frames: %d|"
                "Frame Time: 0.01|" % frames).replace("|", chr(10))
        line = "0.5 1.25 -2 10.5 20.25 -30 1 2 3" + chr(10)
        data = (head + line * frames).encode()
        work = lambda: [dirinv._core.parse_bvh(data) for _ in range(200)]
    else:
        n = 10_000_000 if kind == "grid" else 2_000_000
        q = rng.normal(size=(n, 4))
        q[:, 1] *= 0.05
        samples = 1 << 22
        work = lambda: [dirinv.motion_direction(q, method=kind, samples=samples)
                        for _ in range(50)]
    signal.signal(signal.SIGINT, handler)
    print("ready", flush=True)
    t0 = time.perf_counter()
    try:
        work()
        result = {"finished": True}
    except KeyboardInterrupt:
        result = {"caught": time.time(), "ran": time.perf_counter() - t0, "handled": bool(handled)}
    print(json.dumps(result), flush=True)
    """
)


def _latency(kind: str) -> float:
    """Seconds from SIGINT to the child's ``except KeyboardInterrupt`` (see the module)."""
    # The child imports the same dirinv as this process.
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(dirinv.__file__)))
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD, kind],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert p.stdout is not None
        assert p.stdout.readline().strip() == "ready"
        time.sleep(0.5)  # the call is well under way (each takes seconds)
        sent = time.time()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    result = json.loads(out.strip().splitlines()[-1])
    assert "caught" in result, f"the call finished before the signal: {result}"
    assert result["handled"]
    latency = float(result["caught"] - sent)
    print(f"{kind}: KeyboardInterrupt {latency * 1e3:.1f} ms after SIGINT")
    return latency


@pytest.mark.parametrize("kind", ["canonicalize", "grid", "exact", "bvh"])
def test_sigint_interrupts_long_calls(kind):
    # The target is 0.2 s; this 2-core machine is shared, hence the slack, and a second try
    # when the first was slow (a 1.9 s BVH case was seen once in CI, 0.17-0.23 s otherwise:
    # the VM's page allocator has slow spells). Two slow tries in a row fail.
    latency = _latency(kind)
    if latency >= 1.0:
        latency = min(latency, _latency(kind))
    assert latency < 1.0
