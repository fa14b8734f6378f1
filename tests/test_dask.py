"""dirinv on Dask: the corpus job on a real local cluster (a scheduler and two worker
processes), byte for byte the local job, a killed worker's files retried and none lost or
reported twice; dirinv.dask's array functions on any chunking; dask stays optional."""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import dirinv
from dirinv import _job, cli
from dirinv._job import tasks as _tasks

SAMPLES = dirinv.samples()
PER_FRAME = ["yaw_angle", "yaw_quat", "canonicalize", "clearance"]


def _corpus(folder: Path, copies: int) -> list:
    folder.mkdir()
    for k in range(copies):
        for p in SAMPLES:
            (folder / f"{k}_{p.name}").write_bytes(p.read_bytes())
    return cli.collect_paths([folder])


def _features_job(out: Path) -> _job.Job:
    return _job.Job(
        functools.partial(_tasks.features_file, out_dir=out),
        functools.partial(_tasks.features_targets, out_dir=out),
        clean=[out],
    )


def _tree(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed", reason='needs pip install "dirinv[dask]"')
    pythonpath = str(Path(dirinv.__file__).parents[1])  # the dirinv under test, in the workers
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = pythonpath + (os.pathsep + old if old else "")
    try:
        with distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=40,
        ) as c:
            yield c
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old


def test_cluster_job_is_the_local_job_byte_for_byte(tmp_path, cluster, capsys):
    c = cluster
    paths = _corpus(tmp_path / "in", copies=1)
    (tmp_path / "in" / "bad.txt").write_text("{ not json")
    paths = cli.collect_paths([tmp_path / "in"])
    local = _job.run_job(_features_job(tmp_path / "local"), paths, workers=1)
    argv = ["features", str(tmp_path / "in"), "--out", str(tmp_path / "dask")]
    assert cli.main(argv + ["--scheduler", c.scheduler_address]) == 1  # the bad file
    io = capsys.readouterr()
    assert "bad.txt" in io.err and "1 of 6 files failed" in io.err
    assert [Path(o).name for o in io.out.split()] == [
        Path(o).name for r in local for o in r.outputs
    ]
    assert _tree(tmp_path / "dask") == _tree(tmp_path / "local")
    assert sum(r.error is not None for r in local) == 1


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs POSIX SIGKILL")
def test_a_killed_worker_is_retried_and_nothing_is_lost_or_twice(tmp_path, cluster):
    c = cluster
    paths = _corpus(tmp_path / "in", copies=6)
    pids = [n.process.pid for n in c.workers.values()]
    killed = []

    def kill_one(outcome):
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(outcome.path)

    res = _job.run_job(
        _features_job(tmp_path / "dask"), paths, scheduler=c.scheduler_address, on_outcome=kill_one
    )
    assert killed
    assert [r.path for r in res] == [str(p) for p in paths]
    assert all(r.error is None for r in res), [r.error for r in res if r.error]
    _job.run_job(_features_job(tmp_path / "local"), paths, workers=1)
    assert _tree(tmp_path / "dask") == _tree(tmp_path / "local")
    c.wait_for_workers(2, timeout=60)  # the nanny restarted it


def test_array_functions_match_numpy_on_any_chunking(cluster):
    da = pytest.importorskip("dask.array")
    distributed = pytest.importorskip("distributed")
    import dirinv.dask as dd

    rng = np.random.default_rng(5)
    q = rng.normal(size=(101, 4))
    v = rng.normal(size=(101, 6, 3))
    # On the cluster's workers: blocks travel pickled there (and may arrive unaligned).
    lazy, want, what = [], [], []
    for chunks in (2, 7, 101):
        dq = da.from_array(q, chunks=(chunks, 4))
        dv = da.from_array(v, chunks=(chunks, 3, 3))
        for d in ("x", "-z", (0.3, -0.2, 0.9)):
            for fn in PER_FRAME:
                lazy.append(getattr(dd, fn)(dq, d, up="z"))
                want.append(getattr(dirinv, fn)(q, d, up="z"))
                what.append((fn, chunks, d))
            lazy.append(dd.to_invariant(dq[:, None], dv, d))
            want.append(dirinv.to_invariant(q[:, None], v, d))
            what.append(("to_invariant", chunks, d))
    with distributed.Client(cluster, set_as_default=False) as client:
        got = client.compute(lazy, sync=True)
    for g, w, case in zip(got, want, what):
        # the core's vector and scalar loops may round the last bit differently
        assert np.allclose(g, w, rtol=0, atol=1e-13), case


