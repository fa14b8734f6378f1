"""Absurd header values cost no more than the file: a BVH claiming 4e12 frames, DeepMimic
JSON nested 200 000 deep, an AMASS .npz whose .npy headers claim gigabytes. Each is rejected
quickly, with a message naming the line or the array, and peak memory stays a small multiple
of the file's size: Python allocations by tracemalloc, Rust allocations by the peak resident
size (ru_maxrss) of a subprocess against a baseline subprocess that reads a sane file.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

import dirinv
from dirinv.io.deepmimic import read_deepmimic
from dirinv.io.errors import MotionFileError

ABSURD_BVH = (
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
    "MOTION\nFrames: 4000000000000\nFrame Time: 0.01\n1 2 3\n4 5 6\n"
)
SANE_BVH = ABSURD_BVH.replace("4000000000000", "2")
#: Allowed peak of Python allocations: a small multiple of the file plus fixed overhead.
SLACK = 256 * 1024


def _peak_python(call) -> tuple[int, BaseException]:
    """(tracemalloc peak in bytes, the exception ``call`` raised)."""
    tracemalloc.start()
    try:
        call()
    except Exception as e:  # noqa: BLE001 - returned for the caller to check
        err = e
    else:
        tracemalloc.stop()
        raise AssertionError("no error raised")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak, err


def _max_rss_kb(code: str) -> int:
    """Peak resident size (KiB) of a fresh interpreter that runs ``code`` after importing
    dirinv; the code must print nothing. Skips where there is no ``resource`` (Windows)."""
    pytest.importorskip("resource", reason="peak RSS through resource.getrusage (POSIX)")
    prog = "\n".join(
        [
            "import resource, sys",
            # the same dirinv as this process (a source tree, or an installed wheel)
            f"sys.path.insert(0, {os.path.dirname(os.path.dirname(dirinv.__file__))!r})",
            "import dirinv",
            code,
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)",
        ]
    )
    out = subprocess.run(
        [sys.executable, "-c", prog], capture_output=True, text=True, timeout=60, check=True
    )
    return int(out.stdout.split()[-1])


def test_bvh_with_absurd_frame_count_is_rejected_quickly_naming_the_line(tmp_path):
    p = tmp_path / "absurd.bvh"
    p.write_text(ABSURD_BVH)
    t0 = time.perf_counter()
    peak, err = _peak_python(lambda: dirinv.read_bvh(p))
    assert time.perf_counter() - t0 < 2.0
    assert isinstance(err, MotionFileError)
    assert "absurd.bvh:11:" in str(err)  # the last frame line
    assert "2 of the 4000000000000 frames" in str(err) and "line 8" in str(err)
    assert peak < 8 * p.stat().st_size + SLACK


def test_bvh_with_absurd_frame_count_allocates_nothing_in_rust(tmp_path):
    """The Rust parser's allocations show in the subprocess's peak resident size: reading
    the absurd file costs no more than reading the same file with an honest count."""
    absurd, sane = tmp_path / "absurd.bvh", tmp_path / "sane.bvh"
    absurd.write_text(ABSURD_BVH)
    sane.write_text(SANE_BVH)
    read = "try:\n    dirinv.read_bvh({!r})\nexcept ValueError:\n    pass"
    base = _max_rss_kb(read.format(str(sane)))
    got = _max_rss_kb(read.format(str(absurd)))
    assert got - base < 8 * 1024, (base, got)  # KiB: the old reader took ~400 MB


def test_bvh_without_channels_cannot_ask_for_gigabytes(tmp_path):
    p = tmp_path / "empty.bvh"
    p.write_text(
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n}\nMOTION\nFrames: 4000000000\nFrame Time: 1\n"
    )
    peak, err = _peak_python(lambda: dirinv.read_bvh(p))
    assert isinstance(err, MotionFileError) and "too large" in str(err) and ":7:" in str(err)
    assert peak < SLACK


def _deepmimic_file(tmp_path: Path, frames: str) -> Path:
    p = tmp_path / "motion.txt"
    p.write_text('{"Loop": "wrap",\n"Frames": ' + frames + "}")
    return p


def test_deepmimic_with_absurd_nesting_is_an_error_naming_the_line(tmp_path):
    p = _deepmimic_file(tmp_path, "[" * 200_000 + "]" * 200_000)
    peak, err = _peak_python(lambda: read_deepmimic(p))
    assert isinstance(err, MotionFileError)  # not a RecursionError
    assert "motion.txt:2:" in str(err) and "nested too deep" in str(err)
    assert peak < 8 * p.stat().st_size + SLACK


def test_deepmimic_with_a_huge_frames_table_of_the_wrong_width(tmp_path):
    """Many well-formed frames of the wrong width: the Rust pass reads them (8 bytes per
    number) and the error names frame 0's line without a second, JSON parse."""
    row = json.dumps([0.5] * 10)
    p = _deepmimic_file(tmp_path, "[\n" + ",\n".join([row] * 20_000) + "\n]")
    peak, err = _peak_python(lambda: read_deepmimic(p))
    assert isinstance(err, MotionFileError) and "motion.txt:3:" in str(err)
    assert "frame 0: expected 44 numbers" in str(err) and "got 10" in str(err)
    assert peak < 4 * p.stat().st_size + SLACK, peak


