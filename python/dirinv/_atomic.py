"""Atomic file output: nothing half-written survives a crash, Ctrl-C or ``kill -9``.

On Linux each output is written to an unnamed ``O_TMPFILE`` in its own folder and linked
into place when complete, so a process killed at any moment leaves no file behind (a
half-written unnamed file has no name to leave). Replacing an existing file links the
finished file under a hidden temporary name (``.NAME.XXXX.dirinv-tmp``) and renames it over
the target; elsewhere (no ``O_TMPFILE``: macOS, some filesystems) the whole write goes to
such a named temporary. Only a kill between those two steps can leave one;
:func:`clean_temporaries` removes them (the corpus job calls it on start), and
:func:`is_complete` tells a whole output from one a power cut left without its data.

Portability: the ``O_TMPFILE`` route and the fsync of a folder (through a descriptor of the
folder) are Linux and POSIX features; Windows has neither, and there every write takes the
named temporary and folders are not synced (:func:`fsync_path`). ``DIRINV_PORTABLE_FILES=1``
in the environment makes Linux take that same route (:func:`portable_files`, read at every
write, so worker processes follow it), which is how the tests check it.

What is written is the caller's: :func:`atomic_write` runs a ``write(f)`` callback
(:mod:`dirinv._npz` passes its ``.npz`` writer).
"""

from __future__ import annotations

import errno
import math
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any, BinaryIO, Callable, List, Union

import numpy as np

#: Suffix of the named temporaries (kept distinctive so cleaning never touches user files).
TMP_SUFFIX = ".dirinv-tmp"

#: The environment variable that forces the portable route (see the module docstring).
PORTABLE_ENV = "DIRINV_PORTABLE_FILES"

_O_TMPFILE = getattr(os, "O_TMPFILE", 0)
# errnos meaning "this filesystem / kernel has no O_TMPFILE": use a named temporary instead.
_NO_TMPFILE = {errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL, errno.ENOENT, errno.ENOSYS}


def portable_files() -> bool:
    """Whether writes and syncs use only what Windows also has (a named temporary and
    ``os.replace``; no folder fsync): on Windows, or when ``DIRINV_PORTABLE_FILES`` is set
    to anything but ``""`` or ``"0"`` (read at each call).

    >>> import os
    >>> portable_files() == (os.name == "nt" or os.environ.get(PORTABLE_ENV, "0") != "0")
    True
    """
    return os.name == "nt" or os.environ.get(PORTABLE_ENV, "") not in ("", "0")


def _umask_mode() -> int:
    """0o666 less the process umask: the mode a plain ``open(path, "w")`` would give."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _unlink_quietly(path: str) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _write_fd(fd: int, write: Callable[[BinaryIO], None], sync: bool) -> None:
    """``write`` into the open descriptor ``fd`` (closed afterwards), then flush (+ fsync)."""
    with os.fdopen(fd, "wb") as f:
        write(f)
        f.flush()
        if sync:
            os.fsync(f.fileno())


def _named_temp(path: Path) -> str:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    os.close(fd)
    return tmp


def _linkat(fd_path: str, path: Path) -> None:
    """linkat(AT_SYMLINK_FOLLOW) of ``/proc/self/fd/N``: names the unnamed file, atomically.
    (A dst_dir_fd makes ``os.link`` call linkat; plain link(2) would not follow the link.)"""
    dfd = os.open(path.parent, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.link(fd_path, path.name, dst_dir_fd=dfd, follow_symlinks=True)
    finally:
        os.close(dfd)


def _link_into_place(fd_path: str, path: Path) -> None:
    """Give the finished unnamed file ``fd_path`` (``/proc/self/fd/N``) the name ``path``."""
    try:
        _linkat(fd_path, path)
        return
    except FileExistsError:
        pass
    tmp = _named_temp(path)
    try:
        os.unlink(tmp)  # linkat needs a free name; mkstemp only reserved a unique one
        _linkat(fd_path, Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        _unlink_quietly(tmp)
        raise


def _atomic_write_tmpfile(path: Path, write: Callable[[BinaryIO], None], sync: bool) -> bool:
    """The O_TMPFILE route; False if this system or filesystem cannot do it."""
    if not _O_TMPFILE or portable_files() or not os.path.isdir("/proc/self/fd"):
        return False
    try:
        fd = os.open(path.parent, os.O_WRONLY | _O_TMPFILE | getattr(os, "O_CLOEXEC", 0), 0o666)
    except OSError as e:
        if e.errno in _NO_TMPFILE:
            return False
        raise
    keep = os.dup(fd)  # the link needs the file open after the writer closed its handle
    try:
        _write_fd(fd, write, sync)
        _link_into_place(f"/proc/self/fd/{keep}", path)
    finally:
        os.close(keep)
    return True


def atomic_write(path: Path, write: Callable[[BinaryIO], None], sync: bool = True) -> Path:
    """Runs ``write(f)`` on an unnamed (else hidden temporary) file in ``path``'s folder,
    syncs it (unless ``sync`` is False), then puts it in place under ``path``; on any failure
    (Ctrl-C too) nothing is left behind."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if _atomic_write_tmpfile(path, write, sync):
        return path
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    try:
        _write_fd(fd, write, sync)
        os.chmod(tmp, _umask_mode())  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        _unlink_quietly(tmp)
        raise
    return path


