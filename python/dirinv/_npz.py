"""The ``.npz`` format as dirinv writes and reads it: reproducible archives, checked reads.

Reproducibility: :func:`write_npz` writes ``.npz`` archives with zip entries dated
1980-01-01 00:00:00 (``np.savez`` stamps the current time into every entry), so outputs are
byte-for-byte the same whenever and wherever they are written; :func:`atomic_savez` writes
one atomically (:mod:`dirinv._atomic`).

Checked reads: :func:`open_npz` opens an archive only after every member's ``.npy`` header
has been checked against the bytes the archive holds (:class:`NpzSizeError`), and words the
error for a file that is no archive; :func:`dirinv_format` is the one test of "is this an
``.npz`` dirinv wrote, and of what".
"""

from __future__ import annotations

import io
import math
import struct
import sys
import zipfile
import zlib
from pathlib import Path
from typing import IO, Any, Mapping, Optional, Tuple, Union

import numpy as np

from . import _core
from ._atomic import atomic_write

#: The date of every zip entry written by :func:`write_npz` (the earliest zip can store).
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def write_npz(f: IO[bytes], arrays: Mapping[str, Any], compress: bool = True) -> None:
    """Write ``arrays`` as an ``.npz`` archive to the binary file ``f``, reproducibly.

    What ``np.savez`` / ``np.savez_compressed`` write (``NAME.npy`` entries, read back by
    ``np.load``), except that every entry is dated :data:`ZIP_DATE` instead of now, so the
    bytes depend on the arrays alone. ``compress=False`` stores the entries (``ZIP_STORED``:
    as fast as copying), True deflates them (zlib, level 6, one core).

    Stored archives to a seekable file are written here, byte for byte as :mod:`zipfile`
    writes them (ZIP64 entries), but with each array's buffer written as it is and its
    CRC-32 from :func:`dirinv._core.crc32`: zipfile's own route (zlib's CRC at about 2 GB/s,
    NumPy copying the data in 16 MiB pieces) made a stored ``.npz`` cost several times
    its ``.npy``.

    >>> import io, numpy as np
    >>> buf = io.BytesIO()
    >>> write_npz(buf, {"a": np.arange(3.0)}, compress=False)
    >>> np.load(io.BytesIO(buf.getvalue()))["a"]
    array([0., 1., 2.])
    """
    if not compress and f.seekable():
        _write_stored_npz(f, arrays)
        return
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(f, mode="w", compression=method, allowZip64=True) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=ZIP_DATE)
            info.compress_type = method
            info.external_attr = _MEMBER_ATTR
            with zf.open(info, "w", force_zip64=True) as entry:
                np.lib.format.write_array(entry, np.asanyarray(value), allow_pickle=False)


#: The external attributes of every member (what np.savez's entries carry: rw-------).
_MEMBER_ATTR = 0o600 << 16
# The zip records (APPNOTE 4.3), as zipfile packs them.
_LOCAL = struct.Struct("<4s2B4HL2L2H")
_CENTRAL = struct.Struct("<4s4B4HL2L5H2L")
_END = struct.Struct("<4s4H2LH")
_END64 = struct.Struct("<4sQ2H2L4Q")
_END64_LOCATOR = struct.Struct("<4sLQL")
_ZIP64_LIMIT = (1 << 31) - 1
_ZIP64_VERSION = 45
_CREATE_SYSTEM = 0 if sys.platform == "win32" else 3  # what zipfile.ZipInfo records


def _npy_parts(value: Any) -> Tuple[bytes, Any]:
    """The ``.npy`` bytes of ``value`` as (header, data): data is the array's own buffer
    (as uint8, no copy) for a plain C-contiguous array, else everything is in the header."""
    arr = np.asanyarray(value)
    fmt = np.lib.format
    out = io.BytesIO()
    if type(arr) is not np.ndarray or arr.dtype.hasobject or not arr.flags.c_contiguous:
        fmt.write_array(out, arr, allow_pickle=False)
        return out.getvalue(), np.empty(0, np.uint8)
    header = fmt.header_data_from_array_1_0(arr)
    try:  # the version write_array picks: 1.0 unless the header does not fit
        fmt.write_array_header_1_0(out, header)
    except ValueError:
        out = io.BytesIO()
        fmt.write_array_header_2_0(out, header)
    return out.getvalue(), arr.reshape(-1).view(np.uint8)


