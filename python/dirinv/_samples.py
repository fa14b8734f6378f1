"""Sample clips shipped inside the package (DeepMimic humanoid, MIT licence).

The files under ``dirinv/data/deepmimic`` come from the public DeepMimic repository,
copyright (c) 2018 Xue Bin Peng, MIT licence; the licence text travels with them
(``dirinv/data/deepmimic/LICENSE.txt``).
"""

from __future__ import annotations

from pathlib import Path
from typing import List

_DATA = Path(__file__).parent / "data"


def samples() -> List[Path]:
    """Paths of the bundled sample motion clips, sorted by name.

    Parameters
    ----------
    None

    Returns
    -------
    list of pathlib.Path
        The DeepMimic clips (Y-up, (w, x, y, z) in the file; read them with
        :func:`dirinv.read_motion`), without the character file.

    Examples
    --------
    >>> import dirinv
    >>> [p.name for p in dirinv.samples()][:2]
    ['humanoid3d_backflip.txt', 'humanoid3d_crawl.txt']
    """
    return sorted(
        p for p in (_DATA / "deepmimic").glob("humanoid3d_*.txt") if "character" not in p.name
    )


def sample_path(name: str) -> Path:
    """Path of one bundled file by short or full name ("walk", "humanoid3d_walk.txt", "character").

    Parameters
    ----------
    name : str
        A clip's short name ("walk", "backflip"), its file name, or "character" (the
        DeepMimic humanoid skeleton the clips are read with).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        Listing the available names when there is no such sample.

    Examples
    --------
    >>> import dirinv
    >>> dirinv.sample_path("walk").name
    'humanoid3d_walk.txt'
    """
    for cand in (name, f"humanoid3d_{name}.txt", f"{name}.txt"):
        p = _DATA / "deepmimic" / cand
        if p.is_file():
            return p
    names = [p.stem.replace("humanoid3d_", "") for p in samples()] + ["character"]
    raise FileNotFoundError(f"No bundled sample {name!r}; available: {', '.join(names)}.")