def clean_temporaries(folder: Union[str, Path]) -> List[Path]:
    """Remove the hidden ``.*.dirinv-tmp`` files that an interrupted write left in ``folder``
    and its subfolders; returns what was removed (nothing if the folder does not exist)."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for p in folder.rglob(f".*{TMP_SUFFIX}"):
        if p.is_file():
            _unlink_quietly(str(p))
            removed.append(p)
    return removed


def atomic_save_npy(path: Union[str, Path], array: Any) -> Path:
    """``np.save`` of one array to ``path``, atomically; returns the path written."""
    return atomic_write(Path(path), lambda f: np.save(f, np.asarray(array), allow_pickle=False))


def atomic_write_bytes(path: Union[str, Path], data: bytes) -> Path:
    """Write ``data`` to ``path``, atomically; returns the path written."""

    def write(f: BinaryIO) -> None:
        f.write(data)

    return atomic_write(Path(path), write)


def fsync_path(path: Union[str, Path]) -> None:
    """fsync the file (or folder) at ``path``: makes an output written with ``sync=False``
    durable later, from any thread or process (the page cache is the system's). Windows
    syncs only files opened for writing and cannot open a folder: there (and under
    :func:`portable_files`) a folder is left alone and a file is opened read-write."""
    is_dir = os.path.isdir(path)
    portable = portable_files()
    if is_dir and portable:
        return
    if is_dir:
        flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)
    else:
        flags = os.O_RDWR if portable else os.O_RDONLY
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def is_complete(path: Union[str, Path]) -> bool:
    """Whether the output at ``path`` is whole: an ``.npz`` whose zip directory reads and
    whose members lie inside the file, an ``.npy`` holding all the data its header claims;
    any other existing file. A file cut short (a power cut before it was synced can leave a
    name with no data) is not.

    >>> import tempfile, numpy as np
    >>> p = Path(tempfile.mkdtemp()) / "a.npy"
    >>> np.save(p, np.arange(4.0)); is_complete(p)
    True
    >>> p.write_bytes(p.read_bytes()[:-8]) and is_complete(p)
    False
    """
    p = Path(path)
    try:
        size = p.stat().st_size
        if p.suffix == ".npz":
            with zipfile.ZipFile(p) as z:
                return all(i.header_offset + i.compress_size < size for i in z.infolist())
        if p.suffix == ".npy":
            fmt = np.lib.format
            with open(p, "rb") as f:
                version = fmt.read_magic(f)
                read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
                shape, _, dtype = read(f)
                return f.tell() + math.prod(shape) * dtype.itemsize == size
        return p.is_file()
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return False
