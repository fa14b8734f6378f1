"""Atomic writes: a temporary file beside the target, then a rename."""

import os
import stat

import numpy as np
import pytest

from dirinv._files import atomic_savez, atomic_write_bytes


def test_atomic_outputs_get_ordinary_permissions(tmp_path):
    mask = os.umask(0o022)
    try:
        a = atomic_write_bytes(tmp_path / "a.bin", b"x")
        b = atomic_savez(tmp_path / "b.npz", x=np.zeros(3))
    finally:
        os.umask(mask)
    for p in (a, b):
        assert stat.S_IMODE(p.stat().st_mode) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.npz"]


def test_core_crc32_is_zlibs():
    import zlib

    from dirinv import _core

    rng = np.random.default_rng(3)
    for n in (0, 1, 15, 16, 17, 63, 64, 65, 1000, 1 << 20):
        data = rng.integers(0, 256, n, dtype=np.uint8)
        assert _core.crc32(data) == zlib.crc32(data)
        half = n // 2
        assert _core.crc32(data[half:], _core.crc32(data[:half])) == zlib.crc32(data)
    with pytest.raises(ValueError, match="C-contiguous"):
        _core.crc32(np.zeros(10, np.uint8)[::2])
    with pytest.raises(TypeError):
        _core.crc32(np.zeros(10))  # not uint8