def test_yaw_rate_and_velocity_are_right_across_chunk_boundaries():
    da = pytest.importorskip("dask.array")
    import dirinv.dask as dd

    m = dirinv.read_motion(dirinv.sample_path("run"))
    f = dirinv.features(m, direction="lateral")
    r = m.lateral
    gq = m.global_quat()
    pos = m.global_positions(gq)
    for chunks in (1, 3, 10):
        rate = dd.yaw_rate(da.from_array(gq[:, 0], chunks=(chunks, 4)), r, m.frame_time)
        assert np.allclose(rate.compute(), f["yaw_rate"], rtol=0, atol=1e-9)
        vel = dd.velocity(da.from_array(pos, chunks=(chunks, -1, 3)), m.frame_time).compute()
        assert np.allclose(vel, np.diff(pos, axis=0) / m.frame_time, rtol=0, atol=1e-12)


def test_a_search_direction_is_refused_for_dask_arrays():
    da = pytest.importorskip("dask.array")
    import dirinv.dask as dd

    q = da.from_array(np.tile([0.0, 0, 0, 1], (4, 1)), chunks=2)
    with pytest.raises(ValueError, match="whole clip"):
        dd.canonicalize(q, "auto")


def _bad_clip():
    """250 frames with a zero row at frame 203 and a NaN one at 230: in the fourth chunk of
    60, never the first."""
    q = np.random.default_rng(7).normal(size=(250, 4))
    q[203] = 0.0
    q[230, 1] = np.nan
    return q


@pytest.mark.parametrize("fn", PER_FRAME)
def test_on_invalid_nan_matches_numpy_on_a_bad_row_in_a_later_chunk(fn):
    da = pytest.importorskip("dask.array")
    import dirinv.dask as dd

    q = _bad_clip()
    got = getattr(dd, fn)(da.from_array(q, chunks=(60, 4)), "z", on_invalid="nan").compute()
    want = getattr(dirinv, fn)(q, "z", on_invalid="nan")
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.isnan(got[203]).all() and np.isnan(got[230]).all()
    assert np.allclose(got, want, rtol=0, atol=1e-13, equal_nan=True)


def test_on_invalid_nan_in_to_invariant_and_yaw_rate():
    da = pytest.importorskip("dask.array")
    import dirinv.dask as dd

    q = _bad_clip()
    v = np.random.default_rng(8).normal(size=(250, 3, 3))
    v[100, 2, 0] = np.inf  # a bad vector: only that vector is NaN
    dq, dv = da.from_array(q[:, None], chunks=(60, 1, 4)), da.from_array(v, chunks=(60, 3, 3))
    got = dd.to_invariant(dq, dv, "x", on_invalid="nan").compute()
    want = dirinv.to_invariant(q[:, None], v, "x", on_invalid="nan")
    assert np.allclose(got, want, rtol=0, atol=1e-13, equal_nan=True)
    assert np.isnan(got[100, 2]).all() and not np.isnan(got[100, :2]).any()
    rate = dd.yaw_rate(da.from_array(q, chunks=(60, 4)), "x", 0.1, on_invalid="nan").compute()
    assert set(np.flatnonzero(np.isnan(rate))) == {202, 203, 229, 230}


@pytest.mark.parametrize("fn", PER_FRAME + ["to_invariant"])
def test_on_invalid_raise_is_lazy_and_names_the_row_in_the_whole_array(fn):
    da = pytest.importorskip("dask.array")
    import dirinv.dask as dd

    q = _bad_clip()
    dq = da.from_array(q, chunks=(60, 4))
    if fn == "to_invariant":
        v = da.from_array(np.ones((250, 2, 3)), chunks=(60, 2, 3))
        lazy = dd.to_invariant(dq[:, None], v, "x")  # "raise" is the default
    else:
        lazy = getattr(dd, fn)(dq, "x")  # building the graph reads no row: no error
    with pytest.raises(ValueError, match=r"quat\[203(, 0)?\] has zero norm"):
        lazy.compute()
    # the chunks without a bad row compute, and the NumPy API's error is the same one
    assert np.isfinite(lazy[:180].compute()).all()
    with pytest.raises(ValueError, match=r"quat\[203\] has zero norm"):
        dirinv.canonicalize(q, "x")