def _write_stored_npz(f: IO[bytes], arrays: Mapping[str, Any]) -> None:
    """:func:`write_npz` with ``compress=False`` to the seekable ``f`` (see there)."""
    y, mo, d, h, mi, sec = ZIP_DATE
    dosdate, dostime = (y - 1980) << 9 | mo << 5 | d, h << 11 | mi << 5 | sec // 2
    central = []
    start = f.tell()
    for name, value in arrays.items():
        header, data = _npy_parts(value)
        size = len(header) + data.nbytes
        crc = _core.crc32(data, _core.crc32(np.frombuffer(header, np.uint8)))
        try:
            fname, flags = f"{name}.npy".encode("ascii"), 0
        except UnicodeEncodeError:
            fname, flags = f"{name}.npy".encode(), 0x800
        offset = f.tell() - start
        extra = struct.pack("<HHQQ", 1, 16, size, size)
        f.write(_LOCAL.pack(
            b"PK\x03\x04", _ZIP64_VERSION, 0, flags, zipfile.ZIP_STORED, dostime, dosdate,
            crc, 0xFFFFFFFF, 0xFFFFFFFF, len(fname), len(extra),
        ))  # fmt: skip
        f.write(fname + extra + header)
        f.write(data)
        big = [size, size] if size > _ZIP64_LIMIT else []
        at = [offset] if offset > _ZIP64_LIMIT else []
        zip64 = big + at
        cextra = struct.pack("<HH" + "Q" * len(zip64), 1, 8 * len(zip64), *zip64) if zip64 else b""
        central.append(_CENTRAL.pack(
            b"PK\x01\x02", _ZIP64_VERSION, _CREATE_SYSTEM, _ZIP64_VERSION, 0, flags,
            zipfile.ZIP_STORED, dostime, dosdate, crc, 0xFFFFFFFF if big else size,
            0xFFFFFFFF if big else size, len(fname), len(cextra), 0, 0, 0, _MEMBER_ATTR,
            0xFFFFFFFF if at else offset,
        ) + fname + cextra)  # fmt: skip
    cd_offset = f.tell() - start
    for record in central:
        f.write(record)
    count, cd_size = len(central), f.tell() - start - cd_offset
    if count > 0xFFFF or cd_offset > _ZIP64_LIMIT or cd_size > _ZIP64_LIMIT:
        end64 = f.tell() - start
        f.write(_END64.pack(
            b"PK\x06\x06", 44, _ZIP64_VERSION, _ZIP64_VERSION, 0, 0, count, count,
            cd_size, cd_offset,
        ))  # fmt: skip
        f.write(_END64_LOCATOR.pack(b"PK\x06\x07", 0, end64, 1))
        count, cd_size = min(count, 0xFFFF), min(cd_size, 0xFFFFFFFF)
        cd_offset = min(cd_offset, 0xFFFFFFFF)
    f.write(_END.pack(b"PK\x05\x06", 0, 0, count, count, cd_size, cd_offset, 0))


def npz_path(path: Union[str, Path]) -> Path:
    """``path`` with ``.npz`` appended unless it already ends so (what ``np.savez`` does)."""
    path = Path(path)
    return path if path.suffix == ".npz" else Path(f"{path}.npz")


def atomic_savez(
    path: Union[str, Path], *, compress: bool = True, sync: bool = True, **arrays: Any
) -> Path:
    """:func:`write_npz` of ``arrays`` to ``path`` (``.npz`` appended if missing), atomically;
    returns the path written."""
    path = npz_path(path)
    return atomic_write(path, lambda f: write_npz(f, arrays, compress), sync)


class NpzSizeError(ValueError):
    """An ``.npz`` member whose ``.npy`` header claims more data than the archive holds."""

    def __init__(self, path: Any, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.reason = reason


#: Deflate expands at most ~1032:1; a member claiming more than this ratio is a lie.
_MAX_DEFLATE_RATIO = 1100


def _check_sizes(z: Any, path: Any) -> None:
    """Every ``.npy`` member's claimed shape against the bytes the archive holds for it, so
    that ``z[key]`` never allocates for data that is not there (NumPy allocates the whole
    claimed array before it reads)."""
    fmt = np.lib.format
    for info in z.zip.infolist():
        if not info.filename.endswith(".npy"):
            continue
        held = info.file_size
        if info.compress_type != zipfile.ZIP_STORED:
            held = min(held, info.compress_size * _MAX_DEFLATE_RATIO + 1024)
        try:
            with z.zip.open(info) as f:
                version = fmt.read_magic(f)
                read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
                shape, _, dtype = read(f)
                start = f.tell()
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error):
            continue  # np.load words the error when the member is read
        claimed = math.prod(shape) * dtype.itemsize
        if claimed > held - start:
            raise NpzSizeError(
                path, f"{info.filename[:-4]!r} claims shape {tuple(shape)} of {dtype} "
                f"({claimed} bytes), but the archive holds {max(held - start, 0)} bytes for it"
            )  # fmt: skip


def open_npz(path: Any, what: str) -> Any:
    """``np.load(path)`` of an ``.npz`` archive, or a ValueError naming the file and ``what``
    it should have been (NumPy's own message for a text file talks about pickles).

    Every member's ``.npy`` header is checked against the bytes the archive holds for it
    first (:class:`NpzSizeError`): a crafted header cannot make a read allocate more than
    the file itself backs."""
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        if isinstance(e, (FileNotFoundError, IsADirectoryError, PermissionError)):
            raise
        raise ValueError(f"{path}: not a dirinv {what} file (not an .npz archive).") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: not a dirinv {what} file (a single .npy array, not an .npz).")
    try:
        _check_sizes(z, path)
    except BaseException:
        z.close()
        raise
    return z


def dirinv_format(path: Any) -> Optional[str]:
    """The ``format`` tag of an ``.npz`` dirinv wrote (``"dirinv.Motion/1"``,
    ``"dirinv.Features/1"``); None for any other file: not an archive, no ``format`` member,
    or one that is not a ``"dirinv."`` string. Only that member is read.

    >>> import tempfile, numpy as np
    >>> from pathlib import Path
    >>> d = Path(tempfile.mkdtemp())
    >>> np.savez(d / "x.npz", format="dirinv.Motion/1"); np.savez(d / "y.npz", a=np.ones(2))
    >>> dirinv_format(d / "x.npz"), dirinv_format(d / "y.npz"), dirinv_format(d / "none.npz")
    ('dirinv.Motion/1', None, None)
    """
    try:
        with zipfile.ZipFile(path) as zf:
            if "format.npy" not in zf.namelist():
                return None
            with zf.open("format.npy") as f:
                tag = np.lib.format.read_array(f, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error):
        return None
    if tag.ndim != 0 or tag.dtype.kind != "U" or not str(tag).startswith("dirinv."):
        return None
    return str(tag)