def test_deepmimic_json_route_stays_a_small_multiple_of_the_file(tmp_path):
    """A ragged table goes through Python's json (~32 bytes per number held): the error
    names the bad row's line and memory stays within 16x the file."""
    row = json.dumps([0.5] * 44)
    p = _deepmimic_file(tmp_path, "[\n" + ",\n".join([row] * 5_000 + ["[1]"]) + "\n]")
    peak, err = _peak_python(lambda: read_deepmimic(p))
    assert isinstance(err, MotionFileError) and f"motion.txt:{5_003}:" in str(err)
    assert "frame 5000: expected 44 numbers" in str(err)
    assert peak < 16 * p.stat().st_size + SLACK, peak


def _npy(shape, data: bytes, dtype="<f8") -> bytes:
    b = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        b, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    return b.getvalue() + data


def _amass(path: Path, poses_shape, compression=zipfile.ZIP_STORED) -> Path:
    with zipfile.ZipFile(path, "w", compression) as z:
        z.writestr("poses.npy", _npy(poses_shape, b"\0" * 8 * 156 * 2))
        z.writestr("trans.npy", _npy((2, 3), b"\0" * 48))
        z.writestr("mocap_framerate.npy", _npy((), np.float64(30).tobytes()))
    return path


@pytest.mark.parametrize("compression", [zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED])
@pytest.mark.parametrize("frames", [2_000_000, 10**15])
def test_amass_npz_whose_header_claims_absurd_shapes(tmp_path, compression, frames):
    p = _amass(tmp_path / "clip.npz", (frames, 156), compression)
    peak, err = _peak_python(lambda: dirinv.read_amass(p))
    assert isinstance(err, MotionFileError)
    assert f"'poses' claims shape ({frames}, 156)" in str(err)
    assert peak < 8 * p.stat().st_size + SLACK, peak


def test_amass_npz_with_honest_headers_still_reads(tmp_path):
    p = _amass(tmp_path / "clip.npz", (2, 156), zipfile.ZIP_DEFLATED)
    m = dirinv.read_amass(p)
    assert m.num_frames == 2 and m.up == "z"


def test_every_npz_reader_checks_member_sizes(tmp_path):
    """Motion.load goes through the same check (open_npz), not only read_amass."""
    p = tmp_path / "m.npz"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("local_quat.npy", _npy((10**9, 4), b"\0" * 64))
    peak, err = _peak_python(lambda: dirinv.Motion.load(p))
    assert isinstance(err, ValueError) and "'local_quat' claims shape" in str(err)
    assert peak < SLACK


def test_bvh_without_channels_is_bounded_at_8_mib(tmp_path):
    """Found by the fuzzer's allocation limit: no channels and `Frames: 2000000` made the
    Rust parser fill 128 MB of identity rotations for a 100-byte file."""
    p = tmp_path / "static.bvh"
    text = "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
    p.write_text(text + "MOTION\nFrames: 2000000\nFrame Time: 0.1\n")
    sane = tmp_path / "sane.bvh"
    sane.write_text(text + "MOTION\nFrames: 2\nFrame Time: 0.1\n")
    read = "try:\n    dirinv.read_bvh({!r})\nexcept ValueError:\n    pass"
    base = _max_rss_kb(read.format(str(sane)))
    with pytest.raises(MotionFileError, match=r"static\.bvh:11: .*too large"):
        dirinv.read_bvh(p)
    assert _max_rss_kb(read.format(str(p))) - base < 8 * 1024
