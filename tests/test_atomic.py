"""Atomic writes (``dirinv._atomic``) on both routes, each test run on both by the
``files_route`` fixture: Linux's unnamed ``O_TMPFILE`` linked into place (no name exists
until the file is whole), and the portable route (``DIRINV_PORTABLE_FILES=1``, what Windows
does: a hidden named temporary moved over the target with ``os.replace``, no folder fsync).
Their permissions, what a folder shows during a write, the environment switch, the portable
fsync; and the core's CRC-32, which the ``.npz`` writer (``dirinv._npz``) uses."""

import os
import stat
import sys

import numpy as np
import pytest

from dirinv import _atomic
from dirinv._atomic import atomic_write_bytes
from dirinv._npz import atomic_savez


def _o_tmpfile_works(folder) -> bool:
    """Whether this system and the filesystem of ``folder`` can open an unnamed file."""
    flag = getattr(os, "O_TMPFILE", 0)
    if not flag or not sys.platform.startswith("linux"):
        return False
    try:
        os.close(os.open(folder, os.O_WRONLY | flag, 0o600))
    except OSError:
        return False
    return True


@pytest.mark.skipif(os.name == "nt", reason="Windows keeps no POSIX permission bits")
def test_atomic_outputs_get_ordinary_permissions(tmp_path, files_route):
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


def test_the_portable_route_writes_through_a_named_temporary(tmp_path, files_route):
    """While a write runs, its folder shows a hidden ``.NAME.*.dirinv-tmp`` on the portable
    route (forced here by the fixture) and nothing on the O_TMPFILE route; afterwards only
    the output is there, with the bytes written."""
    seen = []

    def write(f):
        f.write(b"half")
        seen.extend(sorted(p.name for p in tmp_path.iterdir()))
        f.write(b" and the rest")

    _atomic.atomic_write(tmp_path / "x.bin", write)
    portable = files_route == "portable" or not _o_tmpfile_works(tmp_path)
    assert _atomic.portable_files() == (files_route == "portable" or os.name == "nt")
    if portable:
        assert len(seen) == 1 and seen[0].startswith(".x.bin.") and seen[0].endswith(".dirinv-tmp")
    else:
        assert seen == []
    assert [p.name for p in tmp_path.iterdir()] == ["x.bin"]
    assert (tmp_path / "x.bin").read_bytes() == b"half and the rest"


@pytest.mark.parametrize("value", ["", "0", "1", "yes"])
def test_portable_files_reads_the_environment_at_each_call(monkeypatch, value):
    monkeypatch.setenv(_atomic.PORTABLE_ENV, value)
    assert _atomic.portable_files() == (value not in ("", "0") or os.name == "nt")
    monkeypatch.delenv(_atomic.PORTABLE_ENV)
    assert _atomic.portable_files() == (os.name == "nt")


def test_fsync_path_on_the_portable_route_skips_folders_and_opens_files_read_write(
    tmp_path, monkeypatch, files_route
):
    """What Windows needs (no folder handles; fsync only of a file open for writing), and on
    the default POSIX route a folder opened and synced too."""
    opened = []
    real_open = os.open

    def record(path, flags, *args, **kwargs):
        opened.append((os.path.basename(path), flags & (os.O_RDONLY | os.O_WRONLY | os.O_RDWR)))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", record)
    f = tmp_path / "out.bin"
    f.write_bytes(b"data")
    _atomic.fsync_path(f)
    _atomic.fsync_path(tmp_path)
    portable = files_route == "portable" or os.name == "nt"
    if portable:
        assert opened == [("out.bin", os.O_RDWR)]
    else:
        assert opened == [("out.bin", os.O_RDONLY), (tmp_path.name, os.O_RDONLY)]
