"""The corpus job (dirinv._job and its tasks, the CLI's --workers/--dtype/--compress/
--skip-existing): same bytes for any number of workers, failures isolated per file, atomic
outputs that survive kill -9, and a resumable job.

The tests that write files take the ``files_route`` fixture (conftest.py): each runs on the
default route and again with the portable one forced (``DIRINV_PORTABLE_FILES=1``, what
Windows does), and must give the same results."""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import dirinv
from dirinv import _atomic, _job, _npz, cli
from dirinv._job import tasks as _tasks

SAMPLES = dirinv.samples()


def _corpus(folder: Path, copies: int = 2) -> Path:
    """``copies`` copies of every bundled sample clip, plus a broken clip."""
    folder.mkdir()
    for k in range(copies):
        for p in SAMPLES:
            (folder / f"{k}_{p.name}").write_bytes(p.read_bytes())
    return folder


def _features_job(out: Path, **kw) -> _job.Job:
    opts = dict(out_dir=out, **kw)
    return _job.Job(
        functools.partial(_tasks.features_file, **opts),
        functools.partial(_tasks.features_targets, **opts),
        clean=[out],
    )


def _tree(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def crash_on_walk(path: Path) -> _job.FileResult:
    """A per-file function whose worker dies on one file (spawned workers import this module)."""
    if "walk" in Path(path).name:
        os._exit(7)
    return _job.FileResult(frames=1)


def crash_on_walk_while_crawl_runs(path: Path) -> _job.FileResult:
    """Like :func:`crash_on_walk`, with the crawl file in flight on the other worker when
    the walk's worker dies (both start together; the crawl takes longer)."""
    name = Path(path).name
    if "walk" in name:
        time.sleep(0.5)
        os._exit(7)
    if "crawl" in name:
        time.sleep(2.0)
    return _job.FileResult(frames=1)


def test_a_neighbour_in_flight_when_a_worker_dies_is_not_blamed(tmp_path):
    """Both files are in flight at both breaks; run alone, only the walk kills its worker."""
    names = ["humanoid3d_crawl.txt", "humanoid3d_walk.txt"]
    paths = [tmp_path / n for n in names]
    res = _job.run_job(_job.Job(crash_on_walk_while_crawl_runs), paths, workers=2)
    assert [Path(r.path).name for r in res if r.error] == ["humanoid3d_walk.txt"]
    assert [r.frames for r in res if not r.error] == [1]


def test_outputs_are_the_same_bytes_for_one_and_two_workers(tmp_path, files_route):
    src = _corpus(tmp_path / "in")
    paths = cli.collect_paths([src])
    runs = {}
    for n in (1, 2):
        out = tmp_path / f"out{n}"
        res = _job.run_job(_features_job(out), paths, workers=n)
        assert [r.path for r in res] == [str(p) for p in paths]  # input order
        assert all(r.error is None and r.frames > 0 for r in res)
        runs[n] = _tree(out)
    assert runs[1] == runs[2] and len(runs[1]) == len(paths)
    # ... and the same as Features.save of the library call, stored (not deflated).
    m = _tasks.read_clip(paths[0])
    m.source = str(paths[0].resolve())
    f = dirinv.features(m)
    f.save(tmp_path / "lib.npz", compress=False)
    assert (tmp_path / "lib.npz").read_bytes() == runs[1][paths[0].stem + ".npz"]


def test_npz_entries_carry_a_fixed_date_and_the_chosen_compression(tmp_path, files_route):
    arrays = {"a": np.arange(1000.0), "b": np.array("text")}
    for compress, method in ((False, zipfile.ZIP_STORED), (True, zipfile.ZIP_DEFLATED)):
        p = _npz.atomic_savez(tmp_path / f"x{compress}", compress=compress, **arrays)
        with zipfile.ZipFile(p) as z:
            assert [i.date_time for i in z.infolist()] == [_npz.ZIP_DATE] * 2
            assert {i.compress_type for i in z.infolist()} == {method}
        with np.load(p) as z:
            assert np.array_equal(z["a"], arrays["a"]) and str(z["b"]) == "text"
    first = (tmp_path / "xFalse.npz").read_bytes()
    time.sleep(2.1)  # zip dates have a 2 s resolution: np.savez would differ now
    _npz.atomic_savez(tmp_path / "again.npz", compress=False, **arrays)
    assert (tmp_path / "again.npz").read_bytes() == first


def test_replacing_a_file_is_atomic_and_leaves_no_temporary(tmp_path, files_route):
    p = _npz.atomic_savez(tmp_path / "x.npz", a=np.zeros(3))
    _npz.atomic_savez(p, a=np.ones(3))
    with np.load(p) as z:
        assert z["a"].tolist() == [1.0, 1.0, 1.0]
    assert [q.name for q in tmp_path.iterdir()] == ["x.npz"]


@pytest.mark.parametrize("compress", [True, False])
def test_named_temporary_fallback_when_o_tmpfile_is_missing(tmp_path, monkeypatch, compress):
    monkeypatch.setattr(_atomic, "_O_TMPFILE", 0)
    _npz.atomic_savez(tmp_path / "x.npz", a=np.zeros(3))

    def boom(*_a, **_k):
        raise KeyboardInterrupt

    # (deflated members go through NumPy's writer, stored ones through ours)
    monkeypatch.setattr(np.lib.format, "write_array", boom)
    monkeypatch.setattr(_npz, "_npy_parts", boom)
    with pytest.raises(KeyboardInterrupt):
        _npz.atomic_savez(tmp_path / "y.npz", compress=compress, a=np.zeros(3))
    assert [q.name for q in tmp_path.iterdir()] == ["x.npz"]


def test_clean_temporaries_removes_only_dirinv_leftovers(tmp_path):
    (tmp_path / ".a.npz.k3j2.dirinv-tmp").write_bytes(b"half")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / ".b.npz.x.dirinv-tmp").write_bytes(b"half")
    (tmp_path / ".keep.tmp").write_bytes(b"user's")
    (tmp_path / "c.npz").write_bytes(b"user's")
    removed = _atomic.clean_temporaries(tmp_path)
    assert len(removed) == 2
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == [".keep.tmp", "c.npz"]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_bad_file_fails_alone(tmp_path, workers, files_route):
    src = _corpus(tmp_path / "in", copies=1)
    (src / "bad.txt").write_text('{"Loop": "wrap", "Frames": [[0.1, 1, 2]]}')
    paths = cli.collect_paths([src])
    res = _job.run_job(_features_job(tmp_path / "out"), paths, workers=workers)
    bad = [r for r in res if r.error]
    assert [Path(r.path).name for r in bad] == ["bad.txt"]
    assert bad[0].error.startswith(str(src / "bad.txt"))
    assert len(list((tmp_path / "out").iterdir())) == len(SAMPLES)


