"""The AMASS reader is Python (dirinv.io.amass over NumPy's .npz loader), so cargo-fuzz
cannot reach it: a bounded random-mutation loop instead. Valid clips are mutated at the
byte level (flips, truncation, absurd digits in the .npy headers) and at the structure
level (members rewritten with random shapes and dtypes); every outcome must be a Motion or
a ValueError/TypeError naming the file, and no case may allocate more than a small
multiple of the file (tracemalloc)."""

from __future__ import annotations

import io
import re
import time
import tracemalloc
import zipfile

import numpy as np
import pytest
from amass_synthetic import write_amass

import dirinv

#: Iterations per loop; each read is ~1 ms, so the whole file stays well under 10 s.
ROUNDS = 250
SLACK = 512 * 1024
DTYPES = ["<f8", "<f4", ">f8", "<f2", "<i8", "|u1", "|b1", "<U4", "<c16", "|V8"]


def _check(path, size, outcomes):
    tracemalloc.reset_peak()
    try:
        m = dirinv.read_amass(path)
    except (ValueError, TypeError) as e:
        assert str(path) in str(e), repr(e)  # the message names the file
        outcomes.add(type(e).__name__)
    else:
        assert np.isfinite(m.local_quat).all() and np.isfinite(m.root_pos).all()
        outcomes.add("ok")
    _, peak = tracemalloc.get_traced_memory()
    assert peak < 16 * size + SLACK, (peak, size)


def _byte_mutants(raw: bytes, rng: np.random.Generator):
    """Bit flips, 0xff runs, truncations, and header digits blown up to absurd counts."""
    digits = [m.start() for m in re.finditer(rb"\((\d+)", raw)]
    while True:
        b = bytearray(raw)
        kind = rng.integers(4)
        if kind == 0:
            for i in rng.integers(0, len(b), size=rng.integers(1, 8)):
                b[i] ^= 1 << int(rng.integers(8))
        elif kind == 1:
            i = int(rng.integers(len(b)))
            b[i : i + int(rng.integers(1, 16))] = b"\xff" * 8
        elif kind == 2:
            del b[int(rng.integers(len(b))) :]
        elif digits:
            i = digits[int(rng.integers(len(digits)))] + 1
            b[i : i + 1] = str(10 ** int(rng.integers(1, 19))).encode()[:1] * int(
                rng.integers(1, 4)
            )  # a longer number: header lengths no longer match
        yield bytes(b)


def _npy(shape, dtype: str, data: bytes) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        out, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    return out.getvalue() + data


def _structure_mutant(rng: np.random.Generator, path) -> None:
    """A zip of the AMASS keys whose members have random shapes, dtypes and data lengths."""
    keys = ["poses", "trans", "betas", "gender", "mocap_framerate"]
    with zipfile.ZipFile(
        path, "w", [zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED][rng.integers(2)]
    ) as z:
        for key in keys:
            if rng.random() < 0.1:
                continue
            ndim = int(rng.integers(0, 4))
            choices = [0, 1, 2, 3, 156, 165, 10**6, 10**12, 2**62]
            shape = tuple(int(rng.choice(choices)) for _ in range(ndim))
            data = rng.bytes(int(rng.integers(0, 4096)))
            z.writestr(f"{key}.npy", _npy(shape, str(rng.choice(DTYPES)), data))


def test_random_byte_mutations_of_a_valid_clip(tmp_path):
    rng = np.random.default_rng(10)
    src = write_amass(tmp_path / "src.npz", T=8)
    raw = src.read_bytes()
    p = tmp_path / "clip.npz"
    outcomes: set = set()
    tracemalloc.start()
    try:
        t0 = time.perf_counter()
        for _, b in zip(range(ROUNDS), _byte_mutants(raw, rng)):
            p.write_bytes(b)
            _check(p, len(b), outcomes)
    finally:
        tracemalloc.stop()
    assert "ValueError" in outcomes or "MotionFileError" in outcomes
    assert time.perf_counter() - t0 < 30


def test_random_shapes_and_dtypes_in_the_members(tmp_path):
    rng = np.random.default_rng(11)
    p = tmp_path / "clip.npz"
    outcomes: set = set()
    tracemalloc.start()
    try:
        for _ in range(ROUNDS):
            _structure_mutant(rng, p)
            _check(p, p.stat().st_size, outcomes)
    finally:
        tracemalloc.stop()
    assert outcomes  # every round ended in one of the allowed outcomes


def test_found_by_the_loop_a_bad_crc_is_a_motion_file_error(tmp_path):
    """A flipped byte inside a stored member: zipfile's CRC check used to escape as
    zipfile.BadZipFile."""
    raw = bytearray(write_amass(tmp_path / "src.npz", T=8).read_bytes())
    at = raw.index(b"trans.npy") + 200  # inside the member's data
    raw[at] ^= 0x55
    p = tmp_path / "clip.npz"
    p.write_bytes(bytes(raw))
    with pytest.raises(dirinv.MotionFileError, match=r"cannot read 'trans': damaged archive"):
        dirinv.read_amass(p)


def test_found_by_the_loop_a_broken_central_directory_is_a_motion_file_error(tmp_path):
    raw = bytearray(write_amass(tmp_path / "src.npz", T=8).read_bytes())
    at = raw.rindex(b"PK\x01\x02")  # the last central-directory entry's magic
    raw[at + 1] ^= 0xFF
    p = tmp_path / "clip.npz"
    p.write_bytes(bytes(raw))
    with pytest.raises(dirinv.MotionFileError, match="not an AMASS .npz"):
        dirinv.read_amass(p)
