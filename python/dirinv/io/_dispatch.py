"""`read_motion`: the reader of a file chosen from its suffix, else from its first bytes.

The formats are the entries of :data:`FORMATS`, in order. A format claims file suffixes
and recognises the start of a file (``sniff``, given up to 4 KiB with a UTF-8 BOM and
leading blanks removed); ``read`` turns the path and :class:`Options` into a Motion.
To add a format, write its ``read(path, options)`` and add a :class:`Format` to
:data:`FORMATS` (the CLI's folder scan takes its suffixes from there:
:func:`motion_suffixes`). When several formats claim a suffix (two kinds of ``.npz``), the
first whose ``sniff`` (and ``probe``, given the path, for formats that share a container: an
AMASS ``.npz`` has ``poses`` and ``trans`` arrays, a dirinv one a ``format`` tag) accepts
the file reads it (the first claimant if none does); a file whose suffix nobody claims goes
to the first format whose ``sniff`` and ``probe`` accept it.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, List, Optional, Tuple

from ..motion import Motion, PathLike, is_saved_motion
from .amass import is_amass_npz, read_amass
from .bvh import checked_frame_time, read_bvh
from .deepmimic import read_deepmimic
from .errors import MotionFileError
from .rig import resolve_facing

__all__ = ["FORMATS", "Format", "Options", "motion_suffixes", "read_motion"]

#: Bytes of the file's start given to ``Format.sniff``.
HEAD_BYTES = 4096


@dataclass(frozen=True)
class Options:
    """The keywords of :func:`read_motion`, handed to every format's ``read``."""

    up: str = "y"
    facing: Any = None
    lateral: Any = None
    character: Optional[PathLike] = None
    end_sites: bool = True
    root: Optional[str] = "auto"
    frame_time: Optional[float] = None


@dataclass(frozen=True)
class Format:
    """A motion file format :func:`read_motion` knows."""

    label: str  # for messages: "BVH"
    suffixes: Tuple[str, ...]  # lower case, with the dot: (".bvh",)
    sniff: Callable[[bytes], bool]  # does a file starting with these bytes have the format?
    read: Callable[[Path, Options], Motion]
    probe: Optional[Callable[[Path], bool]] = None  # a closer look, for shared containers
    #: Suffixes its files have that it does not claim (DeepMimic's .txt and .json, shared
    #: with other files: sniffed instead); a folder scan collects these too.
    found_as: Tuple[str, ...] = ()

    def accepts(self, path: Path, head: bytes) -> bool:
        """``sniff(head)`` and, if there is one, ``probe(path)``."""
        return self.sniff(head) and (self.probe is None or self.probe(path))


def _with_axes(m: Motion, opts: Options) -> Motion:
    """``m`` with the root-frame axes the caller overrides (formats that carry their own)."""
    if opts.facing is not None or opts.lateral is not None:
        m.facing, m.lateral = resolve_facing(m, opts.facing, opts.lateral)
    return m


def _read_bvh(path: Path, opts: Options) -> Motion:
    return read_bvh(
        path,
        up=opts.up,
        facing=opts.facing,
        lateral=opts.lateral,
        end_sites=opts.end_sites,
        root=opts.root,
        frame_time=opts.frame_time,
    )


def _read_deepmimic(path: Path, opts: Options) -> Motion:
    return _with_axes(read_deepmimic(path, character=opts.character), opts)


def _read_amass(path: Path, opts: Options) -> Motion:
    return _with_axes(read_amass(path), opts)


def _read_dirinv_npz(path: Path, opts: Options) -> Motion:
    """A file :meth:`Motion.save` wrote; every problem but a missing file is a MotionFileError."""
    try:
        m = Motion.load(path)
    except FileNotFoundError:
        raise
    except (ValueError, OSError, KeyError, zipfile.BadZipFile) as e:
        reason = str(e).removeprefix(f"{path}: ")
        raise MotionFileError(path, 0, f"not a readable dirinv .npz: {reason}") from None
    return _with_axes(m, opts)


FORMATS: List[Format] = [
    Format("BVH", (".bvh",), lambda head: head[:9].upper() == b"HIERARCHY", _read_bvh),
    Format(
        "DeepMimic JSON",
        (),
        lambda head: head[:1] == b"{",
        _read_deepmimic,
        found_as=(".txt", ".json"),
    ),
    Format(
        "a dirinv .npz",
        (".npz",),
        lambda head: head[:2] == b"PK",
        _read_dirinv_npz,
        is_saved_motion,
    ),
    Format("AMASS .npz", (".npz",), lambda head: head[:2] == b"PK", _read_amass, is_amass_npz),
]