def test_a_dying_worker_fails_its_file_only(tmp_path):
    paths = [tmp_path / p.name for p in SAMPLES]
    res = _job.run_job(_job.Job(crash_on_walk), paths, workers=2)
    assert [Path(r.path).name for r in res if r.error] == ["humanoid3d_walk.txt"]
    assert "worker process died" in next(r.error for r in res if r.error)
    assert sum(r.frames for r in res) == len(SAMPLES) - 1


def test_two_inputs_with_one_output_name_are_refused(tmp_path, files_route):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    for d in (a, b):
        (d / "walk.txt").write_bytes(SAMPLES[-1].read_bytes())
    res = _job.run_job(_features_job(tmp_path / "out"), [a / "walk.txt", b / "walk.txt"])
    assert res[0].error is None and "same output file as" in res[1].error


def test_skip_existing_leaves_finished_outputs_alone(tmp_path, capsys, files_route):
    src = _corpus(tmp_path / "in", copies=1)
    out = tmp_path / "out"
    assert cli.main(["features", str(src), "--out", str(out), "--workers", "1"]) == 0
    done = out / f"0_{SAMPLES[0].stem}.npz"
    stamp = done.stat().st_mtime_ns
    (out / f"0_{SAMPLES[1].stem}.npz").unlink()
    capsys.readouterr()
    argv = ["features", str(src), "--out", str(out), "--skip-existing", "--workers", "1"]
    assert cli.main(argv) == 0
    io = capsys.readouterr()
    assert io.out.split() == [str(out / f"0_{SAMPLES[1].stem}.npz")]
    assert f"{len(SAMPLES) - 1} of {len(SAMPLES)} files skipped" in io.err
    assert done.stat().st_mtime_ns == stamp