def test_on_invalid_raise_names_a_later_row_of_its_own_chunk():
    da = pytest.importorskip("dask.array")
    import dirinv.dask as dd

    q = _bad_clip()
    q[203] = (0.0, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"quat\[230\] is not finite"):
        dd.yaw_angle(da.from_array(q, chunks=(60, 4)), "x").compute()


def test_a_bad_on_invalid_is_refused_when_the_graph_is_built():
    da = pytest.importorskip("dask.array")
    import dirinv.dask as dd

    q = da.from_array(np.tile([0.0, 0, 0, 1], (4, 1)), chunks=2)
    for fn in PER_FRAME:
        with pytest.raises(ValueError, match="on_invalid"):
            getattr(dd, fn)(q, "x", on_invalid="skip")
    with pytest.raises(ValueError, match="on_invalid"):
        dd.to_invariant(q[:, None], da.ones((4, 1, 3), chunks=2), on_invalid="ignore")


def test_dask_stays_optional():
    code = (
        "import sys; import dirinv; "
        "assert not [m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')]; "
        "sys.modules['dask'] = None; sys.modules['dask.array'] = None\n"
        "try:\n    import dirinv.dask\nexcept ImportError as e:\n    print(e)\n"
        "sys.modules['distributed'] = None\n"
        "from dirinv import _job\nfrom dirinv._job import tasks as _tasks\n"
        "try:\n    _job.run_job(_job.Job(_tasks.analyze_file), [dirinv.samples()[0]], "
        "scheduler='tcp://127.0.0.1:1')\nexcept ImportError as e:\n    print(e)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert len(lines) == 2 and all('pip install "dirinv[dask]"' in x for x in lines)


def test_a_dask_task_syncs_its_outputs_and_folder_before_returning(tmp_path, monkeypatch):
    """Outside a worker, ``run_one_on_dask`` is run_one plus the fsyncs; a file that cannot
    be synced makes the Outcome an error naming it; with sync off nothing is synced."""
    synced = []
    monkeypatch.setattr(_job.step, "fsync_path", lambda p: synced.append(os.path.abspath(p)))
    out = tmp_path / "out"
    o = _job.cluster.run_one_on_dask(_features_job(out), 0, SAMPLES[0])
    assert o.error is None and len(o.outputs) == 1
    assert synced == [os.path.abspath(o.outputs[0]), str(out)]
    synced.clear()
    unsynced = replace(_features_job(out), sync=False)
    assert _job.cluster.run_one_on_dask(unsynced, 0, SAMPLES[0]).error is None
    assert synced == []

    def broken(path):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(_job.step, "fsync_path", broken)
    o = _job.cluster.run_one_on_dask(_features_job(out), 0, SAMPLES[1])
    assert o.error == f"{o.outputs[0]}: input/output error"


_STARTS: list = []  # one entry per file whose compute began (in-process cluster below)


def _counting_features(path, out_dir):
    _STARTS.append(path)
    return _tasks.features_file(path, out_dir=out_dir)


def test_a_dask_worker_computes_its_next_file_while_a_task_syncs(tmp_path, monkeypatch):
    """The task leaves the worker's thread pool before its fsyncs: with one worker thread,
    the next file's compute starts while an fsync is still waiting. (Had the task synced
    inside the pool, each wait below would time out.)"""
    distributed = pytest.importorskip("distributed", reason='needs pip install "dirinv[dask]"')
    paths = _corpus(tmp_path / "in", copies=1)
    overlapped = []

    def waiting_fsync(path):
        if os.path.isdir(path):
            return
        started = len(_STARTS)
        if started >= len(paths):
            return  # the last file: no next compute to wait for
        deadline = time.monotonic() + 5
        while len(_STARTS) <= started and time.monotonic() < deadline:
            time.sleep(0.005)
        overlapped.append(len(_STARTS) > started)

    monkeypatch.setattr(_job.step, "fsync_path", waiting_fsync)
    _STARTS.clear()
    out = tmp_path / "out"
    job = _job.Job(
        functools.partial(_counting_features, out_dir=out),
        functools.partial(_tasks.features_targets, out_dir=out),
    )
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        dashboard_address=None,
        silence_logs=40,
    ) as c:
        res = _job.run_job(job, paths, scheduler=c.scheduler_address)
    assert all(r.error is None for r in res), [r.error for r in res if r.error]
    assert overlapped and all(overlapped), overlapped
    assert _tree(out) == _tree(_run_local(tmp_path / "local", paths))


def _run_local(out: Path, paths: list) -> Path:
    _job.run_job(_features_job(out), paths, workers=1)
    return out
