"""Atomic writes: a temporary file beside the target, then a rename."""

import os
import stat

import numpy as np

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