def test_dtype_and_compress_options(tmp_path, capsys, files_route):
    out = tmp_path / "out"
    argv = ["features", str(SAMPLES[0]), "--out", str(out), "--dtype", "float32"]
    assert cli.main(argv + ["--compress", "zlib"]) == 0
    f = dirinv.Features.load(out / f"{SAMPLES[0].stem}.npz")
    assert f["joint_vel"].dtype == np.float32
    with zipfile.ZipFile(out / f"{SAMPLES[0].stem}.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_DEFLATED}
    with pytest.raises(SystemExit) as e:
        cli.main(["features", str(SAMPLES[0]), "--out", str(out), "--workers", "0"])
    assert e.value.code == 2 and "--workers" in capsys.readouterr().err


def test_analyze_with_two_workers_matches_one(capsys):
    rows = {}
    for n in ("1", "2"):
        assert cli.main(["analyze", "--json", "--workers", n]) == 0
        rows[n] = capsys.readouterr().out
    assert rows["1"] == rows["2"] and len(json.loads(rows["1"])) == len(SAMPLES)


def test_progress_shows_files_frames_per_second_and_eta():
    prog = _job.Progress(4, "features", enabled=False, total_bytes=400)
    assert "ETA --" in prog.line()
    prog.step("a", frames=1000, nbytes=100)
    line = prog.line()
    assert "1/4 files" in line and "frames/s" in line and "ETA --" not in line
    assert prog.eta() == pytest.approx((time.perf_counter() - prog.start) * 3, rel=0.2)


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups (killpg)")
def test_kill_9_leaves_only_complete_outputs_and_the_job_resumes(tmp_path, files_route):
    src = _corpus(tmp_path / "in", copies=8)
    out, ref = tmp_path / "out", tmp_path / "ref"
    cmd = [sys.executable, "-m", "dirinv", "features", str(src), "--workers", "2", "--out"]
    env = dict(os.environ, PYTHONPATH=str(Path(dirinv.__file__).parents[1]))
    proc = subprocess.Popen(
        cmd + [str(out)],
        env=env,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(out.glob("*.npz"))) < 3:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    left = sorted(p for p in out.iterdir() if not p.name.startswith("."))
    hidden = sorted(p.name for p in out.iterdir() if p.name.startswith("."))
    assert 3 <= len(left) < 5 * 8, "the job should have been killed midway"
    assert all(p.suffix == ".npz" for p in left)
    for p in left:
        dirinv.Features.load(p)  # complete and readable
    if files_route == "portable" or not sys.platform.startswith("linux"):
        # A write in flight has a name: its temporary, which the resumed job removes.
        assert all(n.endswith(_atomic.TMP_SUFFIX) for n in hidden), hidden
    else:
        assert hidden == []  # an unnamed O_TMPFILE file leaves nothing
    subprocess.run(cmd + [str(out), "--skip-existing"], env=env, check=True, capture_output=True)
    subprocess.run(cmd + [str(ref), "--workers", "1"], env=env, check=True, capture_output=True)
    assert _tree(out) == _tree(ref)


def test_is_complete_tells_whole_outputs_from_cut_ones(tmp_path, files_route):
    npz = tmp_path / "a.npz"
    _npz.atomic_savez(npz, compress=False, a=np.arange(100.0), b=np.eye(3))
    npy = tmp_path / "a.npy"
    _atomic.atomic_save_npy(npy, np.arange(12.0).reshape(3, 4))
    assert _atomic.is_complete(npz) and _atomic.is_complete(npy)
    for p in (npz, npy):
        whole = p.read_bytes()
        for cut in (0, 1, len(whole) // 2, len(whole) - 1):
            p.write_bytes(whole[:cut])
            assert not _atomic.is_complete(p), (p.name, cut)
        p.write_bytes(whole)
        assert _atomic.is_complete(p)
    assert not _atomic.is_complete(tmp_path / "missing.npz")
    (tmp_path / "notes.txt").write_text("x")
    assert _atomic.is_complete(tmp_path / "notes.txt")


def test_skip_existing_redoes_an_output_cut_short(tmp_path, files_route):
    src = _corpus(tmp_path / "in", copies=1)
    out = tmp_path / "out"
    paths = cli.collect_paths([src])
    first = _job.run_job(_features_job(out), paths, workers=1)
    whole = _tree(out)
    cut = Path(first[0].outputs[0])
    cut.write_bytes(b"")  # what a power cut can leave of an output not yet synced
    again = _job.run_job(_features_job(out), paths, workers=1, skip_existing=True)
    assert [r.skipped for r in again] == [False] + [True] * (len(paths) - 1)
    assert _tree(out) == whole


def test_several_workers_leave_the_syncing_to_this_process(tmp_path, monkeypatch, files_route):
    """Workers write without fsync; this process fsyncs every output before reporting it,
    and the output folder at the end."""
    synced = []
    real = _atomic.fsync_path

    def record(path):
        synced.append(os.path.abspath(path))
        real(path)

    monkeypatch.setattr(_job.step, "fsync_path", record)
    src = _corpus(tmp_path / "in")
    out = tmp_path / "out"
    paths = cli.collect_paths([src])
    seen = []

    def on_outcome(o):  # every output is synced before its Outcome arrives
        seen.append(all(os.path.abspath(p) in synced for p in o.outputs))

    res = _job.run_job(_features_job(out), paths, workers=2, on_outcome=on_outcome)
    outputs = [os.path.abspath(p) for r in res for p in r.outputs]
    assert len(outputs) == len(paths) and all(seen)
    assert sorted(synced) == sorted(outputs + [str(out)])
    # With sync off, nothing is synced.
    synced.clear()
    job = dataclasses.replace(_features_job(tmp_path / "out2"), sync=False)
    _job.run_job(job, paths, workers=2)
    assert synced == []


def test_a_file_that_cannot_be_synced_is_reported_failed(tmp_path, monkeypatch, files_route):
    def broken(path):
        if str(path).endswith(".npz") and SAMPLES[0].stem in str(path):
            raise OSError(5, "Input/output error")

    monkeypatch.setattr(_job.step, "fsync_path", broken)
    src = _corpus(tmp_path / "in", copies=1)
    res = _job.run_job(_features_job(tmp_path / "out"), cli.collect_paths([src]), workers=2)
    bad = [r for r in res if r.error]
    assert len(bad) == 1 and SAMPLES[0].stem in bad[0].error
    assert bad[0].error.endswith("input/output error")


def _zipfile_npz(path: Path, arrays: dict) -> None:
    """The stored .npz that zipfile and NumPy write (write_npz's deflate route, stored)."""
    with open(path, "wb") as f:
        with zipfile.ZipFile(f, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
            for name, v in arrays.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=_npz.ZIP_DATE)
                info.external_attr = 0o600 << 16
                with zf.open(info, "w", force_zip64=True) as entry:
                    np.lib.format.write_array(entry, np.asanyarray(v), allow_pickle=False)


@pytest.mark.parametrize(
    "value",
    [
        np.arange(1000.0),
        np.arange(12, dtype=np.float32).reshape(3, 4),
        np.arange(12.0).reshape(3, 4).T,  # not C-contiguous: NumPy's own writer
        np.array("text"),
        np.zeros((0, 3)),
        np.float64(2.5),
        np.array([b"ab", b"c"]),
        np.arange(6, dtype=">f8").reshape(2, 3),  # big-endian: the bytes as they are
        np.array([True, False, True]),
        np.zeros(3, dtype=[("a", "<f4"), ("b", "<i8")]),  # structured
    ],
)
def test_stored_npz_is_the_bytes_zipfile_and_numpy_write(tmp_path, value):
    ours = tmp_path / "ours.npz"
    with open(ours, "wb") as f:
        _npz.write_npz(f, {"v": value}, compress=False)
    with zipfile.ZipFile(ours) as z:
        member = z.read("v.npy")
    with open(tmp_path / "np.npy", "wb") as f:
        np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)
    assert member == (tmp_path / "np.npy").read_bytes()
    np.testing.assert_array_equal(np.load(ours)["v"], value)
    # The whole archive is what zipfile writes (the deflate route's code, stored), for this
    # member and with more members.
    for arrays in ({"v": value}, {"v": value, "w": np.arange(5), "ü": np.ones(2)}):
        _zipfile_npz(tmp_path / "zf.npz", arrays)
        with open(ours, "wb") as f:
            _npz.write_npz(f, arrays, compress=False)
        assert ours.read_bytes() == (tmp_path / "zf.npz").read_bytes()
        with zipfile.ZipFile(ours) as z:
            assert z.testzip() is None


def test_stored_npz_with_more_members_than_a_zip_directory_counts(tmp_path):
    """Over 65,535 members: the ZIP64 end records, as zipfile writes them."""
    arrays = {f"m{i}": np.uint8(i % 256) for i in range(70_000)}
    ours, theirs = tmp_path / "ours.npz", tmp_path / "zf.npz"
    with open(ours, "wb") as f:
        _npz.write_npz(f, arrays, compress=False)
    _zipfile_npz(theirs, arrays)
    assert ours.read_bytes() == theirs.read_bytes()
    assert int(np.load(ours)["m69999"]) == 69999 % 256
