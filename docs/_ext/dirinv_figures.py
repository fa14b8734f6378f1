"""The manual's figures, drawn with dirinv's own plotting code when the manual is built.

Each figure is a function of the bundled DeepMimic clips (``dirinv.sample_path``; the same
files as ``../shared/data/deepmimic``), written to ``docs/_generated/`` (not committed) on
every build. The README's one figure is the first of them, committed as
``docs/_static/backflip_sphere.png``; regenerate it with
``python docs/_ext/dirinv_figures.py --readme``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Callable, Dict

HERE = Path(__file__).resolve().parent
DOCS = HERE.parent
README_FIGURE = DOCS / "_static" / "backflip_sphere.png"


def _motion(name: str) -> Any:
    import dirinv

    return dirinv.read_motion(dirinv.sample_path(name))


def backflip_sphere(path: Path, dpi: int = 75) -> None:
    """The backflip's p_t on the sphere, the facing axis and the exact optimum, X's field."""
    import dirinv
    from dirinv.plot import plot_sphere

    m = _motion("backflip")
    best = dirinv.motion_direction(m)
    plot_sphere(
        m,
        {"facing +X": "x", "motion direction": best},
        field="facing +X",
        path=path,
        dpi=dpi,
        title="DeepMimic backflip: the vertical seen from the root",
    )


def field_x(path: Path) -> None:
    """The paper's picture for X: the heading field of r = +X, singular at +-X."""
    from dirinv.plot import plot_sphere

    plot_sphere(_motion("crawl"), {"X": "x"}, field="X", path=path, title="r = +X (facing)")


def field_z(path: Path) -> None:
    """The same clip under r = +Z: singular at +-Z instead, and the trajectory stays clear."""
    from dirinv.plot import plot_sphere

    plot_sphere(_motion("crawl"), {"Z": "z"}, field="Z", path=path, title="r = +Z (lateral)")


def crawl_clearance(path: Path) -> None:
    from dirinv.plot import plot_clearance

    m = _motion("crawl")
    plot_clearance(m, {"facing +X": "x", "lateral +Z": "z", "exact": "exact"}, path=path)


def getup_features(path: Path) -> None:
    from dirinv.plot import plot_feature_dif_dim

    plot_feature_dif_dim(_motion("getup_faceup"), path=path)


FIGURES: Dict[str, Callable[[Path], None]] = {
    "field_x.png": field_x,
    "field_z.png": field_z,
    "crawl_clearance.png": crawl_clearance,
    "getup_features.png": getup_features,
}


def generate(app: Any) -> None:
    out = Path(app.srcdir) / "_generated"
    out.mkdir(exist_ok=True)
    for name, draw in FIGURES.items():
        draw(out / name)


def setup(app: Any) -> Dict[str, Any]:
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


if __name__ == "__main__":
    if sys.argv[1:] != ["--readme"]:
        sys.exit("usage: python docs/_ext/dirinv_figures.py --readme")
    backflip_sphere(README_FIGURE)
    print(README_FIGURE)