def motion_suffixes() -> Tuple[str, ...]:
    """The suffixes of motion files, from :data:`FORMATS` (claimed ones and ``found_as``),
    in order and once each: what ``dirinv analyze DIR`` and ``dirinv features DIR`` collect.

    >>> motion_suffixes()
    ('.bvh', '.txt', '.json', '.npz')
    """
    found: List[str] = []
    for f in FORMATS:
        found += [s for s in f.suffixes + f.found_as if s not in found]
    return tuple(found)


def _head(path: Path) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(HEAD_BYTES).lstrip(b"\xef\xbb\xbf").lstrip()


def _choose(path: Path) -> Format:
    claimants = [f for f in FORMATS if path.suffix.lower() in f.suffixes]
    if len(claimants) == 1:
        return claimants[0]
    head = _head(path)
    for f in claimants or FORMATS:
        if f.accepts(path, head):
            return f
    if claimants:
        return claimants[0]  # its reader says what is wrong with the file
    labels = [f.label for f in FORMATS]
    expected = ", ".join(labels[:-1]) + " or " + labels[-1] if len(labels) > 1 else labels[0]
    raise MotionFileError(path, 0, f"unknown motion format (expected {expected})")


def read_motion(
    path: PathLike,
    *,
    up: str = "y",
    facing: Any = None,
    lateral: Any = None,
    character: Optional[PathLike] = None,
    end_sites: bool = True,
    root: Optional[str] = "auto",
    frame_time: Optional[float] = None,
) -> Motion:
    """Read any supported motion file: BVH, DeepMimic JSON, AMASS or a dirinv ``.npz``.

    The format comes from the extension (``.bvh``, ``.npz``) or, for others (DeepMimic
    uses ``.txt``), from the first non-blank characters (``HIERARCHY``, ``{`` or a zip
    archive's ``PK``). An ``.npz`` holding ``poses`` and ``trans`` is AMASS, read root-only
    (:func:`dirinv.read_amass` without a body model: Z-up, whatever ``up`` says); any
    other ``.npz`` must be one :meth:`dirinv.Motion.save` wrote.

    Parameters
    ----------
    path : str or Path
        The motion file.
    up : {"y", "z"}, default "y"
        World vertical of BVH files (DeepMimic is always Y-up; ``.npz`` files carry theirs).
    facing, lateral : str or array_like of 3 floats, optional
        Override the root-frame axes of any format (see :func:`dirinv.read_bvh`); when only
        one is given the other is inferred from the rest pose and made perpendicular.
    character : str or Path, optional
        DeepMimic character file (see :func:`dirinv.read_deepmimic`).
    end_sites : bool, default True
        BVH: keep End Sites as joints (see :func:`dirinv.read_bvh`).
    root : "auto", None or str, default "auto"
        BVH: the joint that becomes the root (see :func:`dirinv.read_bvh`); other formats
        have one root and refuse a joint name.
    frame_time : float, optional
        Seconds per frame instead of the file's (any format).

    Returns
    -------
    Motion
        As :func:`dirinv.read_bvh`, :func:`dirinv.read_deepmimic`,
        :func:`dirinv.read_amass` or :meth:`dirinv.Motion.load` return it: ``local_quat``
        (T, J, 4) in (x, y, z, w), ``root_pos`` (T, 3), the rig's ``facing`` and ``lateral`` axes.

    Raises
    ------
    MotionFileError
        For content no reader recognises or that its reader rejects.
    OSError
        When the file cannot be read (missing, a folder, no permission).

    Examples
    --------
    >>> import dirinv
    >>> dirinv.read_motion(dirinv.sample_path("run")).num_frames
    25
    >>> dirinv.read_motion(dirinv.sample_path("run"), facing="-z").lateral  # facing x up
    (1.0, 0.0, 0.0)
    """
    p = Path(path)
    opts = Options(
        up=up,
        facing=facing,
        lateral=lateral,
        character=character,
        end_sites=end_sites,
        root=root,
        frame_time=frame_time,
    )
    fmt = _choose(p)
    if fmt.label != "BVH" and root not in ("auto", None):
        raise ValueError(f"{p}: `root`={root!r} is for BVH files; {fmt.label} has one root.")
    m = fmt.read(p, opts)
    if frame_time is not None:
        m.frame_time = checked_frame_time(frame_time, m.frame_time)
    return m
