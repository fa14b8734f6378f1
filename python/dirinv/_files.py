"""Atomic file output: nothing half-written survives a crash or Ctrl-C."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, BinaryIO, Callable, Union

import numpy as np


def _umask_mode() -> int:
    """0o666 less the process umask: the mode a plain ``open(path, "w")`` would give."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _atomic_write(path: Path, write: Callable[[BinaryIO], None]) -> Path:
    """Runs ``write(f)`` on a temporary file beside ``path``, syncs it, then renames it into
    place; on any failure (Ctrl-C too) the temporary file is removed and nothing is left."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _umask_mode())  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_savez(path: Union[str, Path], **arrays: Any) -> Path:
    """``np.savez_compressed`` into a temporary file in the same folder, then ``os.replace``."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
    return _atomic_write(path, lambda f: np.savez_compressed(f, **arrays))


def atomic_save_npy(path: Union[str, Path], array: Any) -> Path:
    """``np.save`` of one array into a temporary file beside ``path``, then ``os.replace``."""
    return _atomic_write(Path(path), lambda f: np.save(f, np.asarray(array), allow_pickle=False))


def atomic_write_bytes(path: Union[str, Path], data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file and ``os.replace``."""
    def write(f: BinaryIO) -> None:
        f.write(data)

    return _atomic_write(Path(path), write)


def open_npz(path: Any, what: str) -> Any:
    """``np.load(path)`` of an ``.npz`` archive, or a ValueError naming the file and ``what``
    it should have been (NumPy's own message for a text file talks about pickles)."""
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as e:
        if isinstance(e, (FileNotFoundError, IsADirectoryError, PermissionError)):
            raise
        raise ValueError(f"{path}: not a dirinv {what} file (not an .npz archive).") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: not a dirinv {what} file (a single .npy array, not an .npz).")
    return z
